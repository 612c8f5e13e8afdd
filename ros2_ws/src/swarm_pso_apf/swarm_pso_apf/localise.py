"""Odometry drift bounded against the known map with the 16 proximity rays (robust-fusion).

Wheel odometry (Eq. 5) drifts without bound: a robot that spins in a crosscut gathers heading
error, and after a few hundred seconds it can believe itself 2-3 m from where it is, which in
3-4 m roadways puts it inside a pillar on its own map. The tracker here keeps a pose estimate of
its own: each control step it moves the last estimate by the odometry's increment (in the
robot's frame, so that no heading error is carried over), then corrects it by one damped
Gauss-Newton step that pulls the rays' end points onto the map's walls:

    residual of ray j = signed distance from its end point to the nearest wall,
    end point = (x, y) + r_j (cos(theta + a_j), sin(theta + a_j)),

minimised over (dx, dy, dtheta) with the map's signed distance field (bilinear, positive in
free space), a robust weight (rays ending farther than ``outlier`` from any wall, such as those
that see another robot, count nothing) and a damping that leaves directions the rays cannot
see (along a straight roadway) to the odometry. Each correction is capped per step. A robot that
sees no wall keeps dead reckoning.

With a free range R > 0 (robust-fusion-v2) a ray that returned nothing says something too: no
wall lies within R along it. Where the estimate puts the point R along such a ray inside a
wall, that point's signed distance (negative) is one more residual, pulling the estimate's
position (not its heading: turned, the ray's long lever would swing the heading to slip the
point out of the wall) out of walls the robot does not see. In a roadway wider than twice the
sensor range a robot sees no wall at all, its heading error goes uncorrected, and its
estimate drifts sideways (3 m after 20 m driven, 0.17 rad off, is seen on generated mines)
until the robot believes itself inside a pillar and its plans go nowhere; the free rays keep
the estimate where the robot can be (at least R from every wall it does not see). With a
correct estimate the term is zero: it adds no bias.

One compiled kernel (:func:`track_kernel`) with a robot axis, which the localiser node calls
with one robot and the batch engine's compiled step with all; sums over the rays run sensor by
sensor and the 3 x 3 systems are solved in closed form (Cramer's rule).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.ieee_math import cos, hypot, sin

from swarm_pso_apf.geometry import SENSOR_ANGLES, wrap_one
from swarm_pso_apf.map_cache import map_cached

__all__ = ['WallField', 'signed_distance_kernel', 'track', 'track_kernel']

#: Rays whose end point lies farther than this from every mapped wall count nothing (m).
OUTLIER = 0.5
#: Residuals beyond this weigh less (Huber) (m).
HUBER = 0.15
#: Damping of the normal equations (m^2 per unit weight): unobserved directions stay put.
DAMPING = 2.0
#: The largest correction per control step (m, rad).
MAX_SHIFT, MAX_TURN = 0.05, 0.02


@dataclass(frozen=True)
class WallField:
    """The signed distance (m) from points of the map to the nearest wall: positive in free
    space, negative inside walls and outside the map; sampled at cell centres."""

    sdf: NDArray[np.float64]  # (H, W)
    origin: tuple[float, float]  # lower-left corner of the sampled grid (m)
    resolution: float  # (m)

    @classmethod
    def of(cls, free: NDArray[np.bool_], origin: tuple[float, float], resolution: float,
           finest: float = 0.1) -> WallField:
        """The field of an occupancy grid (row 0 at the lowest y), on cells of at most
        ``finest`` metres, with one blocked cell of border around the map."""
        k = max(1, math.ceil(resolution / finest - 1e-9))
        fine = np.repeat(np.repeat(np.asarray(free, dtype=bool), k, axis=0), k, axis=1)
        fine = np.pad(fine, 1, constant_values=False)
        res = resolution / k
        return cls(signed_distance_kernel(fine, res), (origin[0] - res, origin[1] - res), res)

    @classmethod
    def shared(cls, free: NDArray[np.bool_], origin: tuple[float, float], resolution: float
               ) -> WallField:
        """:meth:`of`, made once per process for a map (:mod:`swarm_pso_apf.map_cache`)."""
        return map_cached('walls', free, (tuple(origin), float(resolution)),
                          lambda: cls.of(free, origin, resolution))

    def at(self, x: NDArray[np.float64], y: NDArray[np.float64]
           ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(distance, d/dx, d/dy) at points (any shape), bilinear between cell centres; points
        off the sampled grid are as far inside a wall as its border."""
        h, w = self.sdf.shape
        u = (x - self.origin[0]) / self.resolution - 0.5
        v = (y - self.origin[1]) / self.resolution - 0.5
        u = np.clip(np.where(np.isfinite(u), u, 0.0), 0.0, w - 1.000001)
        v = np.clip(np.where(np.isfinite(v), v, 0.0), 0.0, h - 1.000001)
        c0, r0 = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
        fu, fv = u - c0, v - r0
        f00, f01 = self.sdf[r0, c0], self.sdf[r0, c0 + 1]
        f10, f11 = self.sdf[r0 + 1, c0], self.sdf[r0 + 1, c0 + 1]
        low = f00 + fu * (f01 - f00)
        high = f10 + fu * (f11 - f10)
        value = low + fv * (high - low)
        ddx = ((f01 - f00) + fv * ((f11 - f10) - (f01 - f00))) / self.resolution
        ddy = (high - low) / self.resolution
        return value, ddx, ddy

    @property
    def frame(self) -> NDArray[np.float64]:
        """(origin x, origin y, resolution) as the kernels take them (m)."""
        return np.array([self.origin[0], self.origin[1], self.resolution])


@njit(cache=True)
def _lower_envelope(f: NDArray[np.float64], out: NDArray[np.float64], v: NDArray[np.int64],
                    z: NDArray[np.float64]) -> None:
    """The squared distance transform of one line: ``out[q]`` = min over p of (q - p)^2 + f[p]
    (f: squared distances so far, inf where none), by the lower envelope of the parabolas
    (Felzenszwalb and Huttenlocher, 2012). Every value is a sum of squares of integers: exact."""
    n = len(f)
    k = -1
    for q in range(n):
        if f[q] == np.inf:
            continue
        if k < 0:
            k = 0
            v[0], z[0], z[1] = q, -np.inf, np.inf
            continue
        while True:
            p = v[k]
            s = ((f[q] + q * q) - (f[p] + p * p)) / (2.0 * (q - p))
            if s <= z[k] and k > 0:
                k -= 1
                continue
            if s <= z[k]:  # (k == 0: the first parabola is beaten everywhere)
                v[0], z[0], z[1] = q, -np.inf, np.inf
                break
            k += 1
            v[k], z[k], z[k + 1] = q, s, np.inf
            break
    if k < 0:
        out[:] = np.inf
        return
    j = 0
    for q in range(n):
        while z[j + 1] < q:
            j += 1
        p = v[j]
        out[q] = (q - p) * (q - p) + f[p]


@njit(cache=True)
def _distance_to(grid: NDArray[np.bool_], target: bool) -> NDArray[np.float64]:
    """(H, W) the Euclidean distance (in cells) from each cell to the nearest cell whose value
    is ``target`` (0 on those), as scipy.ndimage.distance_transform_edt gives it: the square
    root of an exact sum of squares."""
    h, w = grid.shape
    d2 = np.empty((h, w))
    line = np.empty(max(h, w))
    out = np.empty(max(h, w))
    v = np.empty(max(h, w), dtype=np.int64)
    z = np.empty(max(h, w) + 1)
    for c in range(w):  # along each column
        for r in range(h):
            line[r] = 0.0 if grid[r, c] == target else np.inf
        _lower_envelope(line[:h], out[:h], v, z)
        d2[:, c] = out[:h]
    for r in range(h):  # then along each row
        _lower_envelope(d2[r].copy(), out[:w], v, z)
        for c in range(w):
            d2[r, c] = math.sqrt(out[c])
    return d2


@njit(cache=True)
def signed_distance_kernel(fine: NDArray[np.bool_], res: float) -> NDArray[np.float64]:
    """The signed distance (m) of every cell centre of ``fine`` (True: free) to the boundary
    between free and blocked cells: half a cell less than the distance to the nearest cell of
    the other kind, positive in free cells."""
    outside = _distance_to(fine, False)  # free cells: to the nearest blocked
    inside = _distance_to(fine, True)  # blocked cells: to the nearest free
    h, w = fine.shape
    sdf = np.empty((h, w))
    for r in range(h):
        for c in range(w):
            # Cell centres to the boundary between the two: half a cell less on either side.
            sdf[r, c] = (outside[r, c] - 0.5 if fine[r, c] else -(inside[r, c] - 0.5)) * res
    return sdf


@njit(cache=True)
def _wall_at(sdf: NDArray[np.float64], frame: NDArray[np.float64], x: float, y: float
             ) -> tuple[float, float, float]:
    """(distance, d/dx, d/dy) of :meth:`WallField.at` at one point; ``frame`` is (origin x,
    origin y, resolution)."""
    h, w = sdf.shape
    u = (x - frame[0]) / frame[2] - 0.5
    v = (y - frame[1]) / frame[2] - 0.5
    u = min(max(u if math.isfinite(u) else 0.0, 0.0), w - 1.000001)
    v = min(max(v if math.isfinite(v) else 0.0, 0.0), h - 1.000001)
    c0, r0 = math.floor(u), math.floor(v)
    fu, fv = u - c0, v - r0
    f00, f01 = sdf[r0, c0], sdf[r0, c0 + 1]
    f10, f11 = sdf[r0 + 1, c0], sdf[r0 + 1, c0 + 1]
    low = f00 + fu * (f01 - f00)
    high = f10 + fu * (f11 - f10)
    value = low + fv * (high - low)
    ddx = ((f01 - f00) + fv * ((f11 - f10) - (f01 - f00))) / frame[2]
    ddy = (high - low) / frame[2]
    return value, ddx, ddy


@njit(cache=True)
def _det3(m: NDArray[np.float64]) -> float:
    """The determinant of a 3 x 3 matrix, expanded along its first row."""
    return float(m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
            - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
            + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))


@njit(cache=True)
def track_kernel(estimate: NDArray[np.float64], last_odometry: NDArray[np.float64],
                 odometry: NDArray[np.float64], ranges: NDArray[np.float64],
                 sdf: NDArray[np.float64], frame: NDArray[np.float64],
                 free_range: float = 0.0) -> NDArray[np.float64]:
    """:func:`track` compiled: the wall field as its ``sdf`` and ``frame`` (origin x, origin y,
    resolution)."""
    n = len(estimate)
    out = np.empty((n, 3))
    m = np.empty((3, 3))
    b = np.empty(3)
    rows = np.empty(3)
    for i in range(n):
        # The odometry's increment in the frame of the last odometry, composed onto the estimate.
        prev, now = last_odometry[i], odometry[i]
        dx, dy = now[0] - prev[0], now[1] - prev[1]
        c, s = cos(prev[2]), sin(prev[2])
        rel0, rel1 = c * dx + s * dy, -s * dx + c * dy
        rel2 = wrap_one(now[2] - prev[2])
        c, s = cos(estimate[i, 2]), sin(estimate[i, 2])
        x = estimate[i, 0] + c * rel0 - s * rel1
        y = estimate[i, 1] + s * rel0 + c * rel1
        th = wrap_one(estimate[i, 2] + rel2)
        m[:, :] = 0.0
        b[:] = 0.0
        for j in range(16):  # the sums ray by ray, in order
            free = free_range > 0 and ranges[i, j] == math.inf  # no wall within free_range
            r = ranges[i, j] if math.isfinite(ranges[i, j]) else \
                (free_range if free else math.nan)
            angle = th + SENSOR_ANGLES[j]
            ca, sa = cos(angle), sin(angle)
            ex, ey = x + r * ca, y + r * sa
            seen = math.isfinite(ex) and math.isfinite(ey)
            d, gx, gy = _wall_at(sdf, frame, ex if seen else x, ey if seen else y)
            use = seen and (d < 0.0 if free else abs(d) < OUTLIER)
            a = abs(d)
            weight = (1.0 if a <= HUBER else HUBER / max(a, 1e-12)) if use else 0.0
            rr = r if seen else 0.0
            # d(residual)/d(dx, dy, dtheta): the field's gradient times d(end point)/d(pose).
            # (A free ray moves the position only: turned, its long lever would swing the
            # heading to slip the point out of the wall.)
            rows[0], rows[1] = gx, gy
            rows[2] = 0.0 if free else gx * (-rr * sa) + gy * (rr * ca)
            res = d if use else 0.0
            for p in range(3):
                for q in range(3):
                    term = weight * rows[p] * rows[q]
                    m[p, q] = term if j == 0 else m[p, q] + term
                term = weight * rows[p] * res
                b[p] = term if j == 0 else b[p] + term
        for p in range(3):
            b[p] = -b[p]
            m[p, p] = m[p, p] + DAMPING
        # Cramer's rule for the 3 x 3 system.
        det = _det3(m)
        step = np.empty(3)
        for k in range(3):
            mk = m.copy()
            mk[:, k] = b
            step[k] = _det3(mk) / det
        shift = hypot(step[0], step[1])
        scale = math.nan if math.isnan(shift) else min(1.0, MAX_SHIFT / max(shift, 1e-12))
        turn = step[2] if math.isnan(step[2]) else min(max(step[2], -MAX_TURN), MAX_TURN)
        new = (x + step[0] * scale, y + step[1] * scale, wrap_one(th + turn))
        predicted = (x, y, th)
        finite = True
        for k in range(3):
            out[i, k] = new[k] if math.isfinite(new[k]) else predicted[k]
            finite = finite and math.isfinite(out[i, k])
        # An increment past float range (a corrupt odometry jump): start again from the odometry.
        if not finite:
            out[i] = odometry[i]
    return out


def track(estimate: NDArray[np.float64], last_odometry: NDArray[np.float64],
          odometry: NDArray[np.float64], ranges: NDArray[np.float64], walls: WallField,
          free_range: float = 0.0) -> NDArray[np.float64]:
    """The new pose estimates (N, 3): last ``estimate`` moved by the odometry's increment from
    ``last_odometry`` to ``odometry`` (N, 3 each), then corrected against ``walls`` with the
    rays' ``ranges`` (N, 16) (m; +inf: no return, no wall within ``free_range`` along the
    ray when that is > 0; NaN: no reading). A robot whose estimate would not be finite starts
    again from its ``odometry``."""
    def arr(a: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.ascontiguousarray(a, dtype=np.float64)

    return track_kernel(arr(estimate), arr(last_odometry), arr(odometry), arr(ranges),
                        walls.sdf, walls.frame, float(free_range))
