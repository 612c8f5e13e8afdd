"""Algorithm 2 for all robots at once: PSO or spiral, APF, local-minimum escape, control.

One call of :func:`motion_step` is one control step of every robot's controller. The
``controller`` node calls it with one robot, the batch engine with all of them: there is no
other implementation. Modes per robot:

* ``PSO``: extended PSO (Eq. 7) picks the expected position; the sensor-based APF (Eq. 19)
  steers towards it around obstacles.
* spiral: a robot in the blind area (nothing sensed, no beacon heard; section 3.2.1)
  follows an expanding Archimedean spiral from where it became blind, APF still active.
* ``ESCAPE``: stuck in a local minimum of the field (no progress towards the attractor over a
  window, or a vanishing resultant while attracted): wall following (the default; Bug2-like,
  it leaves the wall once nearer the goal than where it met it and the way is clear) or a
  random walk, for at most ``escape_steps``.
* goal: drive to a fixed goal (Figs. 12 and 13); the expected position is one step
  towards it at v_max.
"""

from __future__ import annotations

import functools
import math
from typing import TypeAlias, cast

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray
from swarm_fusion import ieee_arrays
from swarm_fusion.ieee_arrays import atan2_into
from swarm_fusion.ieee_math import cos, hypot, sin

from swarm_pso_apf.apf import attraction_one, repulsion_one, scan_to_sensors
from swarm_pso_apf.compiled import parallel_for, twins
from swarm_pso_apf.control import finite_or_zero, steer_one
from swarm_pso_apf.geometry import SENSOR_ANGLES, wrap_one
from swarm_pso_apf.keyed_random import Stream, key_array, key_of, unit_of
from swarm_pso_apf.motion_state import (
    ESCAPE,
    NO_GOAL,
    PSO,
    SEARCH_MODES,
    STATE_FIELDS,
    Body,
    MotionParams,
    MotionState,
    StepResult,
    initial_state,
)
from swarm_pso_apf.pso import PsoParams, decay_one, pso_iteration_one

__all__ = ['ESCAPE', 'PSO', 'STATE_FIELDS', 'Body', 'MotionParams', 'MotionState', 'StepResult',
           'free_ahead_one', 'initial_state', 'motion_step', 'step_kernel', 'step_settings',
           'warm_up']


STREAM_PSO, STREAM_ESCAPE = np.uint64(Stream.PSO), np.uint64(Stream.ESCAPE)

_U0, _U1, _U2 = np.uint64(0), np.uint64(1), np.uint64(2)  # draw indices (unsigned, as keys)

_SIN, _COS = ieee_arrays.sin(SENSOR_ANGLES), ieee_arrays.cos(SENSOR_ANGLES)

_HALF_PI_COS, _HALF_PI_SIN = cos(math.pi / 2), sin(math.pi / 2)

_F: TypeAlias = NDArray[np.float64]

_I: TypeAlias = NDArray[np.int64]

_B: TypeAlias = NDArray[np.bool_]

@njit(cache=True)
def _unit_one(x: float, y: float) -> tuple[float, float]:
    return _unit_of_length(x, y, hypot(x, y))

@njit(cache=True)
def _unit_of_length(x: float, y: float, length: float) -> tuple[float, float]:
    """:func:`_unit_one` of (x, y) whose hypot, ``length``, is known."""
    n = max(length, 1e-12)
    return x / n, y / n

@njit(cache=True)
def _rotate_one(x: float, y: float, c: float, s: float) -> tuple[float, float]:
    return c * x - s * y, s * x + c * y

@njit(cache=True)
def free_ahead_one(ranges: NDArray[np.float64], radius: float, margin: float) -> float:
    """How far a disc of ``radius`` can drive straight ahead before touching a ray's return (m).

    A return at range d on a sensor at angle a lies in the disc's path when |d sin a| is below
    radius + margin; the disc then touches it after d cos a - radius, less the margin.
    """
    gap = math.inf
    for j in range(len(ranges)):
        d = ranges[j]
        if math.isfinite(d) and _COS[j] > 0 and abs(d * _SIN[j]) < radius + margin:
            gap = min(gap, d * _COS[j] - radius - margin)
    return max(gap, 0.0)

@njit(cache=True)
def _ray_clear_one(ranges: NDArray[np.float64], heading: float, bearing: float,
                   distance: float) -> bool:
    """True where the three rays nearest ``bearing`` see nothing nearer than ``distance``."""
    rel = np.empty(len(ranges))
    for j in range(len(ranges)):
        rel[j] = abs(wrap_one(bearing - heading - SENSOR_ANGLES[j]))
    limit = min(distance, 1e9)
    for _ in range(3):  # the three nearest, the lower index first among equals
        best = 0
        for j in range(1, len(ranges)):
            if rel[j] < rel[best]:
                best = j
        seen = ranges[best]
        if not (math.isnan(seen) or seen > limit):
            return False
        rel[best] = math.inf
    return True

def _plan(velocity: _F, inertia: _F, target: _F, since: _I, last_best: _F, mode: _I,
                 escape_left: _I, escape_side: _F, escape_heading: _F, hit_distance: _F,
                 window_start: _F, window_count: _I, spiral_centre: _F, spiral_angle: _F,
                 was_blind: _B, generations: _I, pose_in: _F, ranges_in: _F, personal_best: _F,
                 neighbourhood_best: _F, blind: _B, goal: _F, has_goal: bool, v_max: _F,
                 seed: NDArray[np.uint64], robot_ids: NDArray[np.uint64], step: np.uint64,
                 params: _F,
                 search: int, use_apf: bool, wall_follow: bool
                 ) -> tuple[_F, _F, _B, _F, _F, _F, _F, _F]:
    """Steps 1-3 of :func:`motion_step` (targets, Eq. 19, local minima and the escape's
    direction) for every robot; the new state in place of copies of the old, and the desired
    velocities, and the pose and ranges as read. ``params`` holds the scalar parameters (see
    :func:`_params`)."""
    (dt, sensor_range, attraction_gain, repulsion_gain, stuck_window, stuck_progress,
     min_force, escape_steps, follow_distance, spiral_spacing, reach, iteration_steps,
     c1, c2, gain, max_step, min_step, inertia_decay, inertia_floor) = params
    n = len(pose_in)
    pose, ranges = np.empty_like(pose_in), np.empty_like(ranges_in)
    desired = np.empty((n, 2))
    aim_xy, off_x, off_y = np.empty((n, 2)), np.empty(n), np.empty(n)
    repel = np.zeros((n, 2))
    to_attr = np.empty(n)
    obstacle = np.zeros(n, dtype=np.bool_)
    for i in prange(n):
        for c in range(3):  # a pose that is not finite counts as 0, a NaN range as none
            pose[i, c] = pose_in[i, c] if math.isfinite(pose_in[i, c]) else 0.0
        for j in range(ranges_in.shape[1]):
            ranges[i, j] = math.inf if math.isnan(ranges_in[i, j]) else ranges_in[i, j]
        x, y, heading = pose[i, 0], pose[i, 1], pose[i, 2]
        r = ranges[i]
        # 1. The temporary target x' (section 4.4).
        gap = math.nan  # the distance to x' while it stays where it was (else found below)
        if not has_goal:
            is_blind = blind[i] and search != 1  # the random walk ignores the signals
            if is_blind and not was_blind[i]:
                spiral_centre[i, 0], spiral_centre[i, 1], spiral_angle[i] = x, y, 0.0
            angle = spiral_angle[i]
            px = py = 0.0  # the spiral's point: a blind robot's target
            if is_blind:
                radius = spiral_spacing * angle / (2.0 * math.pi)
                px = spiral_centre[i, 0] + radius * cos(angle)
                py = spiral_centre[i, 1] + radius * sin(angle)
                # Advance along the spiral at about v_max, but wait for a robot the walls
                # hold back.
                if hypot(px - x, py - y) < 1.0:
                    angle = angle + v_max[i] * dt / max(radius, 0.5 * spiral_spacing)
                    radius = spiral_spacing * angle / (2.0 * math.pi)
                    px = spiral_centre[i, 0] + radius * cos(angle)
                    py = spiral_centre[i, 1] + radius * sin(angle)
            spiral_angle[i] = angle
            was_blind[i] = is_blind
            gap = hypot(target[i, 0] - x, target[i, 1] - y)
            reached = gap < reach
            changed = (math.isnan(last_best[i, 0]) or math.isnan(last_best[i, 1])
                       or abs(neighbourhood_best[i, 0] - last_best[i, 0]) > 1e-9
                       or abs(neighbourhood_best[i, 1] - last_best[i, 1]) > 1e-9)
            iterate = not is_blind and mode[i] != ESCAPE and (
                reached or changed or since[i] >= iteration_steps)
            if iterate:
                key = key_of(seed[i % len(seed)], robot_ids[i], step, STREAM_PSO)
                r1, r2, r3 = unit_of(key, _U0), unit_of(key, _U1), unit_of(key, _U2)
                if search == 1:
                    heading_r = 2.0 * math.pi * r1
                    vx, vy = max_step * cos(heading_r), max_step * sin(heading_r)
                    tx, ty = x + vx, y + vy
                else:
                    vx, vy, tx, ty = pso_iteration_one(
                        velocity[i, 0], velocity[i, 1], x, y, personal_best[i, 0],
                        personal_best[i, 1], neighbourhood_best[i, 0],
                        neighbourhood_best[i, 1], inertia[i], r1, r2, r3, c1, c2, gain,
                        max_step, min_step)
                velocity[i, 0], velocity[i, 1] = vx, vy
                target[i, 0], target[i, 1] = tx, ty
                inertia[i] = decay_one(inertia[i], inertia_decay, inertia_floor)
                last_best[i, 0] = neighbourhood_best[i, 0]
                last_best[i, 1] = neighbourhood_best[i, 1]
                generations[i] += 1
            if is_blind:
                velocity[i, 0] = velocity[i, 1] = 0.0
                target[i, 0], target[i, 1] = px, py
            since[i] = 0 if iterate or is_blind else since[i] + 1
            if iterate or is_blind:
                gap = math.nan
        else:
            target[i, 0], target[i, 1] = goal[i, 0], goal[i, 1]
        # This control step's expected position: one step of at most v_max dt towards x'.
        gx, gy = target[i, 0] - x, target[i, 1] - y
        if math.isnan(gap):  # x' moved (or the distance to it is NaN: the same NaN again)
            gap = hypot(gx, gy)
        reach_now = min(gap, v_max[i] * dt)
        ux, uy = _unit_of_length(gx, gy, gap)
        ex, ey = x + ux * reach_now, y + uy * reach_now
        # 2. Eq. 19: attraction to the expected position plus the rays' repulsion.
        ax, ay = attraction_one(ex, ey, x, y, attraction_gain, dt)
        if use_apf:
            repel[i, 0], repel[i, 1] = repulsion_one(r, heading, sensor_range, repulsion_gain)
        fx, fy = ax + repel[i, 0], ay + repel[i, 1]
        # 3. Local minima: judge progress towards the attractor over a window.
        to_attr[i] = gap
        attracted = hypot(ax, ay) > min_force
        count = window_count[i] + 1
        if window_count[i] == 0:
            window_start[i] = to_attr[i]
        window_over = count >= stuck_window
        no_progress = window_over and window_start[i] - to_attr[i] < stuck_progress \
            and to_attr[i] > 1.5
        vanishing = attracted and hypot(fx, fy) < min_force
        # A local minimum of the field needs an obstacle in sight: in the open nothing is
        # stuck. Exploring along planned paths there is no local minimum to escape: the path
        # goes round the walls.
        for j in range(len(r)):
            if math.isfinite(r[j]):
                obstacle[i] = True
        planned = search >= 2 and has_goal  # explore's or a plug-in's planned way
        stuck = mode[i] != ESCAPE and use_apf and obstacle[i] and (no_progress or vanishing) \
            and not planned
        window_count[i] = 0 if window_over else count
        rx, ry = _unit_one(repel[i, 0], repel[i, 1])
        if stuck:
            mode[i] = ESCAPE
            escape_left[i] = escape_steps
            hit_distance[i] = to_attr[i]
            wx, wy = _unit_one(ax, ay)
            lx, ly = _rotate_one(rx, ry, _HALF_PI_COS, _HALF_PI_SIN)
            escape_side[i] = 1.0 if lx * wx + ly * wy >= 0 else -1.0
            escape_heading[i] = -math.pi + 2 * math.pi * unit_of(
                key_of(seed[i % len(seed)], robot_ids[i], step, STREAM_ESCAPE), _U0)
        desired[i, 0], desired[i, 1] = fx, fy
        if mode[i] == ESCAPE:
            side = escape_side[i]
            if wall_follow:
                near = math.inf
                for j in range(len(r)):
                    if math.isfinite(r[j]):
                        near = min(near, r[j])
                turn = side * math.pi / 2
                if math.isfinite(near):
                    tx, ty = _rotate_one(rx, ry, cos(turn), sin(turn))
                    keep = (follow_distance - near) * 2.0
                    dx, dy = _unit_one(tx + keep * rx, ty + keep * ry)
                else:
                    turn = side * math.pi / 3
                    dx, dy = _rotate_one(cos(heading), sin(heading), cos(turn),
                                         sin(turn))
                desired[i, 0] = dx * v_max[i] + repel[i, 0]
                desired[i, 1] = dy * v_max[i] + repel[i, 1]
            else:
                walk = escape_heading[i]
                desired[i, 0] = cos(walk) * v_max[i] + repel[i, 0]
                desired[i, 1] = sin(walk) * v_max[i] + repel[i, 1]
            escape_left[i] -= 1
        # The arguments of the two atan2 (in one pass, after this loop): the desired velocity
        # (:func:`swarm_pso_apf.control.aim_of`'s arguments) and the
        # attractor's offset (the escapes' bearing).
        aim_xy[i, 0], aim_xy[i, 1] = finite_or_zero(desired[i, 0], desired[i, 1])
        off_x[i], off_y[i] = target[i, 0] - x, target[i, 1] - y
    return desired, to_attr, obstacle, pose, ranges, aim_xy, off_x, off_y

#: :func:`_plan` on one core and on all (:mod:`swarm_pso_apf.compiled`).
_plan_kernel, _plan_parallel = twins(_plan)

@njit(cache=True)
def _finish_kernel(mode: _I, escape_left: _I, hit_distance: _F, window_count: _I, pose: _F,
                   ranges: _F, desired: _F, aim: _F, bearing: _F, to_attr: _F, obstacle: _B,
                   v_max: _F, omega_max: _F, radius: _F, dt: float, escape_steps: int,
                   escape_detour: float, margin: float, brake_time: float, use_apf: bool
                   ) -> tuple[_F, _F]:
    """The end of the escapes (Bug2) and step 4 of :func:`motion_step`: (v, omega)."""
    n = len(pose)
    v, omega = np.empty(n), np.empty(n)
    for i in range(n):
        heading = pose[i, 2]
        if mode[i] == ESCAPE:
            # Leave the escape: out of time, nothing in sight any more, nearer the attractor
            # than where the escape began with the way clear (Bug2), or led astray (another
            # robot followed as if it were a wall): farther than that by more than the detour.
            left, hit, d = escape_left[i], hit_distance[i], to_attr[i]
            if left <= 0 or not obstacle[i] or d > hit + escape_detour or (
                    escape_steps - left > 10 and d < hit - 0.3
                    and _ray_clear_one(ranges[i], heading, bearing[i], d)):
                mode[i] = PSO
                window_count[i] = 0
        # 4. Eq. 3, 4, 8, 9, and no faster than the robot can stop before what it sees ahead
        #    (the governor belongs to the collision avoidance: no-apf drives blind).
        v[i], omega[i] = steer_one(desired[i, 0], desired[i, 1], aim[i], heading, v_max[i],
                                   omega_max[i], dt)
        if use_apf:
            v[i] = min(v[i], free_ahead_one(ranges[i], radius[i], margin) / brake_time)
    return v, omega

@njit(cache=True)
def step_kernel(velocity: _F, inertia: _F, target: _F, since: _I, last_best: _F, mode: _I,
                 escape_left: _I, escape_side: _F, escape_heading: _F, hit_distance: _F,
                 window_start: _F, window_count: _I, spiral_centre: _F, spiral_angle: _F,
                 was_blind: _B, generations: _I, pose_in: _F, ranges_in: _F, personal_best: _F,
                 neighbourhood_best: _F, blind: _B, goal: _F, has_goal: bool, v_max: _F,
                 omega_max: _F, radius: _F, seed: NDArray[np.uint64],
                 robot_ids: NDArray[np.uint64],
                 step: np.uint64, params: _F, search: int, use_apf: bool, wall_follow: bool,
                 escape_steps: int, escape_detour: float, margin: float, brake_time: float,
                 parallel: bool) -> tuple[_F, _F]:
    """:func:`motion_step` whole, the state updated in place: :func:`_plan`, the two atan2:
    the escapes' bearing to the
    attractor and the direction of the desired velocity (Eq. 3), then
    :func:`_finish_kernel`."""
    if parallel:
        desired, to_attr, obstacle, pose, ranges, aim_xy, off_x, off_y = _plan_parallel(
            velocity, inertia, target, since, last_best, mode, escape_left, escape_side,
            escape_heading, hit_distance, window_start, window_count, spiral_centre,
            spiral_angle, was_blind, generations, pose_in, ranges_in, personal_best,
            neighbourhood_best, blind, goal, has_goal, v_max, seed, robot_ids, step, params,
            search, use_apf, wall_follow)
    else:
        desired, to_attr, obstacle, pose, ranges, aim_xy, off_x, off_y = _plan_kernel(
            velocity, inertia, target, since, last_best, mode, escape_left, escape_side,
            escape_heading, hit_distance, window_start, window_count, spiral_centre,
            spiral_angle, was_blind, generations, pose_in, ranges_in, personal_best,
            neighbourhood_best, blind, goal, has_goal, v_max, seed, robot_ids, step, params,
            search, use_apf, wall_follow)
    n = len(pose)
    bearing, aim = np.empty(n), np.empty(n)
    atan2_into(off_y, off_x, bearing)
    atan2_into(np.ascontiguousarray(aim_xy[:, 1]), np.ascontiguousarray(aim_xy[:, 0]), aim)
    dt = params[_DT]
    return _finish_kernel(mode, escape_left, hit_distance, window_count, pose, ranges, desired,
                          aim, bearing, to_attr, obstacle, v_max, omega_max, radius, dt,
                          escape_steps, escape_detour, margin, brake_time, use_apf)

def _seed_keys(seed: int | NDArray[np.int64] | NDArray[np.uint64]) -> NDArray[np.uint64]:
    """One seed, or one per robot (runs stepped together), as the kernel takes them: the
    int64 bits as uint64 (a uint64 array is taken as it is: the keys already)."""
    if type(seed) is np.ndarray and seed.dtype == np.uint64:
        return cast('NDArray[np.uint64]', seed)
    if np.ndim(seed) == 0:
        return key_array(int(seed))
    return np.ascontiguousarray(np.asarray(seed, dtype=np.int64).reshape(-1)).view(np.uint64)

def _u64(value: int) -> np.uint64:
    """A key part as the keyed draws take it (an int64 seen as its 64 bits)."""
    return np.uint64(int(value) & 0xFFFFFFFFFFFFFFFF)

@functools.lru_cache(maxsize=64)
def step_settings(pso: PsoParams, m: MotionParams
                  ) -> tuple[NDArray[np.float64], int, bool, bool, int, float, float, float]:
    """The parameters of :func:`step_kernel` after ``step``: (params, search, use_apf,
    wall_follow, escape_steps, escape_detour, margin, brake_time)."""
    return (_params(pso, m), SEARCH_MODES[m.search], m.use_apf, m.escape == 'wall_follow',
            m.escape_steps, m.escape_detour, m.margin, m.brake_time)

#: The place of dt in :func:`_params`' array (the first).
_DT = 0


def _params(pso: PsoParams, m: MotionParams) -> NDArray[np.float64]:
    return np.array([m.dt, m.sensor_range, m.attraction_gain, m.repulsion_gain, m.stuck_window,
                     m.stuck_progress, m.min_force, m.escape_steps, m.follow_distance,
                     m.spiral_spacing, pso.reach, pso.iteration_steps, pso.c1, pso.c2,
                     pso.gain, pso.max_step, pso.min_step, pso.inertia_decay,
                     pso.inertia_floor], dtype=np.float64)

def motion_step(state: MotionState, pose: NDArray[np.float64], ranges: NDArray[np.float64],
                personal_best: NDArray[np.float64], neighbourhood_best: NDArray[np.float64],
                blind: NDArray[np.bool_], pso: PsoParams, m: MotionParams, body: Body,
                seed: int | NDArray[np.int64] | NDArray[np.uint64],
                robot_ids: NDArray[np.int64], step: int,
                goal: NDArray[np.float64] | None = None, in_place: bool = False) -> StepResult:
    """One control step of Algorithm 2 for every robot.

    Args:
        state: controller memory from the previous step.
        pose: (N, 3) the robots' own pose estimates (odometry) (m, m, rad).
        ranges: (N, 16) proximity readings (m), +inf for no return.
        personal_best, neighbourhood_best: (N, 2) from the fusion (m).
        blind: (N,) nothing sensed and no beacon heard (spiral search).
        body: (N,) each robot's radius and limits.
        seed, robot_ids, step: the key of the PSO's and the random walk's draws (``seed``:
            one, or one per robot for runs stepped together).
        goal: (N, 2) fixed goals instead of PSO (Figs. 12, 13), or None.
        in_place: update ``state``'s arrays instead of copies (a driver that keeps no old
            state, such as the batch engine; the same numbers either way).
    """
    new = state if in_place else MotionState(*[getattr(state, name).copy()
                                               for name in STATE_FIELDS])
    has_goal = goal is not None
    v, omega = step_kernel(
        new.velocity, new.inertia, new.target, new.since, new.last_best, new.mode,
        new.escape_left, new.escape_side, new.escape_heading, new.hit_distance,
        new.window_start, new.window_count, new.spiral_centre, new.spiral_angle,
        new.was_blind, new.generations, np.ascontiguousarray(pose, dtype=np.float64),
        np.ascontiguousarray(ranges, dtype=np.float64),
        np.ascontiguousarray(personal_best, dtype=np.float64),
        np.ascontiguousarray(neighbourhood_best, dtype=np.float64),
        np.ascontiguousarray(blind, dtype=np.bool_),
        np.ascontiguousarray(goal, dtype=np.float64) if has_goal else NO_GOAL, has_goal,
        body.v_max, body.omega_max, body.radius, _seed_keys(seed),
        np.ascontiguousarray(robot_ids, dtype=np.int64).view(np.uint64), _u64(step),
        *step_settings(pso, m), parallel_for(len(pose)))
    return StepResult(v, omega, new.target.copy(), new)

def warm_up() -> None:
    """Load the controller's compiled kernels (from numba's cache, or compile them): a node
    calls this before it announces itself, so that its first step does not pay for it (a
    process that loads them on its first step can miss a lockstep world's timeout)."""
    pose = np.zeros((1, 3))
    pso = PsoParams()
    motion_step(initial_state(pose, pso), pose, np.full((1, 16), np.inf), pose[:, :2],
                pose[:, :2], np.zeros(1, dtype=bool), pso, MotionParams(),
                Body.one(0.3, 1.0, 2.0), 0, np.zeros(1, dtype=np.int64), 0)
    scan_to_sensors(-7 * np.pi / 8, np.pi / 8, np.full(16, np.inf), 0.0, 1.0)  # its scans
