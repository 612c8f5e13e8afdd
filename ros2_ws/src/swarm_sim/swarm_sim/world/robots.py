"""Differential-drive robots as discs: kinematics (Eq. 1, 2), wheel speeds, contacts, odometry.

Every function takes arrays with a leading robot axis (N, ...). Ground truth (what the world
knows) and each robot's odometry estimate (Eq. 5, what the robot knows) are kept apart: the
estimate integrates noisy encoder increments and drifts with the distance driven.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_pso_apf.control import clip_one

from swarm_sim.world.grid_kernels import wall_distance_kernel
from swarm_sim.world.maps import OccupancyMap
from swarm_sim.world.motion_kernels import integrate_kernel, move_robots_kernel, odometry_one

__all__ = [
    'TOLERANCE',
    'Contacts',
    'MotionResult',
    'body_speeds',
    'clip_commands',
    'disc_hits_wall',
    'integrate_unicycle',
    'move_robots',
    'odometry_update',
    'wall_distance',
    'wheel_speeds',
]


# Eq. 2: 0 <= v <= v_max, -omega_max <= omega <= omega_max (Eq. 9 clips omega from above only;
# the paper's notes take Eq. 2's two-sided clip). Non-finite commands become 0 (stop).
def clip_commands(v: NDArray[np.float64], omega: NDArray[np.float64],
                  v_max: NDArray[np.float64] | float, omega_max: NDArray[np.float64] | float
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Commands (N,) within the limits of Eq. 2; NaN and inf are replaced by 0
    (:func:`swarm_pso_apf.control.clip_one` for every robot)."""
    v, omega = (np.asarray(a, dtype=np.float64).reshape(-1) for a in (v, omega))
    n = len(v)
    vm, wm = (np.broadcast_to(np.asarray(a, dtype=np.float64), (n,)) for a in (v_max, omega_max))
    out = [clip_one(float(v[i]), float(omega[i]), float(vm[i]), float(wm[i])) for i in range(n)]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


# The one-to-one mapping between (v, omega) and the wheels' angular speeds (section 2.1.2).
def wheel_speeds(v: NDArray[np.float64], omega: NDArray[np.float64], wheel_radius: float,
                 axle_length: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(omega_right, omega_left) (rad/s) for body speeds v (m/s), omega (rad/s)."""
    half = 0.5 * axle_length
    return (v + omega * half) / wheel_radius, (v - omega * half) / wheel_radius


def body_speeds(omega_right: NDArray[np.float64], omega_left: NDArray[np.float64],
                wheel_radius: float, axle_length: float
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(v, omega) (m/s, rad/s) from the wheels' angular speeds; inverse of wheel_speeds."""
    right, left = omega_right * wheel_radius, omega_left * wheel_radius
    return 0.5 * (right + left), (right - left) / axle_length


# Eq. 1, integrated exactly for constant (v, omega) over a time tau (an arc, or a line).
def integrate_unicycle(poses: NDArray[np.float64], v: NDArray[np.float64],
                       omega: NDArray[np.float64], tau: float) -> NDArray[np.float64]:
    """Poses (N, 3) after driving (v, omega) for tau seconds: x' = v cos, y' = v sin, th' = w."""
    n = len(poses)
    return integrate_kernel(np.ascontiguousarray(poses, dtype=np.float64),
                            np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)).copy(),
                            np.broadcast_to(np.asarray(omega, dtype=np.float64), (n,)).copy(),
                            float(tau))


def wall_distance(grid: OccupancyMap, centres: NDArray[np.float64], reach: float
                  ) -> NDArray[np.float64]:
    """Distance (N,) from each centre to the nearest non-free cell (a square) or the map's edge,
    exact within ``reach`` metres and +inf beyond it."""
    pts = np.ascontiguousarray(np.asarray(centres, dtype=np.float64).reshape(-1, 2))
    return wall_distance_kernel(*grid.kernel_args, pts, float(reach))


def disc_hits_wall(grid: OccupancyMap, centres: NDArray[np.float64],
                   radii: NDArray[np.float64]) -> NDArray[np.bool_]:
    """True where a disc (N,) overlaps a non-free cell or leaves the map (exact)."""
    reach = float(np.max(radii, initial=0.0))
    return np.asarray(wall_distance(grid, centres, reach) < radii)


#: The longest travel of one substep of :func:`move_robots` (m): a stopped disc is within this of
#: its contact.
TOLERANCE = 0.01


@dataclass(frozen=True)
class MotionResult:
    """What one control period of motion did.

    Attributes:
        poses: (N, 3) new ground-truth poses.
        fraction: (N,) fraction of the commanded motion carried out (1 unless stopped).
        wall_contact: (N,) the robot was stopped by a wall.
        robot_contact: (N,) the robot was stopped by another robot.
    """

    poses: NDArray[np.float64]
    fraction: NDArray[np.float64]
    wall_contact: NDArray[np.bool_]
    robot_contact: NDArray[np.bool_]


class Contacts:
    """Contacts counted as onsets: a robot that touches a wall (or another robot) and stays
    against it is one contact, until it has been free again."""

    def __init__(self, n: int) -> None:
        self.wall = 0
        self.robot = 0
        self._in_wall = np.zeros(n, dtype=bool)
        self._in_robot = np.zeros(n, dtype=bool)

    @property
    def total(self) -> int:
        """Wall and robot contacts together."""
        return self.wall + self.robot

    def count(self, moved: MotionResult) -> None:
        """Add the contacts that began in this period of motion."""
        self.add(moved.wall_contact, moved.robot_contact)

    def add(self, wall: NDArray[np.bool_], robot: NDArray[np.bool_]) -> None:
        """Add the contacts that began in a period whose robots were stopped by a wall
        (``wall``, (N,)) or by another robot (``robot``)."""
        self.wall += _onsets(wall, self._in_wall)
        self.robot += _onsets(robot, self._in_robot)
        self._in_wall, self._in_robot = wall, robot


@njit(cache=True)
def _onsets(now: NDArray[np.bool_], before: NDArray[np.bool_]) -> int:
    """How many robots are in contact now and were not before."""
    count = 0
    for i in range(len(now)):
        if now[i] and not before[i]:
            count += 1
    return count


def move_robots(grid: OccupancyMap, poses: NDArray[np.float64], radii: NDArray[np.float64],
                v: NDArray[np.float64], omega: NDArray[np.float64], dt: float,
                tolerance: float = TOLERANCE, alive: NDArray[np.bool_] | None = None,
                near: tuple[float, NDArray[np.intp]] | None = None) -> MotionResult:
    """Drive every robot (v, omega) for dt; motion that would overlap stops at contact.

    The period is cut into substeps of at most ``tolerance`` metres of travel. In each substep a
    robot whose next pose would overlap a wall or another robot's next (or kept) pose stays
    where it is for the rest of the period, so no disc ever enters a wall or another disc and
    a stopped robot is within ``tolerance`` of the contact. Robots not ``alive`` do not move but
    still block others.

    No centre moves more than ``|v| dt`` in the period, so only robots whose clearance at the
    start is less than their radius plus that can touch a wall, and only pairs closer than the
    sum of their radii and travels can touch each other: the substeps test just those (a
    spatial index finds the pairs), which gives the same result as testing everything.

    ``near``: (reach, pairs) the caller already has for these poses (``near_pairs(poses,
    reach)``, e.g. the ones the rays used): taken instead of a new query when reach is enough.
    """
    n = len(poses)
    alive = np.ones(n, dtype=bool) if alive is None else np.ascontiguousarray(alive, np.bool_)
    near_reach, pairs = (-1.0, np.zeros((0, 2), dtype=np.intp)) if near is None else near
    current, fraction, wall, robot = move_robots_kernel(
        *grid.kernel_args, np.ascontiguousarray(poses, dtype=np.float64),
        np.ascontiguousarray(radii, dtype=np.float64),
        np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=np.float64), (n,))),
        np.ascontiguousarray(np.broadcast_to(np.asarray(omega, dtype=np.float64), (n,))),
        float(dt), float(tolerance), alive, float(near_reach),
        np.ascontiguousarray(pairs, dtype=np.intp).reshape(-1, 2))
    return MotionResult(current, fraction, wall, robot)


# Eq. 5: dead reckoning from encoder increments, with proportional noise on each wheel.
def odometry_update(estimate: NDArray[np.float64], distance: NDArray[np.float64],
                    rotation: NDArray[np.float64], axle_length: float,
                    noise: NDArray[np.float64], noise_ratio: float) -> NDArray[np.float64]:
    """The robot's own pose estimate (N, 3) after one period
    (:func:`swarm_sim.world.motion_kernels.odometry_one` for every robot).

    Args:
        estimate: (N, 3) the estimate at t.
        distance: (N,) true distance driven by the centre in the period (m).
        rotation: (N,) true heading change in the period (rad).
        axle_length: distance between the wheels (m).
        noise: (N, 2) standard-normal draws for the right and left encoders.
        noise_ratio: standard deviation of each encoder's error as a fraction of its increment.
    """
    e = np.asarray(estimate, dtype=np.float64)
    d, r = np.asarray(distance, dtype=np.float64), np.asarray(rotation, dtype=np.float64)
    z = np.asarray(noise, dtype=np.float64)
    return np.array([odometry_one(e[i, 0], e[i, 1], e[i, 2], d[i], r[i], axle_length,
                                  z[i, 0], z[i, 1], noise_ratio) for i in range(len(e))]
                    ).reshape(-1, 3)
