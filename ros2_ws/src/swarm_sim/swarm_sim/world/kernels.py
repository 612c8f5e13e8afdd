"""The world's inner loops, compiled with numba: wall clearance, ray casts, motion with contacts.

These are the simulator's hot paths (per robot, per ray, per 1 cm substep). Written as plain
loops and compiled (``numba.njit``, no fastmath: IEEE arithmetic as in Python), they run at
C speed without the temporary arrays a numpy formulation needs. :mod:`swarm_sim.world.rays` and
:mod:`swarm_sim.world.robots` wrap them with the public, documented functions; nothing else calls
them. Compiled code is cached beside this file (``__pycache__``), so a process pays the
compile (a few seconds) only the first time after an install.

Map arguments: ``occ`` (rows, cols) bool, True for a non-free cell, row 0 at the lowest y;
``ox, oy`` the lower-left corner and ``res`` the cell size (m). Outside the map is blocked.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray
from swarm_pso_apf.compiled import twins
from swarm_pso_apf.control import clip_one
from swarm_pso_apf.geometry import hypot_against
from swarm_pso_apf.geometry import wrap_one as _wrap
from swarm_pso_apf.keyed_random import key_of, normal_kernel, normal_picked_kernel, unit_of

from swarm_sim.world.spatial import _pairs_kernel, grouped_pairs

__all__ = ['advance_kernel', 'cast_rays_kernel', 'deliver_kernel', 'first_within',
           'integrate_kernel', 'move_coupled_parallel', 'move_coupled_serial',
           'move_free_parallel', 'move_free_serial', 'move_kernel', 'move_robots_kernel',
           'noisy_range_one', 'observe_rays_kernel', 'odometry_one', 'sense_rays_kernel',
           'wall_distance_kernel', 'walls_crossed_kernel', 'world_advance', 'world_deliver',
           'world_rays']

_EPS = 1e-12
# Slack on the bounds that decide which robots and pairs the substeps test (m); far above any
# rounding, far below any distance that matters.
_MARGIN = 1e-6


@njit(cache=True)
def _blocked(occ: NDArray[np.bool_], row: int, col: int) -> bool:
    rows, cols = occ.shape
    return not (0 <= row < rows and 0 <= col < cols) or occ[row, col]


@njit(cache=True)
def _clearance(occ: NDArray[np.bool_], ox: float, oy: float, res: float, px: float, py: float,
               reach: float) -> float:
    """Distance from (px, py) to the nearest blocked cell (a square), inf beyond ``reach``."""
    cells = math.ceil(reach / res) + 1
    row0 = math.floor((py - oy) / res)
    col0 = math.floor((px - ox) / res)
    best = math.inf
    for row in range(row0 - cells, row0 + cells + 1):
        for col in range(col0 - cells, col0 + cells + 1):
            if not _blocked(occ, row, col):
                continue
            x0 = ox + col * res
            y0 = oy + row * res
            dx = max(max(x0 - px, 0.0), px - (x0 + res))
            dy = max(max(y0 - py, 0.0), py - (y0 + res))
            d = math.hypot(dx, dy)
            if d < best:
                best = d
    return best if best <= reach else math.inf


@njit(cache=True)
def _touches(occ: NDArray[np.bool_], ox: float, oy: float, res: float, px: float, py: float,
             reach: float, limit: float) -> bool:
    """``_clearance(occ, ox, oy, res, px, py, reach) < limit`` for ``limit <= reach``, exactly
    (the same cells, the same distances), but done at the first cell nearer than ``limit``,
    and a cell farther than ``limit`` along x or y alone, or clearly nearer or farther, costs no
    hypot (:func:`~swarm_pso_apf.geometry.hypot_against`)."""
    cells = math.ceil(reach / res) + 1
    row0 = math.floor((py - oy) / res)
    col0 = math.floor((px - ox) / res)
    for row in range(row0 - cells, row0 + cells + 1):
        y0 = oy + row * res
        dy = max(max(y0 - py, 0.0), py - (y0 + res))
        if dy >= limit:
            continue
        for col in range(col0 - cells, col0 + cells + 1):
            if not _blocked(occ, row, col):
                continue
            x0 = ox + col * res
            dx = max(max(x0 - px, 0.0), px - (x0 + res))
            if dx < limit and hypot_against(dx, dy, limit) < limit:
                return True
    return False


@njit(cache=True)
def wall_distance_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                         centres: NDArray[np.float64], reach: float) -> NDArray[np.float64]:
    """(N,) clearance of each centre (N, 2) within ``reach``, inf beyond."""
    out = np.empty(centres.shape[0])
    for i in range(centres.shape[0]):
        out[i] = _clearance(occ, ox, oy, res, centres[i, 0], centres[i, 1], reach)
    return out


@njit(cache=True)
def _traversal(ox: float, oy: float, res: float, x0: float, y0: float, dx: float, dy: float
               ) -> tuple[int, int, int, int, float, float, float, float]:
    """Start of an exact grid traversal (Amanatides-Woo) from (x0, y0) along the unit (dx, dy):
    the cell (col, row), the steps (+-1), the distance between x and y cell borders, and the
    distance to the first x and y border."""
    gx, gy = (x0 - ox) / res, (y0 - oy) / res
    cx, cy = math.floor(gx), math.floor(gy)
    sx = 1 if dx >= 0 else -1
    sy = 1 if dy >= 0 else -1
    tdx = res / abs(dx) if abs(dx) > _EPS else math.inf
    tdy = res / abs(dy) if abs(dy) > _EPS else math.inf
    tx = ((cx + 1 - gx) if sx > 0 else (gx - cx)) * tdx if tdx < math.inf else math.inf
    ty = ((cy + 1 - gy) if sy > 0 else (gy - cy)) * tdy if tdy < math.inf else math.inf
    return cx, cy, sx, sy, tdx, tdy, tx, ty


@njit(cache=True)
def _ray_wall(occ: NDArray[np.bool_], ox: float, oy: float, res: float, x0: float, y0: float,
              dx: float, dy: float, max_range: float) -> float:
    """Distance along a ray to the first blocked cell (Amanatides-Woo), inf beyond range."""
    cx, cy, sx, sy, tdx, tdy, tx, ty = _traversal(ox, oy, res, x0, y0, dx, dy)
    t = 0.0
    while t <= max_range:
        if _blocked(occ, cy, cx):
            return t
        if tx < ty:
            t = tx
            cx += sx
            tx += tdx
        else:
            t = ty
            cy += sy
            ty += tdy
    return math.inf


@njit(cache=True)
def walls_crossed_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                         start: NDArray[np.float64], end: NDArray[np.float64]) -> NDArray[np.intp]:
    """(P,) walls on each segment start[p] -> end[p] (P, 2): the runs of blocked cells that the
    segment passes through (every cell it touches, exactly), counted when it enters one; a
    segment that starts in a blocked cell counts that run too."""
    out = np.zeros(start.shape[0], dtype=np.intp)
    for p in range(start.shape[0]):
        out[p] = _walls_on(occ, ox, oy, res, start[p, 0], start[p, 1], end[p, 0], end[p, 1])
    return out


@njit(cache=True)
def _walls_on(occ: NDArray[np.bool_], ox: float, oy: float, res: float, x0: float, y0: float,
              x1: float, y1: float) -> int:
    """The walls on the segment (x0, y0) -> (x1, y1), as :func:`walls_crossed_kernel` counts
    them."""
    length = math.hypot(x1 - x0, y1 - y0)
    dx = (x1 - x0) / length if length > 0 else 1.0
    dy = (y1 - y0) / length if length > 0 else 0.0
    cx, cy, sx, sy, tdx, tdy, tx, ty = _traversal(ox, oy, res, x0, y0, dx, dy)
    inside = _blocked(occ, cy, cx)
    count = 1 if inside else 0
    while min(tx, ty) <= length:
        if tx < ty:
            cx += sx
            tx += tdx
        else:
            cy += sy
            ty += tdy
        now = _blocked(occ, cy, cx)
        if now and not inside:
            count += 1
        inside = now
    return count


@njit(cache=True)
def deliver_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                   truth: NDArray[np.float64], alive: NDArray[np.bool_],
                   senders: NDArray[np.int64], origin: NDArray[np.float64], comm: float,
                   runs: NDArray[np.intp], seed: NDArray[np.uint64],
                   robots: NDArray[np.uint64], step: np.uint64, stream: np.uint64,
                   loss: float, occlusion: bool) -> NDArray[np.intp]:
    """(P, 2) (receiver, beacon) pairs of the beacons sent from ``origin`` (M, 2) by
    ``senders`` (M,) (:meth:`swarm_sim.world.world.World.observe`): live receivers of the
    sender's run (``runs[g]:runs[g + 1]``, senders ascending) within ``comm`` of where the
    beacon was sent, not its sender; with ``loss`` > 0 each beacon misses each receiver with
    that probability (the receiver's keyed draw of ``stream`` at the sender's id), and with
    ``occlusion`` a wall between them blocks it. A NaN origin (a dead sender's) reaches
    nobody. Sorted by receiver, then beacon."""
    points = np.ascontiguousarray(truth[:, :2])
    pairs = grouped_pairs(points, origin, comm * (1 + 1e-9), False, runs,
                          np.searchsorted(senders, runs).astype(np.intp))
    keep = np.zeros(len(pairs), dtype=np.bool_)
    count = 0
    for p in range(len(pairs)):
        r, b = pairs[p, 0], pairs[p, 1]
        if not (hypot_against(truth[r, 0] - origin[b, 0], truth[r, 1] - origin[b, 1],
                              comm) <= comm
                and r != senders[b] and alive[r]):
            continue
        if loss > 0:
            key = key_of(seed[r % len(seed)], robots[r], step, stream)
            if unit_of(key, robots[senders[b]]) < loss:
                continue
        if occlusion and _walls_on(occ, ox, oy, res, truth[r, 0], truth[r, 1], origin[b, 0],
                                   origin[b, 1]) != 0:
            continue
        keep[p] = True
        count += 1
    out = np.empty((count, 2), dtype=np.intp)
    k = 0
    for p in range(len(pairs)):
        if keep[p]:
            out[k, 0], out[k, 1] = pairs[p, 0], pairs[p, 1]
            k += 1
    return out


@njit(cache=True)
def _cast_robot(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                poses: NDArray[np.float64], radii: NDArray[np.float64], max_range: float,
                angles: NDArray[np.float64], first: NDArray[np.intp], others: NDArray[np.intp],
                r: int, out: NDArray[np.float64]) -> None:
    """Robot r's ranges into ``out[r]``: walls and the discs of ``others[first[r]:first[r+1]]``."""
    x0, y0, theta = poses[r, 0], poses[r, 1], poses[r, 2]
    for s in range(angles.shape[0]):
        a = theta + angles[s]
        dx, dy = math.cos(a), math.sin(a)
        best = _ray_wall(occ, ox, oy, res, x0, y0, dx, dy, max_range)
        for p in range(first[r], first[r + 1]):
            o = others[p]
            qx, qy = poses[o, 0] - x0, poses[o, 1] - y0
            rad = radii[o]
            d2 = qx * qx + qy * qy
            if d2 <= rad * rad:
                best = 0.0
                continue
            proj = qx * dx + qy * dy
            disc = proj * proj - (d2 - rad * rad)
            if disc >= 0.0 and proj >= 0.0:
                best = min(best, proj - math.sqrt(disc))
        out[r, s] = best if best <= max_range else math.inf


@njit(cache=True)
def cast_rays_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                     poses: NDArray[np.float64], radii: NDArray[np.float64], max_range: float,
                     angles: NDArray[np.float64], first: NDArray[np.intp],
                     others: NDArray[np.intp]) -> NDArray[np.float64]:
    """(N, 16) ranges: walls and the discs of the robots ``others[first[i]:first[i + 1]]``."""
    out = np.empty((poses.shape[0], angles.shape[0]))
    for r in range(poses.shape[0]):
        _cast_robot(occ, ox, oy, res, poses, radii, max_range, angles, first, others, r, out)
    return out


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
        return (x + v * tau * math.cos(mid), y + v * tau * math.sin(mid), _wrap(th + dth),
                known, sin_known, cos_known)
    if th == known and math.copysign(1.0, th) == math.copysign(1.0, known):  # +-0 apart
        sin_th, cos_th = sin_known, cos_known
    else:
        sin_th, cos_th = math.sin(th), math.cos(th)
    end = th + dth
    sin_end, cos_end = math.sin(end), math.cos(end)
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
            if near_wall[i] and _touches(occ, ox, oy, res, x, y, radii[i], radii[i]):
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
                if near_wall[i] and _touches(occ, ox, oy, res, candidate[i, 0],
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
        near_wall[i] = moving[i] and _touches(occ, ox, oy, res, poses[i, 0], poses[i, 1],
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


@njit(cache=True)
def noisy_range_one(clean: float, noise: float, std: float, max_range: float) -> float:
    """A return with Gaussian noise (``noise`` standard normal, ``std`` in m), kept in
    [0, max_range]; no return (+inf) stays none."""
    if not math.isfinite(clean):
        return math.inf
    return min(max(clean + std * noise, 0.0), max_range)


def _cast_rays(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
               poses: NDArray[np.float64], radii: NDArray[np.float64], max_range: float,
               angles: NDArray[np.float64], pairs: NDArray[np.intp]) -> NDArray[np.float64]:
    """Every robot's 16 clean ranges: :func:`_cast_robot` against the discs of ``pairs``
    (sorted (i, j): robot i's rays test robot j)."""
    n = poses.shape[0]
    first = np.zeros(n + 1, dtype=np.intp)
    for p in range(len(pairs)):
        first[pairs[p, 0] + 1] += 1
    for i in range(n):
        first[i + 1] += first[i]
    others = pairs[:, 1].copy()
    out = np.empty((n, angles.shape[0]))
    for r in prange(n):
        _cast_robot(occ, ox, oy, res, poses, radii, max_range, angles, first, others, r, out)
    return out


#: :func:`_cast_rays` on one core and on all (:mod:`swarm_pso_apf.compiled`).
cast_rays_serial, cast_rays_parallel = twins(_cast_rays)


@njit(cache=True)
def sense_rays_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                      poses: NDArray[np.float64], radii: NDArray[np.float64], max_range: float,
                      angles: NDArray[np.float64], pairs: NDArray[np.intp],
                      seed: NDArray[np.uint64], robots: NDArray[np.uint64],
                      step: NDArray[np.uint64], stream: NDArray[np.uint64], std: float,
                      parallel: bool) -> NDArray[np.float64]:
    """Every robot's 16 noisy ranges (the world's sensing of a step): :func:`_cast_rays`,
    then :func:`noisy_range_one` with the keyed standard-normal noise of each ray (``stream``,
    draw j of robot i's key: ``normal_kernel(seed, robots, step, stream, 16)[i, j]``), drawn
    for the rays that return only (a ray with no return has none)."""
    if parallel:
        out = cast_rays_parallel(occ, ox, oy, res, poses, radii, max_range, angles, pairs)
    else:
        out = cast_rays_serial(occ, ox, oy, res, poses, radii, max_range, angles, pairs)
    n, m = out.shape
    count = 0
    for i in range(n):
        for j in range(m):
            if math.isfinite(out[i, j]):
                count += 1
            else:
                out[i, j] = math.inf
    rows, cols = np.empty(count, dtype=np.intp), np.empty(count, dtype=np.intp)
    k = 0
    for i in range(n):
        for j in range(m):
            if math.isfinite(out[i, j]):
                rows[k], cols[k] = i, j
                k += 1
    noise = normal_picked_kernel(seed, robots, step, stream[0], m, rows, cols, parallel)
    for p in range(count):
        i, j = rows[p], cols[p]
        out[i, j] = noisy_range_one(out[i, j], noise[p], std, max_range)
    return out


@njit(cache=True)
def observe_rays_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                        poses: NDArray[np.float64], radii: NDArray[np.float64],
                        max_range: float, angles: NDArray[np.float64],
                        seed: NDArray[np.uint64], robots: NDArray[np.uint64],
                        step: NDArray[np.uint64], stream: NDArray[np.uint64], std: float,
                        parallel: bool, runs: NDArray[np.intp]
                        ) -> tuple[float, NDArray[np.intp], NDArray[np.float64]]:
    """A step's rays in one call (:meth:`swarm_sim.world.world.World.observe`): the pairs of
    robots whose discs the rays can return (:func:`swarm_sim.world.rays.ray_pairs`: within
    ``max_range`` plus the largest radius, within each run ``runs[g]:runs[g + 1]``), the keyed
    standard-normal noise of the rays (``stream``), and :func:`sense_rays_kernel`. Returns (reach,
    pairs, ranges)."""
    widest = 0.0  # np.max(radii, initial=0.0)
    for r in radii:
        if r > widest or math.isnan(r):
            widest = r
    reach = max_range + widest + 1e-9
    points = np.ascontiguousarray(poses[:, :2])
    pairs = grouped_pairs(points, points, reach, True, runs, runs)
    return reach, pairs, sense_rays_kernel(occ, ox, oy, res, poses, radii, max_range, angles,
                                           pairs, seed, robots, step, stream, std, parallel)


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
    return x + ds * math.cos(th + 0.5 * dth), y + ds * math.sin(th + 0.5 * dth), _wrap(th + dth)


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
    """One period of motion of the world (:meth:`swarm_sim.world.world.World.advance`): the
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
        driven[i] += math.hypot(poses[i, 0] - truth[i, 0], poses[i, 1] - truth[i, 1])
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


# The world's three compiled parts of a step with the world's constants grouped as
# :class:`swarm_sim.world.world.World` keeps them (``grid``: the map's ``kernel_args``; ``rays``,
# ``radio``, ``motion``, ``body``, ``target``: see ``World.kernel_constants``), so that the
# world's own methods and the batch engine's compiled step (``engine.lockstep_kernel``) call
# them with the same arguments from one place.


@njit(cache=True)
def world_rays(grid, rays, truth, seed, robots, step_key, runs):  # type: ignore[no-untyped-def]
    """:func:`observe_rays_kernel` of the world: (reach, pairs, ranges)."""
    radii, max_range, angles, stream, std, parallel = rays
    return observe_rays_kernel(grid[0], grid[1], grid[2], grid[3], truth, radii, max_range,
                               angles, seed, robots, step_key, stream, std, parallel, runs)


@njit(cache=True)
def world_deliver(  # type: ignore[no-untyped-def]
        grid, radio, truth, alive, senders, origin, runs, seed, robots, step):
    """:func:`deliver_kernel` of the world."""
    comm, stream, loss, occlusion = radio
    return deliver_kernel(grid[0], grid[1], grid[2], grid[3], truth, alive, senders, origin,
                          comm, runs, seed, robots, step, stream, loss, occlusion)


@njit(cache=True)
def world_advance(  # type: ignore[no-untyped-def]
        grid, motion, body, target, truth, odometry, v, omega, alive, near_reach, near, seed,
        robots, step_key, distance, runs):
    """:func:`advance_kernel` of the world, and :func:`first_within` of the new poses:
    (truth, odometry, distance, stopped by a wall, stopped by a robot, finder)."""
    dt, tolerance, axle_length, stream, noise, parallel, parallel_coupled = motion
    poses, odom, driven, wall, robot = advance_kernel(
        grid[0], grid[1], grid[2], grid[3], truth, odometry, body[0], v, omega, body[1],
        body[2], alive, dt, tolerance, near_reach, near, axle_length, seed, robots, step_key,
        stream, noise, distance, parallel, parallel_coupled, runs)
    return poses, odom, driven, wall, robot, first_within(poses, alive, target[0], target[1],
                                                          target[2], runs)


def warm_up() -> None:
    """Compile (or load from the cache) every kernel once, serial and parallel twins alike:
    ``scripts/setup`` calls this after a build, so that no run pays the compile."""
    from swarm_pso_apf import compiled
    from swarm_pso_apf.motion import warm_up as controller_warm_up

    from swarm_sim.batch.engine import simulate, simulate_runs
    from swarm_sim.scenario.scenario import load_scenario
    from swarm_sim.world.timing import Phases

    scenario = load_scenario('fig10_mine').with_overrides(max_steps=12)
    other = scenario.with_overrides(seed=scenario.seed + 1)
    least = compiled.PARALLEL_MIN
    try:
        for compiled.PARALLEL_MIN in (least, 0):  # a run on one core, and one on all
            simulate(scenario)
            simulate(scenario, phases=Phases(enabled=True))  # part by part, as the world node
            simulate_runs([scenario, other], [scenario.seed, other.seed])  # runs together
    finally:
        compiled.PARALLEL_MIN = least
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
