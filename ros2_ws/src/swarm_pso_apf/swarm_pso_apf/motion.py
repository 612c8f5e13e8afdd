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
from dataclasses import dataclass, fields
from typing import TypeAlias, cast

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray
from swarm_fusion.numpy_math import arctan2_into

from swarm_pso_apf.apf import attraction_one, repulsion_one, scan_to_sensors
from swarm_pso_apf.compiled import parallel_for, twins
from swarm_pso_apf.control import finite_or_zero, steer_one
from swarm_pso_apf.errors import MotionError
from swarm_pso_apf.geometry import SENSOR_ANGLES, wrap_one
from swarm_pso_apf.keyed_random import Stream, key_array, key_of, unit_of
from swarm_pso_apf.pso import PsoParams, decay_one, pso_iteration_one

__all__ = ['ESCAPE', 'PSO', 'STATE_FIELDS', 'Body', 'MotionParams', 'MotionState', 'StepResult',
           'free_ahead_one', 'initial_state', 'motion_step', 'step_kernel', 'step_settings',
           'warm_up']

PSO, ESCAPE = 0, 1
STREAM_PSO, STREAM_ESCAPE = np.uint64(Stream.PSO), np.uint64(Stream.ESCAPE)
_U0, _U1, _U2 = np.uint64(0), np.uint64(1), np.uint64(2)  # draw indices (unsigned, as keys)


@dataclass(frozen=True)
class MotionParams:
    """The controller's parameters (APF, limits, escape, spiral); PSO constants apart.

    Attributes:
        dt: control period (s).
        sensor_range: S_R of the proximity sensors (m).
        attraction_gain: multiplies (x' - x) / dt in Eq. 19 (-).
        repulsion_gain: multiplies the sum of reading increments (1/s).
        escape: 'wall_follow' or 'random_walk'.
        stuck_window: steps over which progress is judged (-).
        stuck_progress: progress towards the attractor below this in a window is stuck (m).
        min_force: a resultant below this (while attracted) is a local minimum (m/s).
        escape_steps: longest escape (-).
        follow_distance: distance to keep from the wall while following it (m).
        escape_detour: an escape that leads this much farther from the attractor than where
            it began is abandoned (m).
        brake_time, margin: the speed governor: v <= (free distance ahead - margin) /
            brake_time, where the free distance is how far the disc can go straight on before
            it touches what a ray sees (the actuator-side filtering of section 2.1.2).
        spiral_spacing: distance between the spiral's turns (m).
        use_apf: False disables the potential field (the no-apf baseline).
        search: 'pso' (the paper's), 'random_walk': each iteration's target is a random
            point max_step away, whatever the signals say (the random-walk baseline), or
            'explore': coordinated coverage of the known map towards the evidence, along
            planned paths (the robust-fusion strategy, :mod:`swarm_pso_apf.explore`).
        explore_cell, cover_radius, evidence_weight, goal_steps, lookahead, goal_reach,
            goal_distance: the exploration's coverage cell (m), the radius that covers a cell
            (m), the pull of the evidence on goals (-), the most steps a goal may take (-), how
            far ahead on the planned path the expected position lies (m), when a goal counts as
            reached (m), and how far along the roadways a new goal is at least (m).
        use_bounds, bound_slack: the exploration takes its goals among the cells that the
            fewest range bounds (RF bursts and calls heard, the robot's own and its
            neighbours') rule out; a cell is ruled out by a bound when its centre is farther
            than the bound plus ``bound_slack`` (m: the cell's size and odometry drift).
        climb_area, climb_step, climb_steps: while the cells the bounds leave cover more than
            ``climb_area`` (m^2; inf: never), a robot with evidence climbs the gas's slope
            instead of covering, ``climb_step`` (m) at a time, each for at most
            ``climb_steps`` control steps (:mod:`swarm_pso_apf.explore`).
        sink_radius: where the slope pointed into rock (no step up it along the roadways), a
            robot climbs no more within this distance (m; 0: it always tries).
        sight_range, sight_walls, sight_evidence, sight_needed, sight_every, sight_detected:
            the silence of the miner's RF tag as evidence (``sight_range`` 0: not used). Every
            ``sight_every`` control steps, for each reading (its own, and those in the beacons
            it hears) that detected neither a burst nor a call, every coverage cell within
            ``sight_range`` of where it was taken (and in its line of sight, with
            ``sight_walls``: the tag's signal does not pass rock) gains ``sight_evidence``
            (nats: -log of the chance that a miner there would have gone unheard that long);
            a cell with ``sight_needed`` is covered, as if a robot had been there. A reading
            that detected one, with range bound b (and slack) within ``sight_detected``,
            starts the cells in its sight between ``sight_near`` x b and b again from nothing
            (:mod:`swarm_pso_apf.explore`).
        localise: each robot takes its pose from odometry corrected against the known map
            with the rays (:mod:`swarm_pso_apf.localise`; in the graph a localiser node per
            robot), for its fusion (the places of its readings, beacons and range bounds) and
            its controller, instead of the odometry itself (exploring only: it needs the map).
    """

    dt: float = 0.1
    sensor_range: float = 1.5
    attraction_gain: float = 1.0
    repulsion_gain: float = 0.6
    escape: str = 'wall_follow'
    stuck_window: int = 20
    stuck_progress: float = 0.15
    min_force: float = 0.05
    escape_steps: int = 300
    follow_distance: float = 0.6
    escape_detour: float = 6.0
    brake_time: float = 0.4
    margin: float = 0.05
    spiral_spacing: float = 2.0
    use_apf: bool = True
    search: str = 'pso'
    explore_cell: float = 1.0
    cover_radius: float = 1.8
    evidence_weight: float = 2.0
    goal_steps: int = 400
    lookahead: float = 2.0
    goal_reach: float = 0.6
    goal_distance: float = 6.0
    use_bounds: bool = True
    bound_slack: float = 1.5
    climb_area: float = 600.0
    climb_step: float = 6.0
    climb_steps: int = 40
    sink_radius: float = 15.0
    sight_range: float = 0.0
    sight_walls: bool = True
    sight_evidence: float = 0.05
    sight_needed: float = 6.9
    sight_every: int = 1
    sight_detected: float = 70.0
    sight_near: float = 0.0
    localise: bool = False

    def __post_init__(self) -> None:
        for name in ('dt', 'sensor_range', 'follow_distance', 'spiral_spacing',
                     'escape_detour', 'brake_time', 'explore_cell', 'cover_radius', 'lookahead',
                     'goal_reach', 'goal_distance', 'bound_slack', 'climb_step'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                msg = f'motion.{name} must be positive, got {value}'
                raise MotionError(msg)
        for name in ('attraction_gain', 'repulsion_gain', 'stuck_progress', 'min_force',
                     'margin'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                msg = f'motion.{name} must be >= 0, got {value}'
                raise MotionError(msg)
        if self.search not in ('pso', 'random_walk', 'explore'):
            msg = f"motion.search must be 'pso', 'random_walk' or 'explore', got {self.search!r}"
            raise MotionError(msg)
        if self.escape not in ('wall_follow', 'random_walk'):
            msg = f"motion.escape must be 'wall_follow' or 'random_walk', got {self.escape!r}"
            raise MotionError(msg)
        if not (math.isfinite(self.sink_radius) and self.sink_radius >= 0):
            msg = f'motion.sink_radius must be >= 0, got {self.sink_radius}'
            raise MotionError(msg)
        if not self.climb_area > 0:  # inf allowed: never climb
            msg = f'motion.climb_area must be positive (inf: never climb), got {self.climb_area}'
            raise MotionError(msg)
        if not (math.isfinite(self.evidence_weight) and self.evidence_weight >= 0) \
                or self.goal_steps < 1:
            msg = 'motion.evidence_weight must be >= 0 and motion.goal_steps >= 1'
            raise MotionError(msg)
        if not all(math.isfinite(v) and v >= 0 for v in (
                self.sight_range, self.sight_evidence, self.sight_needed, self.sight_detected,
                self.sight_near)) \
                or self.sight_every < 1:
            msg = ('motion.sight_range, sight_evidence, sight_needed, sight_detected and '
                   'sight_near must be >= 0, sight_every >= 1')
            raise MotionError(msg)
        if self.climb_steps < 1:
            msg = f'motion.climb_steps must be >= 1, got {self.climb_steps}'
            raise MotionError(msg)
        if self.stuck_window < 2 or self.escape_steps < 1:
            msg = 'motion.stuck_window must be >= 2 and motion.escape_steps >= 1'
            raise MotionError(msg)


@dataclass(frozen=True)
class Body:
    """What each robot is, (N,) each: its size and the limits of Eq. 2.

    One per robot, so that a swarm of unequal robots (Fig. 12) is one call; a node builds it
    for its one robot (:meth:`one`).
    """

    radius: NDArray[np.float64]  # (N,) ranges are measured from the centre of the disc (m)
    v_max: NDArray[np.float64]  # (N,) (m/s), Eq. 2
    omega_max: NDArray[np.float64]  # (N,) (rad/s), Eq. 2

    def __post_init__(self) -> None:
        for name in ('radius', 'v_max', 'omega_max'):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.ndim != 1 or not (np.all(np.isfinite(value)) and np.all(value > 0)):
                msg = f'{name} must be positive, one per robot, got {value.tolist()}'
                raise MotionError(msg)
            object.__setattr__(self, name, value)
        if not len(self.radius) == len(self.v_max) == len(self.omega_max):
            msg = 'radius, v_max and omega_max must have one value per robot each'
            raise MotionError(msg)

    @classmethod
    def one(cls, radius: float, v_max: float, omega_max: float) -> Body:
        """The body of a single robot (what a node calls the pure functions with)."""
        return cls(np.array([radius]), np.array([v_max]), np.array([omega_max]))


@dataclass(frozen=True)
class MotionState:
    """Each robot's controller memory, (N, ...) each."""

    velocity: NDArray[np.float64]  # (N, 2) PSO velocity v(t) (m per iteration)
    inertia: NDArray[np.float64]  # (N,) zeta_k
    target: NDArray[np.float64]  # (N, 2) the current iteration's expected position x' (m)
    since: NDArray[np.int64]  # (N,) control steps since the iteration began
    last_best: NDArray[np.float64]  # (N, 2) neighbourhood best the iteration was made with
    mode: NDArray[np.int64]  # (N,) PSO (or spiral while blind) or ESCAPE
    escape_left: NDArray[np.int64]  # (N,) steps of escape left
    escape_side: NDArray[np.float64]  # (N,) +1 wall on the left, -1 on the right
    escape_heading: NDArray[np.float64]  # (N,) random-walk heading (rad)
    hit_distance: NDArray[np.float64]  # (N,) distance to the attractor when the escape began
    window_start: NDArray[np.float64]  # (N,) distance to the attractor at the window's start
    window_count: NDArray[np.int64]  # (N,) steps into the window
    spiral_centre: NDArray[np.float64]  # (N, 2)
    spiral_angle: NDArray[np.float64]  # (N,) (rad)
    was_blind: NDArray[np.bool_]  # (N,)
    generations: NDArray[np.int64]  # (N,) PSO iterations (Eq. 7) run so far


STATE_FIELDS = tuple(f.name for f in fields(MotionState))
_NO_GOAL = np.zeros((0, 2))


def initial_state(positions: NDArray[np.float64], pso: PsoParams) -> MotionState:
    """Algorithm 2 lines 1-13: v = 0, zeta = zeta_0, every robot in PSO mode."""
    n = len(positions)
    pos = np.asarray(positions, dtype=np.float64)[:, :2]
    return MotionState(
        velocity=np.zeros((n, 2)), inertia=np.full(n, pso.inertia), target=pos.copy(),
        since=np.full(n, 10**9, dtype=np.int64), last_best=np.full((n, 2), np.nan),
        mode=np.zeros(n, dtype=np.int64), escape_left=np.zeros(n, dtype=np.int64),
        escape_side=np.ones(n), escape_heading=np.zeros(n), hit_distance=np.full(n, np.inf),
        window_start=np.full(n, np.inf), window_count=np.zeros(n, dtype=np.int64),
        spiral_centre=np.asarray(positions, dtype=np.float64)[:, :2].copy(),
        spiral_angle=np.zeros(n), was_blind=np.zeros(n, dtype=bool),
        generations=np.zeros(n, dtype=np.int64))


@dataclass(frozen=True)
class StepResult:
    """One control step's output: commands, expected positions and the new state."""

    v: NDArray[np.float64]  # (N,) (m/s)
    omega: NDArray[np.float64]  # (N,) (rad/s)
    expected: NDArray[np.float64]  # (N, 2) the temporary target x' the robot drives to (m)
    state: MotionState


# --- the compiled step ---------------------------------------------------------------------
# One control step of every robot in one compiled call (numba, no fastmath: IEEE arithmetic,
# the numbers of the numpy formulation it replaced): two loops, with numpy's own atan2 loop in
# between (swarm_fusion.numpy_math: its rounding is numpy's, not the C library's). The
# equations are the ones of pso.py, apf.py and control.py, called per robot.

_SIN, _COS = np.sin(SENSOR_ANGLES), np.cos(SENSOR_ANGLES)
_HALF_PI_COS, _HALF_PI_SIN = math.cos(math.pi / 2), math.sin(math.pi / 2)
_SEARCH = {'pso': 0, 'random_walk': 1, 'explore': 2}
_F: TypeAlias = NDArray[np.float64]
_I: TypeAlias = NDArray[np.int64]
_B: TypeAlias = NDArray[np.bool_]


@njit(cache=True)
def _unit_one(x: float, y: float) -> tuple[float, float]:
    return _unit_of_length(x, y, math.hypot(x, y))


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
                px = spiral_centre[i, 0] + radius * math.cos(angle)
                py = spiral_centre[i, 1] + radius * math.sin(angle)
                # Advance along the spiral at about v_max, but wait for a robot the walls
                # hold back.
                if math.hypot(px - x, py - y) < 1.0:
                    angle = angle + v_max[i] * dt / max(radius, 0.5 * spiral_spacing)
                    radius = spiral_spacing * angle / (2.0 * math.pi)
                    px = spiral_centre[i, 0] + radius * math.cos(angle)
                    py = spiral_centre[i, 1] + radius * math.sin(angle)
            spiral_angle[i] = angle
            was_blind[i] = is_blind
            gap = math.hypot(target[i, 0] - x, target[i, 1] - y)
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
                    vx, vy = max_step * math.cos(heading_r), max_step * math.sin(heading_r)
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
            gap = math.hypot(gx, gy)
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
        attracted = math.hypot(ax, ay) > min_force
        count = window_count[i] + 1
        if window_count[i] == 0:
            window_start[i] = to_attr[i]
        window_over = count >= stuck_window
        no_progress = window_over and window_start[i] - to_attr[i] < stuck_progress \
            and to_attr[i] > 1.5
        vanishing = attracted and math.hypot(fx, fy) < min_force
        # A local minimum of the field needs an obstacle in sight: in the open nothing is
        # stuck. Exploring along planned paths there is no local minimum to escape: the path
        # goes round the walls.
        for j in range(len(r)):
            if math.isfinite(r[j]):
                obstacle[i] = True
        planned = search == 2 and has_goal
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
                    tx, ty = _rotate_one(rx, ry, math.cos(turn), math.sin(turn))
                    keep = (follow_distance - near) * 2.0
                    dx, dy = _unit_one(tx + keep * rx, ty + keep * ry)
                else:
                    turn = side * math.pi / 3
                    dx, dy = _rotate_one(math.cos(heading), math.sin(heading), math.cos(turn),
                                         math.sin(turn))
                desired[i, 0] = dx * v_max[i] + repel[i, 0]
                desired[i, 1] = dy * v_max[i] + repel[i, 1]
            else:
                walk = escape_heading[i]
                desired[i, 0] = math.cos(walk) * v_max[i] + repel[i, 0]
                desired[i, 1] = math.sin(walk) * v_max[i] + repel[i, 1]
            escape_left[i] -= 1
        # The arguments of the two atan2 (numpy's, after this loop): the desired velocity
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
    """:func:`motion_step` whole, the state updated in place: :func:`_plan`, the two atan2
    (numpy's own loop, :mod:`swarm_fusion.numpy_math`): the escapes' bearing to the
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
    arctan2_into(off_y, off_x, bearing)
    arctan2_into(np.ascontiguousarray(aim_xy[:, 1]), np.ascontiguousarray(aim_xy[:, 0]), aim)
    return _finish_kernel(mode, escape_left, hit_distance, window_count, pose, ranges, desired,
                          aim, bearing, to_attr, obstacle, v_max, omega_max, radius, params[0],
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
    return (_params(pso, m), _SEARCH[m.search], m.use_apf, m.escape == 'wall_follow',
            m.escape_steps, m.escape_detour, m.margin, m.brake_time)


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
        np.ascontiguousarray(goal, dtype=np.float64) if has_goal else _NO_GOAL, has_goal,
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
