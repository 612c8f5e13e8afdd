"""The headless batch engine: one run of the whole swarm, stepped without ROS.

A thin driver of :class:`swarm_sim.sim.world.World`: every robot's answers are computed
in-process with the functions the nodes call, :mod:`swarm_fusion.fusion` (what each ``fusion``
node runs) and :func:`swarm_pso_apf.motion.motion_step` (what each ``controller`` node runs),
for all robots at once, in the lockstep graph's order: observe, sense, hear, transmit, move.
The same scenario, seed and faults give the same run as ``swarm run`` in lockstep.
"""

from __future__ import annotations

import ctypes
import functools
import platform
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.fusion import (
    FusionMemory,
    blind_kernel,
    hear_kernel,
    hear_pairs,
    initial_memory,
    is_blind,
    must_sense,
    sense,
    sense_kernel,
    sense_settings,
)
from swarm_pso_apf.explore import (
    Climb,
    explore_kernel,
)
from swarm_pso_apf.geometry import through_quaternion, through_quaternion_kernel
from swarm_pso_apf.localise import track_kernel
from swarm_pso_apf.motion import (
    STATE_FIELDS,
    MotionState,
    initial_state,
    motion_step,
    step_kernel,
    step_settings,
)

from swarm_sim.batch.explorer import NOT_EXPLORING, Explorer
from swarm_sim.errors import SimError
from swarm_sim.scenario.scenario import Scenario
from swarm_sim.sim.world import StepInputs, StepOutputs, World
from swarm_sim.world.kernels import world_advance, world_deliver, world_rays
from swarm_sim.world.outcome import Faults, Observation, RunResult
from swarm_sim.world.radio_kernels import beacon_origins
from swarm_sim.world.signals import world_readings
from swarm_sim.world.timing import Phases

__all__ = ['keep_freed_memory', 'lockstep_kernel', 'simulate', 'simulate_runs', 'transported']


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
def lockstep_kernel(  # type: ignore[no-untyped-def]
        world, truth, odometry, distance, alive, runs, air, memory, sampling, period_key,
        roadway, lapse, sensing, ids, robot_keys, seed_keys, step, step_key, state, control,
        exploring, explorer):
    """One lockstep step of the whole swarm in one compiled call, the step of
    :func:`simulate_runs`: the world's rays, readings (on a ``sampling`` step: the
    sampling period ``period_key``, ``roadway`` the roadway models' inputs) and delivery,
    with ``exploring`` (robust-fusion) each robot's localiser
    (:func:`swarm_pso_apf.localise.track_kernel`), each robot's fusion
    (:func:`swarm_fusion.fusion.sense_kernel`, :func:`~swarm_fusion.fusion.hear_kernel`), with
    ``exploring`` its exploration (:func:`swarm_pso_apf.explore.explore_kernel`), its
    controller (:func:`swarm_pso_apf.motion.step_kernel`), the beacons it sends, and the world's
    motion, in the graph's order; the very kernels the world, localiser, fusion and controller
    nodes call, with the same arguments (the observation as the messages carry it,
    :func:`transported`). ``explorer`` is :meth:`Explorer.kernel_args` (a stand-in of the
    same types when not exploring), its arrays updated in place.

    ``world`` is the world's ``kernel_constants``; the world's parts are its own
    (``kernels.world_rays``, ``world_deliver``, ``world_advance``). The other arguments are the
    world's and the robots' arrays, grouped (see :class:`_Lockstep`);
    ``memory`` (the fusion's arrays) and ``state`` (the controller's) are updated in place.
    Returns (heard, sensed, senders, origin, payload, truth, odometry, distance, wall, robot,
    finder): the pairs delivered, whether any robot sensed, the beacons sent, the motion.
    """
    grid, rays, radio, motion, body, target, signals = world  # World.kernel_constants
    air_sender, air_origin, air_best, air_fusion, air_position, air_bound, air_gas = air
    code, normalised, fusion, position, pb, pbf, nb_pos, nb_fusion, nb_id, bound, gas = memory
    # World.observe: the rays (and the pairs of robots they test), the beacons delivered.
    reach, pairs, ranges = world_rays(grid, rays, truth, seed_keys, robot_keys, step_key,
                                      runs)
    if len(air_sender) == 0:
        heard = np.zeros((0, 2), dtype=np.intp)
    else:
        heard = world_deliver(grid, radio, truth, alive, air_sender, air_origin, runs,
                              seed_keys, robot_keys, step)
    if sampling:
        road_points, road_values = roadway
        readings, arrived = world_readings(grid, signals, truth, seed_keys, robot_keys,
                                           period_key, step, road_points, road_values)
        fresh = alive & arrived
    else:
        readings, fresh = np.zeros((len(truth), 3)), np.zeros(len(truth), dtype=np.bool_)
    pose, ranges = transported(odometry, ranges)
    (free, move_masks, grid_of, frame, centres, lookup, shape, cover_frame, planned_cell, part,
     cover_start, cover_of, search_a, search_b, covered, goal, since, others, field, chosen,
     closest, stalled, ruled_out, climbing, samples, sample_next, sinks, sink_next, goal_cell,
     field_limit, field_source, field_box, least, n_least, n_uncovered, exposure, seen_step,
     explore_params, estimate, last_odometry, sdf, wall_frame, localising) = explorer
    if exploring and localising:  # the localiser node's pose: odometry corrected on the map
        estimate[:] = track_kernel(estimate, last_odometry, pose, ranges, sdf, wall_frame)
        last_odometry[:] = pose
        pose = estimate.copy()
        pose[:, 2] = through_quaternion_kernel(np.ascontiguousarray(estimate[:, 2]))
    # The fusion: sense (when a reading came, or the step's bound and gas reading lapse), hear.
    sensed = False
    for i in range(len(fresh)):
        sensed = sensed or fresh[i]
    # (The memory's arrays are the engine's own: the new values are written into them.)
    if must_sense(sensed, lapse):
        (thresholds, weights, used, all_used, best_decay, broadcast_always, tag_power_d0,
         tag_loss_rate, rf_margin, call_energy, call_exponent, call_margin) = sensing
        (new_code, new_normalised, new_fusion, new_position, new_pb, new_pbf, new_nb_fusion,
         new_bound, new_gas, sends) = sense_kernel(
            code, normalised, fusion, position, pb, pbf, nb_fusion, readings, pose, fresh,
            thresholds, weights, used, all_used, best_decay, broadcast_always, tag_power_d0,
            tag_loss_rate, rf_margin, call_energy, call_exponent, call_margin)
        code[:], normalised[:], fusion[:], position[:] = (new_code, new_normalised, new_fusion,
                                                          new_position)
        pb[:], pbf[:], nb_fusion[:], bound[:], gas[:] = (new_pb, new_pbf, new_nb_fusion,
                                                         new_bound, new_gas)
        broadcast = sends & alive
    else:
        broadcast = np.zeros(len(fresh), dtype=np.bool_)
    if sensed or len(heard):
        beacon = np.ascontiguousarray(heard[:, 1])
        elected_pos, elected_fusion, elected_id = hear_kernel(
            pb, pbf, nb_pos, nb_fusion, nb_id, ids, np.ascontiguousarray(heard[:, 0]),
            air_best[beacon], air_fusion[beacon], ids[air_sender[beacon]])
        nb_pos[:], nb_fusion[:], nb_id[:] = elected_pos, elected_fusion, elected_id
    # The beacons sent (World.transmit), from where their senders truly are.
    senders = np.flatnonzero(broadcast).astype(np.int64)
    origin = beacon_origins(truth, alive, senders)
    payload = (pb[senders], pbf[senders], position[senders], bound[senders], gas[senders])
    # The exploration's goals (robust-fusion), the controller, then the world's motion.
    if exploring:
        beacon = np.ascontiguousarray(heard[:, 1])
        goals = explore_kernel(
            free, move_masks, grid_of, frame, centres, lookup, shape, cover_frame, planned_cell,
            part, cover_start, cover_of, search_a, search_b, covered, goal, since, others, field,
            chosen, closest, stalled, ruled_out, climbing, samples, sample_next, sinks,
            sink_next, goal_cell, field_limit, field_source, field_box, least, n_least,
            n_uncovered, exposure, seen_step, np.ascontiguousarray(pose[:, :2]), ids,
            np.ascontiguousarray(heard[:, 0]).astype(np.int64), ids[air_sender[beacon]],
            air_position[beacon], nb_pos, nb_fusion > 0, position, bound, air_bound[beacon],
            True, np.int64(step), gas, air_gas[beacon], explore_params)
    else:
        goals = np.zeros((0, 2))
    (velocity, inertia, pso_target, since, last_best, mode, escape_left, escape_side,
     escape_heading, hit_distance, window_start, window_count, spiral_centre, spiral_angle,
     was_blind, generations) = state  # MotionState, in STATE_FIELDS' order
    radius, v_max, omega_max = body
    (params, search, use_apf, wall_follow, escape_steps, escape_detour, margin,
     brake_time) = control
    _radii, _range, _angles, _stream, _std, parallel = rays  # parallel: also the controller's
    v, omega = step_kernel(
        velocity, inertia, pso_target, since, last_best, mode, escape_left, escape_side,
        escape_heading, hit_distance, window_start, window_count, spiral_centre, spiral_angle,
        was_blind, generations, pose, ranges, pb, nb_pos, blind_kernel(pbf, nb_id), goals,
        exploring, v_max, omega_max, radius, seed_keys, robot_keys, step, params, search,
        use_apf, wall_follow, escape_steps, escape_detour, margin, brake_time, parallel)
    new_truth, new_odometry, new_distance, wall, robot, finder = world_advance(
        grid, motion, body, target, truth, odometry, v, omega, alive, reach, pairs,
        seed_keys, robot_keys, step_key, distance, runs)
    return (heard, sensed, senders, origin, payload, new_truth, new_odometry, new_distance, wall,
            robot, finder)

class _Lockstep:
    """:func:`simulate_runs`'s step as one :func:`lockstep_kernel` call: the world's constants
    and the robots' memories as the kernel takes them, and the world's bookkeeping after."""

    def __init__(self, world: World, memory: FusionMemory, state: MotionState,
                 explore: Explorer | None = None) -> None:
        s = world.scenario
        self.world = world
        self.explore = explore
        self.explorer = NOT_EXPLORING if explore is None else explore.kernel_args()
        nb = memory.neighbourhood
        self.memory = tuple(a.copy() for a in (
            memory.code, memory.normalised, memory.fusion, memory.position, memory.personal_best,
            memory.personal_best_fusion, nb.position, nb.fusion, nb.robot_id, memory.bound,
            memory.gas))  # the engine's own, written in place
        self.sensing = sense_settings(s.fusion)
        self.state = tuple(getattr(state, name) for name in STATE_FIELDS)
        self.generations = state.generations  # the state's own array, updated in place
        self.control = step_settings(s.pso, s.motion)
        self.lapse = False

    def step(self) -> None:
        """One step of the world and every robot (the world's step k to k + 1)."""
        self.world.step_whole(self._compute)

    def _compute(self, i: StepInputs) -> StepOutputs:
        (heard, self.lapse, senders, origin, payload, truth, odometry, distance, wall, robot,
         finder) = lockstep_kernel(
            i.constants, i.truth, i.odometry, i.distance, i.alive, i.runs, i.flight,
            self.memory, i.sampling, i.period_key, i.roadway, self.lapse, self.sensing, i.ids,
            i.robot_keys, i.seed_keys, i.step, i.step_key, self.state, self.control,
            self.explore is not None, self.explorer)
        self.world.generations = self.generations if self.explore is None \
            else self.explore.generations
        return StepOutputs(heard, senders, origin, payload, truth, odometry, distance, wall,
                           robot, finder)


@functools.cache
def keep_freed_memory() -> bool:
    """Let this process's C allocator (glibc's malloc) keep the memory freed between steps.

    A large swarm's step allocates and frees arrays of megabytes (its rays, its noise): by
    default glibc hands each back to the system and the next step's touches fault its pages in
    again (N = 10,000: about 700 page faults a step). Arrays up to 32 MiB then come from the
    heap, and the heap is trimmed only beyond 256 MiB free. Once per process; False where the C
    library is not glibc (nothing changed)."""
    if platform.system() != 'Linux' or platform.libc_ver()[0] != 'glibc':
        return False
    try:
        libc = ctypes.CDLL('libc.so.6')
    except OSError:
        return False
    m_trim_threshold, m_mmap_threshold = -1, -3  # malloc.h
    return bool(libc.mallopt(m_mmap_threshold, 32 << 20)) and \
        bool(libc.mallopt(m_trim_threshold, 256 << 20))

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

def _shared_scenario(scenarios: Sequence[Scenario], seeds: Sequence[int]) -> Scenario:
    """The one scenario of runs to step together (they may differ in their seed only)."""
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
    return scenario

def simulate_runs(scenarios: Sequence[Scenario], seeds: Sequence[int],
                  faults: Faults | None = None,
                  on_step: Callable[[World], None] | None = None,
                  phases: Phases | None = None) -> list[RunResult]:
    """Several runs of one scenario stepped together, in one world whose runs cannot see each
    other (:class:`World`): each run's outcome, each the one :func:`simulate` gives it alone.

    ``scenarios`` differ in their seed (and so their start poses) only: one per run, with
    ``seeds`` the runs' seeds. With ``phases`` enabled the step is taken part by part
    (:class:`_Phased`, each part timed), else in one compiled call (:class:`_Lockstep`).
    """
    scenario = _shared_scenario(scenarios, seeds)
    phases = phases or Phases()
    keep_freed_memory()
    starts = None if len(scenarios) == 1 else np.stack([s.start_poses for s in scenarios])
    world = World(scenario, int(seeds[0]), faults or Faults(), phases=phases,
                  seeds=tuple(int(v) for v in seeds), starts=starts)
    memory = initial_memory(world.odometry)
    state = initial_state(world.odometry, scenario.pso)
    start = world.odometry.copy()
    start[:, 2] = through_quaternion(start[:, 2])  # as the first odom message has it
    explore = Explorer(scenario, start, world.body.radius) \
        if scenario.motion.search == 'explore' else None
    if on_step is not None:
        on_step(world)
    stepper: _Lockstep | _Phased = _Lockstep(world, memory, state, explore) \
        if not phases.enabled else _Phased(world, memory, state, explore, phases)
    while not world.done:
        stepper.step()
        if on_step is not None:
            on_step(world)
    return world.results()

class _Phased:
    """:func:`simulate_runs`'s step part by part, each part timed (``phases``): the world's
    methods and the robots' functions one after the other, as the nodes call them."""

    def __init__(self, world: World, memory: FusionMemory, state: MotionState,
                 explore: Explorer | None, phases: Phases) -> None:
        n = world.n
        self.world, self.memory, self.state, self.explore = world, memory, state, explore
        self.phases = phases
        self.no_reading, self.no_fresh = np.zeros((n, 3)), np.zeros(n, dtype=bool)
        self.nobody = np.zeros(0, dtype=np.int64)
        self.lapse = False  # the last step sensed: this step's bound and gas reading lapse
        self.nothing_heard = (np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), np.zeros(0),
                              np.zeros(0))

    def step(self) -> None:
        """One step of the world and every robot (the world's step k to k + 1)."""
        world, phases = self.world, self.phases
        obs = world.observe()
        odometry, ranges = transported(obs.odometry, obs.ranges)
        with phases('fusion'):
            pose, sensed, broadcast = self._sense(obs, odometry, ranges)
        with phases('radio'):
            receiver, sender, sent_at, bound, gas = self._hear(obs, sensed, broadcast)
        with phases('pso_apf'):
            memory, explore = self.memory, self.explore
            blind = is_blind(memory.personal_best_fusion, memory.neighbourhood.robot_id)
            goal = None
            if explore is not None:
                goal = explore.step(pose[:, :2], world.ids, receiver, sender, sent_at,
                                    memory.neighbourhood.position,
                                    memory.neighbourhood.fusion > 0, memory.position,
                                    memory.bound, bound, Climb(world.step, memory.gas, gas))
            s = world.scenario
            out = motion_step(self.state, pose, ranges, memory.personal_best,
                              memory.neighbourhood.position, blind, s.pso, s.motion,
                              world.body, world.seed_keys, world.ids, world.step, goal=goal,
                              in_place=True)
        self.state = out.state
        # The robots' count of iterations, as the graph's controllers report it.
        world.generations = self.state.generations if explore is None \
            else explore.generations
        world.advance(out.v, out.omega)

    def _sense(self, obs: Observation, odometry: NDArray[np.float64],
               ranges: NDArray[np.float64]
               ) -> tuple[NDArray[np.float64], bool, NDArray[np.bool_]]:
        """The fusion's sense: (the pose each robot knows, whether any sensed, who sends)."""
        world = self.world
        if obs.readings is None:  # not a sampling step
            fresh, readings = self.no_fresh, self.no_reading
        else:
            fresh, readings = world.alive & obs.reading_ok, obs.readings
        # Where each robot is as it knows it (robust-fusion: the localiser's pose): the
        # place of its reading, its beacon and its range bound, and what it drives on.
        pose = odometry if self.explore is None else self.explore.localise(odometry, ranges)
        sensed = bool(np.count_nonzero(fresh))
        if must_sense(sensed, self.lapse):
            self.memory, broadcast = sense(self.memory, readings, pose, fresh,
                                           world.scenario.fusion)
            broadcast &= world.alive
        else:
            broadcast = self.no_fresh
        self.lapse = sensed
        return pose, sensed, broadcast

    def _hear(self, obs: Observation, sensed: bool, broadcast: NDArray[np.bool_]
              ) -> tuple[Any, ...]:
        """The election of the beacons heard, and the beacons sent: (receiver, sender,
        sent_at, bound, gas) of the beacons heard, as the exploration takes them."""
        world, ids = self.world, self.world.ids
        # Every robot elects, whether it heard a beacon or not (its own best counts).
        receiver, beacon = obs.heard[:, 0], obs.heard[:, 1]
        if obs.inbox is None or len(beacon) == 0:
            best, fusion, sent_at, bound, gas = self.nothing_heard
            sender = self.nobody
        else:
            best, fusion, sent_at, bound, gas = (part[beacon] for part in obs.inbox)
            sender = ids[obs.sender[beacon]]  # the senders' ids within their runs
        # With no beacon heard and no fresh reading nothing can change the election: the
        # own best, its only candidate, stood in the election of the step before (every
        # step elects after it senses), and nothing has changed either since.
        if sensed or len(beacon):
            self.memory = hear_pairs(self.memory, ids, receiver, best, fusion, sender)
        memory = self.memory
        if np.count_nonzero(broadcast):
            world.transmit(np.flatnonzero(broadcast), (memory.personal_best[broadcast],
                                            memory.personal_best_fusion[broadcast],
                                            memory.position[broadcast],
                                            memory.bound[broadcast],
                                            memory.gas[broadcast]))
        else:
            world.transmit(ids[:0])
        return receiver, sender, sent_at, bound, gas
