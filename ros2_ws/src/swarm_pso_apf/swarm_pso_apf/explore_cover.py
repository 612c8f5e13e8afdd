"""Coverage and evidence, compiled: which coverage cells the range bounds rule out, the cells a
robot covers by being near them, and robust-fusion-v2's silence (the cells in sight of a
reading that heard no burst gain evidence until they count as covered; a detection restarts
them).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.ieee_math import cos, hypot, log, sin

from swarm_pso_apf.explore_map import (
    SIGHT_DETECTED,
    SIGHT_EVERY,
    SIGHT_EVIDENCE,
    SIGHT_NEAR,
    SIGHT_NEEDED,
    SIGHT_RANGE,
    SIGHT_SPREAD,
    SIGHT_WALLS,
    SLACK,
    Coverage,
    cover_cell,
)
from swarm_pso_apf.geometry import hypot_against

__all__ = ['rule_out']


@njit(cache=True)
def rule_out_one(counts: NDArray[np.int64], centres: NDArray[np.float64], x: float, y: float,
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
        rule_out_one(out, coverage.centres, float(p[0]), float(p[1]), float(r), slack)
    return out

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
        cover_cell(covered, ruled_out, counts, k)

@njit(cache=True)
def look_again(covered: NDArray[np.bool_], exposure: NDArray[np.float64], needed: float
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
def _visible(lookup: NDArray[np.int64], shape: tuple[int, int], frame: NDArray[np.float64],
             grid: NDArray[np.bool_], plan_frame: NDArray[np.float64], x: float, y: float,
             radius: float, walls: bool, inner: float
             ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The coverage cells (grid ``frame``) whose centre is within ``radius`` of (x, y) (and no
    nearer than ``inner``), each once: (their indices, their centres' distances). With
    ``walls`` only those in a straight line of sight through the robot's planning ``grid``
    (the free cells shrunk by its radius, so that a line that grazes a corner does not
    count): rays half a coverage cell of arc apart at the range, each through every planning
    cell it touches (an exact traversal) up to the first blocked one beyond the robot's own
    half metre; a coverage cell counts where a free planning cell on the ray has its centre
    in it. Without, the disc (the signal passes rock). Its work and memory grow with the
    radius, not with the map."""
    if radius <= 0 or not (math.isfinite(x) and math.isfinite(y) and math.isfinite(radius)):
        return np.empty(0, dtype=np.int64), np.empty(0)
    rows, cols = shape
    cell = frame[2]
    reach = math.ceil(radius / cell) + 1
    c0 = math.floor((x - frame[0]) / cell)
    r0 = math.floor((y - frame[1]) / cell)
    side = 2 * reach + 1  # the window of coverage cells round (x, y) that can be within radius
    ks = np.empty(side * side, dtype=np.int64)
    ds = np.empty(side * side)
    n = 0
    if not walls:
        for rr in range(max(r0 - reach, 0), min(r0 + reach + 1, rows)):
            for cc in range(max(c0 - reach, 0), min(c0 + reach + 1, cols)):
                k = lookup[rr * cols + cc]
                d = hypot(frame[0] + (cc + 0.5) * cell - x, frame[1] + (rr + 0.5) * cell - y)
                if k >= 0 and inner <= d <= radius:
                    ks[n], ds[n] = k, d
                    n += 1
        return ks[:n], ds[:n]
    taken = np.zeros(side * side, dtype=np.bool_)
    h, w = grid.shape
    res = plan_frame[2]
    n_rays = max(8, math.ceil(2.0 * math.pi * radius / (0.5 * cell)))
    u0, v0 = (x - plan_frame[0]) / res, (y - plan_frame[1]) / res  # in planning cells
    for a in range(n_rays):
        angle = 2.0 * math.pi * a / n_rays
        dx, dy = cos(angle), sin(angle)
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
                at = (r - r0 + reach) * side + (c - c0 + reach)
                if 0 <= r < rows and 0 <= c < cols and abs(r - r0) <= reach and \
                        abs(c - c0) <= reach and not taken[at]:
                    k = lookup[r * cols + c]
                    d = hypot(frame[0] + (c + 0.5) * cell - x, frame[1] + (r + 0.5) * cell - y)
                    if k >= 0 and inner <= d <= radius:
                        taken[at] = True
                        ks[n], ds[n] = k, d
                        n += 1
            if tx < ty:
                t, tx, pc = tx, tx + tdx, pc + sx
            else:
                t, ty, pr = ty, ty + tdy, pr + sy
    return ks[:n], ds[:n]

@njit(cache=True)
def _sight(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64], counts: NDArray[np.int64],
           exposure: NDArray[np.float64], seen_step: NDArray[np.int64],
           lookup: NDArray[np.int64], shape: tuple[int, int], frame: NDArray[np.float64],
           grid: NDArray[np.bool_], plan_frame: NDArray[np.float64], x: float, y: float,
           view: int, radius: float, evidence: float, params: NDArray[np.float64],
           inner: float = 0.0, restart: bool = False) -> None:
    """:func:`_credit` (``evidence``, or ``restart``) to every coverage cell in sight of
    (x, y) (:func:`_visible`) within ``radius`` and no nearer than ``inner``, the place of a
    reading of step ``view``."""
    ks, _ = _visible(lookup, shape, frame, grid, plan_frame, x, y, radius,
                     params[SIGHT_WALLS] != 0.0, inner)
    for k in ks:
        _credit(covered, ruled_out, counts, exposure, seen_step, k, view, evidence,
                params[SIGHT_NEEDED], restart)

@njit(cache=True)
def _weigh(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64], counts: NDArray[np.int64],
           exposure: NDArray[np.float64], lookup: NDArray[np.int64], shape: tuple[int, int],
           frame: NDArray[np.float64], grid: NDArray[np.bool_], plan_frame: NDArray[np.float64],
           x: float, y: float, bound: float, params: NDArray[np.float64]) -> None:
    """A detection with range bound ``bound`` taken at (x, y), weighed as evidence by the
    tag's law. The level heard is the one expected at ``level_at`` = bound x
    sqrt(``sight_near``) (the bound less the fusion's margin of shadowing); a miner at
    distance d would have given it with likelihood exp(-z^2 / 2), z = ``sight_spread`` x
    ln(d / level_at) (the shadowing's standard normal deviate). Every cell in sight within the
    bound (and the sight range) gains z^2 / 2 (at most ``sight_needed``), and then all of
    them lose what the likeliest of them has (the cells beyond the sight range that the
    bound still allows count as having no evidence yet): the detection shows the miner is in
    reach, so the cells that explain it best no longer count as covered by silence. Cells a
    robot covered by going there stay covered and out of it; those that must be visited
    (evidence -inf) stay so."""
    needed = params[SIGHT_NEEDED]
    spread = params[SIGHT_SPREAD]
    level_at = bound * math.sqrt(params[SIGHT_NEAR])
    if not (level_at > 0 and spread > 0):
        return
    outer = bound + params[SLACK]
    reach = min(outer, params[SIGHT_RANGE])
    ks, ds = _visible(lookup, shape, frame, grid, plan_frame, x, y, reach,
                      params[SIGHT_WALLS] != 0.0, 0.0)
    gain = np.empty(len(ks))
    least = math.inf
    if outer > reach:  # the cells beyond the range: their best distance, no evidence
        z = spread * log(reach / level_at) if level_at < reach else 0.0
        least = min(0.5 * z * z, needed)
    for j in range(len(ks)):
        k = ks[j]
        z = spread * log(max(ds[j], 0.5) / level_at)
        gain[j] = min(0.5 * z * z, needed)
        if covered[k] and exposure[k] < needed:
            continue  # a robot went there (or gave it up): not a place the miner can be
        least = min(least, max(exposure[k], 0.0) + gain[j])
    if not math.isfinite(least):
        least = 0.0
    for j in range(len(ks)):
        k = ks[j]
        before = exposure[k]
        if (covered[k] and before < needed) or before == -math.inf:
            continue
        exposure[k] = before + gain[j] - least
        if exposure[k] >= needed:
            cover_cell(covered, ruled_out, counts, k)
        elif before >= needed:
            covered[k] = False

@njit(cache=True)
def heard_at(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64],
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
        every = max(1, int(params[SIGHT_EVERY]))
        if view % every == 0:
            _sight(covered, ruled_out, counts, exposure, seen_step, lookup, shape, frame, grid,
                   plan_frame, x, y, view, params[SIGHT_RANGE], params[SIGHT_EVIDENCE],
                   params)
    elif math.isfinite(bound) and params[SIGHT_SPREAD] > 0:
        counts[2] = -1
        _weigh(covered, ruled_out, counts, exposure, lookup, shape, frame, grid, plan_frame, x,
               y, bound, params)
    elif math.isfinite(bound) and bound + params[SLACK] <= params[SIGHT_DETECTED]:
        counts[2] = -1
        _sight(covered, ruled_out, counts, exposure, seen_step, lookup, shape, frame, grid,
               plan_frame, x, y, view, bound + params[SLACK], 0.0, params,
               bound * params[SIGHT_NEAR] - params[SLACK], True)

@njit(cache=True)
def count_left(covered: NDArray[np.bool_], ruled_out: NDArray[np.int64],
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
