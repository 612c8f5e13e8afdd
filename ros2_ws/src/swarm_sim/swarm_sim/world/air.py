"""The ventilation's air as the filaments and the anemometer take it: every state of the
ventilation (the one it starts with, then each change of ``signals.ventilation.schedule``)
solved once (:func:`air_states`), as face velocities and a code per cell, and the velocity at
any point (:func:`air_at_kernel`).

A cell's velocity varies linearly between its faces on each axis (the face velocities of
:class:`~swarm_sim.world.roadway.Flow`, zero at walls), so that the interpolated flow has the
discrete flow's divergence in every cell and carries nothing through a wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy import ndimage

from swarm_sim.errors import SimError
from swarm_sim.world.maps import OCCUPIED, OccupancyMap
from swarm_sim.world.roadway import Flow, ventilation
from swarm_sim.world.signal_params import VentilationParams

__all__ = [
    'AIR',
    'BLOCKED',
    'INTAKE',
    'RETURN',
    'AirStates',
    'air_at_kernel',
    'air_states',
    'state_at',
]

#: The codes of :attr:`AirStates.kind`: free air, a cell the air cannot enter (a wall, a
#: closed region, off the map), an intake (fresh air: gas reaching it is gone, as the steady
#: field's c = 0 there), a return (the air leaves the map with its gas at the cell's rate,
#: :attr:`AirStates.leave`).
AIR, BLOCKED, INTAKE, RETURN = 0, 1, 2, 3
#: Air slower than this (m/s) is still: 1 mm in 30 years.
TINY_SPEED = 1e-12


@dataclass(frozen=True)
class AirStates:
    """The ventilation's states, S of them, on the map's grid (H, W).

    Attributes:
        times: (S,) when each state begins (s); the first is 0.
        east: (S, H, W + 1) velocity across the west face of cell (r, c) towards +x, at
            [s, r, c] (m/s; [s, r, W] is the east face of the last column).
        north: (S, H + 1, W) velocity across the south face of cell (r, c) towards +y (m/s).
        kind: (S, H, W) :data:`AIR`, :data:`BLOCKED`, :data:`INTAKE` or :data:`RETURN` per
            cell.
        leave: (S, H, W) the share of a return cell's air that leaves the map a second (1/s:
            the air leaving it over its volume) in a return inside the map (a shaft); 0
            elsewhere, and on the map's border, whose face there carries the air out.
        clear: (S, H, W) how many cells away (in the max norm) the nearest cell that is not
            free air, or the map's edge, is (0 in such a cell; at most 255): a filament that
            moves fewer cells than that meets nothing.
    """

    times: NDArray[np.float64]
    east: NDArray[np.float64]
    north: NDArray[np.float64]
    kind: NDArray[np.uint8]
    leave: NDArray[np.float64]
    clear: NDArray[np.uint8]


def _clearance(kind: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """(H, W) :attr:`AirStates.clear` of one state's codes."""
    padded = np.pad(kind == AIR, 1, constant_values=False)
    far = np.asarray(ndimage.distance_transform_cdt(padded, metric='chessboard'))
    out: NDArray[np.uint8] = np.minimum(far[1:-1, 1:-1], 255).astype(np.uint8)
    return out


def _state(grid: OccupancyMap, flow: Flow, closed: NDArray[np.bool_]
           ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.uint8],
                      NDArray[np.float64]]:
    h, w = grid.shape
    east = np.zeros((h, w + 1))
    east[:, 1:-1] = flow.u_east
    north = np.zeros((h + 1, w))
    north[1:-1, :] = flow.u_north
    # The potential flow dies away exponentially into a dead end, to subnormal numbers, whose
    # arithmetic is some twenty times slower: air slower than TINY_SPEED is still air.
    east[np.abs(east) < TINY_SPEED] = 0.0
    north[np.abs(north) < TINY_SPEED] = 0.0
    kind = np.where(grid.occupied | closed, BLOCKED, AIR).astype(np.uint8)
    kind[flow.intake] = INTAKE
    kind[flow.outlet] = RETURN
    out = np.where(flow.outlet, np.maximum(-flow.net_outflow(), 0.0), 0.0)  # (m^3/s)
    leave = out / (grid.resolution * grid.resolution * flow.height)
    # A return on the map's border lets its air out through the border: the face there
    # carries it (a filament the air takes across is gone); one inside the map (a shaft)
    # lets it out at the cell's rate.
    area = flow.face_area
    h, w = grid.shape
    for r, c in zip(*np.nonzero(flow.outlet), strict=True):
        if c == w - 1:
            east[r, w] = out[r, c] / area
        elif c == 0:
            east[r, 0] = -out[r, c] / area
        elif r == h - 1:
            north[h, c] = out[r, c] / area
        elif r == 0:
            north[0, c] = -out[r, c] / area
        else:
            continue
        leave[r, c] = 0.0
    return east, north, kind, leave


def _closed_cells(grid: OccupancyMap, boxes: tuple[tuple[float, float, float, float], ...],
                  where: str) -> NDArray[np.bool_]:
    """(H, W) the cells whose centres lie in the boxes; a box over no free cell is an error."""
    centres = grid.cell_centres()
    out = np.zeros(grid.shape, dtype=bool)
    for k, (x0, y0, x1, y1) in enumerate(boxes):
        inside = (centres[..., 0] >= x0) & (centres[..., 0] <= x1) & \
            (centres[..., 1] >= y0) & (centres[..., 1] <= y1)
        if not (inside & ~grid.occupied).any():
            msg = f'{where}.closed[{k}]: {[x0, y0, x1, y1]} holds no free cell of the map'
            raise SimError(msg)
        out |= inside
    return out


def air_states(grid: OccupancyMap, v: VentilationParams, first: Flow | None = None
               ) -> AirStates:
    """Every state of the ventilation ``v`` on ``grid``, each flow solved once (``first``:
    the flow of the state it starts with, when solved already)."""
    if first is None:
        first = ventilation(grid, v.intakes, v.returns, v.air_speed, v.height)
    flows = [(0.0, first, np.zeros(grid.shape, dtype=bool))]
    for k, change in enumerate(v.schedule):
        where = f'signals.ventilation.schedule[{k}]'
        closed = _closed_cells(grid, change.closed, where)
        shut = OccupancyMap(np.where(closed, np.int8(OCCUPIED), grid.values).astype(np.int8),
                            grid.resolution, grid.origin)
        speed = change.air_speed or v.air_speed
        try:
            flow = ventilation(shut, v.intakes, v.returns, speed, v.height, where=where)
        except SimError as err:
            msg = f'{err} (with its regions closed)'
            raise SimError(msg) from None
        flows.append((change.at, flow, closed))
    parts = [_state(grid, flow, closed) for _, flow, closed in flows]
    return AirStates(np.array([t for t, _, _ in flows]), np.stack([p[0] for p in parts]),
                     np.stack([p[1] for p in parts]), np.stack([p[2] for p in parts]),
                     np.stack([p[3] for p in parts]),
                     np.stack([_clearance(p[2]) for p in parts]))


def state_at(times: NDArray[np.float64], t: float) -> int:
    """The index of the ventilation's state at time ``t`` (s)."""
    if len(times) == 1:  # no schedule: one state
        return 0
    return max(0, int(np.searchsorted(times, t, side='right')) - 1)


@njit(cache=True, inline='always')
def air_at_kernel(east: NDArray[np.float64], north: NDArray[np.float64], ox: float,
                  oy: float, res: float, x: float, y: float) -> tuple[float, float]:
    """The air's velocity (m/s) at (x, y) in one state (``east``, ``north`` of one state of
    :class:`AirStates`): linear between the faces of the point's cell; 0 outside the map."""
    h, w = east.shape[0], north.shape[1]
    fx = (x - ox) * (1.0 / res)
    fy = (y - oy) * (1.0 / res)
    c, r = math.floor(fx), math.floor(fy)
    if not (0 <= r < h and 0 <= c < w):
        return 0.0, 0.0
    tx, ty = fx - c, fy - r
    vx = (1.0 - tx) * east[r, c] + tx * east[r, c + 1]
    vy = (1.0 - ty) * north[r, c] + ty * north[r + 1, c]
    return vx, vy
