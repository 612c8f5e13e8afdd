"""Choosing a robot's next goal, compiled: the uncovered cell of least roadway distance plus
weighted distance from the evidence, among the cells the fewest bounds rule out and in the
robot's own part of the work, with the distance fields of the planner kept bounded
(:func:`choose`); or the cell whose way there passes over the most of what is left to search
per metre (:func:`choose_by_gain`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit, objmode
from numpy.typing import NDArray
from swarm_fusion.ieee_math import exp, hypot

from swarm_pso_apf.explore_map import FIELD_MARGIN, FIRST_REACH, SAMPLE_AGE, gas_slope
from swarm_pso_apf.planner import (
    MOVES,
    cell_kernel,
    centre_kernel,
    free_cell_kernel,
    search_frontier,
    search_reset,
    search_run,
    search_run_within,
    search_source,
)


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
def nearest_centre(centres: NDArray[np.float64], lookup: NDArray[np.int64],
                    shape: tuple[int, int], frame: NDArray[np.float64], x: float, y: float,
                    covered: NDArray[np.bool_], ruled_out: NDArray[np.int64], least: int,
                    use_bounds: bool, every: bool) -> int:
    """The coverage cell whose centre is nearest (x, y) (numpy.argmin of the distances: the
    first of equals) among all (``every``) or those left to search (:func:`is_left`),
    searched ring by ring round the point's coverage cell; -1: none."""
    rows, cols = shape
    c0 = math.floor((x - frame[0]) / frame[2])
    r0 = math.floor((y - frame[1]) / frame[2])
    best, where = math.inf, -1
    if not (0 <= r0 < rows and 0 <= c0 < cols):  # off the coverage grid: every cell
        dists = np.empty(len(centres))
        for k in range(len(centres)):
            keep = every or is_left(covered, ruled_out, least, use_bounds, k)
            dists[k] = hypot(centres[k, 0] - x, centres[k, 1] - y) if keep else math.inf
        k = _first_least(dists)
        return k if every or is_left(covered, ruled_out, least, use_bounds, k) else -1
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
                if k < 0 or not (every or is_left(covered, ruled_out, least, use_bounds, k)):
                    continue
                d = hypot(centres[k, 0] - x, centres[k, 1] - y)
                if d < best or (d == best and k < where):
                    best, where = d, k
    return where

@njit(cache=True)
def set_field(fields: Any, i: int, plan: Any, ws: Any, gx: float, gy: float, limit: float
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
    offset = hypot(cx - gx, cy - gy)
    search_reset(ws)
    search_source(ws, cell)
    search_run(ws, moves, w, frame, limit)
    dist, _slot, _heap_d, _heap_n, _touched, settled, count = ws  # planner.workspace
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
def field_within(plan: Any, ws: Any, gx: float, gy: float, m: int, reach: float) -> bool:
    """Whether cell ``m``'s value in the distance field to (gx, gy) is at most ``reach`` (m),
    searching no farther."""
    grid, moves, _, frame = plan
    w = grid.shape[1]
    cell = free_cell_kernel(grid, frame, gx, gy)
    if cell < 0:
        return False
    cx, cy = centre_kernel(frame, cell // w, cell % w)
    offset = hypot(cx - gx, cy - gy)
    search_reset(ws)
    search_source(ws, cell)
    search_run(ws, moves, w, frame, reach)
    # (A cell the search did not settle is farther than the reach, offset or not.)
    dist, slot, _heap_d, _heap_n, _touched, _settled, _count = ws
    ok = slot[m] == -2 and dist[m] + offset <= reach
    search_reset(ws)
    return bool(ok)

@njit(cache=True)
def ensure(fields: Any, i: int, plan: Any, ws: Any, gx: float, gy: float, m: int) -> None:
    """Robot ``i``'s field searched far enough that cell ``m`` holds its final value: a free
    cell of the goal's part that the search has not reached yet makes it search twice as far
    (and a margin more), from the start."""
    field, limit_of, source_of, _ = fields
    grid, _, part, _ = plan
    w = grid.shape[1]
    while field[i, m] == np.inf and limit_of[i] < np.inf and source_of[i] >= 0 and \
            grid[m // w, m % w] and part[m] == part[source_of[i]]:
        set_field(fields, i, plan, ws, gx, gy, 2.0 * limit_of[i] + FIELD_MARGIN)

@njit(cache=True)
def ensure_around(fields: Any, i: int, plan: Any, ws: Any, gx: float, gy: float, x: float,
                   y: float) -> None:
    """What :func:`~swarm_pso_apf.planner.waypoint_kernel` reads of the field at (x, y) made
    final: the robot's cell, and where that has no way to the goal, the cells within two of it
    (the steepest descent reads only cells below one it has, which are final)."""
    grid, _moves, _part, frame = plan
    field, _limit_of, _source_of, _box = fields
    h, w = grid.shape
    r, c = cell_kernel(frame, h, w, x, y)
    ensure(fields, i, plan, ws, gx, gy, r * w + c)
    if math.isfinite(field[i, r * w + c]):
        return
    for rr in range(max(r - 2, 0), min(r + 3, h)):
        for cc in range(max(c - 2, 0), min(c + 3, w)):
            ensure(fields, i, plan, ws, gx, gy, rr * w + cc)

@njit(cache=True)
def is_left(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64], least: int,
             use_bounds: bool, k: int) -> bool:
    """Whether cell ``k`` is left to search: uncovered, and (with bounds) ruled out by the
    fewest bounds."""
    return not covered[k] and (not use_bounds or ruled_out[k] == least)

@njit(cache=True)
def choose(grid: NDArray[np.bool_], moves: NDArray[np.uint8], part: NDArray[np.int32],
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
    rival_dist, rival_slot, _heap_d, _heap_n, _touched, _settled, _count = wb  # workspace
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
        offset = hypot(sx - x, sy - y)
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
                        near += hypot(ox - x, oy - y) <= 2.0 * limit + 2.0
                if near != sources:
                    search_reset(wb)
                    for k in range(known):
                        if cells[k] >= 0:
                            ox, oy = centre_kernel(frame, cells[k] // w, cells[k] % w)
                            if hypot(ox - x, oy - y) <= 2.0 * limit + 2.0:
                                search_source(wb, cells[k])
                    sources = near
                search_run(wb, moves, w, frame, limit)
                search_run_within(wa, moves, w, frame, reach, wb, offset)
            else:
                search_run(wa, moves, w, frame, reach)
            dist, _slot, _heap_d, _heap_n, _touched, settled, count = wa
            n_settled = count[2]
            for t in range(scanned, n_settled):
                m = settled[t]
                road = dist[m] + offset
                if not road >= goal_distance:
                    continue
                if known and rival_slot[m] == -2 and rival_dist[m] < road:
                    continue  # nearer another robot: its part of the work
                for q in range(cover_start[m], cover_start[m + 1]):
                    k = cover_of[q]
                    if not is_left(covered, ruled_out, least, use_bounds, k):
                        continue
                    cost = road
                    if has_evidence:
                        cost = cost + evidence_weight * hypot(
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
    dist, slot, _heap_d, _heap_n, _touched, settled, count = wa
    n_settled = count[2]
    any_mine, best_far, far_k, best_near, near_k = False, math.inf, -1, math.inf, -1
    for t in range(n_settled):
        m = settled[t]
        road = dist[m] + offset
        if known and rival_slot[m] == -2 and rival_dist[m] < road:
            continue
        for q in range(cover_start[m], cover_start[m + 1]):
            k = cover_of[q]
            if not is_left(covered, ruled_out, least, use_bounds, k):
                continue
            any_mine = True
            cost = road
            if has_evidence:
                cost = cost + evidence_weight * hypot(centres[k, 0] - evidence_x,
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
            if slot[m] == -2 or not is_left(covered, ruled_out, least, use_bounds, k):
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
            open_[k] = is_left(covered, ruled_out, least, use_bounds, k)
        gx, gy, goal_road = _choose_everywhere(road_all, open_, centres, x, y, evidence_x,
                                               evidence_y, has_evidence, evidence_weight,
                                               goal_distance)
    else:
        # No cell of its own with a finite cost: the nearest open cell in a straight line.
        k = nearest_centre(centres, lookup, shape, cover_frame, x, y, covered, ruled_out, least,
                            use_bounds, False)
        gx, gy, goal_road = centres[k, 0], centres[k, 1], math.inf
    search_reset(wa)
    search_reset(wb)
    return gx, gy, goal_road

@njit(cache=True)
def left_weight(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64], least: int,
                use_bounds: bool, exposure: NDArray[np.float64], k: int) -> float:
    """What cell ``k`` adds to a way that passes over it: 0 when it is not left to search
    (:func:`is_left`), else the chance, relative to a cell never seen, that a miner there would
    have gone unheard so far: exp(-its silence's evidence) (1 with none, or when it is to be
    searched again by going there)."""
    if not is_left(covered, ruled_out, least, use_bounds, k):
        return 0.0
    e = exposure[k]
    return exp(-e) if e > 0 else 1.0

@njit(cache=True)
def choose_by_gain(grid: NDArray[np.bool_], moves: NDArray[np.uint8],
                   frame: NDArray[np.float64], centres: NDArray[np.float64],
                   planned_cell: NDArray[np.int64], cover_start: NDArray[np.int64],
                   cover_of: NDArray[np.int64], covered: NDArray[np.bool_],
                   ruled_out: NDArray[np.int64], least: int, use_bounds: bool,
                   exposure: NDArray[np.float64], x: float, y: float,
                   mates: NDArray[np.float64], evidence_x: float, evidence_y: float,
                   has_evidence: bool, evidence_weight: float, goal_distance: float,
                   overhead: float, horizon: float, wa: Any, wb: Any
                   ) -> tuple[float, float, float]:
    """The next goal of one robot at (x, y) by what its way there gains per metre: the goal
    and its distance along the roadways; NaN: no goal of this kind (the caller takes
    :func:`choose`'s).

    Each planning cell's shortest path from the robot (the search tree of a Dijkstra from its
    cell, as far as ``horizon``; each cell's parent the settled neighbour it is reached from)
    passes over the coverage
    cells planned at the cells on it; the path's gain is the sum of their
    :func:`left_weight`, those nearer another robot along the roadways (its part of the work)
    left out. The goal is the coverage cell left to search, of this robot's part, at least
    ``goal_distance`` and at most ``horizon`` away, whose planning cell has the greatest

        gain / (distance + ``evidence_weight`` x distance from the evidence + ``overhead``),

    the first of equals in the search's order, at the first of its cells left (in the order of
    ``cover_of``). ``overhead`` (m) is what a goal costs beyond its distance (turning, slowing,
    choosing again): the larger, the longer the runs a robot takes. So a robot sweeps whole
    roadways that nobody has seen instead of the nearest cell left, and goes back for a few
    cells left at a roadway's edge only when nothing better remains; ``horizon`` keeps each
    goal near enough to be reached in its time (the robot chooses again there, with what it
    has heard on the way), and beyond it, when nothing is left nearer, the nearest rule goes
    on (:func:`choose`)."""
    h, w = grid.shape
    src = free_cell_kernel(grid, frame, x, y)
    if src < 0:
        return math.nan, math.nan, math.inf
    search_reset(wb)
    rivals = False
    for k in range(len(mates)):
        if math.isfinite(mates[k, 0]) and math.isfinite(mates[k, 1]):
            cell = free_cell_kernel(grid, frame, mates[k, 0], mates[k, 1])
            if cell >= 0:
                search_source(wb, cell)
                rivals = True
    # Both searches go no farther than the horizon: no cell beyond it is a goal, nor on the
    # way to one (a way's cells are nearer than its end), nor nearer another robot than a goal
    # within it is to this one.
    if rivals:
        search_run(wb, moves, w, frame, horizon)
    rival_dist, rival_slot, _hd, _hn, _tb, _sb, _cb = wb
    sx, sy = centre_kernel(frame, src // w, src % w)
    offset = hypot(sx - x, sy - y)
    search_reset(wa)
    search_source(wa, src)
    search_run(wa, moves, w, frame, horizon)
    dist, slot, _heap_d, _heap_n, _touched, settled, count = wa
    straight, diagonal = frame[3], frame[4]
    gain = np.zeros(h * w)
    best, best_k = -1.0, -1
    for t in range(count[2]):
        m = settled[t]
        before = 0.0
        if t > 0:  # the parent: the settled neighbour it is reached from (the first of equals)
            bits = moves[m]
            via = math.inf
            for k in range(8):
                if not (bits >> k) & 1:
                    continue
                n = m + MOVES[k, 0] * w + MOVES[k, 1]
                length = diagonal if MOVES[k, 0] != 0 and MOVES[k, 1] != 0 else straight
                if slot[n] == -2 and dist[n] < dist[m] and dist[n] + length < via:
                    via, before = dist[n] + length, gain[n]
        road = dist[m] + offset
        if rivals and rival_slot[m] == -2 and rival_dist[m] < road:
            gain[m] = before  # another robot's part: it gains nothing here
            continue
        here, first = 0.0, -1
        for q in range(cover_start[m], cover_start[m + 1]):
            k = cover_of[q]
            add = left_weight(covered, ruled_out, least, use_bounds, exposure, k)
            if add > 0:
                here += add
                if first < 0:
                    first = k
        gain[m] = before + here
        if first < 0 or not goal_distance <= road <= horizon:
            continue
        cost = road + overhead
        if has_evidence:
            cost += evidence_weight * hypot(centres[first, 0] - evidence_x,
                                            centres[first, 1] - evidence_y)
        score = gain[m] / cost
        if score > best:
            best, best_k = score, first
    search_reset(wa)
    search_reset(wb)
    if best_k < 0:
        return math.nan, math.nan, math.inf
    return centres[best_k, 0], centres[best_k, 1], dist[planned_cell[best_k]] + offset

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
            d = d + evidence_weight * hypot(centres[k, 0] - evidence_x,
                                                 centres[k, 1] - evidence_y)
        cost[k] = d if mine[k] and math.isfinite(d) else math.inf
    if not np.isfinite(cost).any():
        for k in range(n):
            # (The open cells were narrowed to the far ones too: ``mine`` is ``open_``.)
            keep = mine[k] if any_far else open_[k]
            cost[k] = hypot(centres[k, 0] - x, centres[k, 1] - y) if keep else math.inf
    k = _first_least(cost)
    return centres[k, 0], centres[k, 1], road[k]

@njit(cache=True)
def slope_of(samples: NDArray[np.float64], step: int) -> tuple[bool, float, float]:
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
