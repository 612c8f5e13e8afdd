"""What robust-fusion's exploration knows and keeps (:mod:`swarm_pso_apf.explore`): the coverage
grid over the map (:class:`Coverage`), the gas climb's parameters (:class:`Climb`), each
robot's state (:class:`ExploreState`), the map's planning grids shared by every robot of a
process (:class:`ExploreMap`, :func:`shared_map`), the settings array the kernel reads
(:func:`explore_settings`, indexed by the constants below) and the gas's slope
(:func:`gas_slope`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.ieee_math import hypot

from swarm_pso_apf.geometry import hypot_against
from swarm_pso_apf.map_cache import map_cached
from swarm_pso_apf.motion import MotionParams
from swarm_pso_apf.planner import (
    FreeGrid,
    moves_kernel,
    workspace,
)

__all__ = ['Climb', 'Coverage', 'ExploreMap', 'ExploreState', 'explore_on_map',
           'explore_settings', 'gas_slope', 'initial_explore', 'planning_grid', 'shared_map']


def planning_grid(free: NDArray[np.bool_], origin: tuple[float, float], resolution: float,
                  radius: float, finest: float = 0.5) -> FreeGrid:
    """The cells a robot of ``radius`` can drive through, at most ``finest`` metres a side (a
    coarse map, such as Fig. 10's 3 m cells, is split): the free cells whose centre is more
    than ``radius`` (and a tenth of a cell) from the nearest blocked cell's edge, or all free
    cells when that shrinking would leave nothing."""
    from scipy import ndimage

    k = max(1, math.ceil(resolution / finest - 1e-9))
    fine = np.repeat(np.repeat(free, k, axis=0), k, axis=1)
    res = resolution / k
    clear = (ndimage.distance_transform_edt(fine) - 0.5) * res  # to the blocked cell's edge
    shrunk = fine & (clear > radius + 0.1 * res)
    return FreeGrid(shrunk if shrunk.any() else fine, origin, res)

@dataclass(frozen=True)
class Coverage:
    """The coverage cells of a map: their centres and which are reachable free space."""

    centres: NDArray[np.float64]  # (C, 2) (m), the cells with free space under their centre
    shape: tuple[int, int]  # (rows, cols) of the coverage grid
    index: NDArray[np.int64]  # (C,) row * cols + col of each cell
    origin: tuple[float, float] = (0.0, 0.0)  # lower-left corner of the coverage grid (m)
    cell: float = 1.0  # side of a cell (m)

    @classmethod
    def of(cls, grid: FreeGrid, cell: float) -> Coverage:
        """The coverage cells of ``grid``: those whose centre lies in a free map cell."""
        h, w = grid.free.shape
        width, height = w * grid.resolution, h * grid.resolution
        cols, rows = max(1, math.ceil(width / cell)), max(1, math.ceil(height / cell))
        cx = grid.origin[0] + (np.arange(cols) + 0.5) * cell
        cy = grid.origin[1] + (np.arange(rows) + 0.5) * cell
        gx, gy = np.meshgrid(cx, cy)
        pts = np.stack([gx.ravel(), gy.ravel()], axis=-1)
        mc = np.clip(np.floor((pts[:, 0] - grid.origin[0]) / grid.resolution).astype(np.int64),
                     0, w - 1)
        mr = np.clip(np.floor((pts[:, 1] - grid.origin[1]) / grid.resolution).astype(np.int64),
                     0, h - 1)
        ok = grid.free[mr, mc]
        return cls(pts[ok], (rows, cols), np.flatnonzero(ok).astype(np.int64), grid.origin, cell)

    def near(self, points: NDArray[np.float64], radius: float) -> NDArray[np.bool_]:
        """(C,) cells whose centre is within ``radius`` of any of ``points`` (P, 2)."""
        out = np.zeros(len(self.centres), dtype=bool)
        rows, cols = self.shape
        lookup = np.full(rows * cols, -1, dtype=np.int64)
        lookup[self.index] = np.arange(len(self.index))
        uncounted = np.array([0, 0, -1], dtype=np.int64)
        frame = np.array([self.origin[0], self.origin[1], self.cell])
        centres = np.ascontiguousarray(self.centres, dtype=np.float64)
        for p in np.asarray(points, dtype=np.float64).reshape(-1, 2):
            cover_near(out, np.zeros(len(out), dtype=np.int64), uncounted, centres, lookup,
                        (int(rows), int(cols)), frame, float(p[0]), float(p[1]), float(radius))
        return out

@dataclass(frozen=True)
class Climb:
    """The gas readings of one step for the slope: each robot's own (N,) (kg/m^3, taken at
    ``reading_at``, NaN: none) and those in the heard beacons (P,) (at ``heard_position``)."""

    step: int
    gas: NDArray[np.float64]
    heard_gas: NDArray[np.float64]

#: Gas samples kept per robot for the slope, and for how long (control steps).
SAMPLES, SAMPLE_AGE = 96, 100

#: Places remembered per robot where the gas's slope pointed into rock.
SINKS = 16

def _inverse3(a: list[list[float]]) -> tuple[float, list[list[float]]]:
    """(det a, the inverse of a) of a 3 x 3 matrix, by cofactors (the inverse of a singular one
    is not finite)."""
    c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1]
    c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2]
    c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0]
    det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02
    if det == 0.0:
        return 0.0, [[math.inf] * 3 for _ in range(3)]
    c10 = a[0][2] * a[2][1] - a[0][1] * a[2][2]
    c11 = a[0][0] * a[2][2] - a[0][2] * a[2][0]
    c12 = a[0][1] * a[2][0] - a[0][0] * a[2][1]
    c20 = a[0][1] * a[1][2] - a[0][2] * a[1][1]
    c21 = a[0][2] * a[1][0] - a[0][0] * a[1][2]
    c22 = a[0][0] * a[1][1] - a[0][1] * a[1][0]
    # inverse = adjugate / det, the adjugate the transposed cofactors
    return det, [[c00 / det, c10 / det, c20 / det], [c01 / det, c11 / det, c21 / det],
                 [c02 / det, c12 / det, c22 / det]]


def gas_slope(points: NDArray[np.float64], log_gas: NDArray[np.float64]
              ) -> NDArray[np.float64] | None:
    """The direction (2,) in which the gas rises, from readings at ``points`` (M, 2): the
    least-squares plane through log concentration, or None when the samples do not show one
    (fewer than 8, spread over less than 0.5 m, or a slope under twice its standard error)."""
    m = len(log_gas)
    if m < 8:
        return None
    centred = points - points.mean(axis=0)
    if float(np.sqrt(np.mean(np.sum(centred * centred, axis=1)))) < 0.5:
        return None
    # The normal equations of log_gas ~ c0 + c1 x + c2 y, by plain sums and the 3 x 3 inverse
    # by cofactors: no BLAS or LAPACK, whose kernels (and their last bits) depend on the CPU.
    cols = (np.ones(m), np.ascontiguousarray(centred[:, 0]), np.ascontiguousarray(centred[:, 1]))
    normal = [[float(np.sum(u * v)) for v in cols] for u in cols]
    det, inverse = _inverse3(normal)
    if abs(det) < 1e-12:
        return None
    rhs = [float(np.sum(u * log_gas)) for u in cols]
    coef = [sum(inverse[i][j] * rhs[j] for j in range(3)) for i in range(3)]
    resid = log_gas - (coef[0] * cols[0] + coef[1] * cols[1] + coef[2] * cols[2])
    var = float(np.sum(resid * resid)) / max(m - 3, 1)
    g = np.array(coef[1:])
    size = float(hypot(coef[1], coef[2]))
    quad = var * (coef[1] * (inverse[1][1] * coef[1] + inverse[1][2] * coef[2])
                  + coef[2] * (inverse[2][1] * coef[1] + inverse[2][2] * coef[2]))
    spread = math.sqrt(max(quad, 0.0)) / max(size, 1e-12)
    if size <= 0 or size < 2.0 * spread:
        return None
    return np.asarray(g / size, dtype=np.float64)

@dataclass(frozen=True)
class ExploreState:
    """Each robot's exploration memory, (N, ...) each.

    A robot's distance field to its goal is kept as far as it has been searched: the cells
    within ``field_limit`` (m along the roadways) of the goal's cell hold their distance, the
    others inf until the robot needs them (it then searches farther, :func:`ensure`).
    ``least``, ``n_least`` and ``n_uncovered`` count the cells left to search as the kernel
    goes (``n_uncovered`` -1: to be counted at the next step)."""

    covered: NDArray[np.bool_]  # (N, C) the cells each robot knows to be covered
    goal: NDArray[np.float64]  # (N, 2) its current goal (m); NaN: none yet
    since: NDArray[np.int64]  # (N,) control steps since the goal was chosen
    others: NDArray[np.float64]  # (N, N_ids, 2) last known position of every other robot
    field: NDArray[np.float64]  # (N, H * W) the distance field to its goal (inf: none yet)
    goals_chosen: NDArray[np.int64]  # (N,) goals chosen so far
    closest: NDArray[np.float64]  # (N,) the least distance to the goal along its path so far
    stalled: NDArray[np.int64]  # (N,) control steps since that distance last shrank
    ruled_out: NDArray[np.int64]  # (N, C) how many of the bounds it knows rule each cell out
    climbing: NDArray[np.bool_]  # (N,) the goal is a step up the gas's slope
    samples: NDArray[np.float64]  # (N, SAMPLES, 4) recent gas readings: x, y, log c, step
    sample_next: NDArray[np.int64]  # (N,) where the next one goes (a ring)
    sinks: NDArray[np.float64]  # (N, SINKS, 2) where the slope led into rock (a ring; NaN)
    sink_next: NDArray[np.int64]  # (N,) where the next one goes
    goal_cell: NDArray[np.int64]  # (N,) the coverage cell nearest the goal (-1: no goal)
    field_limit: NDArray[np.float64]  # (N,) how far the field is searched (m; inf: all)
    field_source: NDArray[np.int64]  # (N,) the field's source cell (-1: none)
    field_box: NDArray[np.int64]  # (N, 4) rows and columns [r0, r1) x [c0, c1) it wrote
    least: NDArray[np.int64]  # (N,) the fewest bounds that rule out an uncovered cell
    n_least: NDArray[np.int64]  # (N,) uncovered cells ruled out by that few
    n_uncovered: NDArray[np.int64]  # (N,) uncovered cells (-1: count them)
    exposure: NDArray[np.float64]  # (N, C) evidence of the tag's silence (nats, sight_range)
    seen_step: NDArray[np.int64]  # (N, C) the step of the last view that gave it (-1: none)
    gas_best: NDArray[np.float64]  # (N, 3) the strongest gas reading known: log c, x, y

#: The fields of :class:`ExploreState` in the order :func:`explore_kernel` takes them.
EXPLORE_FIELDS = ('covered', 'goal', 'since', 'others', 'field', 'goals_chosen', 'closest',
                  'stalled', 'ruled_out', 'climbing', 'samples', 'sample_next', 'sinks',
                  'sink_next', 'goal_cell', 'field_limit', 'field_source', 'field_box', 'least',
                  'n_least', 'n_uncovered', 'exposure', 'seen_step', 'gas_best')

def initial_explore(coverage: Coverage, n: int, ids: int, cells: int = 0) -> ExploreState:
    """Nothing covered, no goal, no bound; ``ids``: how many robot ids can be heard of;
    ``cells``: the planning grid's cells (the fields are made at the first step otherwise)."""
    c = len(coverage.centres)
    return ExploreState(np.zeros((n, c), dtype=bool), np.full((n, 2), np.nan),
                        np.zeros(n, dtype=np.int64), np.full((n, ids, 2), np.nan),
                        np.full((n, cells), np.inf), np.zeros(n, dtype=np.int64),
                        np.full(n, np.inf), np.zeros(n, dtype=np.int64),
                        np.zeros((n, c), dtype=np.int64), np.zeros(n, dtype=bool),
                        np.full((n, SAMPLES, 4), np.nan), np.zeros(n, dtype=np.int64),
                        np.full((n, SINKS, 2), np.nan), np.zeros(n, dtype=np.int64),
                        np.full(n, -1, dtype=np.int64), np.full(n, np.inf),
                        np.full(n, -1, dtype=np.int64), np.zeros((n, 4), dtype=np.int64),
                        np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64),
                        np.full(n, -1, dtype=np.int64), np.zeros((n, c)),
                        np.full((n, c), -1, dtype=np.int64),
                        np.tile([-np.inf, np.nan, np.nan], (n, 1)))

@njit(cache=True)
def cover_near(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64],
                counts: NDArray[np.int64], centres: NDArray[np.float64],
                lookup: NDArray[np.int64], shape: tuple[int, int], frame: NDArray[np.float64],
                x: float, y: float, radius: float) -> None:
    """Mark the cells (of one robot's ``covered``, (C,)) whose centre is within ``radius`` of
    (x, y); ``frame`` is the coverage grid's (origin x, origin y, cell). ``counts`` (least,
    n_least, n_uncovered) follow (see :func:`cover_cell`)."""
    if not (math.isfinite(x) and math.isfinite(y)):
        return
    rows, cols = shape
    reach = math.ceil(radius / frame[2]) + 1
    # Only the cells of the square round the point can be within the radius.
    c = math.floor((x - frame[0]) / frame[2])
    r = math.floor((y - frame[1]) / frame[2])
    for rr in range(max(r - reach, 0), min(r + reach + 1, rows)):
        for cc in range(max(c - reach, 0), min(c + reach + 1, cols)):
            k = lookup[rr * cols + cc]
            if k >= 0 and hypot_against(centres[k, 0] - x, centres[k, 1] - y,
                                        radius) <= radius:
                cover_cell(covered, ruled_out, counts, k)

@njit(cache=True)
def cover_cell(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64], counts: NDArray[np.int64],
           k: int) -> None:
    """Cell ``k`` covered, and the counts of the cells left (least, n_least, n_uncovered)
    with it (n_least 0 with cells still uncovered: the least is counted again, n_uncovered
    -1)."""
    if covered[k]:
        return
    covered[k] = True
    if counts[2] < 0:
        return
    counts[2] -= 1
    if ruled_out[k] == counts[0]:
        counts[1] -= 1
        if counts[1] == 0 and counts[2] > 0:
            counts[2] = -1

def explore_on_map(free: NDArray[np.bool_], origin: tuple[float, float], resolution: float,
                   radii: NDArray[np.float64], cell: float, ids: int
                   ) -> tuple[list[FreeGrid], Coverage, ExploreState]:
    """Everything the exploration needs from the map, for robots of ``radii`` (N,): where each
    can drive (its own radius), the coverage cells, and the initial state. The batch engine
    calls it with the scenario's grid for all robots, a controller node with /map for its own;
    ``ids``: how many robot ids beacons can come from."""
    by_size = {float(r): planning_grid(free, origin, resolution, float(r))
               for r in sorted({float(r) for r in radii})}
    coverage = Coverage.of(FreeGrid(free, origin, resolution), cell)
    grids = [by_size[float(r)] for r in radii]
    return grids, coverage, initial_explore(coverage, len(radii), ids, grids[0].free.size)

def shared_map(free: NDArray[np.bool_], origin: tuple[float, float], resolution: float,
               radii: NDArray[np.float64], cell: float
               ) -> tuple[list[FreeGrid], Coverage, ExploreMap]:
    """:func:`explore_on_map`'s grids and coverage, and their :class:`ExploreMap`, made once
    per process for a map and robots of ``radii`` (:mod:`swarm_pso_apf.map_cache`)."""
    def make() -> tuple[list[FreeGrid], Coverage, ExploreMap]:
        grids, coverage, _ = explore_on_map(free, origin, resolution, radii, cell, 0)
        return grids, coverage, ExploreMap.of(grids, coverage)

    return map_cached('explore', free, (tuple(origin), float(resolution),
                                        tuple(float(r) for r in radii), float(cell)), make)

@dataclass(frozen=True)
class ExploreMap:
    """The map as :func:`explore_kernel` takes it: each robot's planning grid (stacked, the
    robots of one size sharing theirs), its connected parts, the coverage cells, and the
    arrays of two searches (reused from step to step: a search costs the cells it reaches)."""

    free: NDArray[np.bool_]  # (G, H, W) the planning grids
    moves: NDArray[np.uint8]  # (G, H * W) planner.moves_kernel of each
    grid_of: NDArray[np.int64]  # (N,) each robot's grid
    frame: NDArray[np.float64]  # (5,) FreeGrid.frame of them all
    centres: NDArray[np.float64]  # (C, 2) the coverage cells' centres (m)
    lookup: NDArray[np.int64]  # (rows * cols,) coverage grid position -> cell (-1: none)
    shape: tuple[int, int]  # (rows, cols) of the coverage grid
    cover_frame: NDArray[np.float64]  # (3,) coverage grid's origin (m) and cell (m)
    planned_cell: NDArray[np.int64]  # (C,) the planning grid's cell of each coverage centre
    part: NDArray[np.int32]  # (G, H * W) the connected part of each free cell (0: blocked)
    cover_start: NDArray[np.int64]  # (H * W + 1,) the coverage cells of planning cell m are
    cover_of: NDArray[np.int64]  # cover_of[cover_start[m]:cover_start[m + 1]]
    search_a: tuple[Any, ...]  # planner.workspace of the grid's cells, twice
    search_b: tuple[Any, ...]

    @classmethod
    def of(cls, grids: Sequence[FreeGrid], coverage: Coverage) -> ExploreMap:
        """The kernel's map of the robots' ``grids`` (N,) and the ``coverage``."""
        from scipy import ndimage

        distinct: list[FreeGrid] = []
        grid_of = []
        for g in grids:
            k = next((j for j, d in enumerate(distinct) if d is g), -1)
            if k < 0:
                distinct.append(g)
                k = len(distinct) - 1
            grid_of.append(k)
        first = distinct[0]
        if any(g.free.shape != first.free.shape or g.frame.tolist() != first.frame.tolist()
               for g in distinct):
            msg = "the robots' planning grids must share their shape, origin and resolution"
            raise ValueError(msg)
        h, w = first.free.shape
        res = first.resolution
        mc = np.clip(np.floor((coverage.centres[:, 0] - first.origin[0]) / res)
                     .astype(np.int64), 0, w - 1)
        mr = np.clip(np.floor((coverage.centres[:, 1] - first.origin[1]) / res)
                     .astype(np.int64), 0, h - 1)
        planned = mr * w + mc
        rows, cols = coverage.shape
        lookup = np.full(rows * cols, -1, dtype=np.int64)
        lookup[coverage.index] = np.arange(len(coverage.index))
        free = first.free[None] if len(distinct) == 1 else np.stack([g.free for g in distinct])
        # A diagonal move needs both cells beside it free: the parts are 4-connected.
        part = np.stack([ndimage.label(g)[0].reshape(-1) for g in free]).astype(np.int32)
        order = np.argsort(planned, kind='stable')
        start = np.searchsorted(planned[order], np.arange(h * w + 1)).astype(np.int64)
        free = np.ascontiguousarray(free)
        moves = np.stack([moves_kernel(g) for g in free])
        return cls(free, moves, np.array(grid_of, dtype=np.int64), first.frame,
                   np.ascontiguousarray(coverage.centres, dtype=np.float64), lookup,
                   (int(rows), int(cols)),
                   np.array([coverage.origin[0], coverage.origin[1], coverage.cell]),
                   planned, part, start, order.astype(np.int64), workspace(h * w),
                   workspace(h * w))


    def kernel_args(self) -> tuple[Any, ...]:
        """The map as :func:`explore_kernel` takes it, in its order."""
        return (self.free, self.moves, self.grid_of, self.frame, self.centres, self.lookup,
                self.shape, self.cover_frame, self.planned_cell, self.part, self.cover_start,
                self.cover_of, self.search_a, self.search_b)

def explore_settings(p: MotionParams) -> NDArray[np.float64]:
    """The exploration's parameters as :func:`explore_kernel` takes them."""
    return np.array([p.cover_radius, p.bound_slack, p.goal_steps, p.stuck_window,
                     float(p.use_bounds), p.climb_area, p.goal_reach, p.climb_steps,
                     p.sink_radius, p.climb_step, p.evidence_weight, p.goal_distance,
                     p.lookahead, p.sight_range, float(p.sight_walls), p.sight_evidence,
                     p.sight_needed, p.sight_every, p.sight_detected, p.sight_near,
                     p.gain_overhead, p.gain_horizon,
                     float(p.evidence_source == 'gas'), float(p.nearest_on_gas),
                     p.sight_spread, p.free_range])

COVER_RADIUS, SLACK, GOAL_STEPS, STUCK, USE_BOUNDS, CLIMB_AREA, REACH, CLIMB_STEPS, \
    SINK_RADIUS, CLIMB_STEP, EVIDENCE, GOAL_DISTANCE, LOOKAHEAD, SIGHT_RANGE, \
    SIGHT_WALLS, SIGHT_EVIDENCE, SIGHT_NEEDED, SIGHT_EVERY, SIGHT_DETECTED, \
    SIGHT_NEAR, GAIN_OVERHEAD, GAIN_HORIZON, EVIDENCE_GAS, NEAREST_ON_GAS, \
    SIGHT_SPREAD, FREE_RANGE = range(26)

#: How many parameters :func:`explore_settings` gives.
N_SETTINGS = 26

#: The first radius (m beyond ``goal_distance``) a goal's search reaches; it doubles.
FIRST_REACH = 10.0

#: How much farther than the robot a goal's field is searched at first (m).
FIELD_MARGIN = 3.0
