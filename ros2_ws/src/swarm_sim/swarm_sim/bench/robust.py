"""``swarm bench``'s robust-fusion part: the project's own strategy in the engine, on a mine of
real size, in a sweep, and in the composed graph.

* engine: 5 robots on ``mine_roadway`` (seed 1, to the find), the median of three runs.
* district: ``swarm mine room-and-pillar --seed 1`` at 800 m x 500 m (pillars 8-16 m, 1,600 x
  1,000 cells of 0.5 m), 50 robots, in a fresh process with empty caches: the roadway
  fields from nothing, the planning grids and wall field, then the real-time factor of
  ``steps`` steps and the process's peak resident memory.
* sweep: 300 runs of 5 robots (seeds 1-100 on ``mine_roadway``, ``mine_panel`` and a
  generated 200 m x 120 m room-and-pillar layout, up to 6,000 steps each) through
  :func:`run_batch` on two processes.
* graph: ``swarm run`` lockstep composed, 5 robots on ``mine_roadway``
  (:func:`swarm_sim.bench.graph.bench_graph`).
* scaling: how a step's cost grows with the map's free cells and the robot count: generated
  layouts of about 10^4, 10^5 and 10^6 free cells, 5, 20 and 50 robots.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

__all__ = ['DISTRICT', 'bench_robust', 'district', 'district_child', 'format_robust']

#: The large layout: (width, height, pillar sides) in metres.
DISTRICT = (800.0, 500.0, (8.0, 16.0))
#: The scaling layouts: (width, height, pillar sides) in metres.
SCALES = ((120.0, 80.0, (8.0, 16.0)), (400.0, 250.0, (8.0, 16.0)),
          (1000.0, 700.0, (6.0, 12.0)))


def _layout(work: Path, width: float, height: float, pillar: tuple[float, float],
            robots: int, seed: int = 1, miner: float = 45.0) -> Path:
    from swarm_sim.scenario.mines import MineParams, write_mine

    out = work / f'mine_{width:g}x{height:g}_{robots}'
    made = write_mine('room-and-pillar', seed, out, MineParams(width, height, pillar=pillar,
                                                               miner_distance=miner),
                      robots=robots)
    return Path(made['scenario'])


def bench_engine_rf(repeats: int = 3, scenario: str = 'mine_roadway',
                    strategy: str = 'robust-fusion', steps: int | None = None
                    ) -> dict[str, Any]:
    """``strategy`` (robust-fusion), 5 robots on ``scenario`` (mine_roadway), seed 1, to the
    find (or ``steps``): the median of three."""
    from swarm_sim.batch.engine import simulate
    from swarm_sim.scenario.scenario import apply_strategy, load_scenario

    s = apply_strategy(load_scenario(scenario), strategy).with_overrides(max_steps=steps)
    simulate(s.with_overrides(max_steps=30))  # the kernels, the map's grids and fields
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = simulate(s)
        walls.append(time.perf_counter() - t0)
    wall = sorted(walls)[len(walls) // 2]
    return {'scenario': scenario, 'strategy': strategy, 'robots': 5, 'steps': result.steps,
            'found': result.found, 'wall_s': round(wall, 3),
            'rtf': round(result.steps * s.run.dt / wall, 1),
            'rtf_runs': sorted(round(result.steps * s.run.dt / w, 1) for w in walls)}


def district_child(scenario: str, steps: int) -> int:
    """The measured process of :func:`district`: prints one JSON line (with a filament
    scenario's plume too, :func:`_plume`)."""
    import resource

    import numpy as np
    from swarm_pso_apf.explore import shared_map
    from swarm_pso_apf.localise import WallField

    from swarm_sim.batch.engine import simulate
    from swarm_sim.scenario.scenario import apply_strategy, load_scenario

    simulate(apply_strategy(load_scenario('fig10_mine'), 'robust-fusion')
             .with_overrides(max_steps=5))  # the compiled kernels, from numba's cache
    t0 = time.perf_counter()
    s = apply_strategy(load_scenario(scenario), 'robust-fusion')
    fields_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    free = ~s.grid.occupied
    shared_map(free, s.grid.origin, s.grid.resolution, s.body.radius, s.motion.explore_cell)
    WallField.shared(free, s.grid.origin, s.grid.resolution)
    map_s = time.perf_counter() - t0
    s = s.with_overrides(max_steps=steps)
    plume = _plume(s)
    t0 = time.perf_counter()
    result = simulate(s)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB -> GiB
    h, w = s.grid.shape
    print(json.dumps({
        'grid': f'{w} x {h} cells of {s.grid.resolution:g} m',
        'free_cells': int(np.count_nonzero(free)), 'robots': s.robots.count,
        'strategy': s.strategy, 'steps': result.steps, 'fields_s': round(fields_s, 2),
        'map_s': round(map_s, 2), 'setup_s': round(fields_s + map_s, 2),
        'wall_s': round(wall, 2), 'ms_per_step': round(1e3 * wall / result.steps, 2),
        'rtf': round(result.steps * s.run.dt / wall, 2), 'peak_rss_gib': round(peak, 2),
        **plume}))
    return 0


def _plume(s: Any) -> dict[str, Any]:
    """A filament scenario's world set up once (the plume's start, timed) and its filaments:
    alive, the cap, the memory of their state; nothing for other scenarios."""
    from swarm_sim.sim.world import World

    if s.signals.gas.model != 'filaments':
        return {}
    t0 = time.perf_counter()
    world = World(s, s.seed)
    world_s = time.perf_counter() - t0
    world.signal_inputs()  # the mine's kernels loaded before the timed run
    assert world.mine is not None and world.mine.filaments is not None
    state = world.mine.filaments
    return {'world_s': round(world_s, 2), 'filaments': int(state.count.max()),
            'cap': int(state.f.shape[1]), 'state_mib': round(state.nbytes / 2**20, 2)}


def district(scenario: Path, steps: int, work: Path) -> dict[str, Any]:
    """:func:`district_child` in a fresh process whose field cache is empty."""
    cache = work / f'cache_{scenario.stem}'
    env = dict(os.environ, SWARM_CACHE=str(cache))
    out = subprocess.run([sys.executable, '-m', 'swarm_sim.bench.robust', '_district',
                          str(scenario), str(steps)], env=env, capture_output=True, text=True,
                         check=False)
    if out.returncode != 0:
        lines = out.stderr.strip().splitlines()
        return {'scenario': scenario.name, 'error': lines[-1] if lines else 'failed'}
    return dict(json.loads(out.stdout.strip().splitlines()[-1]), scenario=scenario.name)


def bench_sweep_rf(work: Path, runs_each: int = 100, jobs: int = 2) -> dict[str, Any]:
    """300 robust-fusion runs of 5 robots on three mine layouts, on ``jobs`` processes."""
    from swarm_sim.batch.batch import Job, run_batch

    generated = _layout(work, 200.0, 120.0, (10.0, 24.0), 5, seed=2)
    names = ('mine_roadway', 'mine_panel', str(generated))
    batch = [Job(name, 'robust-fusion', 5, seed, max_steps=6000) for name in names
             for seed in range(1, runs_each + 1)]
    t0 = time.perf_counter()
    rows = run_batch(batch, jobs, desc='bench robust-fusion sweep')
    wall = time.perf_counter() - t0
    found = sum(1 for r in rows if str(r.get('found')) in ('True', 'true', '1'))
    return {'runs': len(rows), 'robots': 5, 'max_steps': 6000, 'jobs': jobs,
            'layouts': ['mine_roadway', 'mine_panel', generated.stem],
            'wall_s': round(wall, 1), 'steps': sum(int(r['steps']) for r in rows),
            'found': found}


def bench_graph_rf(work: Path, steps: int = 600, repeats: int = 3) -> dict[str, Any]:
    """Composed lockstep ``swarm run`` of robust-fusion, 5 robots on mine_roadway."""
    from swarm_sim.bench.graph import bench_graph, representative

    runs = [bench_graph(5, steps, work / f'rf{r}', scenario='mine_roadway',
                        strategy='robust-fusion') for r in range(repeats)]
    return representative(runs, 'lockstep')


def bench_robust(work: Path, quick: bool, say: Any = print) -> dict[str, Any]:
    """Every robust-fusion measure (``quick``: a small one of each, for CI)."""
    work.mkdir(parents=True, exist_ok=True)
    out: dict[str, Any] = {}
    say('bench: robust-fusion engine, 5 robots on mine_roadway')
    out['engine'] = bench_engine_rf(1 if quick else 3)
    width, height, pillar = (120.0, 80.0, (8.0, 16.0)) if quick else DISTRICT
    robots, steps = (10, 100) if quick else (50, 1000)
    say(f'bench: robust-fusion, {robots} robots on a generated {width:g} m x {height:g} m '
        'layout (fields from nothing)')
    out['district'] = district(_layout(work, width, height, pillar, robots), steps, work)
    say('bench: robust-fusion sweep' + (' (quick: 6 runs)' if quick else ' (300 runs)'))
    out['sweep'] = bench_sweep_rf(work, 2 if quick else 100)
    say('bench: robust-fusion, composed graph, 5 robots')
    out['graph'] = bench_graph_rf(work, 60 if quick else 600, 1 if quick else 3)
    scaling = []
    for width, height, pillar in SCALES[:1] if quick else SCALES:
        for n in (5,) if quick else (5, 20, 50):
            say(f'bench: robust-fusion scaling, {width:g} m x {height:g} m, {n} robots')
            scaling.append(district(_layout(work, width, height, pillar, n), 50 if quick
                                     else 600, work))
    out['scaling'] = scaling
    return out


def format_robust(r: dict[str, Any]) -> list[str]:
    """The robust-fusion part as markdown lines."""
    lines = []
    e = r.get('engine')
    if e:
        lines.append(f"robust-fusion engine, {e['robots']} robots on {e['scenario']}: "
                     f"{e['steps']:,} steps, {e['rtf']:g}x real time (median; of "
                     f"{', '.join(f'{v:g}' for v in e['rtf_runs'])})")
    d = r.get('district')
    if d and 'error' not in d:
        lines.append(f"robust-fusion engine, {d['robots']} robots on {d['scenario']} "
                     f"({d['grid']}, {d['free_cells']:,} free): fields from nothing "
                     f"{d['fields_s']:g} s + planning and wall field {d['map_s']:g} s; "
                     f"{d['steps']:,} steps at {d['rtf']:g}x real time "
                     f"({d['ms_per_step']:g} ms a step); peak RSS {d['peak_rss_gib']:g} GiB")
    elif d:
        lines.append(f"robust-fusion district: failed: {d['error']}")
    sw = r.get('sweep')
    if sw:
        lines.append(f"robust-fusion sweep: {sw['runs']} runs of {sw['robots']} robots "
                     f"(up to {sw['max_steps']:,} steps; {', '.join(sw['layouts'])}) on "
                     f"{sw['jobs']} processes in {sw['wall_s']:g} s; found in {sw['found']}")
    g = r.get('graph')
    if g and 'rtf' in g:
        runs = ', '.join(f'{v:g}' for v in g.get('rtf_runs', ()))
        lines.append(f"robust-fusion composed graph, {g['robots']} robots, lockstep: "
                     f"{g['rtf']:g}x real time (median run; of {runs})")
    rows = [x for x in r.get('scaling', []) if 'error' not in x]
    if rows:
        lines += ['', '| scaling: free cells | robots | setup s (fields + planning) '
                  '| ms per step | real-time factor | peak RSS GiB |',
                  '|---:|---:|---:|---:|---:|---:|']
        lines += [f"| {x['free_cells']:,} | {x['robots']} | {x['setup_s']:g} | "
                  f"{x['ms_per_step']:g} | {x['rtf']:g}x | {x['peak_rss_gib']:g} |"
                  for x in rows]
    return lines


if __name__ == '__main__' and len(sys.argv) == 4 and sys.argv[1] == '_district':
    sys.exit(district_child(sys.argv[2], int(sys.argv[3])))
