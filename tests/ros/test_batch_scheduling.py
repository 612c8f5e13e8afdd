"""A lockstep --processes run is a batch job: the launcher and every process it starts run
under SCHED_BATCH (launcher.batch_scheduling), and the caller's policy comes back after."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from swarm_sim.ros.launcher import batch_scheduling

CHILD = [sys.executable, '-c', 'import os; print(os.sched_getscheduler(0))']


def test_the_block_and_its_children_run_batch_and_the_policy_comes_back() -> None:
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
    with batch_scheduling(True) as on:
        if not on:
            pytest.skip('this machine does not let a process take SCHED_BATCH')
        assert os.sched_getscheduler(0) == os.SCHED_BATCH
        child = int(subprocess.run(CHILD, capture_output=True, text=True, check=True).stdout)
        assert child == os.SCHED_BATCH  # a node process started by the launcher inherits it
    assert os.sched_getscheduler(0) == os.SCHED_OTHER


def test_disabled_it_changes_nothing() -> None:
    with batch_scheduling(False) as on:
        assert not on
        assert os.sched_getscheduler(0) == os.SCHED_OTHER
        child = int(subprocess.run(CHILD, capture_output=True, text=True, check=True).stdout)
        assert child == os.SCHED_OTHER
