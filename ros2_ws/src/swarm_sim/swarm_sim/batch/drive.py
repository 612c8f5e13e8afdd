"""Robots driving to fixed goals with the motion controller (the set-up of Figs. 12 and 13).

The world side (rays, motion with contacts) and the robot side (:func:`motion_step` with fixed
goals) are the same functions the simulator and the controller node use. Poses are ground
truth here: the figures are about the potential field, not about odometry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from swarm_fusion import ieee_arrays
from swarm_pso_apf.motion import Body, MotionParams, initial_state, motion_step
from swarm_pso_apf.pso import PsoParams

from swarm_sim.world.maps import OccupancyMap
from swarm_sim.world.rays import cast_rays
from swarm_sim.world.robots import Contacts, move_robots, wall_distance

__all__ = ['DriveResult', 'drive_to_goals']


@dataclass(frozen=True)
class DriveResult:
    """Trajectories and safety figures of a drive."""

    trajectories: NDArray[np.float64]  # (steps + 1, N, 3)
    reached: NDArray[np.bool_]  # (N,)
    steps: NDArray[np.int64]  # (N,) step at which each robot arrived (or the limit)
    path_length: NDArray[np.float64]  # (N,) (m)
    min_wall_clearance: NDArray[np.float64]  # (N,) closest the disc came to a wall (m)
    min_robot_gap: float  # closest two discs came (m), inf for one robot
    wall_contacts: int
    robot_contacts: int


def drive_to_goals(grid: OccupancyMap, poses: NDArray[np.float64], body: Body,
                   goals: NDArray[np.float64], m: MotionParams, max_steps: int = 1500,
                   tolerance: float = 0.3, seed: int = 1) -> DriveResult:
    """Drive every robot to its goal; a robot that arrives (within ``tolerance``) stops."""
    n = len(poses)
    radii = body.radius
    state = initial_state(poses, PsoParams())
    ids = np.arange(n, dtype=np.int64)
    traj = [poses.copy()]
    reached = np.zeros(n, dtype=bool)
    steps = np.full(n, max_steps, dtype=np.int64)
    contacts = Contacts(n)
    clearance = wall_distance(grid, poses[:, :2], m.sensor_range) - radii
    gap = np.inf
    for k in range(max_steps):
        ranges = cast_rays(grid, poses, radii, m.sensor_range)
        out = motion_step(state, poses, ranges, poses[:, :2], poses[:, :2],
                          np.zeros(n, dtype=bool), PsoParams(), m, body, seed, ids, k,
                          goal=goals)
        state = out.state
        v = np.where(reached, 0.0, out.v)
        omega = np.where(reached, 0.0, out.omega)
        moved = move_robots(grid, poses, radii, v, omega, m.dt)
        poses = moved.poses
        contacts.count(moved)
        traj.append(poses.copy())
        clearance = np.minimum(clearance,
                               wall_distance(grid, poses[:, :2], m.sensor_range) - radii)
        if n > 1:
            d = ieee_arrays.hypot(*(poses[:, None, :2] - poses[None, :, :2]).transpose(2, 0, 1))
            d = d - radii[:, None] - radii[None, :]
            np.fill_diagonal(d, np.inf)
            gap = min(gap, float(d.min()))
        arrived = ~reached & (ieee_arrays.hypot(*(goals - poses[:, :2]).T) <= tolerance)
        steps = np.where(arrived, k + 1, steps)
        reached |= arrived
        if reached.all():
            break
    t = np.asarray(traj)
    length = np.sum(ieee_arrays.hypot(*np.diff(t[:, :, :2], axis=0).transpose(2, 0, 1)), axis=0)
    return DriveResult(t, reached, steps, length, clearance, gap, contacts.wall, contacts.robot)
