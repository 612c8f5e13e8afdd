"""The robots' side of one lockstep step, for every robot at once, compiled: what each robot's
localiser, fusion and controller nodes do with the step's observation, in the graph's order.

Both loops of the batch engine take the robots' step here: the compiled step
(:func:`swarm_sim.batch.engine.lockstep_kernel`, the world's parts compiled too) and the step
taken part by part (the world's :meth:`~swarm_sim.sim.world.World.observe`, ``transmit`` and
``advance``, each part timed). Three parts, each one phase of a timed step:

* :func:`robots_sense` (phase ``fusion``): the observation as the messages carry it, the
  localiser's pose (robust-fusion), the fusion's sense;
* :func:`robots_hear` (phase ``radio``): the election of the beacons heard, the beacons sent;
* :func:`robots_move` (phase ``pso_apf``): the exploration's goals (robust-fusion) and the
  controller's command.

The arguments are the engine's bundles (:class:`swarm_sim.batch.engine.Robots`): ``memory``
the fusion's arrays and ``state`` the controller's (updated in place), ``explorer`` the
exploration's map, state and parameters and the localiser's
(:meth:`swarm_sim.batch.explorer.Explorer.kernel_args`), ``payload`` the beacons in flight
(personal best, its fusion, the sender's position, range bound and gas reading).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.fusion import blind_kernel, hear_kernel, must_sense, sense_kernel
from swarm_pso_apf.explore import explore_kernel
from swarm_pso_apf.explore_map import FREE_RANGE
from swarm_pso_apf.geometry import through_quaternion_kernel
from swarm_pso_apf.localise import track_kernel
from swarm_pso_apf.motion import step_kernel

__all__ = ['robots_hear', 'robots_move', 'robots_sense', 'transported']


@njit(cache=True)
def transported(odometry: NDArray[np.float64], ranges: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The odometry (N, 3) and ranges (N, 16) of an observation as the robots' nodes receive
    them, so that batch and graph runs agree exactly: the headings through the Odometry
    quaternion, the ranges through LaserScan's float32 (IEEE rounding, as numpy's astype)."""
    odom = odometry.copy()
    odom[:, 2] = through_quaternion_kernel(np.ascontiguousarray(odometry[:, 2]))
    out = np.empty_like(ranges)
    for i in range(ranges.shape[0]):
        for j in range(ranges.shape[1]):
            out[i, j] = np.float64(np.float32(ranges[i, j]))
    return odom, out


@njit(cache=True)
def robots_sense(  # type: ignore[no-untyped-def]
        odometry, ranges, readings, fresh, alive, sensed_before, memory, sensing, exploring,
        explorer):
    """The observation as the nodes receive it, each robot's pose (with robust-fusion's
    localiser: the odometry corrected on the map, its heading through the quaternion) and
    the fusion's sense when a step needs it (:func:`~swarm_fusion.fusion.must_sense`):
    (pose, ranges, whether any robot sensed, who sends a beacon)."""
    pose, ranges = transported(odometry, ranges)
    (_free, _masks, _grid_of, _frame, _centres, _lookup, _shape, _cover_frame, _planned,
     _part, _cover_start, _cover_of, _search_a, _search_b, _covered, _goal, _since, _others,
     _field, _chosen, _closest, _stalled, _ruled_out, _climbing, _samples, _sample_next,
     _sinks, _sink_next, _goal_cell, _field_limit, _field_source, _field_box, _least,
     _n_least, _n_uncovered, _exposure, _seen_step, _gas_best, _params, estimate,
     last_odometry, sdf, wall_frame, localising) = explorer
    if exploring and localising:  # the localiser node's pose
        estimate[:] = track_kernel(estimate, last_odometry, pose, ranges, sdf, wall_frame,
                                   _params[FREE_RANGE])
        last_odometry[:] = pose
        pose = estimate.copy()
        pose[:, 2] = through_quaternion_kernel(np.ascontiguousarray(estimate[:, 2]))
    sensed = False
    for i in range(len(fresh)):
        sensed = sensed or fresh[i]
    if not must_sense(sensed, sensed_before):
        return pose, ranges, sensed, np.zeros(len(fresh), dtype=np.bool_)
    code, normalised, fusion, position, pb, pbf, _nb_pos, nb_fusion, _nb_id, bound, gas = memory
    (thresholds, weights, used, all_used, best_decay, broadcast_always, tag_power_d0,
     tag_loss_rate, rf_margin, call_energy, call_exponent, call_margin) = sensing
    (new_code, new_normalised, new_fusion, new_position, new_pb, new_pbf, new_nb_fusion,
     new_bound, new_gas, sends) = sense_kernel(
        code, normalised, fusion, position, pb, pbf, nb_fusion, readings, pose, fresh,
        thresholds, weights, used, all_used, best_decay, broadcast_always, tag_power_d0,
        tag_loss_rate, rf_margin, call_energy, call_exponent, call_margin)
    # (The memory's arrays are the engine's own: the new values are written into them.)
    code[:], normalised[:], fusion[:], position[:] = (new_code, new_normalised, new_fusion,
                                                      new_position)
    pb[:], pbf[:], nb_fusion[:], bound[:], gas[:] = (new_pb, new_pbf, new_nb_fusion,
                                                     new_bound, new_gas)
    return pose, ranges, sensed, sends & alive


@njit(cache=True)
def robots_hear(  # type: ignore[no-untyped-def]
        heard, sensed, broadcast, air_sender, payload, ids, memory):
    """Each robot's election of the beacons it heard (``heard``: (receiver, beacon) pairs of
    the beacons in flight, sent by ``air_sender`` with ``payload``); with nothing heard and
    nothing sensed nothing can change it, and it is skipped. Then the beacons it sends:
    (senders, their payload)."""
    _code, _normalised, _fusion, position, pb, pbf, nb_pos, nb_fusion, nb_id, bound, gas = \
        memory
    air_best, air_fusion, _air_position, _air_bound, _air_gas = payload
    if sensed or len(heard):
        beacon = np.ascontiguousarray(heard[:, 1])
        elected_pos, elected_fusion, elected_id = hear_kernel(
            pb, pbf, nb_pos, nb_fusion, nb_id, ids, np.ascontiguousarray(heard[:, 0]),
            air_best[beacon], air_fusion[beacon], ids[air_sender[beacon]])
        nb_pos[:], nb_fusion[:], nb_id[:] = elected_pos, elected_fusion, elected_id
    senders = np.flatnonzero(broadcast).astype(np.int64)
    return senders, (pb[senders], pbf[senders], position[senders], bound[senders],
                     gas[senders])


@njit(cache=True)
def robots_move(  # type: ignore[no-untyped-def]
        pose, ranges, heard, air_sender, payload, ids, memory, state, control, body,
        parallel, exploring, explorer, seed_keys, robot_keys, step, external):
    """The exploration's goals (robust-fusion, from the beacons heard), or a plug-in
    strategy's (``external``, (N, 2); (0, 2) for none), and each robot's command (v, omega)
    from the controller, its ``state`` updated in place."""
    _code, _normalised, _fusion, position, pb, pbf, nb_pos, nb_fusion, nb_id, bound, gas = \
        memory
    _air_best, _air_fusion, air_position, air_bound, air_gas = payload
    (free, move_masks, grid_of, frame, centres, lookup, shape, cover_frame, planned_cell, part,
     cover_start, cover_of, search_a, search_b, covered, goal, since_goal, others, field,
     chosen, closest, stalled, ruled_out, climbing, samples, sample_next, sinks, sink_next,
     goal_cell, field_limit, field_source, field_box, least, n_least, n_uncovered, exposure,
     seen_step, gas_best, explore_params, _estimate, _last_odometry, _sdf, _wall_frame,
     _localising) = explorer
    if exploring:
        beacon = np.ascontiguousarray(heard[:, 1])
        goals = explore_kernel(
            free, move_masks, grid_of, frame, centres, lookup, shape, cover_frame, planned_cell,
            part, cover_start, cover_of, search_a, search_b, covered, goal, since_goal, others,
            field, chosen, closest, stalled, ruled_out, climbing, samples, sample_next, sinks,
            sink_next, goal_cell, field_limit, field_source, field_box, least, n_least,
            n_uncovered, exposure, seen_step, gas_best, np.ascontiguousarray(pose[:, :2]), ids,
            np.ascontiguousarray(heard[:, 0]).astype(np.int64), ids[air_sender[beacon]],
            air_position[beacon], nb_pos, nb_fusion > 0, position, bound, air_bound[beacon],
            True, np.int64(step), gas, air_gas[beacon], explore_params)
        has_goal = True
    else:
        goals = external
        has_goal = len(external) > 0
    (velocity, inertia, pso_target, since, last_best, mode, escape_left, escape_side,
     escape_heading, hit_distance, window_start, window_count, spiral_centre, spiral_angle,
     was_blind, generations) = state  # MotionState, in STATE_FIELDS' order
    radius, v_max, omega_max = body
    (params, search, use_apf, wall_follow, escape_steps, escape_detour, margin,
     brake_time) = control
    return step_kernel(
        velocity, inertia, pso_target, since, last_best, mode, escape_left, escape_side,
        escape_heading, hit_distance, window_start, window_count, spiral_centre, spiral_angle,
        was_blind, generations, pose, ranges, pb, nb_pos, blind_kernel(pbf, nb_id), goals,
        has_goal, v_max, omega_max, radius, seed_keys, robot_keys, step, params, search,
        use_apf, wall_follow, escape_steps, escape_detour, margin, brake_time, parallel)
