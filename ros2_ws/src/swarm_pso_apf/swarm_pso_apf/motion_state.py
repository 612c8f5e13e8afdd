"""What the motion controller is given and keeps: its parameters (:class:`MotionParams`), the
robots' bodies (:class:`Body`), each robot's state between steps (:class:`MotionState`,
:func:`initial_state`) and one step's result (:class:`StepResult`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from swarm_pso_apf.errors import MotionError
from swarm_pso_apf.pso import PsoParams

__all__ = ['Body', 'MotionParams', 'MotionState', 'StepResult', 'initial_state']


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
            planned paths (the robust-fusion strategy, :mod:`swarm_pso_apf.explore`), or
            'external': the expected positions come from the plug-in strategy ``plugin``
            (:mod:`swarm_pso_apf.strategy`), along ways it planned.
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
        sight_spread: > 0: a detection is weighed by the tag's law instead: every cell in
            sight within its bound b gains z^2 / 2 (at most ``sight_needed``), z =
            ``sight_spread`` x ln(d / (b sqrt(``sight_near``))) for a cell d away (the
            shadowing's deviate: 10 x path-loss exponent / (its std in dB x ln 10)), and all of
            them then lose what the likeliest has (:mod:`swarm_pso_apf.explore_cover`).
        gain_overhead, gain_horizon: how a robot chooses its goals: ``gain_overhead`` 0, the
            nearest cell left to search (along the roadways, plus the pull of the evidence);
            > 0, the cell at most ``gain_horizon`` away whose way there passes over the most of
            what is left per metre of (distance + pull + ``gain_overhead``), what is left
            weighed by the silence's evidence (m, m;
            :func:`swarm_pso_apf.explore_goals.choose_by_gain`).
        evidence_source, nearest_on_gas: what the evidence that pulls the goals is: 'fusion',
            the neighbourhood best of the fusion, or 'gas', the strongest gas reading the
            robot knows of (its own and those in the beacons it heard; the fusion's best
            until it has one). With ``nearest_on_gas`` and a gas reading known, the robot
            takes the nearest cell left (along the roadways, plus the pull of that reading)
            instead of goals by gain: it works outward from the plume's strongest place.
        localise: each robot takes its pose from odometry corrected against the known map
            with the rays (:mod:`swarm_pso_apf.localise`; in the graph a localiser node per
            robot), for its fusion (the places of its readings, beacons and range bounds) and
            its controller, instead of the odometry itself (exploring only: it needs the map).
        free_rays: the localiser also takes a ray that returned nothing as evidence that no
            wall lies within ``sensor_range`` along it.
        plugin: the entry-point name of the plug-in strategy of search 'external'.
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
    sight_spread: float = 0.0
    gain_overhead: float = 0.0
    gain_horizon: float = 25.0
    evidence_source: str = 'fusion'
    nearest_on_gas: bool = False
    localise: bool = False
    free_rays: bool = False
    plugin: str = ''

    @property
    def free_range(self) -> float:
        """How far a ray that returned nothing says no wall lies (m; 0: it says nothing): the
        localiser's ``free_range`` (:mod:`swarm_pso_apf.localise`)."""
        return self.sensor_range if self.free_rays else 0.0

    def __post_init__(self) -> None:
        for name in ('dt', 'sensor_range', 'follow_distance', 'spiral_spacing',
                     'escape_detour', 'brake_time', 'explore_cell', 'cover_radius', 'lookahead',
                     'goal_reach', 'goal_distance', 'bound_slack', 'climb_step', 'gain_horizon'):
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
        if self.search not in SEARCH_MODES:
            msg = ("motion.search must be 'pso', 'random_walk', 'explore' or 'external', got "
                   f'{self.search!r}')
            raise MotionError(msg)
        if (self.search == 'external') != bool(self.plugin):
            msg = ("motion.plugin names the plug-in strategy of search 'external' (and only "
                   f'of it), got search {self.search!r} and plugin {self.plugin!r}')
            raise MotionError(msg)
        if self.evidence_source not in ('fusion', 'gas'):
            msg = f"motion.evidence_source must be 'fusion' or 'gas', got {self.evidence_source!r}"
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
                self.sight_near, self.gain_overhead)) \
                or self.sight_every < 1:
            msg = ('motion.sight_range, sight_evidence, sight_needed, sight_detected, '
                   'sight_near and gain_overhead must be >= 0, sight_every >= 1')
            raise MotionError(msg)
        if not (math.isfinite(self.sight_spread) and self.sight_spread >= 0) or \
                (self.sight_spread > 0 and not 0 < self.sight_near < 1):
            msg = ('motion.sight_spread must be >= 0, and with it > 0 motion.sight_near in '
                   f'(0, 1), got {self.sight_spread} and {self.sight_near}')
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

NO_GOAL = np.zeros((0, 2))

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

SEARCH_MODES = {'pso': 0, 'random_walk': 1, 'explore': 2, 'external': 3}
