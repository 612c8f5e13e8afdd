"""The headless batch engine: one run of the whole swarm, stepped without ROS.

A thin driver of :class:`swarm_sim.world.world.World`: every robot's answers are computed
in-process with the functions the nodes call, :mod:`swarm_fusion.fusion` (what each ``fusion``
node runs) and :func:`swarm_pso_apf.motion.motion_step` (what each ``controller`` node runs),
for all robots at once, in the lockstep graph's order: observe, sense, hear, transmit, move.
The same scenario, seed and faults give the same run as ``swarm run`` in lockstep.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.fusion import hear_pairs, initial_memory, is_blind, sense
from swarm_pso_apf.explore import Climb, explore_on_map, explore_step
from swarm_pso_apf.geometry import through_quaternion, through_quaternion_kernel
from swarm_pso_apf.localise import WallField, track
from swarm_pso_apf.motion import initial_state, motion_step

from swarm_sim.errors import SimError
from swarm_sim.scenario.scenario import Scenario
from swarm_sim.world.timing import Phases
from swarm_sim.world.world import Faults, RunResult, World

__all__ = ['simulate', 'simulate_runs', 'transported']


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


class _Explorer:
    """The robust-fusion strategy's exploration (:mod:`swarm_pso_apf.explore`) for all robots,
    on the scenario's map as the controller nodes have it (from /map)."""

    def __init__(self, s: Scenario, odometry: NDArray[np.float64],
                 radius: NDArray[np.float64]) -> None:
        self.grids, self.coverage, self.state = explore_on_map(
            ~s.grid.occupied, s.grid.origin, s.grid.resolution, radius,
            s.motion.explore_cell, s.robots.count)
        self.motion = s.motion
        self.walls = WallField.of(~s.grid.occupied, s.grid.origin, s.grid.resolution) \
            if s.motion.localise else None
        self.pose, self.odometry = odometry.copy(), odometry.copy()

    def localise(self, odometry: NDArray[np.float64], ranges: NDArray[np.float64]
                 ) -> NDArray[np.float64]:
        """Each robot's pose as its fusion and controller take it: the odometry, or with
        ``localise`` the odometry corrected against the map, as the localiser node publishes
        it (its heading through the message's quaternion)."""
        if self.walls is None:
            return odometry
        self.pose = track(self.pose, self.odometry, odometry, ranges, self.walls)
        self.odometry = odometry.copy()
        out = self.pose.copy()
        out[:, 2] = through_quaternion(out[:, 2])
        return out

    @property
    def generations(self) -> NDArray[np.int64]:
        """(N,) goals chosen so far: the strategy's iterations."""
        return self.state.goals_chosen

    def step(self, position: NDArray[np.float64], ids: NDArray[np.int64],
             receiver: NDArray[np.intp], sender: NDArray[np.int64],
             sent_at: NDArray[np.float64], evidence: NDArray[np.float64],
             has_evidence: NDArray[np.bool_], bound_at: NDArray[np.float64],
             bound: NDArray[np.float64], heard_bound: NDArray[np.float64], climb: Climb
             ) -> NDArray[np.float64]:
        out, self.state = explore_step(self.state, self.grids, self.coverage, position, ids,
                                       receiver, sender, sent_at, evidence, has_evidence,
                                       self.motion, bound_at, bound, heard_bound, climb)
        return out


def simulate(scenario: Scenario, seed: int | None = None, faults: Faults | None = None,
             on_step: Callable[[World], None] | None = None,
             phases: Phases | None = None) -> RunResult:
    """Run one search to the end (found, all lost, or the step limit).

    Args:
        seed: the run's seed (default: the scenario's).
        faults: beacon loss, occlusion, sensor dropout, killed robots.
        on_step: called with the world at step 0 and after every step (progress bars, the
            ground-truth log).
        phases: an enabled :class:`Phases` collects the wall time of each part of a step
            (rays, signals, radio, fusion, pso_apf, kinematics).
    """
    seed = scenario.seed if seed is None else seed
    return simulate_runs([scenario], [seed], faults, on_step, phases)[0]


def simulate_runs(scenarios: Sequence[Scenario], seeds: Sequence[int],
                  faults: Faults | None = None,
                  on_step: Callable[[World], None] | None = None,
                  phases: Phases | None = None) -> list[RunResult]:
    """Several runs of one scenario stepped together, in one world whose runs cannot see each
    other (:class:`World`): each run's outcome, each the one :func:`simulate` gives it alone.

    ``scenarios`` differ in their seed (and so their start poses) only: one per run, with
    ``seeds`` the runs' seeds.
    """
    if len(scenarios) != len(seeds) or not scenarios:
        msg = 'simulate_runs: one scenario per seed, at least one'
        raise SimError(msg)
    scenario = scenarios[0]
    for other in scenarios[1:]:
        if {k: v for k, v in other.source.items() if k != 'seed'} != \
                {k: v for k, v in scenario.source.items() if k != 'seed'} or \
                other.strategy != scenario.strategy:
            msg = 'simulate_runs: runs stepped together must share their scenario'
            raise SimError(msg)
    phases = phases or Phases()
    starts = None if len(scenarios) == 1 else np.stack([s.start_poses for s in scenarios])
    world = World(scenario, int(seeds[0]), faults or Faults(), phases=phases,
                  seeds=tuple(int(v) for v in seeds), starts=starts)
    n, ids, body = world.n, world.ids, world.body
    seed_keys = world.seed_keys  # the draws' seed: the run's, or each robot's run's
    memory = initial_memory(world.odometry)
    state = initial_state(world.odometry, scenario.pso)
    no_reading, no_fresh = np.zeros((n, 3)), np.zeros(n, dtype=bool)
    nobody = np.zeros(0, dtype=np.int64)
    lapse = False  # the last step sensed: this step's bound and gas reading lapse
    nothing_heard = (np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), np.zeros(0), np.zeros(0))
    start = world.odometry.copy()
    start[:, 2] = through_quaternion(start[:, 2])  # as the first odom message has it
    explore = _Explorer(scenario, start, body.radius) \
        if scenario.motion.search == 'explore' else None
    if on_step is not None:
        on_step(world)
    while not world.done:
        obs = world.observe()
        odometry, ranges = transported(obs.odometry, obs.ranges)
        with phases('fusion'):
            if obs.readings is None:  # not a sampling step
                fresh, readings = no_fresh, no_reading
            else:
                fresh, readings = world.alive & obs.reading_ok, obs.readings
            # Where each robot is as it knows it (robust-fusion: the localiser's pose): the
            # place of its reading, its beacon and its range bound, and what it drives on.
            pose = odometry if explore is None else explore.localise(odometry, ranges)
            sensed = bool(np.count_nonzero(fresh))
            # Without a fresh reading sense() only lapses the step's bound and gas reading:
            # when they lapsed at the step before, it would change nothing.
            if sensed or lapse:
                memory, broadcast = sense(memory, readings, pose, fresh, scenario.fusion)
                broadcast &= world.alive
            else:
                broadcast = no_fresh
            lapse = sensed
        with phases('radio'):
            # Every robot elects, whether it heard a beacon or not (its own best counts).
            receiver, beacon = obs.heard[:, 0], obs.heard[:, 1]
            if obs.inbox is None or len(beacon) == 0:
                best, fusion, sent_at, bound, gas = nothing_heard
                sender = nobody
            else:
                best, fusion, sent_at, bound, gas = (part[beacon] for part in obs.inbox)
                sender = ids[obs.sender[beacon]]  # the senders' ids within their runs
            # With no beacon heard and no fresh reading nothing can change the election: the
            # own best, its only candidate, stood in the election of the step before (every
            # step elects after it senses), and nothing has changed either since.
            if sensed or len(beacon):
                memory = hear_pairs(memory, ids, receiver, best, fusion, sender)
            if np.count_nonzero(broadcast):
                world.transmit(np.flatnonzero(broadcast), (memory.personal_best[broadcast],
                                                memory.personal_best_fusion[broadcast],
                                                memory.position[broadcast],
                                                memory.bound[broadcast],
                                                memory.gas[broadcast]))
            else:
                world.transmit(ids[:0])
        with phases('pso_apf'):
            blind = is_blind(memory.personal_best_fusion, memory.neighbourhood.robot_id)
            goal = None
            if explore is not None:
                goal = explore.step(pose[:, :2], ids, receiver, sender, sent_at,
                                    memory.neighbourhood.position,
                                    memory.neighbourhood.fusion > 0, memory.position,
                                    memory.bound, bound, Climb(world.step, memory.gas, gas))
            out = motion_step(state, pose, ranges, memory.personal_best,
                              memory.neighbourhood.position, blind, scenario.pso,
                              scenario.motion, body, seed_keys, ids, world.step, goal=goal,
                              in_place=True)
        state = out.state
        # The robots' count of iterations, as the graph's controllers report it.
        world.generations = state.generations if explore is None else explore.generations
        world.advance(out.v, out.omega)
        if on_step is not None:
            on_step(world)
    return world.results()
