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

Pure numpy and scipy, with a robot axis on every array; the per-robot searches run one robot at
a time (a Dijkstra each), so a node calls it with one robot and the batch engine with all.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from swarm_pso_apf.motion import MotionParams
from swarm_pso_apf.planner import FreeGrid, distance_field, nearest_field, waypoint

__all__ = ['Climb', 'Coverage', 'ExploreState', 'explore_on_map', 'explore_step',
           'gas_slope', 'initial_explore', 'planning_grid', 'rule_out']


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
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        out = np.zeros(len(self.centres), dtype=bool)
        lookup = self.__dict__.get('_lookup')
        if lookup is None:  # grid position -> cell number (-1: no cell there)
            lookup = np.full(self.shape[0] * self.shape[1], -1, dtype=np.int64)
            lookup[self.index] = np.arange(len(self.index))
            object.__setattr__(self, '_lookup', lookup)
        rows, cols = self.shape
        reach = math.ceil(radius / self.cell) + 1
        for p in pts[np.all(np.isfinite(pts), axis=1)]:
            # Only the cells of the square round p can be within the radius.
            c = math.floor((p[0] - self.origin[0]) / self.cell)
            r = math.floor((p[1] - self.origin[1]) / self.cell)
            cc = np.arange(max(c - reach, 0), min(c + reach + 1, cols))
            rr = np.arange(max(r - reach, 0), min(r + reach + 1, rows))
            if not len(cc) or not len(rr):
                continue
            k = lookup[(rr[:, None] * cols + cc[None, :]).ravel()]
            k = k[k >= 0]
            out[k[np.hypot(*(self.centres[k] - p).T) <= radius]] = True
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
    """Each robot's exploration memory, (N, ...) each."""

    covered: NDArray[np.bool_]  # (N, C) the cells each robot knows to be covered
    goal: NDArray[np.float64]  # (N, 2) its current goal (m); NaN: none yet
    since: NDArray[np.int64]  # (N,) control steps since the goal was chosen
    others: NDArray[np.float64]  # (N, N_ids, 2) last known position of every other robot
    fields: tuple[NDArray[np.float64] | None, ...]  # per robot, the distance field to its goal
    goals_chosen: NDArray[np.int64]  # (N,) goals chosen so far
    closest: NDArray[np.float64]  # (N,) the least distance to the goal along its path so far
    stalled: NDArray[np.int64]  # (N,) control steps since that distance last shrank
    ruled_out: NDArray[np.int64]  # (N, C) how many of the bounds it knows rule each cell out
    climbing: NDArray[np.bool_]  # (N,) the goal is a step up the gas's slope
    samples: NDArray[np.float64]  # (N, SAMPLES, 4) recent gas readings: x, y, log c, step
    sample_next: NDArray[np.int64]  # (N,) where the next one goes (a ring)
    sinks: NDArray[np.float64]  # (N, SINKS, 2) where the slope led into rock (a ring; NaN)
    sink_next: NDArray[np.int64]  # (N,) where the next one goes


def initial_explore(coverage: Coverage, n: int, ids: int) -> ExploreState:
    """Nothing covered, no goal, no bound; ``ids``: how many robot ids can be heard of."""
    c = len(coverage.centres)
    return ExploreState(np.zeros((n, c), dtype=bool), np.full((n, 2), np.nan),
                        np.zeros(n, dtype=np.int64), np.full((n, ids, 2), np.nan),
                        tuple(None for _ in range(n)), np.zeros(n, dtype=np.int64),
                        np.full(n, np.inf), np.zeros(n, dtype=np.int64),
                        np.zeros((n, c), dtype=np.int64), np.zeros(n, dtype=bool),
                        np.full((n, SAMPLES, 4), np.nan), np.zeros(n, dtype=np.int64),
                        np.full((n, SINKS, 2), np.nan), np.zeros(n, dtype=np.int64))


def rule_out(ruled_out: NDArray[np.int64], coverage: Coverage, at: NDArray[np.float64],
             bound: NDArray[np.float64], slack: float) -> NDArray[np.int64]:
    """One robot's counts (C,) with the bounds ``bound`` (B,) taken at ``at`` (B, 2) added: a
    cell counts one more for each bound its centre lies farther than bound + slack from."""
    out = ruled_out.copy()
    for p, r in zip(np.asarray(at).reshape(-1, 2), np.asarray(bound).reshape(-1), strict=True):
        if np.isfinite(r) and r > 0 and np.all(np.isfinite(p)):
            out += np.hypot(*(coverage.centres - p).T) > r + slack
    return out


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
    return ([by_size[float(r)] for r in radii], coverage,
            initial_explore(coverage, len(radii), ids))


def _choose(grid: FreeGrid, coverage: Coverage, open_: NDArray[np.bool_],
            position: NDArray[np.float64], others: NDArray[np.float64],
            evidence: NDArray[np.float64] | None, p: MotionParams) -> NDArray[np.float64]:
    """The next goal of one robot among the cells ``open_`` (C,): the uncovered ones the fewest
    bounds rule out (see the module docstring)."""
    if not open_.any():
        return position.copy()
    road = distance_field(grid, position)
    h, w = grid.free.shape
    mc = np.clip(np.floor((coverage.centres[:, 0] - grid.origin[0]) / grid.resolution)
                 .astype(np.int64), 0, w - 1)
    mr = np.clip(np.floor((coverage.centres[:, 1] - grid.origin[1]) / grid.resolution)
                 .astype(np.int64), 0, h - 1)
    mine = open_.copy()
    known = others[np.all(np.isfinite(others), axis=1)]
    if len(known):
        # The work split by roadway distance: the cells nearer (along the roadways) to this
        # robot than to the last known place of every other robot it has heard of.
        d_me = road[mr, mc]
        d_other = nearest_field(grid, known)[mr, mc]
        mine &= d_me <= d_other
        if not mine.any():
            mine = open_
    cost = road[mr, mc]
    # Goals a stretch away: the robot covers what lies on the way instead of hopping from one
    # neighbouring cell to the next (unless only near cells are left).
    far = cost >= p.goal_distance
    if (mine & far & np.isfinite(cost)).any():
        mine &= far
    if evidence is not None:
        cost = cost + p.evidence_weight * np.hypot(*(coverage.centres - evidence).T)
    cost = np.where(mine & np.isfinite(cost), cost, np.inf)
    if not np.isfinite(cost).any():
        cost = np.where(open_, np.hypot(*(coverage.centres - position).T), np.inf)
    return np.asarray(coverage.centres[int(np.argmin(cost))], dtype=np.float64).copy()


def explore_step(state: ExploreState, grids: Sequence[FreeGrid], coverage: Coverage,
                 position: NDArray[np.float64], robot_ids: NDArray[np.int64],
                 heard_robot: NDArray[np.intp], heard_id: NDArray[np.int64],
                 heard_position: NDArray[np.float64], evidence: NDArray[np.float64],
                 has_evidence: NDArray[np.bool_], p: MotionParams,
                 reading_at: NDArray[np.float64] | None = None,
                 own_bound: NDArray[np.float64] | None = None,
                 heard_bound: NDArray[np.float64] | None = None,
                 climb: Climb | None = None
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
    """
    n = len(position)
    covered = state.covered.copy()
    others = state.others.copy()
    ok = (heard_id >= 0) & (heard_id < others.shape[1]) & np.all(np.isfinite(heard_position),
                                                                   axis=1)
    others[heard_robot[ok], heard_id[ok]] = heard_position[ok]
    goal, since = state.goal.copy(), state.since + 1
    fields = list(state.fields)
    chosen = state.goals_chosen.copy()
    closest, stalled = state.closest.copy(), state.stalled + 1
    ruled_out = state.ruled_out.copy()
    climbing = state.climbing.copy()
    samples, sample_next = state.samples.copy(), state.sample_next.copy()
    sinks, sink_next = state.sinks.copy(), state.sink_next.copy()
    out = np.empty((n, 2))
    for i in range(n):
        seen = np.concatenate([position[i:i + 1], heard_position[heard_robot == i]])
        covered[i] |= coverage.near(seen, p.cover_radius)
        if own_bound is not None and reading_at is not None:
            ruled_out[i] = rule_out(ruled_out[i], coverage, reading_at[i:i + 1],
                                    own_bound[i:i + 1], p.bound_slack)
        if heard_bound is not None:
            mine = heard_robot == i
            ruled_out[i] = rule_out(ruled_out[i], coverage, heard_position[mine],
                                    heard_bound[mine], p.bound_slack)
        g = goal[i]
        cell = np.argmin(np.hypot(*(coverage.centres - g).T)) if np.isfinite(g).all() else -1
        field = fields[i]
        if field is not None:  # progress along the planned path (held back by others, walls)
            r, c = grids[i].cell(position[i])
            if field[r, c] < closest[i] - 0.2:
                closest[i], stalled[i] = field[r, c], 0
        given_up = since[i] >= p.goal_steps or stalled[i] >= p.stuck_window * 3
        if cell >= 0 and given_up:
            covered[i, cell] = True  # out of time, or no way on: not chosen again
        # The cells left to search: uncovered, and (with bounds) the fewest bounds rule out.
        left = ~covered[i]
        if p.use_bounds and left.any():
            left &= ruled_out[i] == ruled_out[i][left].min()
        wide = climb is not None and bool(has_evidence[i]) and \
            float(left.sum()) * coverage.cell ** 2 > p.climb_area
        reached = bool(np.hypot(*(g - position[i])) < p.goal_reach)
        if climbing[i]:  # a step up the slope: the next when reached, or after its time
            renew = reached or given_up or not wide or since[i] >= p.climb_steps
        else:
            # A goal no longer left to search (covered, or ruled out by a bound heard since it
            # was chosen) is chosen again. (A covering robot turns to climbing at its next
            # goal, not mid-way.)
            renew = cell < 0 or not left[cell] or given_up or reached
        if climb is not None:  # this step's gas readings, own and heard
            at = [reading_at[i:i + 1] if reading_at is not None else position[i:i + 1],
                  heard_position[heard_robot == i]]
            values = [climb.gas[i:i + 1], climb.heard_gas[heard_robot == i]]
            for pts, vals in zip(at, values, strict=True):
                for q, v in zip(pts.reshape(-1, 2), vals.reshape(-1), strict=False):
                    if np.isfinite(v) and v > 0 and np.all(np.isfinite(q)):
                        samples[i, sample_next[i] % SAMPLES] = (q[0], q[1], math.log(v),
                                                                climb.step)
                        sample_next[i] += 1
        climbed = False
        if renew and wide and climb is not None and not np.any(
                np.hypot(*(sinks[i] - position[i]).T) < p.sink_radius):  # not near a sink
            recent = samples[i][np.isfinite(samples[i, :, 3])
                                & (samples[i, :, 3] > climb.step - SAMPLE_AGE)]
            up = gas_slope(recent[:, :2], recent[:, 2])
            if up is not None:  # straight up the gas's slope, where the roadways allow it
                target = position[i] + p.climb_step * up
                r, c = grids[i].cell(target)
                field = distance_field(grids[i], target) if grids[i].free[r, c] else None
                here = grids[i].cell(position[i])
                if field is not None and field[here] <= 1.5 * p.climb_step + 1.0:
                    goal[i], fields[i], climbed = target, field, True
                else:  # the slope leads into rock here: climb no more round this place
                    sinks[i, sink_next[i] % SINKS] = position[i]
                    sink_next[i] += 1
        climbing[i] = climbed or (climbing[i] and not renew)
        if renew and not climbed:
            mates = np.delete(others[i], int(robot_ids[i]), axis=0) \
                if 0 <= robot_ids[i] < others.shape[1] else others[i]
            goal[i] = _choose(grids[i], coverage, left, position[i], mates,
                              evidence[i] if has_evidence[i] else None, p)
            fields[i] = distance_field(grids[i], goal[i])
        if renew:
            since[i] = 0
            closest[i], stalled[i] = np.inf, 0
            chosen[i] += 1
        field = fields[i]
        assert field is not None
        out[i] = waypoint(grids[i], field, position[i], goal[i], p.lookahead)
    return out, replace(state, covered=covered, goal=goal, since=since, others=others,
                        fields=tuple(fields), goals_chosen=chosen, closest=closest,
                        stalled=stalled, ruled_out=ruled_out, climbing=climbing, samples=samples,
                        sample_next=sample_next, sinks=sinks, sink_next=sink_next)
