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

With ``gain_overhead`` > 0 (robust-fusion-v2) the goal is chosen by what the way to it gains
instead (:func:`~swarm_pso_apf.explore_goals.choose_by_gain`): among the same cells, those at
most ``gain_horizon`` away, the one whose shortest path passes over the most of what is left
to search (each cell weighed by the chance its silence leaves) per metre of (the distance, the
evidence's pull, and ``gain_overhead``); the nearest rule when no such cell is left.

The evidence is the neighbourhood best of the fusion, or with ``evidence_source`` 'gas' the
strongest gas reading the robot knows of (its own or in a beacon it heard; the fusion's best
until there is one). With ``nearest_on_gas`` too, a robot that knows of a gas reading takes
its goals by the nearest rule: it sweeps outward from the plume's strongest place, and the
place moves up the plume as the swarm reads more.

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
with all. Only the least-squares fit of the gas's slope (:func:`gas_slope`, its sums in numpy)
is called back in Python, once per goal a climbing robot chooses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.ieee_math import hypot, log

from swarm_pso_apf.explore_cover import count_left, heard_at, look_again, rule_out, rule_out_one
from swarm_pso_apf.explore_goals import (
    choose,
    choose_by_gain,
    ensure,
    ensure_around,
    field_within,
    is_left,
    nearest_centre,
    set_field,
    slope_of,
)
from swarm_pso_apf.explore_map import (
    CLIMB_AREA,
    CLIMB_STEP,
    CLIMB_STEPS,
    COVER_RADIUS,
    EVIDENCE,
    EVIDENCE_GAS,
    EXPLORE_FIELDS,
    FIELD_MARGIN,
    GAIN_HORIZON,
    GAIN_OVERHEAD,
    GOAL_DISTANCE,
    GOAL_STEPS,
    LOOKAHEAD,
    N_SETTINGS,
    NEAREST_ON_GAS,
    REACH,
    SAMPLES,
    SIGHT_NEEDED,
    SIGHT_RANGE,
    SINK_RADIUS,
    SINKS,
    SLACK,
    STUCK,
    USE_BOUNDS,
    Climb,
    Coverage,
    ExploreMap,
    ExploreState,
    cover_cell,
    cover_near,
    explore_on_map,
    explore_settings,
    gas_slope,
    initial_explore,
    planning_grid,
    shared_map,
)
from swarm_pso_apf.motion import MotionParams
from swarm_pso_apf.planner import (
    FreeGrid,
    cell_kernel,
    waypoint_kernel,
)

__all__ = ['EXPLORE_FIELDS', 'N_SETTINGS', 'Climb', 'Coverage', 'ExploreMap', 'ExploreState',
           'explore_kernel', 'explore_on_map', 'explore_settings', 'explore_step', 'gas_slope',
           'initial_explore', 'planning_grid', 'rule_out', 'shared_map']


@njit(cache=True)
def explore_kernel(  # type: ignore[no-untyped-def]
        free, move_masks, grid_of, frame, centres, lookup, shape, cover_frame, planned_cell,
        part, cover_start, cover_of, wa, wb,
        covered, goal, since, others, field, chosen, closest, stalled, ruled_out, climbing,
        samples, sample_next, sinks, sink_next, goal_cell, field_limit, field_source,
        field_box, least, n_least, n_uncovered, exposure, seen_step, gas_best,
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
    cover_radius, slack = params[COVER_RADIUS], params[SLACK]
    use_bounds = params[USE_BOUNDS] != 0.0
    sight = params[SIGHT_RANGE] > 0
    climb_step = params[CLIMB_STEP]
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
        cover_near(covered[i], ruled_out[i], counts, centres, lookup, shape, cover_frame, x,
                    y, cover_radius)
        for b in range(len(heard_robot)):
            if heard_robot[b] == i:
                cover_near(covered[i], ruled_out[i], counts, centres, lookup, shape,
                            cover_frame, heard_position[b, 0], heard_position[b, 1],
                            cover_radius)
        if sight:  # what its own reading and those it heard of say of the cells in sight
            if math.isfinite(gas[i]):
                heard_at(covered[i], ruled_out[i], counts, exposure[i], seen_step[i], lookup,
                          shape, cover_frame, grid, frame, reading_at[i, 0], reading_at[i, 1],
                          step, own_bound[i], params)
            for b in range(len(heard_robot)):
                if heard_robot[b] == i and math.isfinite(heard_gas[b]):
                    heard_at(covered[i], ruled_out[i], counts, exposure[i], seen_step[i],
                              lookup, shape, cover_frame, grid, frame, heard_position[b, 0],
                              heard_position[b, 1], step - 1, heard_bound[b], params)
        if rule_out_one(ruled_out[i], centres, reading_at[i, 0], reading_at[i, 1],
                         own_bound[i], slack):
            counts[2] = -1
        for b in range(len(heard_robot)):
            if heard_robot[b] == i and rule_out_one(
                    ruled_out[i], centres, heard_position[b, 0], heard_position[b, 1],
                    heard_bound[b], slack):
                counts[2] = -1
        cell = goal_cell[i]
        gx, gy = goal[i, 0], goal[i, 1]
        if cell >= 0:  # progress along the planned path (held back by others, walls)
            r, c = cell_kernel(frame, h, w, x, y)
            ensure(fields, i, plan, wa, gx, gy, r * w + c)
            d = field[i, r * w + c]
            if d < closest[i] - 0.2:
                closest[i], stalled[i] = d, 0
        given_up = since[i] >= params[GOAL_STEPS] or stalled[i] >= params[STUCK] * 3
        if cell >= 0 and given_up:
            cover_cell(covered[i], ruled_out[i], counts, cell)  # out of time, or no way on
        # The cells left to search: uncovered, and (with bounds) the fewest bounds rule out.
        if counts[2] < 0:
            count_left(covered[i], ruled_out[i], counts)
        n_left = counts[1] if use_bounds else counts[2]
        if n_left == 0 and sight and look_again(covered[i], exposure[i],
                                                 params[SIGHT_NEEDED]):
            count_left(covered[i], ruled_out[i], counts)
            n_left = counts[1] if use_bounds else counts[2]
        wide = climb and has_evidence[i] and \
            float(n_left) * (cover_frame[2] * cover_frame[2]) > params[CLIMB_AREA]
        reached = hypot(gx - x, gy - y) < params[REACH]
        if climbing[i]:  # a step up the slope: the next when reached, or after its time
            renew = reached or given_up or not wide or since[i] >= params[CLIMB_STEPS]
        else:
            # A goal no longer left to search (covered, or ruled out by a bound heard since it
            # was chosen) is chosen again. (A covering robot turns to climbing at its next
            # goal, not mid-way.)
            renew = cell < 0 or given_up or reached or \
                not is_left(covered[i], ruled_out[i], counts[0], use_bounds, cell)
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
                    slot[0], slot[1], slot[2], slot[3] = qx, qy, log(v), step
                    sample_next[i] += 1
                    if slot[2] > gas_best[i, 0]:  # the strongest reading known
                        gas_best[i, 0], gas_best[i, 1], gas_best[i, 2] = slot[2], qx, qy
        climbed = False
        if renew and wide:
            near_sink = False
            for k in range(SINKS):
                if hypot(sinks[i, k, 0] - x, sinks[i, k, 1] - y) < params[SINK_RADIUS]:
                    near_sink = True
            found, ux, uy = (False, 0.0, 0.0) if near_sink else slope_of(samples[i], step)
            if found:  # straight up the gas's slope, where the roadways allow it
                tx, ty = x + climb_step * ux, y + climb_step * uy
                r, c = cell_kernel(frame, h, w, tx, ty)
                reach = 1.5 * climb_step + 1.0
                hr, hc = cell_kernel(frame, h, w, x, y)
                if grid[r, c] and field_within(plan, wa, tx, ty, hr * w + hc, reach):
                    goal[i, 0], goal[i, 1], climbed = tx, ty, True
                    set_field(fields, i, plan, wa, tx, ty, reach)
                else:  # the slope leads into rock here: climb no more round this place
                    sinks[i, sink_next[i] % SINKS] = position[i]
                    sink_next[i] += 1
        climbing[i] = climbed or (climbing[i] and not renew)
        if renew and not climbed:
            # The evidence that pulls the goals: the fusion's best, or the strongest gas reading.
            ex, ey, has_ev = evidence[i, 0], evidence[i, 1], has_evidence[i]
            by_gain = params[GAIN_OVERHEAD] > 0
            if params[EVIDENCE_GAS] != 0.0 and gas_best[i, 0] > -math.inf:
                ex, ey, has_ev = gas_best[i, 1], gas_best[i, 2], True
                by_gain = by_gain and params[NEAREST_ON_GAS] == 0.0
            rid = robot_ids[i]
            own = 0 <= rid < others.shape[1]
            mates = np.empty((others.shape[1] - (1 if own else 0), 2))
            m = 0
            for k in range(others.shape[1]):
                if not (own and k == rid):
                    mates[m] = others[i, k]
                    m += 1
            gx, gy, road = math.nan, math.nan, math.inf
            if n_left > 0 and by_gain:
                gx, gy, road = choose_by_gain(
                    grid, moves, frame, centres, planned_cell, cover_start, cover_of,
                    covered[i], ruled_out[i], counts[0], use_bounds, exposure[i], x, y, mates,
                    ex, ey, has_ev, params[EVIDENCE], params[GOAL_DISTANCE],
                    params[GAIN_OVERHEAD], params[GAIN_HORIZON], wa, wb)
            if n_left == 0:
                goal[i, 0], goal[i, 1], road = x, y, 0.0
            elif math.isfinite(gx):
                goal[i, 0], goal[i, 1] = gx, gy
            else:
                goal[i, 0], goal[i, 1], road = choose(
                    grid, moves, parts, frame, centres, lookup, shape, cover_frame, planned_cell,
                    cover_start, cover_of, covered[i], ruled_out[i], counts[0], use_bounds, x, y,
                    mates, ex, ey, has_ev, params[EVIDENCE], params[GOAL_DISTANCE],
                    wa, wb)
            if not math.isfinite(road):  # at least the straight way: more when the robot reads it
                road = hypot(goal[i, 0] - x, goal[i, 1] - y)
            set_field(fields, i, plan, wa, goal[i, 0], goal[i, 1], road + FIELD_MARGIN)
        if renew:
            since[i] = 0
            closest[i], stalled[i] = math.inf, 0
            chosen[i] += 1
            goal_cell[i] = nearest_centre(centres, lookup, shape, cover_frame, goal[i, 0],
                                           goal[i, 1], covered[i], ruled_out[i], 0, False, True) \
                if math.isfinite(goal[i, 0]) and math.isfinite(goal[i, 1]) else -1
        gx, gy = goal[i, 0], goal[i, 1]
        ensure_around(fields, i, plan, wa, gx, gy, x, y)
        out[i, 0], out[i, 1] = waypoint_kernel(grid, frame, field[i].reshape(h, w), x, y, gx,
                                               gy, params[LOOKAHEAD])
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
