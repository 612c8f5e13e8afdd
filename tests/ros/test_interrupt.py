"""Ctrl-C at any moment of a run's start-up: the run folder holds a bag that opens (no step in
it) and a summary saying how far the run got, the command exits 130, the summary it prints
names only files that exist, and no process is left."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import pytest
from graph_helpers import our_processes, start_run
from swarm_sim.ros.run_end import bag_opens


@pytest.mark.parametrize(('processes', 'after'), [(False, 0.5), (False, 2.5), (True, 0.5),
                                                  (True, 2.5), (True, 5.0)],
                         ids=['composed-0.5s', 'composed-2.5s', 'processes-0.5s',
                              'processes-2.5s', 'processes-5s'])
def test_ctrl_c_during_the_start_leaves_a_whole_run_folder(tmp_path: Path, processes: bool,
                                                           after: float) -> None:
    run_dir = tmp_path / 'run'
    proc = start_run(run_dir, processes)
    time.sleep(after)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=90)
    assert proc.returncode == 130, out + err
    assert 'Traceback' not in err, err
    assert bag_opens(run_dir / 'bag'), sorted(p.name for p in run_dir.iterdir())
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert summary['interrupted'] is True
    assert isinstance(summary['steps'], int) and summary['steps'] >= 0
    for line in out.splitlines():
        if line.startswith('bag:'):
            assert Path(line.split()[1]).exists(), line
    assert not our_processes(str(run_dir))


def test_ctrl_c_before_the_launcher_holds_it_still_leaves_a_run_folder(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The scenario is loaded and the launcher has not yet held the signals to make the run
    folder (its imports, on a busy machine, for a second or more): a Ctrl-C there comes out of
    the launcher as a KeyboardInterrupt, and the command still leaves a whole folder."""
    from swarm_sim import cli
    from swarm_sim.ros import launcher

    def interrupted(*args: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(launcher, 'run', interrupted)
    run_dir = tmp_path / 'run'
    assert cli.main(['run', 'fig10_mine', '--record', str(run_dir), '--no-plot']) == 130
    assert bag_opens(run_dir / 'bag'), sorted(p.name for p in tmp_path.iterdir())
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert summary['interrupted'] is True and summary['steps'] == 0
    assert summary['scenario'] == 'fig10_mine' and summary['robots'] == 5
