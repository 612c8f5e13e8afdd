"""Differential-drive robots as discs: kinematics (Eq. 1, 2), wheel speeds, contacts, odometry.

Every function takes arrays with a leading robot axis (N, ...). Ground truth (what the world
knows) and each robot's odometry estimate (Eq. 5, what the robot knows) are kept apart: the
estimate integrates noisy encoder increments and drifts with the distance driven.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from swarm_sim.maps import OccupancyMap

__all__ = [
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
    """Commands (N,) within the limits of Eq. 2; NaN and inf are replaced by 0."""
    v = np.where(np.isfinite(v), v, 0.0)
    omega = np.where(np.isfinite(omega), omega, 0.0)
    return np.clip(v, 0.0, v_max), np.clip(omega, -np.asarray(omega_max), omega_max)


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
                       omega: NDArray[np.float64], tau: NDArray[np.float64] | float
                       ) -> NDArray[np.float64]:
    """Poses (N, 3) after driving (v, omega) for tau seconds: x' = v cos, y' = v sin, th' = w."""
    x, y, th = poses[:, 0], poses[:, 1], poses[:, 2]
    dth = omega * tau
    straight = np.abs(dth) < 1e-9
    safe_w = np.where(straight, 1.0, omega)
    arc_x = (np.sin(th + dth) - np.sin(th)) * v / safe_w
    arc_y = (np.cos(th) - np.cos(th + dth)) * v / safe_w
    dx = np.where(straight, v * tau * np.cos(th + 0.5 * dth), arc_x)
    dy = np.where(straight, v * tau * np.sin(th + 0.5 * dth), arc_y)
    return np.stack([x + dx, y + dy, _wrap(th + dth)], axis=-1)


def _wrap(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def wall_distance(grid: OccupancyMap, centres: NDArray[np.float64], reach: float
                  ) -> NDArray[np.float64]:
    """Distance (N,) from each centre to the nearest non-free cell (a square) or the map's edge,
    exact within ``reach`` metres and +inf beyond it."""
    res = grid.resolution
    rows, cols = grid.shape
    cells = int(np.ceil(reach / res)) + 1
    offs = np.arange(-cells, cells + 1)
    row0, col0 = grid.cell_of(centres)
    r, c = np.broadcast_arrays(row0[:, None, None] + offs[None, :, None],
                               col0[:, None, None] + offs[None, None, :])
    inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
    blocked = np.ones(r.shape, dtype=bool)
    blocked[inside] = grid.occupied[r[inside], c[inside]]
    x0 = grid.origin[0] + c * res
    y0 = grid.origin[1] + r * res
    px = centres[:, 0, None, None]
    py = centres[:, 1, None, None]
    dx = np.maximum(np.maximum(x0 - px, 0.0), px - (x0 + res))
    dy = np.maximum(np.maximum(y0 - py, 0.0), py - (y0 + res))
    dist = np.where(blocked, np.hypot(dx, dy), np.inf).min(axis=(1, 2))
    return np.asarray(np.where(dist <= reach, dist, np.inf))


def disc_hits_wall(grid: OccupancyMap, centres: NDArray[np.float64],
                   radii: NDArray[np.float64]) -> NDArray[np.bool_]:
    """True where a disc (N,) overlaps a non-free cell or leaves the map (exact)."""
    reach = float(np.max(radii, initial=0.0))
    return np.asarray(wall_distance(grid, centres, reach) < radii)


def _robot_overlaps(centres: NDArray[np.float64], radii: NDArray[np.float64]
                    ) -> NDArray[np.bool_]:
    """(N, N) True where discs i and j (i != j) overlap."""
    diff = centres[:, None, :] - centres[None, :, :]
    d2 = np.sum(diff * diff, axis=-1)
    reach = radii[:, None] + radii[None, :]
    hit = d2 < reach * reach
    np.fill_diagonal(hit, False)
    return np.asarray(hit)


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


def move_robots(grid: OccupancyMap, poses: NDArray[np.float64], radii: NDArray[np.float64],
                v: NDArray[np.float64], omega: NDArray[np.float64], dt: float,
                tolerance: float = 0.01, alive: NDArray[np.bool_] | None = None) -> MotionResult:
    """Drive every robot (v, omega) for dt; motion that would overlap stops at contact.

    The period is cut into substeps of at most ``tolerance`` metres of travel. In each substep a
    robot whose next pose would overlap a wall or another robot's next (or kept) pose stays
    where it is for the rest of the period, so no disc ever enters a wall or another disc and
    a stopped robot is within ``tolerance`` of the contact. Robots not ``alive`` do not move but
    still block others.
    """
    n = len(poses)
    alive = np.ones(n, dtype=bool) if alive is None else alive
    v = np.where(alive, v, 0.0)
    omega = np.where(alive, omega, 0.0)
    travel = float(np.max(np.abs(v) * dt + np.abs(omega) * dt * radii, initial=0.0))
    substeps = max(1, int(np.ceil(travel / tolerance)))
    tau = dt / substeps
    current = poses.copy()
    moving = alive & ((v != 0) | (omega != 0))
    done = np.zeros(n)
    wall = np.zeros(n, dtype=bool)
    robot = np.zeros(n, dtype=bool)
    for _ in range(substeps):
        if not moving.any():
            break
        candidate = current.copy()
        candidate[moving] = integrate_unicycle(current[moving], v[moving], omega[moving], tau)
        hits_wall = np.zeros(n, dtype=bool)
        hits_wall[moving] = disc_hits_wall(grid, candidate[moving, :2], radii[moving])
        stop = hits_wall.copy()
        hits_robot = np.zeros(n, dtype=bool)
        # A stopped robot keeps its pose, which may now block a robot that was free: repeat.
        while True:
            trial = np.where(stop[:, None], current, candidate)
            overlaps = _robot_overlaps(trial[:, :2], radii)
            blame = moving & ~stop & overlaps.any(axis=1)
            if not blame.any():
                break
            hits_robot |= blame
            stop |= blame
        current = np.where(stop[:, None] | ~moving[:, None], current, candidate)
        done += np.where(moving & ~stop, 1.0, 0.0)
        wall |= hits_wall & moving
        robot |= hits_robot & moving & ~hits_wall
        moving = moving & ~stop
    return MotionResult(current, done / substeps, wall, robot)


# Eq. 5: dead reckoning from encoder increments, with proportional noise on each wheel.
def odometry_update(estimate: NDArray[np.float64], distance: NDArray[np.float64],
                    rotation: NDArray[np.float64], axle_length: float,
                    noise: NDArray[np.float64], noise_ratio: float) -> NDArray[np.float64]:
    """The robot's own pose estimate (N, 3) after one period.

    Args:
        estimate: (N, 3) the estimate at t.
        distance: (N,) true distance driven by the centre in the period (m).
        rotation: (N,) true heading change in the period (rad).
        axle_length: distance between the wheels (m).
        noise: (N, 2) standard-normal draws for the right and left encoders.
        noise_ratio: standard deviation of each encoder's error as a fraction of its increment.
    """
    half = 0.5 * axle_length
    right = (distance + rotation * half) * (1.0 + noise_ratio * noise[:, 0])
    left = (distance - rotation * half) * (1.0 + noise_ratio * noise[:, 1])
    ds = 0.5 * (right + left)
    dth = (right - left) / axle_length
    th = estimate[:, 2]
    return np.stack([
        estimate[:, 0] + ds * np.cos(th + 0.5 * dth),
        estimate[:, 1] + ds * np.sin(th + 0.5 * dth),
        _wrap(th + dth),
    ], axis=-1)
