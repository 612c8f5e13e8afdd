"""The robots' motion, compiled: unicycle arcs in 1 cm substeps that stop at a wall or another
robot (and count the contact), dead reckoning with wheel noise (Eq. 5), and capture of the
target. Map arguments: see :mod:`swarm_sim.world.kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray
from swarm_fusion.ieee_math import cos, hypot, sin
from swarm_pso_apf.compiled import twins
from swarm_pso_apf.control import clip_one
from swarm_pso_apf.geometry import hypot_against
from swarm_pso_apf.geometry import wrap_one as _wrap
from swarm_pso_apf.keyed_random import normal_kernel

from swarm_sim.world.grid_kernels import touches
from swarm_sim.world.spatial import _pairs_kernel

__all__ = ['advance_kernel', 'first_within', 'integrate_kernel', 'move_coupled_parallel',
           'move_coupled_serial', 'move_free_parallel', 'move_free_serial', 'move_kernel',
           'move_robots_kernel', 'odometry_one']


# Slack on the bounds that decide which robots and pairs the substeps test (m); far above any
# rounding, far below any distance that matters.
_MARGIN = 1e-6


@njit(cache=True)
def _arc(x: float, y: float, th: float, v: float, w: float, tau: float
         ) -> tuple[float, float, float]:
    """Eq. 1 integrated exactly for constant (v, w) over tau: an arc, or a line."""
    return _arc_step(x, y, th, v, w, tau, math.nan, 0.0, 0.0)[:3]


@njit(cache=True)
def _arc_step(x: float, y: float, th: float, v: float, w: float, tau: float, known: float,
              sin_known: float, cos_known: float
              ) -> tuple[float, float, float, float, float, float]:
    """:func:`_arc`, with the sine and cosine of the angle ``known`` given (NaN: none): a
    robot's substeps follow one another, and where the wrap left the heading as it was, the
    arc's start is the end of the one before, whose sine and cosine are known (the same
    numbers, half the trigonometry). Returns the pose, and the arc's end angle (unwrapped)
    with its sine and cosine."""
    dth = w * tau
    if abs(dth) < 1e-9:
        mid = th + 0.5 * dth
        return (x + v * tau * cos(mid), y + v * tau * sin(mid), _wrap(th + dth),
                known, sin_known, cos_known)
    if th == known and math.copysign(1.0, th) == math.copysign(1.0, known):  # +-0 apart
        sin_th, cos_th = sin_known, cos_known
    else:
        sin_th, cos_th = sin(th), cos(th)
    end = th + dth
    sin_end, cos_end = sin(end), cos(end)
    return (x + (sin_end - sin_th) * v / w, y + (cos_th - cos_end) * v / w, _wrap(end), end,
            sin_end, cos_end)


@njit(cache=True)
def integrate_kernel(poses: NDArray[np.float64], v: NDArray[np.float64],
                     omega: NDArray[np.float64], tau: float) -> NDArray[np.float64]:
    """(N, 3) poses after driving (v, omega) for tau seconds."""
    out = np.empty_like(poses)
    for i in range(poses.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = _arc(poses[i, 0], poses[i, 1], poses[i, 2], v[i],
                                               omega[i], tau)
    return out


def _move_free(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
               radii: NDArray[np.float64], v: NDArray[np.float64], omega: NDArray[np.float64],
               tau: float, substeps: int, near_wall: NDArray[np.bool_],
               robots: NDArray[np.intp], current: NDArray[np.float64],
               done: NDArray[np.float64], wall: NDArray[np.bool_]) -> None:
    """The substeps of ``robots``, moving robots that no robot can touch this period (nor they
    one): each robot's depend on its own pose and the walls only, one robot at a time (and on
    all cores, the threads started once). ``current``, ``done`` and ``wall`` are updated in
    place (see :func:`_move_coupled`)."""
    for q in prange(len(robots)):
        i = robots[q]
        known, sin_known, cos_known = math.nan, 0.0, 0.0
        for _ in range(substeps):
            x, y, th, known, sin_known, cos_known = _arc_step(
                current[i, 0], current[i, 1], current[i, 2], v[i], omega[i], tau, known,
                sin_known, cos_known)
            if near_wall[i] and touches(occ, ox, oy, res, x, y, radii[i], radii[i]):
                wall[i] = True
                break
            current[i, 0], current[i, 1], current[i, 2] = x, y, th
            done[i] += 1.0


def _move_coupled(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                  radii: NDArray[np.float64], v: NDArray[np.float64],
                  omega: NDArray[np.float64], tau: float, substeps: int,
                  near_wall: NDArray[np.bool_], first: NDArray[np.intp],
                  others: NDArray[np.intp], robots: NDArray[np.intp],
                  moving: NDArray[np.bool_], current: NDArray[np.float64],
                  done: NDArray[np.float64], wall: NDArray[np.bool_],
                  robot: NDArray[np.bool_]) -> None:
    """The substeps of ``robots``, moving robots that can touch each other this period
    (``others[first[i]:first[i + 1]]``: the robots robot i can touch; every moving one of them
    is among ``robots``), substep by substep, all of them at once: each robot's candidate pose,
    a wall stops it, then a robot whose candidate would overlap another's (its candidate, or its
    pose if that one stopped) stops too. ``moving``, ``current``, ``done``, ``wall`` and
    ``robot`` are updated in place: the pose reached, the substeps done, and whether a wall or
    a robot stopped it."""
    m = len(robots)
    candidate = current.copy()
    stop = np.zeros(len(current), dtype=np.bool_)
    blame = np.zeros(len(current), dtype=np.bool_)
    known = np.full(len(current), math.nan)  # each robot's last arc end, its sine, cosine
    sin_known, cos_known = np.zeros(len(current)), np.zeros(len(current))
    for _ in range(substeps):
        still = False
        for q in range(m):
            still = still or moving[robots[q]]
        if not still:
            break
        for q in prange(m):
            i = robots[q]
            stop[i] = False
            if moving[i]:
                (candidate[i, 0], candidate[i, 1], candidate[i, 2], known[i], sin_known[i],
                 cos_known[i]) = _arc_step(current[i, 0], current[i, 1], current[i, 2], v[i],
                                           omega[i], tau, known[i], sin_known[i],
                                           cos_known[i])
                if near_wall[i] and touches(occ, ox, oy, res, candidate[i, 0],
                                             candidate[i, 1], radii[i], radii[i]):
                    stop[i] = True
                    wall[i] = True
        # A stopped robot keeps its pose, which may now block a robot that was free: repeat,
        # each round judged against the poses of the round before (every robot at once).
        changed = True
        while changed:
            changed = False
            for q in prange(m):
                i = robots[q]
                blame[i] = False
                if not moving[i] or stop[i]:
                    continue
                for p in range(first[i], first[i + 1]):
                    j = others[p]
                    keep = stop[j] or not moving[j]
                    qx = candidate[i, 0] - (current[j, 0] if keep else candidate[j, 0])
                    qy = candidate[i, 1] - (current[j, 1] if keep else candidate[j, 1])
                    reach = radii[i] + radii[j]
                    if qx * qx + qy * qy < reach * reach:
                        blame[i] = True
                        break
            for q in range(m):
                i = robots[q]
                if blame[i]:
                    stop[i] = True
                    robot[i] = True
                    changed = True
        for q in prange(m):
            i = robots[q]
            if moving[i]:
                if stop[i]:
                    moving[i] = False
                else:
                    current[i, 0], current[i, 1], current[i, 2] = (
                        candidate[i, 0], candidate[i, 1], candidate[i, 2])
                    done[i] += 1.0


#: :func:`_move_free` and :func:`_move_coupled` on one core and on all
#: (:mod:`swarm_pso_apf.compiled`).
move_free_serial, move_free_parallel = twins(_move_free)


move_free_serial, move_free_parallel = twins(_move_free)
move_coupled_serial, move_coupled_parallel = twins(_move_coupled)


@njit(cache=True)
def move_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                poses: NDArray[np.float64], radii: NDArray[np.float64], v: NDArray[np.float64],
                omega: NDArray[np.float64], dt: float, substeps: int, moving: NDArray[np.bool_],
                near_wall: NDArray[np.bool_], first: NDArray[np.intp], others: NDArray[np.intp],
                parallel: bool = False, parallel_coupled: bool = False
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_],
                           NDArray[np.bool_]]:
    """The substep loop of :func:`swarm_sim.world.robots.move_robots` (see there).

    ``near_wall``: robots that can reach a wall this period (only they are tested);
    ``others[first[i]:first[i + 1]]``: the robots that robot i can touch this period.
    The moving robots that can touch another or be touched are stepped together
    (:func:`_move_coupled`, on all cores with ``parallel_coupled``), the others each on its own
    (:func:`_move_free`, on all cores with ``parallel``): each robot's steps are the same
    either way, as they depend on the robots it can touch only.
    Returns (poses, fraction done, stopped by a wall, stopped by a robot).
    """
    n = poses.shape[0]
    tau = dt / substeps
    current = poses.copy()
    moving = moving.copy()
    done = np.zeros(n)
    wall = np.zeros(n, dtype=np.bool_)
    robot = np.zeros(n, dtype=np.bool_)
    coupled = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if moving[i] and first[i + 1] > first[i]:
            coupled[i] = True
            for p in range(first[i], first[i + 1]):
                coupled[others[p]] = coupled[others[p]] or moving[others[p]]
    free = np.flatnonzero(moving & ~coupled)
    if len(free):
        if parallel:
            move_free_parallel(occ, ox, oy, res, radii, v, omega, tau, substeps, near_wall,
                               free, current, done, wall)
        else:
            move_free_serial(occ, ox, oy, res, radii, v, omega, tau, substeps, near_wall,
                             free, current, done, wall)
    group = np.flatnonzero(coupled)
    # Robots that can touch each other make the substeps start their threads three times a
    # substep: that pays off only for many of them (``parallel_coupled``).
    if len(group):
        if parallel_coupled:
            move_coupled_parallel(occ, ox, oy, res, radii, v, omega, tau, substeps,
                                  near_wall, first, others, group, moving, current, done,
                                  wall, robot)
        else:
            move_coupled_serial(occ, ox, oy, res, radii, v, omega, tau, substeps, near_wall,
                                first, others, group, moving, current, done, wall, robot)
    return current, done / substeps, wall, robot


@njit(cache=True)
def move_robots_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                       poses: NDArray[np.float64], radii: NDArray[np.float64],
                       v: NDArray[np.float64], omega: NDArray[np.float64], dt: float,
                       tolerance: float, alive: NDArray[np.bool_], near_reach: float,
                       near: NDArray[np.intp], parallel: bool = False,
                       parallel_coupled: bool = False
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_],
                                  NDArray[np.bool_]]:
    """:func:`swarm_sim.world.robots.move_robots` whole (see there): which robots and pairs
    the substeps must test, then :func:`move_kernel`. ``near`` (P, 2) sorted pairs within
    ``near_reach`` (-1: none given, they are found here)."""
    n = poses.shape[0]
    v = np.where(alive, v, 0.0)
    omega = np.where(alive, omega, 0.0)
    travel = 0.0
    reach = np.empty(n)
    moving = np.zeros(n, dtype=np.bool_)
    widest = 0.0
    for i in range(n):
        travel = max(travel, abs(v[i]) * dt + abs(omega[i]) * dt * radii[i])
        moving[i] = alive[i] and (v[i] != 0 or omega[i] != 0)
        reach[i] = abs(v[i]) * dt + _MARGIN
        widest = max(widest, radii[i] + reach[i])
    substeps = max(1, math.ceil(travel / tolerance))
    near_wall = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        near_wall[i] = moving[i] and touches(occ, ox, oy, res, poses[i, 0], poses[i, 1],
                                              widest, radii[i] + reach[i])
    need = 2.0 * widest
    pairs = near if near_reach >= need else _pairs_kernel(poses[:, :2].copy(),
                                                          poses[:, :2].copy(), need, True)
    first = np.zeros(n + 1, dtype=np.intp)
    others = np.empty(len(pairs), dtype=np.intp)
    k = 0
    for p in range(len(pairs)):
        i, j = pairs[p, 0], pairs[p, 1]
        contact = radii[i] + radii[j] + reach[i] + reach[j]
        if moving[i] and hypot_against(poses[i, 0] - poses[j, 0], poses[i, 1] - poses[j, 1],
                                       contact) < contact:
            others[k] = j
            first[i + 1] += 1
            k += 1
    for i in range(n):
        first[i + 1] += first[i]
    return move_kernel(occ, ox, oy, res, poses, radii, v, omega, dt, substeps, moving,
                       near_wall, first, others[:k], parallel, parallel_coupled)


# Eq. 5: dead reckoning from encoder increments, with proportional noise on each wheel.
@njit(cache=True)
def odometry_one(x: float, y: float, th: float, distance: float, rotation: float,
                 axle_length: float, noise_right: float, noise_left: float, noise_ratio: float
                 ) -> tuple[float, float, float]:
    """One robot's pose estimate after a period in which its centre drove ``distance`` and
    turned ``rotation``; the encoders err by ``noise_ratio`` times standard-normal draws."""
    half = 0.5 * axle_length
    right = (distance + rotation * half) * (1.0 + noise_ratio * noise_right)
    left = (distance - rotation * half) * (1.0 + noise_ratio * noise_left)
    ds = 0.5 * (right + left)
    dth = (right - left) / axle_length
    return x + ds * cos(th + 0.5 * dth), y + ds * sin(th + 0.5 * dth), _wrap(th + dth)


@njit(cache=True)
def advance_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                   truth: NDArray[np.float64], odometry: NDArray[np.float64],
                   radii: NDArray[np.float64], v: NDArray[np.float64],
                   omega: NDArray[np.float64], v_max: NDArray[np.float64],
                   omega_max: NDArray[np.float64], alive: NDArray[np.bool_], dt: float,
                   tolerance: float, near_reach: float, near: NDArray[np.intp],
                   axle_length: float, seed: NDArray[np.uint64], robots: NDArray[np.uint64],
                   step: NDArray[np.uint64], stream: NDArray[np.uint64], noise_ratio: float,
                   distance: NDArray[np.float64], parallel: bool, parallel_coupled: bool,
                   runs: NDArray[np.intp]
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                              NDArray[np.bool_], NDArray[np.bool_]]:
    """One period of motion of the world (:meth:`swarm_sim.sim.world.World.advance`): the
    commands clipped (Eq. 2), the discs moved with contacts (:func:`move_robots_kernel`), each
    robot's odometry (Eq. 5) with the keyed standard-normal wheel noise of ``stream`` (two
    draws a robot) and the distance it drove. Returns (truth, odometry, distance, stopped by a
    wall, stopped by a robot). ``runs``: where each run's robots begin (R + 1,)."""
    n = truth.shape[0]
    noise = normal_kernel(seed, robots, step, stream, 2, parallel)
    vc, wc = np.zeros(n), np.zeros(n)
    for i in range(n):
        if alive[i]:
            vc[i], wc[i] = clip_one(v[i], omega[i], v_max[i], omega_max[i])
    if len(runs) == 2:
        poses, fraction, wall, robot = move_robots_kernel(
            occ, ox, oy, res, truth, radii, vc, wc, dt, tolerance, alive, near_reach, near,
            parallel, parallel_coupled)
    else:  # each run on its own: its substeps, its pairs (runs cannot touch each other)
        poses, fraction = np.empty_like(truth), np.empty(n)
        wall, robot = np.empty(n, dtype=np.bool_), np.empty(n, dtype=np.bool_)
        first = np.searchsorted(near[:, 0], runs)
        for g in range(len(runs) - 1):
            a, b = runs[g], runs[g + 1]
            mine = near[first[g]:first[g + 1]] - a
            out = move_robots_kernel(occ, ox, oy, res, np.ascontiguousarray(truth[a:b]),
                                     np.ascontiguousarray(radii[a:b]), vc[a:b].copy(),
                                     wc[a:b].copy(), dt, tolerance, alive[a:b].copy(),
                                     near_reach, mine, parallel, parallel_coupled)
            poses[a:b] = out[0]
            fraction[a:b] = out[1]
            wall[a:b] = out[2]
            robot[a:b] = out[3]
    odom = np.empty_like(odometry)
    driven = distance.copy()
    for i in range(n):
        odom[i, 0], odom[i, 1], odom[i, 2] = odometry_one(
            odometry[i, 0], odometry[i, 1], odometry[i, 2], fraction[i] * vc[i] * dt,
            fraction[i] * wc[i] * dt, axle_length, noise[i, 0], noise[i, 1], noise_ratio)
        driven[i] += hypot(poses[i, 0] - truth[i, 0], poses[i, 1] - truth[i, 1])
    return poses, odom, driven, wall, robot


@njit(cache=True)
def first_within(poses: NDArray[np.float64], alive: NDArray[np.bool_], x: float, y: float,
                 radius: float, runs: NDArray[np.intp]) -> NDArray[np.intp]:
    """(R,) per run (robots ``runs[g]:runs[g + 1]``) the first live robot whose centre is
    within ``radius`` of (x, y), as an index into the run, or -1."""
    out = np.full(len(runs) - 1, -1, dtype=np.intp)
    for g in range(len(runs) - 1):
        for i in range(runs[g], runs[g + 1]):
            if alive[i] and hypot_against(poses[i, 0] - x, poses[i, 1] - y, radius) <= radius:
                out[g] = i - runs[g]
                break
    return out
