"""The world's three compiled parts of a step, with the world's constants grouped as
:class:`swarm_sim.sim.world.World` keeps them (``grid``: the map's ``kernel_args``; ``rays``,
``radio``, ``motion``, ``body``, ``target``: see ``World.kernel_constants``), so that the
world's own methods and the batch engine's compiled step (``engine.lockstep_kernel``) call
them with the same arguments from one place.

The inner loops they call are in :mod:`~swarm_sim.world.grid_kernels` (clearance and grid
traversal), :mod:`~swarm_sim.world.radio_kernels` (delivery),
:mod:`~swarm_sim.world.ray_kernels` (the 16 proximity rays) and
:mod:`~swarm_sim.world.motion_kernels` (motion with contacts, odometry, capture). They are
written as plain loops and compiled (``numba.njit``, no fastmath: IEEE arithmetic as in
Python), cached beside their files (``__pycache__``), so a process pays the compile only the
first time after an install.

Map arguments everywhere: ``occ`` (rows, cols) bool, True for a non-free cell, row 0 at the
lowest y; ``ox, oy`` the lower-left corner and ``res`` the cell size (m). Outside the map is
blocked.
"""

from __future__ import annotations

from numba import njit

from swarm_sim.world.motion_kernels import advance_kernel, first_within
from swarm_sim.world.radio_kernels import deliver_kernel
from swarm_sim.world.ray_kernels import observe_rays_kernel

__all__ = ['world_advance', 'world_deliver', 'world_rays']


@njit(cache=True)
def world_rays(grid, rays, truth, seed, robots, step_key, runs):  # type: ignore[no-untyped-def]
    """:func:`observe_rays_kernel` of the world: (reach, pairs, ranges)."""
    radii, max_range, angles, stream, std, parallel = rays
    occ, ox, oy, res = grid
    return observe_rays_kernel(occ, ox, oy, res, truth, radii, max_range,
                               angles, seed, robots, step_key, stream, std, parallel, runs)


@njit(cache=True)
def world_deliver(  # type: ignore[no-untyped-def]
        grid, radio, truth, alive, senders, origin, runs, seed, robots, step):
    """:func:`deliver_kernel` of the world."""
    comm, stream, loss, occlusion = radio
    occ, ox, oy, res = grid
    return deliver_kernel(occ, ox, oy, res, truth, alive, senders, origin,
                          comm, runs, seed, robots, step, stream, loss, occlusion)


@njit(cache=True)
def world_advance(  # type: ignore[no-untyped-def]
        grid, motion, body, target, truth, odometry, v, omega, alive, near_reach, near, seed,
        robots, step_key, distance, runs):
    """:func:`advance_kernel` of the world, and :func:`first_within` of the new poses:
    (truth, odometry, distance, stopped by a wall, stopped by a robot, finder)."""
    dt, tolerance, axle_length, stream, noise, parallel, parallel_coupled = motion
    occ, ox, oy, res = grid
    radius, v_max, omega_max = body
    target_x, target_y, capture_radius = target
    poses, odom, driven, wall, robot = advance_kernel(
        occ, ox, oy, res, truth, odometry, radius, v, omega, v_max, omega_max, alive, dt,
        tolerance, near_reach, near, axle_length, seed, robots, step_key, stream, noise,
        distance, parallel, parallel_coupled, runs)
    return poses, odom, driven, wall, robot, first_within(poses, alive, target_x, target_y,
                                                          capture_radius, runs)
