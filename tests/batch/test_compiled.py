"""The compiled paths change nothing: the parallel twins of the kernels give the serial ones'
run, the keyed draws of several streams are the single-stream draws, the phase timers time
only when asked."""

from __future__ import annotations

import hashlib

import numba
import numpy as np
import pytest
from swarm_pso_apf import compiled
from swarm_pso_apf.keyed_random import normal, normal_streams, uniform, uniform_streams
from swarm_sim.batch.engine import simulate
from swarm_sim.scenario.scenario import load_scenario
from swarm_sim.world.timing import Phases


def _digest(least: int, monkeypatch: pytest.MonkeyPatch) -> tuple[str, int]:
    monkeypatch.setattr(compiled, 'PARALLEL_MIN', least)
    h = hashlib.sha256()
    s = load_scenario('fig10_mine').with_overrides(robots=8, seed=3, max_steps=400)
    r = simulate(s, on_step=lambda w: h.update(w.truth.tobytes() + w.odometry.tobytes()))
    return h.hexdigest(), r.steps


@pytest.mark.skipif(numba.get_num_threads() < 2, reason='one thread: no parallel twin runs')
def test_the_parallel_kernels_give_the_serial_run(monkeypatch: pytest.MonkeyPatch) -> None:
    # PARALLEL_MIN 0: every kernel of the 8-robot run takes its parallel twin (rays, the
    # discs' substeps, Algorithm 2, Box-Muller), spread over the threads.
    serial, steps = _digest(10**9, monkeypatch)
    parallel, steps_parallel = _digest(0, monkeypatch)
    assert steps == steps_parallel == 400
    assert parallel == serial


def test_draws_of_several_streams_are_the_single_stream_draws() -> None:
    ids = np.arange(7)
    both = normal_streams(3, ids, 9, (2, 4), n=3)
    assert both.shape == (2, 7, 3)
    assert np.array_equal(both[0], normal(3, ids, 9, 2, n=3))
    assert np.array_equal(both[1], normal(3, ids, 9, 4, n=3))
    # the source's emissions: one key per period, two streams
    periods = np.arange(5)
    u = uniform_streams(11, 2**32 - 1, periods, (5, 6))
    assert u.shape == (2, 5, 1)
    assert np.array_equal(u[1], uniform(11, 2**32 - 1, periods, 6))
    assert not np.array_equal(u[0], u[1])


def test_phase_timers_time_only_when_enabled() -> None:
    off, on = Phases(), Phases(enabled=True)
    for phases in (off, on):
        for _ in range(3):
            with phases('rays'):
                sum(range(1000))
        with phases('radio'):
            pass
    assert off.seconds == {}
    assert set(on.seconds) == {'rays', 'radio'} and on.seconds['rays'] > 0.0
