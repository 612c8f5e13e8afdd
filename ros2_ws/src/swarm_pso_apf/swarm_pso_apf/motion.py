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

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from swarm_pso_apf.apf import attraction, repulsion
from swarm_pso_apf.control import steer
from swarm_pso_apf.errors import MotionError
from swarm_pso_apf.geometry import SENSOR_ANGLES, wrap_angle
from swarm_pso_apf.keyed_random import Stream, uniform
from swarm_pso_apf.pso import PsoParams, decay_inertia, pso_iteration

__all__ = ['ESCAPE', 'PSO', 'Body', 'MotionParams', 'MotionState', 'StepResult', 'free_ahead',
           'initial_state', 'motion_step']

PSO, ESCAPE = 0, 1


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


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    n = np.hypot(v[:, 0], v[:, 1])
    return np.asarray(v / np.maximum(n, 1e-12)[:, None])


def _rotate(v: NDArray[np.float64], angle: NDArray[np.float64]) -> NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=-1)


def _spiral_target(s: MotionState, position: NDArray[np.float64], blind: NDArray[np.bool_],
                   m: MotionParams, v_max: NDArray[np.float64]
                   ) -> tuple[NDArray[np.float64], MotionState]:
    """Expected positions on each blind robot's expanding spiral (r = spacing angle / 2 pi)."""
    start = blind & ~s.was_blind
    centre = np.where(start[:, None], position, s.spiral_centre)
    angle = np.where(start, 0.0, s.spiral_angle)
    radius = m.spiral_spacing * angle / (2.0 * np.pi)
    point = centre + radius[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    # Advance along the spiral at about v_max, but wait for a robot the walls hold back.
    lag = np.hypot(*(point - position).T)
    step = v_max * m.dt / np.maximum(radius, 0.5 * m.spiral_spacing)
    angle = np.where(blind & (lag < 1.0), angle + step, angle)
    radius = m.spiral_spacing * angle / (2.0 * np.pi)
    point = centre + radius[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    return point, replace(s, spiral_centre=centre, spiral_angle=angle, was_blind=blind)


def _ray_clear(ranges: NDArray[np.float64], headings: NDArray[np.float64],
               bearing: NDArray[np.float64], distance: NDArray[np.float64]) -> NDArray[np.bool_]:
    """True where the three rays nearest ``bearing`` see nothing nearer than ``distance``."""
    rel = wrap_angle(bearing[:, None] - headings[:, None] - SENSOR_ANGLES[None, :])
    nearest = np.argsort(np.abs(rel), axis=1)[:, :3]
    seen = np.take_along_axis(ranges, nearest, axis=1)
    seen = np.where(np.isnan(seen), np.inf, seen)
    return np.asarray(np.all(seen > np.minimum(distance, 1e9)[:, None], axis=1))


_SIN, _COS = np.sin(SENSOR_ANGLES), np.cos(SENSOR_ANGLES)
_FORWARD = _COS > 0


def free_ahead(ranges: NDArray[np.float64], radius: NDArray[np.float64], margin: float
               ) -> NDArray[np.float64]:
    """(N,) how far each disc can drive straight ahead before touching a ray's return (m).

    A return at range d on a sensor at angle a lies in the disc's path when |d sin a| is below
    radius + margin; the disc then touches it after d cos a - radius, less the margin.
    """
    d = np.where(np.isfinite(ranges), ranges, np.inf)
    with np.errstate(invalid='ignore'):
        lateral = np.abs(d * _SIN[None, :])
        ahead = d * _COS[None, :]
    r = np.asarray(radius, dtype=np.float64)[:, None]
    in_path = np.isfinite(d) & _FORWARD[None, :] & (lateral < r + margin)
    gap = np.where(in_path, ahead - r - margin, np.inf)
    return np.asarray(np.maximum(gap.min(axis=1), 0.0))


def _pso_iteration(state: MotionState, x: NDArray[np.float64],
                   personal_best: NDArray[np.float64], neighbourhood_best: NDArray[np.float64],
                   pso: PsoParams, m: MotionParams, seed: int, robot_ids: NDArray[np.int64],
                   step: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Eq. 7 for every robot: (displacement, new expected position), (N, 2) each."""
    r = uniform(seed, robot_ids, step, Stream.PSO, 3)
    v_new, t_new = pso_iteration(state.velocity, x, personal_best, neighbourhood_best,
                                 state.inertia, r, pso)
    if m.search == 'random_walk':
        heading_r = 2.0 * np.pi * r[:, 0]
        v_new = pso.max_step * np.stack([np.cos(heading_r), np.sin(heading_r)], axis=-1)
        t_new = x + v_new
    return v_new, t_new


def motion_step(state: MotionState, pose: NDArray[np.float64], ranges: NDArray[np.float64],
                personal_best: NDArray[np.float64], neighbourhood_best: NDArray[np.float64],
                blind: NDArray[np.bool_], pso: PsoParams, m: MotionParams, body: Body,
                seed: int, robot_ids: NDArray[np.int64], step: int,
                goal: NDArray[np.float64] | None = None) -> StepResult:
    """One control step of Algorithm 2 for every robot.

    Args:
        state: controller memory from the previous step.
        pose: (N, 3) the robots' own pose estimates (odometry) (m, m, rad).
        ranges: (N, 16) proximity readings (m), +inf for no return.
        personal_best, neighbourhood_best: (N, 2) from the fusion (m).
        blind: (N,) nothing sensed and no beacon heard (spiral search).
        body: (N,) each robot's radius and limits.
        seed, robot_ids, step: the key of the PSO's and the random walk's draws.
        goal: (N, 2) fixed goals instead of PSO (Figs. 12, 13), or None.
    """
    pose = np.where(np.isfinite(pose), pose, 0.0)
    ranges = np.where(np.isnan(ranges), np.inf, ranges)
    x, heading = pose[:, :2], pose[:, 2]
    n = len(pose)

    # 1. The temporary target x' (section 4.4): the PSO iteration's expected position (Eq. 7),
    #    a point of the spiral (blind robots), or a fixed goal. A new PSO iteration starts when
    #    the target is reached, the neighbourhood best changed, or iteration_steps have passed.
    if goal is None:
        if m.search == 'random_walk':  # the baseline ignores the signals altogether
            blind = np.zeros(n, dtype=bool)
        spiral, s = _spiral_target(state, x, blind, m, body.v_max)
        reached = np.hypot(*(state.target - x).T) < pso.reach
        changed = np.any(np.abs(neighbourhood_best - state.last_best) > 1e-9, axis=1) | \
            np.isnan(state.last_best).any(axis=1)
        iterate = ~blind & (state.mode != ESCAPE) & (
            reached | changed | (state.since >= pso.iteration_steps))
        # Only iterating robots use a new PSO step: when none does, it is not computed (the
        # draws are keyed, so skipping them changes no other draw).
        if iterate.any():
            v_new, t_new = _pso_iteration(state, x, personal_best, neighbourhood_best, pso, m,
                                          seed, robot_ids, step)
        else:
            v_new, t_new = state.velocity, state.target
        velocity = np.where(iterate[:, None], v_new, state.velocity)
        velocity = np.where(blind[:, None], 0.0, velocity)
        target = np.where(iterate[:, None], t_new, state.target)
        target = np.where(blind[:, None], spiral, target)
        inertia = np.where(iterate, decay_inertia(state.inertia, pso), state.inertia)
        since = np.where(iterate | blind, 0, state.since + 1)
        last_best = np.where(iterate[:, None], neighbourhood_best, state.last_best)
        s = replace(s, target=target, since=since, last_best=last_best,
                    generations=state.generations + iterate)
    else:
        target = goal
        velocity, inertia, s = state.velocity, state.inertia, state
    attractor = target
    # This control step's expected position: one step of at most v_max dt towards x'.
    to_target = target - x
    reach_now = np.minimum(np.hypot(to_target[:, 0], to_target[:, 1]), body.v_max * m.dt)
    expected = x + _unit(to_target) * reach_now[:, None]

    # 2. Eq. 19: attraction to the expected position plus the rays' repulsion.
    attract = attraction(expected, x, m.attraction_gain, m.dt)
    repel = repulsion(ranges, heading, m.sensor_range, m.repulsion_gain) if m.use_apf else \
        np.zeros((n, 2))
    force = attract + repel

    # 3. Local minima: judge progress towards the attractor over a window.
    to_attr = np.hypot(*(attractor - x).T)
    attracted = np.hypot(attract[:, 0], attract[:, 1]) > m.min_force
    count = s.window_count + 1
    window_start = np.where(s.window_count == 0, to_attr, s.window_start)
    window_over = count >= m.stuck_window
    no_progress = window_over & (window_start - to_attr < m.stuck_progress) & (to_attr > 1.5)
    vanishing = attracted & (np.hypot(force[:, 0], force[:, 1]) < m.min_force)
    # A local minimum of the field needs an obstacle in sight: in the open nothing is stuck.
    obstacle = np.isfinite(ranges).any(axis=1)
    # Exploring along planned paths there is no local minimum to escape: the path goes round
    # the walls (and the expected position moves on with the robot, so "no progress towards
    # it" would mean nothing).
    planned = m.search == 'explore' and goal is not None
    stuck = (s.mode != ESCAPE) & m.use_apf & obstacle & (no_progress | vanishing) & (not planned)
    count = np.where(window_over, 0, count)

    mode = np.where(stuck, ESCAPE, s.mode)
    left = np.where(stuck, m.escape_steps, s.escape_left)
    hit = np.where(stuck, to_attr, s.hit_distance)
    rep_dir = _unit(repel)
    wants = _unit(attract)
    tangent_left = _rotate(rep_dir, np.full(n, np.pi / 2))
    side = np.where(stuck, np.where(np.sum(tangent_left * wants, axis=1) >= 0, 1.0, -1.0),
                    s.escape_side)
    walk = np.array(s.escape_heading, dtype=np.float64)
    if stuck.any():  # keyed draws: drawing for the stuck robots alone gives them the same
        walk[stuck] = -np.pi + 2 * np.pi * uniform(seed, robot_ids[stuck], step, Stream.ESCAPE,
                                                   1)[:, 0]

    escaping = mode == ESCAPE
    if escaping.any():
        if m.escape == 'wall_follow':
            near = np.min(np.where(np.isfinite(ranges), ranges, np.inf), axis=1)
            has_wall = np.isfinite(near)
            tangent = _rotate(rep_dir, side * np.pi / 2)
            keep = np.where(has_wall, (m.follow_distance - near) * 2.0, 0.0)
            along = tangent + keep[:, None] * rep_dir
            lost = _rotate(np.stack([np.cos(heading), np.sin(heading)], -1), side * np.pi / 3)
            follow = np.where(has_wall[:, None], _unit(along), lost) * body.v_max[:, None] + repel
            desired = np.where(escaping[:, None], follow, force)
        else:
            walk_dir = np.stack([np.cos(walk), np.sin(walk)], -1) * body.v_max[:, None]
            desired = np.where(escaping[:, None], walk_dir + repel, force)
        left = np.where(escaping, left - 1, left)
        bearing = np.arctan2(attractor[:, 1] - x[:, 1], attractor[:, 0] - x[:, 0])
        clear = np.zeros(n, dtype=bool)  # only the escaping robots need to know
        clear[escaping] = _ray_clear(ranges[escaping], heading[escaping], bearing[escaping],
                                     to_attr[escaping])
        # Leave the escape: out of time, nothing in sight any more, nearer the attractor than
        # where the escape began with the way clear (Bug2), or led astray (another robot
        # followed as if it were a wall): farther than that by more than escape_detour.
        astray = to_attr > hit + m.escape_detour
        done = escaping & ((left <= 0) | ~obstacle | astray
                           | ((m.escape_steps - left > 10) & clear & (to_attr < hit - 0.3)))
        mode = np.where(done, PSO, mode)
        count = np.where(done, 0, count)
    else:
        desired = force

    # 4. Eq. 3, 4, 8, 9: (v, omega) along the desired direction, within the limits, and no
    #    faster than the robot can stop before what its rays see ahead.
    v, omega = steer(desired, heading, body.v_max, body.omega_max, m.dt)
    if m.use_apf:  # the governor belongs to the collision avoidance: no-apf drives blind
        v = np.minimum(v, free_ahead(ranges, body.radius, m.margin) / m.brake_time)
    new = replace(s, velocity=velocity, inertia=inertia, mode=mode, escape_left=left,
                  escape_side=side, escape_heading=walk, hit_distance=hit,
                  window_start=window_start, window_count=count)
    return StepResult(v, omega, target, new)
