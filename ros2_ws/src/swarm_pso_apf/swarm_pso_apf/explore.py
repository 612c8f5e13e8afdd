"""Coordinated exploration of the known map, guided by the swarm's evidence (the project's
``robust-fusion`` strategy; the paper's method is :mod:`swarm_pso_apf.motion` alone).

Each robot keeps a coverage grid of the map (cells of ``explore_cell`` metres): a cell is covered
once any robot it knows of (itself, every step; the others, by the positions in the beacons it
hears) has been within ``cover_radius`` of its centre. When it needs a goal (it reached the
last one within ``goal_reach``, the goal got covered, or it gave the goal up: no way made
towards it along its path for three ``stuck_window``, or ``goal_steps`` passed) it takes the
uncovered cell that minimises

    roadway distance from the robot to the cell + ``evidence_weight`` x distance of the cell
    from the evidence (the neighbourhood best of the fusion), when there is any,

among the uncovered cells that the fewest range bounds rule out (a bound: an RF burst or a call
heard at p puts the miner within r of p, :func:`swarm_fusion.fusion.range_bound`; the robot's
own and those in the beacons it hears; a cell is ruled out by it when its centre lies farther
than r + ``bound_slack`` from p; counting, not excluding, so that one bound made too tight by
lucky shadowing only ranks cells, it cannot hide the miner), and among those the cells nearer
to it, along the roadways, than to the last known place of any other robot it has heard of (a
Voronoi split of the work; all uncovered cells when its own part is done), and at least
``goal_distance`` away when there are such cells. So the swarm sweeps the roadways outward from
the best reading it has, and covers the whole reachable map when it has none: every cell it can
reach is eventually covered, whatever the signals say.

Climbing: while a robot has evidence and the cells the bounds leave it cover more than
``climb_area`` (the miner is far: a wide plume, no tight bound), coverage would sweep a large
area round the best reading; there the robot climbs the gas instead: its goal is ``climb_step``
up the slope of the gas (:func:`gas_slope`: the plane through log concentration of the last
``SAMPLE_AGE`` steps' readings, its own and those in the beacons, the swarm's spread giving the
baseline), renewed when reached or after ``climb_steps``, as long as the roadways allow it (the
goal free and at most 1.5 ``climb_step`` + 1 m away along them; a slope that points through a
pillar is no way to go). Where it does point into rock the robot remembers the place (a sink:
the plume comes through the rock from a source the roadways reach some other way) and climbs
no more within ``sink_radius`` of it, so that it does not climb back into the same dead end
after each goal. Without a significant slope, near a sink, or once the bounds confine the miner
to less than ``climb_area``, it covers. The way to every goal is planned on the map
(:mod:`swarm_pso_apf.planner`); the potential field does the rest.

One compiled kernel (:func:`explore_kernel`) with a robot axis on every array, the per-robot
searches one robot at a time (a Dijkstra each, :mod:`swarm_pso_apf.planner`): the controller
node calls it with one robot (through :func:`explore_step`), the batch engine's compiled step
with all. Only the least-squares fit of the gas's slope (:func:`gas_slope`, numpy's linear
algebra) is called back in Python, once per goal a climbing robot chooses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numba import njit, objmode
from numpy.typing import NDArray

from swarm_pso_apf.geometry import hypot_against
from swarm_pso_apf.map_cache import map_cached
from swarm_pso_apf.motion import MotionParams
from swarm_pso_apf.planner import (
    FreeGrid,
    cell_kernel,
    centre_kernel,
    free_cell_kernel,
    moves_kernel,
    search_frontier,
    search_reset,
    search_run,
    search_run_within,
    search_source,
    waypoint_kernel,
    workspace,
)

__all__ = ['EXPLORE_FIELDS', 'N_SETTINGS', 'Climb', 'Coverage', 'ExploreMap', 'ExploreState',
           'explore_kernel', 'explore_on_map', 'explore_settings', 'explore_step', 'gas_slope',
           'initial_explore', 'planning_grid', 'rule_out', 'shared_map']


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
            _cover_near(out, np.zeros(len(out), dtype=np.int64), uncounted, centres, lookup,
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


def gas_slope(points: NDArray[np.float64], log_gas: NDArray[np.float64]
              ) -> NDArray[np.float64] | None:
    """The direction (2,) in which the gas rises, from readings at ``points`` (M, 2): the
    least-squares plane through log concentration, or None when the samples do not show one
    (fewer than 8, spread over less than 0.5 m, or a slope under twice its standard error)."""
    m = len(log_gas)
    if m < 8:
        return None
    centred = points - points.mean(axis=0)
    if float(np.sqrt(np.mean(np.sum(centred ** 2, axis=1)))) < 0.5:
        return None
    a = np.column_stack([np.ones(m), centred])
    normal = a.T @ a
    if abs(float(np.linalg.det(normal))) < 1e-12:
        return None
    coef = np.linalg.solve(normal, a.T @ log_gas)
    resid = log_gas - a @ coef
    var = float(resid @ resid) / max(m - 3, 1)
    cov = np.linalg.inv(normal)[1:, 1:] * var
    g = coef[1:]
    size = float(np.hypot(g[0], g[1]))
    spread = math.sqrt(max(float(g @ cov @ g), 0.0)) / max(size, 1e-12)
    if size <= 0 or size < 2.0 * spread:
        return None
    return np.asarray(g / size, dtype=np.float64)


@dataclass(frozen=True)
class ExploreState:
    """Each robot's exploration memory, (N, ...) each.

    A robot's distance field to its goal is kept as far as it has been searched: the cells
    within ``field_limit`` (m along the roadways) of the goal's cell hold their distance, the
    others inf until the robot needs them (it then searches farther, :func:`_ensure`).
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


#: The fields of :class:`ExploreState` in the order :func:`explore_kernel` takes them.
EXPLORE_FIELDS = ('covered', 'goal', 'since', 'others', 'field', 'goals_chosen', 'closest',
                  'stalled', 'ruled_out', 'climbing', 'samples', 'sample_next', 'sinks',
                  'sink_next', 'goal_cell', 'field_limit', 'field_source', 'field_box', 'least',
                  'n_least', 'n_uncovered', 'exposure', 'seen_step')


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
                        np.full((n, c), -1, dtype=np.int64))


@njit(cache=True)
def _rule_out_one(counts: NDArray[np.int64], centres: NDArray[np.float64], x: float, y: float,
                  bound: float, slack: float) -> bool:
    """One bound taken at (x, y) added to one robot's ``counts`` (C,), in place; whether it
    counted (a finite, positive bound at a finite place)."""
    if math.isfinite(bound) and bound > 0 and math.isfinite(x) and math.isfinite(y):
        limit = bound + slack
        for k in range(len(centres)):
            if hypot_against(centres[k, 0] - x, centres[k, 1] - y, limit) > limit:
                counts[k] += 1
        return True
    return False


def rule_out(ruled_out: NDArray[np.int64], coverage: Coverage, at: NDArray[np.float64],
             bound: NDArray[np.float64], slack: float) -> NDArray[np.int64]:
    """One robot's counts (C,) with the bounds ``bound`` (B,) taken at ``at`` (B, 2) added: a
    cell counts one more for each bound its centre lies farther than bound + slack from."""
    out = np.array(ruled_out, dtype=np.int64)
    for p, r in zip(np.asarray(at, dtype=np.float64).reshape(-1, 2),
                    np.asarray(bound, dtype=np.float64).reshape(-1), strict=True):
        _rule_out_one(out, coverage.centres, float(p[0]), float(p[1]), float(r), slack)
    return out


@njit(cache=True)
def _cover_near(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64],
                counts: NDArray[np.int64], centres: NDArray[np.float64],
                lookup: NDArray[np.int64], shape: tuple[int, int], frame: NDArray[np.float64],
                x: float, y: float, radius: float) -> None:
    """Mark the cells (of one robot's ``covered``, (C,)) whose centre is within ``radius`` of
    (x, y); ``frame`` is the coverage grid's (origin x, origin y, cell). ``counts`` (least,
    n_least, n_uncovered) follow (see :func:`_cover`)."""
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
                _cover(covered, ruled_out, counts, k)


@njit(cache=True)
def _cover(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64], counts: NDArray[np.int64],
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


@njit(cache=True)
def _credit(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64], counts: NDArray[np.int64],
            exposure: NDArray[np.float64], seen_step: NDArray[np.int64], k: int, view: int,
            evidence: float, needed: float, restart: bool) -> None:
    """Cell ``k`` in sight: one view's silence (``evidence``) credited to it (once per view,
    whichever robots saw it: ``view`` is the step the readings were taken), covering it at
    ``needed``; with ``restart``, a detection in sight of it: its silence explains nothing any
    more (the miner may be there, and emits), so it starts again from nothing, and it is
    uncovered if silence had covered it (the caller counts the cells left anew)."""
    if restart:
        if exposure[k] >= needed:
            covered[k] = False
        exposure[k] = min(exposure[k], 0.0)  # (-inf stays: searched again by going there)
        return
    if seen_step[k] == view:
        return
    seen_step[k] = view
    exposure[k] += evidence
    if exposure[k] >= needed:
        _cover(covered, ruled_out, counts, k)


@njit(cache=True)
def _look_again(covered: NDArray[np.bool_], exposure: NDArray[np.float64], needed: float
                ) -> bool:
    """Everything is covered and the miner not found: the cells that silence alone covered
    are searched again, by going there (their evidence -inf: silence covers them no more).
    Whether there were any."""
    again = False
    for k in range(len(covered)):
        if exposure[k] >= needed:
            covered[k] = False
            exposure[k] = -math.inf
            again = True
    return again


@njit(cache=True)
def _sight(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64], counts: NDArray[np.int64],
           exposure: NDArray[np.float64], seen_step: NDArray[np.int64],
           lookup: NDArray[np.int64], shape: tuple[int, int], frame: NDArray[np.float64],
           grid: NDArray[np.bool_], plan_frame: NDArray[np.float64], x: float, y: float,
           view: int, radius: float, evidence: float, params: NDArray[np.float64],
           inner: float = 0.0, restart: bool = False) -> None:
    """:func:`_credit` (``evidence``, or ``restart``) to every coverage cell (grid ``frame``)
    whose centre is within ``radius`` of (x, y) (and no nearer than ``inner``), the place of a
    reading of step ``view``; with walls only those in a straight line of sight through the
    robot's planning ``grid`` (the free cells shrunk by its radius, so that a line that grazes
    a corner does not count): rays half a coverage cell of arc apart at the range, each through
    every planning cell it touches (an exact traversal) up to the first blocked one beyond the
    robot's own half metre; a coverage cell counts where a free planning cell on the ray has
    its centre in it."""
    if radius <= 0 or not (math.isfinite(x) and math.isfinite(y)):
        return
    rows, cols = shape
    cell = frame[2]
    needed = params[_SIGHT_NEEDED]
    if params[_SIGHT_WALLS] == 0.0:  # the signal passes rock: the disc
        reach = math.ceil(radius / cell) + 1
        c0 = math.floor((x - frame[0]) / cell)
        r0 = math.floor((y - frame[1]) / cell)
        for rr in range(max(r0 - reach, 0), min(r0 + reach + 1, rows)):
            for cc in range(max(c0 - reach, 0), min(c0 + reach + 1, cols)):
                k = lookup[rr * cols + cc]
                d = math.hypot(frame[0] + (cc + 0.5) * cell - x, frame[1] + (rr + 0.5) * cell - y)
                if k >= 0 and inner <= d <= radius:
                    _credit(covered, ruled_out, counts, exposure, seen_step, k, view, evidence,
                            needed, restart)
        return
    h, w = grid.shape
    res = plan_frame[2]
    n_rays = max(8, math.ceil(2.0 * math.pi * radius / (0.5 * cell)))
    u0, v0 = (x - plan_frame[0]) / res, (y - plan_frame[1]) / res  # in planning cells
    for a in range(n_rays):
        angle = 2.0 * math.pi * a / n_rays
        dx, dy = math.cos(angle), math.sin(angle)
        # Every planning cell the ray touches, in order (an exact traversal of the grid).
        pc, pr = math.floor(u0), math.floor(v0)
        sx = 1 if dx > 0 else -1
        sy = 1 if dy > 0 else -1
        tdx = abs(res / dx) if dx != 0 else math.inf
        tdy = abs(res / dy) if dy != 0 else math.inf
        tx = ((pc + (sx > 0)) - u0) * res / dx if dx != 0 else math.inf
        ty = ((pr + (sy > 0)) - v0) * res / dy if dy != 0 else math.inf
        t = 0.0
        while t <= radius:
            if not (0 <= pr < h and 0 <= pc < w):
                break
            if not grid[pr, pc]:
                if t > 0.5:
                    break
            else:
                qx = plan_frame[0] + (pc + 0.5) * res
                qy = plan_frame[1] + (pr + 0.5) * res
                c = math.floor((qx - frame[0]) / cell)
                r = math.floor((qy - frame[1]) / cell)
                if 0 <= r < rows and 0 <= c < cols and lookup[r * cols + c] >= 0 and \
                        inner <= math.hypot(frame[0] + (c + 0.5) * cell - x,
                                            frame[1] + (r + 0.5) * cell - y) <= radius:
                    _credit(covered, ruled_out, counts, exposure, seen_step,
                            lookup[r * cols + c], view, evidence, needed, restart)
            if tx < ty:
                t, tx, pc = tx, tx + tdx, pc + sx
            else:
                t, ty, pr = ty, ty + tdy, pr + sy


@njit(cache=True)
def _heard_at(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64],
              counts: NDArray[np.int64], exposure: NDArray[np.float64],
              seen_step: NDArray[np.int64], lookup: NDArray[np.int64], shape: tuple[int, int],
              frame: NDArray[np.float64], grid: NDArray[np.bool_],
              plan_frame: NDArray[np.float64], x: float, y: float, view: int, bound: float,
              params: NDArray[np.float64]) -> None:
    """A reading of step ``view`` taken at (x, y) with range ``bound`` (+inf: it detected
    neither a burst nor a call): silence over what is in sight within the sight range, once
    every ``sight_every`` steps. A detection whose bound (and slack) lies within
    ``sight_detected`` puts the miner in the sight range, between ``sight_near`` times its
    bound and the bound (the bound allows for a margin of shadowing above the level heard, the
    near end for as much below it; a cell in sight has no wall between): the cells in sight at
    those distances start again from nothing. A weaker one leaves the evidence as it is: a
    burst from within the sight range is heard 97.7 % of the time, whatever else is heard."""
    if bound == math.inf:
        every = max(1, int(params[_SIGHT_EVERY]))
        if view % every == 0:
            _sight(covered, ruled_out, counts, exposure, seen_step, lookup, shape, frame, grid,
                   plan_frame, x, y, view, params[_SIGHT_RANGE], params[_SIGHT_EVIDENCE],
                   params)
    elif math.isfinite(bound) and bound + params[_SLACK] <= params[_SIGHT_DETECTED]:
        counts[2] = -1
        _sight(covered, ruled_out, counts, exposure, seen_step, lookup, shape, frame, grid,
               plan_frame, x, y, view, bound + params[_SLACK], 0.0, params,
               bound * params[_SIGHT_NEAR] - params[_SLACK], True)


@njit(cache=True)
def _count_left(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64],
                counts: NDArray[np.int64]) -> None:
    """(least, n_least, n_uncovered) of one robot counted anew."""
    least, n_least, n_uncovered = -1, 0, 0
    for k in range(len(covered)):
        if covered[k]:
            continue
        n_uncovered += 1
        if least < 0 or ruled_out[k] < least:
            least, n_least = ruled_out[k], 1
        elif ruled_out[k] == least:
            n_least += 1
    counts[0], counts[1], counts[2] = max(least, 0), n_least, n_uncovered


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
                     p.sight_needed, p.sight_every, p.sight_detected, p.sight_near])


_COVER_RADIUS, _SLACK, _GOAL_STEPS, _STUCK, _USE_BOUNDS, _CLIMB_AREA, _REACH, _CLIMB_STEPS, \
    _SINK_RADIUS, _CLIMB_STEP, _EVIDENCE, _GOAL_DISTANCE, _LOOKAHEAD, _SIGHT_RANGE, \
    _SIGHT_WALLS, _SIGHT_EVIDENCE, _SIGHT_NEEDED, _SIGHT_EVERY, _SIGHT_DETECTED, \
    _SIGHT_NEAR = range(20)
#: How many parameters :func:`explore_settings` gives.
N_SETTINGS = 20
#: The first radius (m beyond ``goal_distance``) a goal's search reaches; it doubles.
FIRST_REACH = 10.0
#: How much farther than the robot a goal's field is searched at first (m).
FIELD_MARGIN = 3.0


@njit(cache=True)
def _first_least(values: NDArray[np.float64]) -> int:
    """numpy.argmin: the first least value (the first NaN, if any)."""
    best = 0
    for k in range(len(values)):
        if math.isnan(values[k]):
            return k
        if values[k] < values[best]:
            best = k
    return best


@njit(cache=True)
def _nearest_centre(centres: NDArray[np.float64], lookup: NDArray[np.int64],
                    shape: tuple[int, int], frame: NDArray[np.float64], x: float, y: float,
                    covered: NDArray[np.bool_], ruled_out: NDArray[np.int64], least: int,
                    use_bounds: bool, every: bool) -> int:
    """The coverage cell whose centre is nearest (x, y) (numpy.argmin of the distances: the
    first of equals) among all (``every``) or those left to search (:func:`_is_left`),
    searched ring by ring round the point's coverage cell; -1: none."""
    rows, cols = shape
    c0 = math.floor((x - frame[0]) / frame[2])
    r0 = math.floor((y - frame[1]) / frame[2])
    best, where = math.inf, -1
    if not (0 <= r0 < rows and 0 <= c0 < cols):  # off the coverage grid: every cell
        dists = np.empty(len(centres))
        for k in range(len(centres)):
            keep = every or _is_left(covered, ruled_out, least, use_bounds, k)
            dists[k] = math.hypot(centres[k, 0] - x, centres[k, 1] - y) if keep else math.inf
        k = _first_least(dists)
        return k if every or _is_left(covered, ruled_out, least, use_bounds, k) else -1
    for ring in range(max(rows, cols)):
        # A centre of this ring is at least (ring - 1/2) cells from the point.
        if where >= 0 and (ring - 0.5 - 1e-6) * frame[2] > best:
            break
        for r in range(max(r0 - ring, 0), min(r0 + ring + 1, rows)):
            edge = r == r0 - ring or r == r0 + ring
            step = 1 if edge or ring == 0 else 2 * ring
            for c in range(c0 - ring, c0 + ring + 1, step):
                if c < 0 or c >= cols:
                    continue
                k = lookup[r * cols + c]
                if k < 0 or not (every or _is_left(covered, ruled_out, least, use_bounds, k)):
                    continue
                d = math.hypot(centres[k, 0] - x, centres[k, 1] - y)
                if d < best or (d == best and k < where):
                    best, where = d, k
    return where


@njit(cache=True)
def _set_field(fields: Any, i: int, plan: Any, ws: Any, gx: float, gy: float, limit: float
               ) -> None:
    """Robot ``i``'s field to the goal (gx, gy), searched as far as ``limit`` (m from the goal's
    cell; inf: all of it): :func:`swarm_pso_apf.planner.distance_field`'s values there.
    ``fields`` is (field, limit_of, source_of, box) of the state, ``plan`` (grid, moves, part,
    frame) of the robot's planning grid."""
    field, limit_of, source_of, box = fields
    grid, moves, _, frame = plan
    h, w = grid.shape
    row = field[i]
    for r in range(box[i, 0], box[i, 1]):
        for c in range(box[i, 2], box[i, 3]):
            row[r * w + c] = np.inf
    box[i, :] = 0
    cell = free_cell_kernel(grid, frame, gx, gy)
    source_of[i] = cell
    limit_of[i] = np.inf
    if cell < 0:
        return
    cx, cy = centre_kernel(frame, cell // w, cell % w)
    # The goal's own cell: the straight step from its centre to the goal itself.
    offset = math.hypot(cx - gx, cy - gy)
    search_reset(ws)
    search_source(ws, cell)
    search_run(ws, moves, w, frame, limit)
    dist, settled, count = ws[0], ws[5], ws[6]
    r0, r1, c0, c1 = h, 0, w, 0
    for t in range(count[2]):
        m = settled[t]
        row[m] = dist[m] + offset
        r, c = m // w, m % w
        r0, r1, c0, c1 = min(r0, r), max(r1, r + 1), min(c0, c), max(c1, c + 1)
    box[i, 0], box[i, 1], box[i, 2], box[i, 3] = r0, r1, c0, c1
    if search_frontier(ws) < np.inf:
        limit_of[i] = limit
    search_reset(ws)


@njit(cache=True)
def _within(plan: Any, ws: Any, gx: float, gy: float, m: int, reach: float) -> bool:
    """Whether cell ``m``'s value in the distance field to (gx, gy) is at most ``reach`` (m),
    searching no farther."""
    grid, moves, _, frame = plan
    w = grid.shape[1]
    cell = free_cell_kernel(grid, frame, gx, gy)
    if cell < 0:
        return False
    cx, cy = centre_kernel(frame, cell // w, cell % w)
    offset = math.hypot(cx - gx, cy - gy)
    search_reset(ws)
    search_source(ws, cell)
    search_run(ws, moves, w, frame, reach)
    # (A cell the search did not settle is farther than the reach, offset or not.)
    ok = ws[1][m] == -2 and ws[0][m] + offset <= reach
    search_reset(ws)
    return bool(ok)


@njit(cache=True)
def _ensure(fields: Any, i: int, plan: Any, ws: Any, gx: float, gy: float, m: int) -> None:
    """Robot ``i``'s field searched far enough that cell ``m`` holds its final value: a free
    cell of the goal's part that the search has not reached yet makes it search twice as far
    (and a margin more), from the start."""
    field, limit_of, source_of, _ = fields
    grid, _, part, _ = plan
    w = grid.shape[1]
    while field[i, m] == np.inf and limit_of[i] < np.inf and source_of[i] >= 0 and \
            grid[m // w, m % w] and part[m] == part[source_of[i]]:
        _set_field(fields, i, plan, ws, gx, gy, 2.0 * limit_of[i] + FIELD_MARGIN)


@njit(cache=True)
def _ensure_around(fields: Any, i: int, plan: Any, ws: Any, gx: float, gy: float, x: float,
                   y: float) -> None:
    """What :func:`~swarm_pso_apf.planner.waypoint_kernel` reads of the field at (x, y) made
    final: the robot's cell, and where that has no way to the goal, the cells within two of it
    (the steepest descent reads only cells below one it has, which are final)."""
    grid, frame = plan[0], plan[3]
    h, w = grid.shape
    r, c = cell_kernel(frame, h, w, x, y)
    _ensure(fields, i, plan, ws, gx, gy, r * w + c)
    if math.isfinite(fields[0][i, r * w + c]):
        return
    for rr in range(max(r - 2, 0), min(r + 3, h)):
        for cc in range(max(c - 2, 0), min(c + 3, w)):
            _ensure(fields, i, plan, ws, gx, gy, rr * w + cc)


@njit(cache=True)
def _is_left(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64], least: int,
             use_bounds: bool, k: int) -> bool:
    """Whether cell ``k`` is left to search: uncovered, and (with bounds) ruled out by the
    fewest bounds."""
    return not covered[k] and (not use_bounds or ruled_out[k] == least)


@njit(cache=True)
def _choose(grid: NDArray[np.bool_], moves: NDArray[np.uint8], part: NDArray[np.int32],
            frame: NDArray[np.float64], centres: NDArray[np.float64], lookup: NDArray[np.int64],
            shape: tuple[int, int], cover_frame: NDArray[np.float64],
            planned_cell: NDArray[np.int64], cover_start: NDArray[np.int64],
            cover_of: NDArray[np.int64], covered: NDArray[np.bool_],
            ruled_out: NDArray[np.int64], least: int, use_bounds: bool, x: float, y: float,
            mates: NDArray[np.float64], evidence_x: float, evidence_y: float,
            has_evidence: bool, evidence_weight: float, goal_distance: float, wa: Any,
            wb: Any) -> tuple[float, float, float]:
    """The next goal of one robot at (x, y) among the cells left to search (see the module
    docstring), and its distance along the roadways (inf: not known).

    The same goal as the plain rule's (:func:`_choose_everywhere` over every cell with whole
    fields), first of equals included, with less searching: the roadways are searched outward
    from the robot (``wa``) only as far as the best goal found can be beaten (a goal costs at
    least its distance), and not beyond cells clearly nearer another robot (whatever lies
    beyond them is nearer that robot too: not this robot's part); the other robots' distances
    (``wb``) only as far, and from the robots near enough to matter. Where no goal far enough
    turns up, every cell is weighed as the plain rule says."""
    w = grid.shape[1]
    src = free_cell_kernel(grid, frame, x, y)
    # The other robots heard of, and their cells as nearest_field takes them (-1: none).
    known = 0
    cells = np.empty(len(mates), dtype=np.int64)
    for k in range(len(mates)):
        if math.isfinite(mates[k, 0]) and math.isfinite(mates[k, 1]):
            cells[known] = free_cell_kernel(grid, frame, mates[k, 0], mates[k, 1])
            known += 1
    search_reset(wa)
    search_reset(wb)
    offset = 0.0
    limit = math.inf
    if src >= 0:
        sx, sy = centre_kernel(frame, src // w, src % w)
        offset = math.hypot(sx - x, sy - y)
        search_source(wa, src)
        reach = goal_distance + FIRST_REACH
        best, best_k, scanned, sources = math.inf, -1, 0, -1
        while True:
            limit = reach + offset
            if known:
                # Only a robot within twice the reach (straight) can be nearer a cell in reach;
                # the search of their distances goes on from where it was while no robot
                # comes into that range, and starts again when one does.
                near = 0
                for k in range(known):
                    if cells[k] >= 0:
                        ox, oy = centre_kernel(frame, cells[k] // w, cells[k] % w)
                        near += math.hypot(ox - x, oy - y) <= 2.0 * limit + 2.0
                if near != sources:
                    search_reset(wb)
                    for k in range(known):
                        if cells[k] >= 0:
                            ox, oy = centre_kernel(frame, cells[k] // w, cells[k] % w)
                            if math.hypot(ox - x, oy - y) <= 2.0 * limit + 2.0:
                                search_source(wb, cells[k])
                    sources = near
                search_run(wb, moves, w, frame, limit)
                search_run_within(wa, moves, w, frame, reach, wb, offset)
            else:
                search_run(wa, moves, w, frame, reach)
            dist, settled, n_settled = wa[0], wa[5], wa[6][2]
            for t in range(scanned, n_settled):
                m = settled[t]
                road = dist[m] + offset
                if not road >= goal_distance:
                    continue
                if known and wb[1][m] == -2 and wb[0][m] < road:
                    continue  # nearer another robot: its part of the work
                for q in range(cover_start[m], cover_start[m + 1]):
                    k = cover_of[q]
                    if not _is_left(covered, ruled_out, least, use_bounds, k):
                        continue
                    cost = road
                    if has_evidence:
                        cost = cost + evidence_weight * math.hypot(
                            centres[k, 0] - evidence_x, centres[k, 1] - evidence_y)
                    if cost < best or (cost == best and k < best_k):
                        best, best_k = cost, k
            scanned = n_settled
            frontier = search_frontier(wa)
            if best_k >= 0 and frontier + offset > best:
                search_reset(wa)
                search_reset(wb)
                return centres[best_k, 0], centres[best_k, 1], \
                    dist[planned_cell[best_k]] + offset
            if frontier == np.inf:
                break
            reach = 2.0 * reach
    # No goal far enough in this robot's part: the plain rule over every cell, from the cells
    # the search settled (their distances, and whether another robot is nearer, are known
    # within ``limit``); a cell it did not reach is another robot's part, or no robot's (its
    # connected part holds no other robot, or its planning cell is blocked: inf <= inf).
    dist, slot, settled, n_settled = wa[0], wa[1], wa[5], wa[6][2]
    any_mine, best_far, far_k, best_near, near_k = False, math.inf, -1, math.inf, -1
    for t in range(n_settled):
        m = settled[t]
        road = dist[m] + offset
        if known and wb[1][m] == -2 and wb[0][m] < road:
            continue
        for q in range(cover_start[m], cover_start[m + 1]):
            k = cover_of[q]
            if not _is_left(covered, ruled_out, least, use_bounds, k):
                continue
            any_mine = True
            cost = road
            if has_evidence:
                cost = cost + evidence_weight * math.hypot(centres[k, 0] - evidence_x,
                                                           centres[k, 1] - evidence_y)
            if not math.isfinite(cost):
                continue
            if road >= goal_distance:
                if cost < best_far or (cost == best_far and k < far_k):
                    best_far, far_k = cost, k
            elif cost < best_near or (cost == best_near and k < near_k):
                best_near, near_k = cost, k
    for k in (far_k, near_k):  # a goal a stretch away if there is one, else a near one
        if k >= 0:
            search_reset(wa)
            search_reset(wb)
            return centres[k, 0], centres[k, 1], dist[planned_cell[k]] + offset
    if known and not any_mine:
        # Whether any open cell is no robot's (then it is this robot's too): if none, the
        # robot has no cell of its own and all open cells count at their whole distances.
        peopled = np.empty(known, dtype=np.int64)  # the parts the other robots are in
        for k in range(known):
            peopled[k] = part[cells[k]] if cells[k] >= 0 else -1
        for k in range(len(centres)):
            m = planned_cell[k]
            if slot[m] == -2 or not _is_left(covered, ruled_out, least, use_bounds, k):
                continue
            if part[m] == 0 or not (peopled == part[m]).any():
                any_mine = True
                break
    if known and not any_mine:
        search_reset(wa)
        if src >= 0:
            search_source(wa, src)
            search_run(wa, moves, w, frame, np.inf)
        n = len(centres)
        road_all = np.empty(n)
        open_ = np.empty(n, dtype=np.bool_)
        for k in range(n):
            m = planned_cell[k]
            road_all[k] = dist[m] + offset if slot[m] == -2 else math.inf
            open_[k] = _is_left(covered, ruled_out, least, use_bounds, k)
        gx, gy, goal_road = _choose_everywhere(road_all, open_, centres, x, y, evidence_x,
                                               evidence_y, has_evidence, evidence_weight,
                                               goal_distance)
    else:
        # No cell of its own with a finite cost: the nearest open cell in a straight line.
        k = _nearest_centre(centres, lookup, shape, cover_frame, x, y, covered, ruled_out, least,
                            use_bounds, False)
        gx, gy, goal_road = centres[k, 0], centres[k, 1], math.inf
    search_reset(wa)
    search_reset(wb)
    return gx, gy, goal_road


@njit(cache=True)
def _choose_everywhere(road: NDArray[np.float64], open_: NDArray[np.bool_],
                       centres: NDArray[np.float64], x: float, y: float, evidence_x: float,
                       evidence_y: float, has_evidence: bool, evidence_weight: float,
                       goal_distance: float) -> tuple[float, float, float]:
    """The goal rule of a robot with no cell of its own: every open cell (``open_``, C) counts,
    at its distance ``road`` from the robot along the roadways (inf: none)."""
    n = len(centres)
    mine = open_.copy()
    # Goals a stretch away: the robot covers what lies on the way instead of hopping from one
    # neighbouring cell to the next (unless only near cells are left).
    any_far = False
    for k in range(n):
        if mine[k] and road[k] >= goal_distance and math.isfinite(road[k]):
            any_far = True
            break
    cost = np.empty(n)
    for k in range(n):
        d = road[k]
        if any_far and not d >= goal_distance:
            mine[k] = False
        if has_evidence:
            d = d + evidence_weight * math.hypot(centres[k, 0] - evidence_x,
                                                 centres[k, 1] - evidence_y)
        cost[k] = d if mine[k] and math.isfinite(d) else math.inf
    if not np.isfinite(cost).any():
        for k in range(n):
            # (The open cells were narrowed to the far ones too: ``mine`` is ``open_``.)
            keep = mine[k] if any_far else open_[k]
            cost[k] = math.hypot(centres[k, 0] - x, centres[k, 1] - y) if keep else math.inf
    k = _first_least(cost)
    return centres[k, 0], centres[k, 1], road[k]


@njit(cache=True)
def _slope_of(samples: NDArray[np.float64], step: int) -> tuple[bool, float, float]:
    """(found, direction) of the gas's slope from one robot's recent ``samples`` (SAMPLES, 4):
    :func:`gas_slope` of those of the last ``SAMPLE_AGE`` steps, in ring order."""
    keep = np.zeros(len(samples), dtype=np.bool_)
    for k in range(len(samples)):
        keep[k] = math.isfinite(samples[k, 3]) and samples[k, 3] > step - SAMPLE_AGE
    recent = samples[keep]
    with objmode(up='float64[:]'):
        slope = gas_slope(recent[:, :2], recent[:, 2])
        up = np.full(2, np.nan) if slope is None else slope
    return math.isfinite(up[0]), up[0], up[1]


@njit(cache=True)
def explore_kernel(  # type: ignore[no-untyped-def]
        free, move_masks, grid_of, frame, centres, lookup, shape, cover_frame, planned_cell,
        part, cover_start, cover_of, wa, wb,
        covered, goal, since, others, field, chosen, closest, stalled, ruled_out, climbing,
        samples, sample_next, sinks, sink_next, goal_cell, field_limit, field_source,
        field_box, least, n_least, n_uncovered, exposure, seen_step,
        position, robot_ids, heard_robot, heard_id, heard_position, evidence, has_evidence,
        reading_at, own_bound, heard_bound, climb, step, gas, heard_gas, params):
    """:func:`explore_step` compiled, the state updated in place: the map as
    :class:`ExploreMap` has it (``free`` ... ``search_b``), the state's arrays in the order of
    :data:`EXPLORE_FIELDS`, this step's inputs as :func:`explore_step` takes them (no bound:
    +inf; ``climb`` False: no climbing), ``params`` from :func:`explore_settings`. Returns the
    expected positions (N, 2)."""
    n = len(position)
    h, w = free.shape[1], free.shape[2]
    out = np.empty((n, 2))
    cover_radius, slack = params[_COVER_RADIUS], params[_SLACK]
    use_bounds = params[_USE_BOUNDS] != 0.0
    sight = params[_SIGHT_RANGE] > 0
    climb_step = params[_CLIMB_STEP]
    counts = np.empty(3, dtype=np.int64)
    fields = (field, field_limit, field_source, field_box)
    for b in range(len(heard_robot)):
        hid = heard_id[b]
        if 0 <= hid < others.shape[1] and math.isfinite(heard_position[b, 0]) and \
                math.isfinite(heard_position[b, 1]):
            others[heard_robot[b], hid] = heard_position[b]
    since += 1
    stalled += 1
    for i in range(n):
        grid = free[grid_of[i]]
        moves = move_masks[grid_of[i]]
        parts = part[grid_of[i]]
        plan = (grid, moves, parts, frame)
        x, y = position[i, 0], position[i, 1]
        counts[0], counts[1], counts[2] = least[i], n_least[i], n_uncovered[i]
        # What it covered itself, and what the robots it heard from did.
        _cover_near(covered[i], ruled_out[i], counts, centres, lookup, shape, cover_frame, x,
                    y, cover_radius)
        for b in range(len(heard_robot)):
            if heard_robot[b] == i:
                _cover_near(covered[i], ruled_out[i], counts, centres, lookup, shape,
                            cover_frame, heard_position[b, 0], heard_position[b, 1],
                            cover_radius)
        if sight:  # what its own reading and those it heard of say of the cells in sight
            if math.isfinite(gas[i]):
                _heard_at(covered[i], ruled_out[i], counts, exposure[i], seen_step[i], lookup,
                          shape, cover_frame, grid, frame, reading_at[i, 0], reading_at[i, 1],
                          step, own_bound[i], params)
            for b in range(len(heard_robot)):
                if heard_robot[b] == i and math.isfinite(heard_gas[b]):
                    _heard_at(covered[i], ruled_out[i], counts, exposure[i], seen_step[i],
                              lookup, shape, cover_frame, grid, frame, heard_position[b, 0],
                              heard_position[b, 1], step - 1, heard_bound[b], params)
        if _rule_out_one(ruled_out[i], centres, reading_at[i, 0], reading_at[i, 1],
                         own_bound[i], slack):
            counts[2] = -1
        for b in range(len(heard_robot)):
            if heard_robot[b] == i and _rule_out_one(
                    ruled_out[i], centres, heard_position[b, 0], heard_position[b, 1],
                    heard_bound[b], slack):
                counts[2] = -1
        cell = goal_cell[i]
        gx, gy = goal[i, 0], goal[i, 1]
        if cell >= 0:  # progress along the planned path (held back by others, walls)
            r, c = cell_kernel(frame, h, w, x, y)
            _ensure(fields, i, plan, wa, gx, gy, r * w + c)
            d = field[i, r * w + c]
            if d < closest[i] - 0.2:
                closest[i], stalled[i] = d, 0
        given_up = since[i] >= params[_GOAL_STEPS] or stalled[i] >= params[_STUCK] * 3
        if cell >= 0 and given_up:
            _cover(covered[i], ruled_out[i], counts, cell)  # out of time, or no way on
        # The cells left to search: uncovered, and (with bounds) the fewest bounds rule out.
        if counts[2] < 0:
            _count_left(covered[i], ruled_out[i], counts)
        n_left = counts[1] if use_bounds else counts[2]
        if n_left == 0 and sight and _look_again(covered[i], exposure[i],
                                                 params[_SIGHT_NEEDED]):
            _count_left(covered[i], ruled_out[i], counts)
            n_left = counts[1] if use_bounds else counts[2]
        wide = climb and has_evidence[i] and \
            float(n_left) * cover_frame[2] ** 2 > params[_CLIMB_AREA]
        reached = math.hypot(gx - x, gy - y) < params[_REACH]
        if climbing[i]:  # a step up the slope: the next when reached, or after its time
            renew = reached or given_up or not wide or since[i] >= params[_CLIMB_STEPS]
        else:
            # A goal no longer left to search (covered, or ruled out by a bound heard since it
            # was chosen) is chosen again. (A covering robot turns to climbing at its next
            # goal, not mid-way.)
            renew = cell < 0 or given_up or reached or \
                not _is_left(covered[i], ruled_out[i], counts[0], use_bounds, cell)
        if climb:  # this step's gas readings, own and heard
            for b in range(-1, len(heard_robot)):
                if b < 0:
                    qx, qy, v = reading_at[i, 0], reading_at[i, 1], gas[i]
                elif heard_robot[b] == i:
                    qx, qy, v = heard_position[b, 0], heard_position[b, 1], heard_gas[b]
                else:
                    continue
                if math.isfinite(v) and v > 0 and math.isfinite(qx) and math.isfinite(qy):
                    slot = samples[i, sample_next[i] % SAMPLES]
                    slot[0], slot[1], slot[2], slot[3] = qx, qy, math.log(v), step
                    sample_next[i] += 1
        climbed = False
        if renew and wide:
            near_sink = False
            for k in range(SINKS):
                if math.hypot(sinks[i, k, 0] - x, sinks[i, k, 1] - y) < params[_SINK_RADIUS]:
                    near_sink = True
            found, ux, uy = (False, 0.0, 0.0) if near_sink else _slope_of(samples[i], step)
            if found:  # straight up the gas's slope, where the roadways allow it
                tx, ty = x + climb_step * ux, y + climb_step * uy
                r, c = cell_kernel(frame, h, w, tx, ty)
                reach = 1.5 * climb_step + 1.0
                hr, hc = cell_kernel(frame, h, w, x, y)
                if grid[r, c] and _within(plan, wa, tx, ty, hr * w + hc, reach):
                    goal[i, 0], goal[i, 1], climbed = tx, ty, True
                    _set_field(fields, i, plan, wa, tx, ty, reach)
                else:  # the slope leads into rock here: climb no more round this place
                    sinks[i, sink_next[i] % SINKS] = position[i]
                    sink_next[i] += 1
        climbing[i] = climbed or (climbing[i] and not renew)
        if renew and not climbed:
            rid = robot_ids[i]
            own = 0 <= rid < others.shape[1]
            mates = np.empty((others.shape[1] - (1 if own else 0), 2))
            m = 0
            for k in range(others.shape[1]):
                if not (own and k == rid):
                    mates[m] = others[i, k]
                    m += 1
            if n_left == 0:
                goal[i, 0], goal[i, 1], road = x, y, 0.0
            else:
                goal[i, 0], goal[i, 1], road = _choose(
                    grid, moves, parts, frame, centres, lookup, shape, cover_frame, planned_cell,
                    cover_start, cover_of, covered[i], ruled_out[i], counts[0], use_bounds, x, y,
                    mates, evidence[i, 0],
                    evidence[i, 1], has_evidence[i], params[_EVIDENCE], params[_GOAL_DISTANCE],
                    wa, wb)
            if not math.isfinite(road):  # at least the straight way: more when the robot reads it
                road = math.hypot(goal[i, 0] - x, goal[i, 1] - y)
            _set_field(fields, i, plan, wa, goal[i, 0], goal[i, 1], road + FIELD_MARGIN)
        if renew:
            since[i] = 0
            closest[i], stalled[i] = math.inf, 0
            chosen[i] += 1
            goal_cell[i] = _nearest_centre(centres, lookup, shape, cover_frame, goal[i, 0],
                                           goal[i, 1], covered[i], ruled_out[i], 0, False, True) \
                if math.isfinite(goal[i, 0]) and math.isfinite(goal[i, 1]) else -1
        gx, gy = goal[i, 0], goal[i, 1]
        _ensure_around(fields, i, plan, wa, gx, gy, x, y)
        out[i, 0], out[i, 1] = waypoint_kernel(grid, frame, field[i].reshape(h, w), x, y, gx,
                                               gy, params[_LOOKAHEAD])
        least[i], n_least[i], n_uncovered[i] = counts[0], counts[1], counts[2]
    return out


def explore_step(state: ExploreState, grids: Sequence[FreeGrid], coverage: Coverage,
                 position: NDArray[np.float64], robot_ids: NDArray[np.int64],
                 heard_robot: NDArray[np.intp], heard_id: NDArray[np.int64],
                 heard_position: NDArray[np.float64], evidence: NDArray[np.float64],
                 has_evidence: NDArray[np.bool_], p: MotionParams,
                 reading_at: NDArray[np.float64] | None = None,
                 own_bound: NDArray[np.float64] | None = None,
                 heard_bound: NDArray[np.float64] | None = None,
                 climb: Climb | None = None, in_place: bool = False,
                 explore_map: ExploreMap | None = None
                 ) -> tuple[NDArray[np.float64], ExploreState]:
    """One control step of every robot's exploration: (expected positions (N, 2), new state).

    Args:
        grids: (N,) where each robot can drive (:func:`planning_grid` for its radius).
        position: (N, 2) each robot's own position estimate (m).
        robot_ids: (N,) their ids (rows of ``others``).
        heard_robot, heard_id, heard_position: (P,) the beacons heard this step: which robot
            (row) heard it, the sender's id, and the position in it (m).
        evidence: (N, 2) the neighbourhood best of each robot's fusion (m).
        has_evidence: (N,) whether that best stands on a reading (fusion > 0).
        reading_at: (N, 2) where each robot's reading of this step was taken (m); own_bound:
            (N,) its range bound (+inf: none); heard_bound: (P,) the bounds in the heard beacons
            (taken at ``heard_position``). None: no bounds.
        climb: this step's gas readings, for climbing the gas's slope; None: no climbing.
        in_place: update ``state``'s arrays themselves (a caller that keeps no old state).
        explore_map: :meth:`ExploreMap.of` ``grids`` and ``coverage``, made once by a caller
            that steps often (made here otherwise).
    """
    def f64(a: object, shape: tuple[int, ...]) -> NDArray[np.float64]:
        return np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(shape))

    emap = explore_map or ExploreMap.of(grids, coverage)
    n, m = len(position), len(heard_robot)
    cells = emap.free.shape[1] * emap.free.shape[2]
    if state.field.shape != (n, cells):  # no field yet (an initial state made without the map)
        state = replace(state, field=np.full((n, cells), np.inf),
                        field_box=np.zeros((n, 4), dtype=np.int64))
    arrays = [getattr(state, name) for name in EXPLORE_FIELDS]
    if not in_place:
        arrays = [a.copy() for a in arrays]
    pos = f64(position, (n, 2))
    none = np.full(n, np.inf)
    out = explore_kernel(  # type: ignore[call-arg]
        *emap.kernel_args(), *arrays, pos,
        np.ascontiguousarray(robot_ids, dtype=np.int64),
        np.ascontiguousarray(heard_robot, dtype=np.int64),
        np.ascontiguousarray(heard_id, dtype=np.int64), f64(heard_position, (m, 2)),
        f64(evidence, (n, 2)), np.ascontiguousarray(has_evidence, dtype=np.bool_),
        pos if reading_at is None else f64(reading_at, (n, 2)),
        none if own_bound is None or reading_at is None else f64(own_bound, (n,)),
        np.full(m, np.inf) if heard_bound is None else f64(heard_bound, (m,)),
        climb is not None, 0 if climb is None else int(climb.step),
        np.full(n, np.nan) if climb is None else f64(climb.gas, (n,)),
        np.full(m, np.nan) if climb is None else f64(climb.heard_gas, (m,)),
        explore_settings(p))
    return out, ExploreState(**dict(zip(EXPLORE_FIELDS, arrays, strict=True)))
