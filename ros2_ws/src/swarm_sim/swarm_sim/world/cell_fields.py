"""The per-cell fields of one scenario (steady gas, roadway distance, air flow), as the signal
models read them: :class:`SignalFields` and its interpolation at any point. They are solved and
cached by :mod:`swarm_sim.world.fields`, and sampled by :mod:`swarm_sim.world.signals`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.ieee_math import hypot

from swarm_sim.world.air import AirStates
from swarm_sim.world.maps import OccupancyMap

__all__ = ['SignalFields']


@dataclass(frozen=True)
class SignalFields:
    """Per-cell fields of one scenario, (H, W) each, row 0 at the map origin.

    Attributes:
        gas: steady concentration (kg/m^3), or None for the plume model (for the filaments:
            their time-mean).
        distance: roadway distance from the miner (m, inf where no path), or None.
        flow_x, flow_y: air velocity at the cell centres (m/s), or None.
        flow_rate: air through the section (m^3/s).
        cells: free cells solved for.
        solve_s: wall time of the solve (s); 0 when read from the disk cache.
        cached: where this process had the fields from: 'solved' or 'disk'.
        air: the ventilation's states as the filaments and the anemometer take them
            (:mod:`swarm_sim.world.air`), or None where neither needs them.
        age: the steady gas's mean age (s) per cell, for the filaments (their state at the
            start is drawn from the steady field, each filament of its cell's age), or None.
    """

    grid: OccupancyMap
    gas: NDArray[np.float64] | None
    distance: NDArray[np.float64] | None
    flow_x: NDArray[np.float64] | None
    flow_y: NDArray[np.float64] | None
    flow_rate: float
    cells: int
    solve_s: float
    cached: str
    air: AirStates | None = None
    age: NDArray[np.float64] | None = None

    def gas_at(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Concentration at points (N, 2): bilinear between the centres of the free cells
        around each point (solid cells take no part), 0 in a wall."""
        assert self.gas is not None
        return _bilinear(self.grid, self.gas, points)

    def distance_at(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Roadway distance from the miner to points (N, 2) (m): the shortest over the free
        cells around the point of (their distance + the straight step to the point)."""
        assert self.distance is not None
        g = self.grid
        return _distance_kernel(self.distance, g.origin[0], g.origin[1], g.resolution,
                                _points(points))


def _points(points: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))


@njit(cache=True)
def _distance_kernel(distance: NDArray[np.float64], ox: float, oy: float, res: float,
                     pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """:meth:`SignalFields.distance_at` compiled (the nine cells round each point, in order)."""
    h, w = distance.shape
    out = np.empty(len(pts))
    for k in range(len(pts)):
        x, y = pts[k, 0], pts[k, 1]
        col = math.floor((x - ox) / res)
        row = math.floor((y - oy) / res)
        best = math.inf
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                r, c = row + dr, col + dc
                if not (0 <= r < h and 0 <= c < w):
                    continue
                cx = ox + (c + 0.5) * res
                cy = oy + (r + 0.5) * res
                d = distance[r, c] + hypot(x - cx, y - cy)
                best = math.nan if math.isnan(best) or math.isnan(d) else min(best, d)
        out[k] = best
    return out


def _bilinear(grid: OccupancyMap, field: NDArray[np.float64], points: NDArray[np.float64]
              ) -> NDArray[np.float64]:
    return _bilinear_kernel(field, ~grid.occupied, grid.origin[0], grid.origin[1],
                            grid.resolution, _points(points))


@njit(cache=True)
def _bilinear_kernel(field: NDArray[np.float64], free: NDArray[np.bool_], ox: float, oy: float,
                     res: float, pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """Bilinear between the centres of the free cells round each point (solid cells take no
    part), 0 in a wall."""
    h, w = field.shape
    out = np.empty(len(pts))
    for k in range(len(pts)):
        fx = (pts[k, 0] - ox) / res - 0.5
        fy = (pts[k, 1] - oy) / res - 0.5
        c0, r0 = math.floor(fx), math.floor(fy)
        tx, ty = fx - c0, fy - r0
        total, weight = 0.0, 0.0
        for dr in range(2):
            wr = ty if dr else 1.0 - ty
            for dc in range(2):
                wc = tx if dc else 1.0 - tx
                r, c = r0 + dr, c0 + dc
                if 0 <= r < h and 0 <= c < w and free[r, c]:
                    wgt = wr * wc
                    total += wgt * field[r, c]
                    weight += wgt
        # A point whose four neighbouring centres are all solid (it is inside a wall) reads 0.
        out[k] = total / max(weight, 1e-300) if weight > 0 else 0.0
    return out
