"""``swarm bench``: how fast the batch engine and the ROS graph run, and how cost grows with N.

Every figure is measured on the machine it runs on and written to ``bench/results.json`` with
that machine's description; a markdown table is printed. Nothing here is a test: no duration
is asserted anywhere.

The scenario grows with the swarm at constant robot density: the paper's Fig. 10 mine section
(30 m x 30 m of 3 m roadways, ``fig10_mine``) tiled into a square of ``ceil(N / 5)`` sections,
five robots per section as in the demo, all 16 rays, the three signals, fusion, PSO and APF at
dt = 0.1 s. The miner is in the middle section with a 1 cm capture radius, so that no run ends
early and every run steps the same count.

Parts (``--quick`` runs a small subset of each, for CI):

* engine: steps per second and real-time factor (steps/s x dt) of :func:`simulate`, N = 10,
  100, 1,000, 10,000, and where the time of a step goes (from a second, timed run of the same
  steps: the timers would slow the first);
* rays: rays per second of the vectorised kernel and of the plain per-ray loop, same poses;
* graph: ``swarm run`` lockstep composed (N = 3, 10, 30, 50) and ``--processes`` (N = 3, 10):
  real-time factor between the first and the last step (from the bag's receive times), CPU
  seconds per simulated second and peak resident memory of the whole process tree; each
  three times (a run's speed varies by +-15 % on a shared 2-core host): the run of the
  median real-time factor is reported, with all three (``rtf_runs``);
* realtime: ``--mode realtime`` N = 10, 30, three times each: the run that missed the most
  dt deadlines is reported;
* recorder: in every composed run, messages published (every ``publish`` call in the process is
  counted) against messages in the bag, per topic;
* sweep: the wall time of many small runs through :func:`run_batch` on every core, as users
  run them: 100 runs of 10 robots x 3,000 steps (the tiled scenario, so that every run steps
  the same count), and ``swarm paper table4`` (40 runs of 3-10 robots on ``fig10_mine``);
* robust: robust-fusion (:mod:`swarm_sim.bench.robust`);
* filaments: the signals as a mine gives them (:mod:`swarm_sim.bench.filaments`).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm_sim.bench.engine import (
    bench_engine,
    bench_fields,
    bench_rays,
    bench_sweep,
    bench_table4,
)
from swarm_sim.bench.graph import bench_flood, bench_graph, representative
from swarm_sim.bench.machine import machine

__all__ = ['PARTS', 'Plan', 'plan', 'run_benchmarks']


@dataclass(frozen=True)
class Plan:
    """Sizes and step counts of one benchmark run."""

    engine: tuple[tuple[int, int], ...]  # (N, steps)
    ray_robots: int
    composed: tuple[tuple[int, int], ...]
    processes: tuple[tuple[int, int], ...]
    realtime: tuple[tuple[int, int], ...]
    sweep: tuple[int, int, int]  # (runs, robots, steps)
    table4: bool  # time swarm paper table4
    flood: tuple[int, int]  # (repeats, steps) of each flood comparison (0: none)
    graph_repeats: int = 1  # runs of each graph and realtime configuration

def plan(quick: bool) -> Plan:
    """The full plan, or the quick one (under a minute, for CI)."""
    if quick:
        return Plan(engine=((10, 100), (100, 50)), ray_robots=20, composed=((3, 60),),
                    processes=(), realtime=((3, 30),), sweep=(4, 5, 100), table4=False,
                    flood=(0, 0))
    return Plan(engine=((10, 3000), (100, 1000), (1000, 150), (10000, 40)), ray_robots=100,
                composed=((3, 400), (10, 300), (30, 150), (50, 100)),
                processes=((3, 300), (10, 200)), realtime=((10, 200), (30, 200)),
                sweep=(100, 10, 3000), table4=True, flood=(3, 1500), graph_repeats=3)

#: The parts of the benchmark, for ``swarm bench --only``.
PARTS = ('engine', 'rays', 'fields', 'graph', 'realtime', 'sweep', 'flood', 'robust',
         'filaments')

def _graph_parts(p: Plan, only: tuple[str, ...], work: Path, say: Any) -> dict[str, Any]:
    """The graph's parts of the plan (composed, processes, realtime), each configuration
    run ``p.graph_repeats`` times and the representative run of each kept."""
    results: dict[str, Any] = {}
    every = (('graph_composed', p.composed, False, 'lockstep'),
             ('graph_processes', p.processes, True, 'lockstep'),
             ('realtime', p.realtime, False, 'realtime'))
    parts = [part for part in every
             if ('realtime' if part[3] == 'realtime' else 'graph') in only]
    configs = [(key, n, steps, processes, mode) for key, sizes, processes, mode in parts
               for n, steps in sizes]
    repeated: dict[tuple[str, int], list[dict[str, Any]]] = {}
    # Round by round, every configuration once a round: a slow spell of a shared host then
    # falls on all of them alike, not on the three runs of one.
    for r in range(p.graph_repeats):
        for key, n, steps, processes, mode in configs:
            say(f'bench: graph {mode} {"processes" if processes else "composed"}, {n} '
                f'robots, {steps} steps (round {r + 1} of {p.graph_repeats})')
            repeated.setdefault((key, n), []).append(
                bench_graph(n, steps, work / f'run{r}', processes, mode))
    for key, *_ in parts:
        results[key] = [representative(repeated[(key, n)], mode)
                        for k, n, _steps, _processes, mode in configs if k == key]
    return results


def run_benchmarks(quick: bool, out: Path, say: Any = print,
                   only: tuple[str, ...] = PARTS) -> dict[str, Any]:
    """Run the plan (the parts in ``only``), write ``out/results.json``; returns the results.
    With some parts only, the other parts' figures already in ``out/results.json`` are kept,
    and ``dates`` says when each part was measured."""
    import shutil

    p = plan(quick)
    work = out / 'work'
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    results: dict[str, Any] = {}
    if set(only) != set(PARTS) and (out / 'results.json').exists():
        results = json.loads((out / 'results.json').read_text())
    now = machine()
    dates = results.get('dates') or dict.fromkeys(
        (k for k in PARTS if k in results or (k == 'graph' and 'graph_composed' in results)),
        results.get('machine', now)['date'])
    results.update({'quick': quick, 'machine': now})
    if 'engine' in only:
        results['engine'] = []
        for n, steps in p.engine:
            say(f'bench: engine, {n} robots, {steps} steps')
            results['engine'].append(bench_engine(n, steps))
    if 'rays' in only:
        say(f'bench: rays, {p.ray_robots} robots')
        results['rays'] = bench_rays(p.ray_robots)
    if 'fields' in only:
        say('bench: roadway fields of mine_roadway')
        results['fields'] = bench_fields()
    results.update(_graph_parts(p, only, work, say))
    if 'sweep' in only:
        runs, n, steps = p.sweep
        jobs = os.cpu_count() or 1
        say(f'bench: sweep, {runs} runs of {n} robots x {steps} steps on {jobs} processes')
        sweep = bench_sweep(runs, n, steps, work, jobs)
        if runs == 100 and n == 10 and steps == 3000:
            sweep['runs100_wall_s'] = sweep['wall_s']
        if p.table4:
            say(f'bench: sweep, swarm paper table4 on {jobs} processes')
            sweep['table4_wall_s'] = bench_table4(work, jobs)
        results['sweep'] = sweep
    repeats, steps = p.flood
    if 'flood' in only and repeats:
        results['flood'] = [bench_flood(how, repeats, steps, work, say)
                            for how in ('composed', 'processes')]
    if 'robust' in only:
        from swarm_sim.bench.robust import bench_robust

        results['robust_fusion'] = bench_robust(work / 'robust', quick, say)
    if 'filaments' in only:
        from swarm_sim.bench.filaments import bench_filaments

        results['filaments'] = bench_filaments(work / 'filaments', quick, say)
    composed = [r for r in results.get('graph_composed', []) if 'messages_per_s' in r]
    if composed and 'graph' in only:
        top = max(composed, key=lambda r: r['messages_per_s'])
        results['recorder'] = {k: top.get(k) for k in
                               ('robots', 'messages_per_s', 'published', 'recorded',
                                'recorder_equal')}
    # The CPU of each part: parts measured before this run keep theirs (those measured before
    # it was recorded: the machine they were recorded with).
    cpus = results.get('cpus') or dict.fromkeys(dates, results.get('machine', now)['cpu'])
    for part in only:
        dates[part] = now['date']
        cpus[part] = now['cpu']
    results['dates'] = dates
    results['cpus'] = cpus
    out.mkdir(parents=True, exist_ok=True)
    (out / 'results.json').write_text(json.dumps(results, indent=2) + '\n')
    shutil.rmtree(work, ignore_errors=True)
    return results
