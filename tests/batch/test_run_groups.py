"""Runs stepped together in one world (engine.simulate_runs, World's run axis) are each the run
they are alone, bit for bit: outcomes and every step's poses, whatever ends when."""

from __future__ import annotations

import hashlib

import pytest
from swarm_sim.batch import batch
from swarm_sim.batch.batch import Job, job_scenario, run_batch
from swarm_sim.batch.engine import simulate, simulate_runs
from swarm_sim.errors import SimError
from swarm_sim.world.outcome import Faults

FAULTS = Faults(beacon_loss=0.3, occlusion=True, sensor_dropout=0.1, kill=(1,),
                kill_at_step=150)


def _solo(name: str, strategy: str, robots: int, seeds: list[int], faults: Faults,
          steps: int) -> tuple[list, list[str]]:
    results, digests = [], []
    for seed in seeds:
        h = hashlib.sha256()
        s = job_scenario(Job(name, strategy, robots, seed, faults, max_steps=steps))
        results.append(simulate(s, seed, faults,
                                on_step=lambda w, h=h: h.update(w.truth.tobytes()
                                                                + w.odometry.tobytes())))
        digests.append(h.hexdigest())
    return results, digests


def _together(name: str, strategy: str, robots: int, seeds: list[int], faults: Faults,
              steps: int) -> tuple[list, list[str]]:
    hashes = [hashlib.sha256() for _ in seeds]

    def on_step(w) -> None:  # each run's slice, up to and including the step it ended
        for r, run in enumerate(w.results()):
            if not w.run_over(r) or run.steps == w.step:
                a, b = w.runs[r], w.runs[r + 1]
                hashes[r].update(w.truth[a:b].tobytes() + w.odometry[a:b].tobytes())

    scenarios = [job_scenario(Job(name, strategy, robots, seed, faults, max_steps=steps))
                 for seed in seeds]
    results = simulate_runs(scenarios, seeds, faults, on_step=on_step)
    return results, [h.hexdigest() for h in hashes]


@pytest.mark.parametrize(('name', 'strategy', 'robots', 'faults', 'steps'), [
    ('fig10_mine', 'fusion-pso', 5, Faults(), 700),
    ('fig10_mine', 'gas-only-pso', 3, Faults(), 1500),  # seed 7 finds at step 701: ends first
    ('fig10_mine', 'fusion-pso', 6, FAULTS, 600),
    ('mine_panel', 'robust-fusion', 3, Faults(), 250),
])
def test_runs_stepped_together_are_their_solo_runs(name, strategy, robots, faults, steps) -> None:
    seeds = [1, 2, 3, 7]
    alone, alone_digests = _solo(name, strategy, robots, seeds, faults, steps)
    together, together_digests = _together(name, strategy, robots, seeds, faults, steps)
    assert together == alone
    assert together_digests == alone_digests
    if strategy == 'gas-only-pso':
        assert sorted({r.steps for r in alone}) == [701, 1500]  # the case is what it says


def test_a_batch_writes_the_same_rows_whatever_the_grouping(monkeypatch) -> None:
    jobs = [Job('fig10_mine', 'fusion-pso', n, seed, max_steps=400)
            for n in (3, 5) for seed in (1, 2, 3)]
    grouped = run_batch(jobs)
    monkeypatch.setattr(batch, 'GROUP', 1)
    assert run_batch(jobs) == grouped
    assert [r['seed'] for r in grouped] == [1, 2, 3, 1, 2, 3]


def test_groups_are_runs_of_one_configuration() -> None:
    jobs = [Job('a', 's', 3, 1), Job('a', 's', 5, 1), Job('a', 's', 3, 2), Job('a', 's', 3, 3),
            Job('a', 's', 3, 4, Faults(beacon_loss=0.3))]
    # one worker: groups of at most half a configuration's runs (so that two workers would
    # each get one), in the order the configurations first appear
    assert batch._groups(jobs, 1) == [[0, 2], [3], [1], [4]]
    assert batch._groups(jobs, 2) == [[0], [2], [3], [1], [4]]
    many = [Job('a', 's', 3, seed) for seed in range(40)]
    assert [len(g) for g in batch._groups(many, 1)] == [batch.GROUP] * (40 // batch.GROUP)


def test_only_runs_of_one_scenario_step_together() -> None:
    a = job_scenario(Job('fig10_mine', 'fusion-pso', 3, 1, max_steps=10))
    b = job_scenario(Job('fig10_mine', 'fusion-pso', 3, 2, max_steps=20))
    with pytest.raises(SimError, match='share their scenario'):
        simulate_runs([a, b], [1, 2])
