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

Pure numpy and scipy, with a robot axis on every array; sums over the rays run sensor by
sensor and the 3 x 3 systems are solved in closed form, so that one robot (the controller node)
and many (the batch engine) give the same estimate to the bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from swarm_pso_apf.geometry import SENSOR_ANGLES, wrap_angle

__all__ = ['WallField', 'track']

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
        from scipy import ndimage

        k = max(1, math.ceil(resolution / finest - 1e-9))
        fine = np.repeat(np.repeat(np.asarray(free, dtype=bool), k, axis=0), k, axis=1)
        fine = np.pad(fine, 1, constant_values=False)
        res = resolution / k
        outside = ndimage.distance_transform_edt(fine)  # free cells: to the nearest blocked
        inside = ndimage.distance_transform_edt(~fine)  # blocked cells: to the nearest free
        # Cell centres to the boundary between the two: half a cell less on either side.
        sdf = np.where(fine, outside - 0.5, -(inside - 0.5)) * res
        return cls(np.asarray(sdf, dtype=np.float64),
                   (origin[0] - res, origin[1] - res), res)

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


def _relative(prev: NDArray[np.float64], now: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N, 3) the motion from pose ``prev`` to ``now``, in the frame of ``prev``."""
    dx, dy = now[:, 0] - prev[:, 0], now[:, 1] - prev[:, 1]
    c, s = np.cos(prev[:, 2]), np.sin(prev[:, 2])
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(now[:, 2] - prev[:, 2])],
                    axis=-1)


def _compose(pose: NDArray[np.float64], rel: NDArray[np.float64]) -> NDArray[np.float64]:
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    return np.stack([pose[:, 0] + c * rel[:, 0] - s * rel[:, 1],
                     pose[:, 1] + s * rel[:, 0] + c * rel[:, 1],
                     wrap_angle(pose[:, 2] + rel[:, 2])], axis=-1)


def _det3(c: list[list[NDArray[np.float64]]]) -> NDArray[np.float64]:
    """The determinants (N,) of 3 x 3 matrices given entry by entry, (N,) each."""
    return np.asarray(c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1])
                      - c[0][1] * (c[1][0] * c[2][2] - c[1][2] * c[2][0])
                      + c[0][2] * (c[1][0] * c[2][1] - c[1][1] * c[2][0]))


def track(estimate: NDArray[np.float64], last_odometry: NDArray[np.float64],
          odometry: NDArray[np.float64], ranges: NDArray[np.float64], walls: WallField
          ) -> NDArray[np.float64]:
    """The new pose estimates (N, 3): last ``estimate`` moved by the odometry's increment from
    ``last_odometry`` to ``odometry`` (N, 3 each), then corrected against ``walls`` with the
    rays' ``ranges`` (N, 16) (m; +inf or NaN: no return). A robot whose estimate would not be
    finite starts again from its ``odometry``."""
    predicted = _compose(estimate, _relative(last_odometry, odometry))
    x, y, th = predicted[:, 0], predicted[:, 1], predicted[:, 2]
    r = np.where(np.isfinite(ranges), ranges, np.nan).T  # (16, N): sums run ray by ray
    angle = th[None, :] + SENSOR_ANGLES[:, None]
    ca, sa = np.cos(angle), np.sin(angle)
    ex, ey = x[None, :] + r * ca, y[None, :] + r * sa
    seen = np.isfinite(ex) & np.isfinite(ey)
    d, gx, gy = walls.at(np.where(seen, ex, x[None, :]), np.where(seen, ey, y[None, :]))
    use = seen & (np.abs(d) < OUTLIER)
    a = np.abs(d)
    weight = np.where(use, np.where(a <= HUBER, 1.0, HUBER / np.maximum(a, 1e-12)), 0.0)
    rr = np.where(seen, r, 0.0)
    # d(residual)/d(dx, dy, dtheta): the field's gradient times d(end point)/d(pose).
    jt = gx * (-rr * sa) + gy * (rr * ca)
    res = np.where(use, d, 0.0)
    rows = (gx, gy, jt)

    def total(v: NDArray[np.float64]) -> NDArray[np.float64]:
        acc = np.array(v[0], dtype=np.float64)  # ray by ray, in order: no pairwise summation
        for j in range(1, len(v)):  # for a single robot
            acc = acc + v[j]
        return acc

    m = [[total(weight * rows[i] * rows[j]) for j in range(3)] for i in range(3)]
    b = [-total(weight * rows[i] * res) for i in range(3)]
    for i in range(3):
        m[i][i] = m[i][i] + DAMPING
    # Cramer's rule for the 3 x 3 systems (the same arithmetic for one robot and for many).
    det = _det3(m)

    def replaced(col: int) -> NDArray[np.float64]:
        return _det3([[b[i] if j == col else m[i][j] for j in range(3)] for i in range(3)])

    step = np.stack([replaced(k) / det for k in range(3)], axis=-1)
    shift = np.hypot(step[:, 0], step[:, 1])
    scale = np.minimum(1.0, MAX_SHIFT / np.maximum(shift, 1e-12))
    out = predicted.copy()
    out[:, 0] += step[:, 0] * scale
    out[:, 1] += step[:, 1] * scale
    out[:, 2] = wrap_angle(th + np.clip(step[:, 2], -MAX_TURN, MAX_TURN))
    out = np.where(np.isfinite(out), out, predicted)
    # An increment past float range (a corrupt odometry jump): start again from the odometry.
    return np.where(np.all(np.isfinite(out), axis=1, keepdims=True), out, odometry)
