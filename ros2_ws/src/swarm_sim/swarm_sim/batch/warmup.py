"""Compile (or load from numba's cache) every kernel once: ``scripts/setup`` runs
:func:`warm_up` after a build, so that no run pays the compile."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
from swarm_pso_apf import compiled
from swarm_pso_apf.motion import warm_up as controller_warm_up

from swarm_sim.batch.engine import simulate, simulate_runs
from swarm_sim.scenario.scenario import load_scenario
from swarm_sim.world.grid_kernels import wall_distance_kernel, walls_crossed_kernel
from swarm_sim.world.motion_kernels import integrate_kernel
from swarm_sim.world.ray_kernels import cast_rays_kernel
from swarm_sim.world.timing import Phases

__all__ = ['warm_up']


def _nodes_part() -> None:
    """What the nodes' paths compile besides the engine's one call a step: the controller's
    kernels and the world's step part by part."""
    controller_warm_up()
    simulate(load_scenario('fig10_mine').with_overrides(max_steps=12),
             phases=Phases(enabled=True))


def _mine_part() -> None:
    """The signals as a mine gives them: their kernels in one call a step and part by part,
    the filaments' moves on one core and on all, and a plume's statistics on the grid."""
    from swarm_sim.sim.plume import plume_run
    from swarm_sim.world import filaments

    mine = load_scenario('mine_roadway_filaments').with_overrides(max_steps=8)
    least = filaments.PARALLEL_FILAMENTS
    try:
        for filaments.PARALLEL_FILAMENTS in (least, 10**9):
            simulate(mine)
            simulate(mine, phases=Phases(enabled=True))
    finally:
        filaments.PARALLEL_FILAMENTS = least
    for average in (False, True):
        plume_run(mine, 0.4, np.array([[60.0, 30.0]]), cell_average=average)


def warm_up() -> None:
    """Compile (or load from the cache) every kernel once, serial and parallel twins alike:
    ``scripts/setup`` calls this after a build, so that no run pays the compile.

    numba compiles on one core; with two or more, a second process compiles the nodes' paths
    (:func:`_nodes_part`) while this one compiles the engine's, each writing what it compiled
    to the cache (on 2 cores 157 s in all, against 229 s in one process). Then every path is
    run here, loading from the cache what either compiled and compiling what is left (also
    whatever one process's cache entry lost to the other's, when both wrote one at once)."""
    helper = None
    if (os.cpu_count() or 1) >= 2:
        helper = subprocess.Popen([sys.executable, '-c', 'from swarm_sim.batch.warmup import '
                                   '_nodes_part; _nodes_part()'])
    scenario = load_scenario('fig10_mine').with_overrides(max_steps=12)
    if helper is not None:
        try:
            simulate(scenario)
        finally:
            helper.wait()  # no process left behind, whatever happened here
        if helper.returncode != 0:
            msg = f"compiling the nodes' kernels failed (exit code {helper.returncode})"
            raise RuntimeError(msg)
    other = scenario.with_overrides(seed=scenario.seed + 1)
    least = compiled.PARALLEL_MIN
    try:
        for compiled.PARALLEL_MIN in (least, 0):  # a run on one core, and one on all
            simulate(scenario)
            simulate(scenario, phases=Phases(enabled=True))  # part by part, as the world node
            simulate_runs([scenario, other], [scenario.seed, other.seed])  # runs together
    finally:
        compiled.PARALLEL_MIN = least
    _mine_part()
    controller_warm_up()  # what a controller node loads besides (its scans' returns)
    occ = np.zeros((2, 2), dtype=np.bool_)
    poses = np.array([[0.5, 0.5, 0.0], [1.5, 1.5, 1.0]])
    radii = np.array([0.2, 0.2])
    idx = np.zeros(0, dtype=np.intp)
    first = np.zeros(3, dtype=np.intp)
    wall_distance_kernel(occ, 0.0, 0.0, 1.0, poses[:, :2].copy(), 0.5)
    cast_rays_kernel(occ, 0.0, 0.0, 1.0, poses, radii, 1.0, np.zeros(16), first, idx)
    integrate_kernel(poses, np.ones(2), np.ones(2), 0.1)
    walls_crossed_kernel(occ, 0.0, 0.0, 1.0, poses[:, :2].copy(), poses[::-1, :2].copy())
