"""The benchmark's parts without ROS: the engine's steps per second and where a step's time goes,
the rays, the roadway fields, and sweeps through :func:`swarm_sim.batch.batch.run_batch`.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from swarm_sim.bench.machine import host_ms
from swarm_sim.bench.scenarios import tiled_mine, tiled_mine_mapping

__all__ = ['bench_engine', 'bench_fields', 'bench_rays', 'bench_sweep', 'bench_table4']


def bench_engine(n: int, steps: int) -> dict[str, Any]:
    """One engine run of ``steps`` steps with ``n`` robots, timed per phase."""
    from swarm_sim.batch.engine import simulate
    from swarm_sim.world.timing import Phases

    t0 = time.perf_counter()
    s = tiled_mine(n, steps)
    build = time.perf_counter() - t0
    # A process loads each compiled kernel from numba's cache on its first call (a few tenths
    # of a second in all, once): a short run first, long enough to send, hear and elect
    # beacons, so that the rate is the stepping's.
    simulate(tiled_mine(n, 30 if n <= 1000 else 3))
    # The rate: runs as users run them, nothing timed inside; the median of three (this kind
    # of virtual machine varies by 10-20 % from one run to the next with its host's load).
    walls, host = [], host_ms()
    for _ in range(3):
        t0 = time.perf_counter()
        result = simulate(s)
        walls.append(time.perf_counter() - t0)
    wall = sorted(walls)[1]
    # Where a step's time goes: the same run again with its phases timed (the timers cost a
    # little, so the shares come from this run and the rate from the first).
    phases = Phases(enabled=True)
    t0 = time.perf_counter()
    simulate(s, phases=phases)
    timed = time.perf_counter() - t0
    per_step = {k: round(1e3 * v / result.steps, 3) for k, v in phases.seconds.items()}
    per_step['other'] = round(1e3 * timed / result.steps - sum(per_step.values()), 3)
    rate = result.steps / wall
    return {'robots': n, 'steps': result.steps, 'map_m': list(s.grid.bounds[2:]),
            'build_s': round(build, 3), 'wall_s': round(wall, 3),
            'rtf_of_three': sorted(round(result.steps / w * s.run.dt, 3) for w in walls),
            'steps_per_s': round(rate, 2), 'rtf': round(rate * s.run.dt, 3),
            'robot_steps_per_s': round(rate * n), 'ms_per_step': per_step,
            'contacts': result.contacts, 'host_ms': host}

def bench_rays(n: int, repeats: int = 20) -> dict[str, Any]:
    """Rays per second of :func:`cast_rays` and :func:`cast_rays_loop` on the same poses."""
    from swarm_sim.world.rays import cast_rays, cast_rays_loop

    s = tiled_mine(n, 1)
    poses, radii, reach = s.start_poses, s.radii, s.robots.sensor_range
    t0 = time.perf_counter()
    for _ in range(repeats):
        fast = cast_rays(s.grid, poses, radii, reach)
    vec = (time.perf_counter() - t0) / repeats
    t0 = time.perf_counter()
    slow = cast_rays_loop(s.grid, poses, radii, reach)
    loop = time.perf_counter() - t0
    rays = poses.shape[0] * 16
    same = (fast == slow) | (np.isinf(fast) & np.isinf(slow))
    with np.errstate(invalid='ignore'):
        diff = np.where(same, 0.0, np.abs(fast - slow))
    return {'robots': n, 'rays': rays, 'vectorised_rays_per_s': round(rays / vec),
            'loop_rays_per_s': round(rays / loop), 'speedup': round(loop / vec, 1),
            'max_difference_m': float(np.nan_to_num(diff, nan=np.inf).max())}

def bench_fields(name: str = 'mine_roadway') -> dict[str, Any]:
    """Setting up a scenario's roadway signal fields: solved from nothing (both caches empty),
    then again from the disk cache (as a new process, or the next run, has them)."""
    import tempfile

    from swarm_sim.scenario.scenario import load_scenario
    from swarm_sim.world import fields

    saved, env = dict(fields._MEMORY), os.environ.get('SWARM_CACHE')
    with tempfile.TemporaryDirectory() as cache:
        os.environ['SWARM_CACHE'] = cache
        try:
            fields._MEMORY.clear()
            s = load_scenario(name)  # warms imports, the map and the kernels
            fields._MEMORY.clear()
            for path in Path(cache).glob('*.npz'):
                path.unlink()
            t0 = time.perf_counter()
            first = fields.signal_fields(s.grid, s.signals)
            solve = time.perf_counter() - t0
            fields._MEMORY.clear()
            t0 = time.perf_counter()
            again = fields.signal_fields(s.grid, s.signals)
            cached = time.perf_counter() - t0
        finally:
            fields._MEMORY.clear()
            fields._MEMORY.update(saved)
            if env is None:
                os.environ.pop('SWARM_CACHE', None)
            else:
                os.environ['SWARM_CACHE'] = env
    assert first is not None and again is not None
    h, w = s.grid.shape
    return {'scenario': name, 'grid': f'{w} x {h} cells of {s.grid.resolution} m',
            'free_cells': first.cells, 'setup_s': round(solve, 4),
            'cached_s': round(cached, 4), 'from': again.cached}

def bench_sweep(runs: int, n: int, steps: int, work: Path, jobs: int) -> dict[str, Any]:
    """Wall time of ``runs`` runs of ``n`` robots x ``steps`` steps (fusion-pso on the tiled
    scenario, seeds 1..runs) through :func:`run_batch` on ``jobs`` processes."""
    from swarm_sim.batch.batch import Job, run_batch

    path = work / f'sweep_{n}.yaml'
    path.write_text(yaml.safe_dump(tiled_mine_mapping(n, steps), sort_keys=False))
    batch = [Job(str(path), 'fusion-pso', n, seed) for seed in range(1, runs + 1)]
    t0 = time.perf_counter()
    rows = run_batch(batch, jobs, desc='bench sweep')
    wall = time.perf_counter() - t0
    stepped = sum(int(r['steps']) for r in rows)
    return {'runs': runs, 'robots': n, 'steps': steps, 'jobs': jobs, 'wall_s': round(wall, 2),
            'run_steps_per_s': round(stepped / wall)}

def bench_table4(work: Path, jobs: int) -> float:
    """Wall time (s) of ``swarm paper table4`` as shipped (40 runs), on ``jobs`` processes."""
    import argparse
    import contextlib
    import io

    from swarm_sim.paper import table4

    # The command's own parser, so that every option it has gets its default.
    parser = argparse.ArgumentParser()
    table4.add_arguments(parser)
    args = parser.parse_args(['--repeats', '10', '--seed', '1', '--jobs', str(jobs),
                              '--scenario', 'fig10_mine'])
    args.out = str(work / 'table4')
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        table4.run(args)
    return round(time.perf_counter() - t0, 2)
