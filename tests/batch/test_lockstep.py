"""The engine's step in one compiled call (``lockstep_kernel``) against the step part by part
(the world's observe, transmit and advance around the fusion's and the controller's functions,
as the nodes call them): the same run, step by step, in every configuration it serves."""

from __future__ import annotations

import hashlib
from collections.abc import Callable

import numpy as np
import pytest
from swarm_pso_apf.keyed_random import Stream, normal, normal_picked_kernel
from swarm_sim.batch import engine
from swarm_sim.batch.engine import simulate_runs
from swarm_sim.scenario.scenario import Scenario, apply_strategy, load_scenario
from swarm_sim.sim.world import World
from swarm_sim.world.outcome import Faults
from swarm_sim.world.timing import Phases


def _trace() -> tuple[Callable[[World], None], list[bytes]]:
    """An on_step that keeps every step's poses, odometry, distances, liveness and counters."""
    steps: list[bytes] = []

    def on_step(w: World) -> None:
        h = hashlib.sha256()
        for a in (w.truth, w.odometry, w.distance, w.alive, w.generations):
            h.update(np.ascontiguousarray(a).tobytes())
        h.update(repr((w.step, w.beacons_sent, w.beacons_delivered, w.first_detection_step,
                       w.contacts.total, w.found)).encode())
        steps.append(h.digest())

    return on_step, steps


def _both(monkeypatch: pytest.MonkeyPatch, scenarios: list[Scenario], seeds: list[int],
          faults: Faults) -> None:
    calls = []
    step = engine._Robots.step_whole

    def counted(self: engine._Robots) -> None:
        calls.append(1)
        step(self)

    monkeypatch.setattr(engine._Robots, 'step_whole', counted)
    fused, fused_steps = _trace()
    a = simulate_runs(scenarios, seeds, faults, on_step=fused)
    assert len(calls) == len(fused_steps) - 1 > 0  # the compiled step did run every step
    parts, part_steps = _trace()
    b = simulate_runs(scenarios, seeds, faults, on_step=parts, phases=Phases(enabled=True))
    assert len(calls) == len(fused_steps) - 1  # and the timed run went part by part
    first = next((k for k, (x, y) in enumerate(zip(fused_steps, part_steps, strict=False))
                  if x != y), None)
    assert first is None and len(fused_steps) == len(part_steps), f'differ from step {first}'
    assert [r.as_dict() for r in a] == [r.as_dict() for r in b]


@pytest.mark.parametrize('strategy', ['fusion-pso', 'gas-only-pso', 'no-apf', 'random-walk'])
def test_compiled_step_equals_the_step_part_by_part(monkeypatch: pytest.MonkeyPatch,
                                                    strategy: str) -> None:
    s = apply_strategy(load_scenario('fig10_mine').with_overrides(max_steps=400), strategy)
    _both(monkeypatch, [s], [s.seed], Faults())


def test_compiled_step_with_every_fault(monkeypatch: pytest.MonkeyPatch) -> None:
    s = load_scenario('fig10_mine').with_overrides(max_steps=400, robots=8)
    faults = Faults(beacon_loss=0.3, occlusion=True, sensor_dropout=0.2, kill=(1, 4),
                    kill_at_step=150)
    _both(monkeypatch, [s], [s.seed], faults)


def test_compiled_step_of_runs_stepped_together(monkeypatch: pytest.MonkeyPatch) -> None:
    base = load_scenario('fig10_mine').with_overrides(max_steps=300)
    seeds = [3, 4, 5]
    _both(monkeypatch, [base.with_overrides(seed=v) for v in seeds], seeds,
          Faults(beacon_loss=0.2, occlusion=True))


@pytest.mark.parametrize('strategy', ['robust-fusion', 'robust-fusion-no-localise'])
def test_compiled_step_of_the_exploration_equals_the_step_part_by_part(
        monkeypatch: pytest.MonkeyPatch, strategy: str) -> None:
    s = apply_strategy(load_scenario('fig10_mine').with_overrides(max_steps=400), strategy)
    _both(monkeypatch, [s], [s.seed], Faults())


def test_compiled_exploration_of_runs_stepped_together_with_faults(
        monkeypatch: pytest.MonkeyPatch) -> None:
    base = apply_strategy(load_scenario('mine_panel').with_overrides(max_steps=300),
                          'robust-fusion')
    seeds = [2, 3]
    _both(monkeypatch, [base.with_overrides(seed=v) for v in seeds], seeds,
          Faults(beacon_loss=0.2, occlusion=True, sensor_dropout=0.1, kill=(1,),
                 kill_at_step=100))


def test_picked_normal_draws_are_those_of_the_full_table() -> None:
    rng = np.random.default_rng(11)
    n, robots = 16, 37
    rows = np.sort(rng.integers(0, robots, 300)).astype(np.intp)
    cols = rng.integers(0, n, 300).astype(np.intp)
    table = normal(5, np.arange(robots, dtype=np.int64), 9, Stream.RAY_NOISE, n)
    seed = np.array([5], dtype=np.uint64)
    keys = np.arange(robots, dtype=np.uint64)
    step = np.array([9], dtype=np.uint64)
    for parallel in (False, True):
        got = normal_picked_kernel(seed, keys, step, np.uint64(Stream.RAY_NOISE), n, rows, cols,
                                   parallel)
        assert np.array_equal(got, table[rows, cols])
