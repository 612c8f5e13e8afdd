"""The headless batch engine: one run of the whole swarm, stepped without ROS.

A thin driver of :class:`swarm_sim.sim.world.World`: every robot's answers are computed
in-process with the kernels the nodes call (:mod:`swarm_sim.batch.robot_step`: the fusion
node's :mod:`swarm_fusion.fusion`, the controller's :func:`swarm_pso_apf.motion.step_kernel`,
robust-fusion's localiser and exploration), for all robots at once, in the lockstep graph's
order: observe, sense, hear, transmit, move. The same scenario, seed and faults give the same
run as ``swarm run`` in lockstep.
"""

from __future__ import annotations

import ctypes
import functools
import platform
from collections.abc import Callable, Sequence

import numpy as np
from numba import njit
from swarm_fusion.frames import raw_readings
from swarm_fusion.fusion import FusionMemory, initial_memory, sense_settings
from swarm_pso_apf.geometry import through_quaternion
from swarm_pso_apf.motion import STATE_FIELDS, MotionState, initial_state, step_settings

from swarm_sim.batch.explorer import NOT_EXPLORING, Explorer
from swarm_sim.batch.plugin import PluginRobots
from swarm_sim.batch.robot_step import robots_hear, robots_move, robots_sense
from swarm_sim.errors import SimError
from swarm_sim.scenario.scenario import Scenario
from swarm_sim.sim.step import StepInputs, StepOutputs
from swarm_sim.sim.world import World
from swarm_sim.world.kernels import world_advance, world_deliver, world_rays
from swarm_sim.world.outcome import Faults, RunResult
from swarm_sim.world.radio_kernels import beacon_origins
from swarm_sim.world.signals import world_readings
from swarm_sim.world.timing import Phases

__all__ = ['keep_freed_memory', 'lockstep_kernel', 'simulate', 'simulate_runs']

#: No beacon in flight: the payload's parts (personal best, its fusion, position, bound, gas).
_NO_PAYLOAD = (np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), np.zeros(0), np.zeros(0))
#: ... and a plug-in strategy's beacons' (those, then the sender's RSSI, sound and wind).
_NO_PLUGIN_PAYLOAD = (*_NO_PAYLOAD, np.zeros(0), np.zeros(0), np.zeros((0, 2)))
#: No plug-in strategy's goals (:func:`robots_move`).
_NO_GOALS = np.zeros((0, 2))


@njit(cache=True)
def lockstep_kernel(  # type: ignore[no-untyped-def]
        world, truth, odometry, distance, alive, runs, air, memory, sampling, period_key,
        roadway, lapse, sensing, ids, robot_keys, seed_keys, step, step_key, state, control,
        exploring, explorer):
    """One lockstep step of the whole swarm in one compiled call: the world's rays, readings
    (on a ``sampling`` step: the sampling period ``period_key``, ``roadway`` the roadway
    models' and the mine models' inputs) and delivery, the robots' step
    (:mod:`swarm_sim.batch.robot_step`: sense, hear, move), the beacons sent, and the world's
    motion, in the graph's order.

    ``world`` is the world's ``kernel_constants`` and ``air`` its beacons in flight (sender,
    origin, payload), as :meth:`World.step_whole` gives them; the world's parts are its own
    (``kernels.world_rays``, ``world_deliver``, ``world_advance``). The robots' bundles are
    :class:`_Robots`' (``memory`` and ``state`` updated in place). Returns (heard, sensed,
    senders, origin, payload, truth, odometry, distance, wall, robot, finder): the pairs
    delivered, whether any robot sensed, the beacons sent, the motion.
    """
    grid, rays, radio, motion, body, target, signals = world  # World.kernel_constants
    air_sender, air_origin, payload = air
    # World.observe: the rays (and the pairs of robots they test), the beacons delivered.
    reach, pairs, ranges = world_rays(grid, rays, truth, seed_keys, robot_keys, step_key,
                                      runs)
    if len(air_sender) == 0:
        heard = np.zeros((0, 2), dtype=np.intp)
    else:
        heard = world_deliver(grid, radio, truth, alive, air_sender, air_origin, runs,
                              seed_keys, robot_keys, step)
    if sampling:
        gas_road, road, mine = roadway
        readings, arrived = world_readings(grid, signals, truth, seed_keys, robot_keys,
                                           period_key, step, gas_road, road, mine)
        fresh = alive & arrived
    else:
        readings, fresh = np.zeros((len(truth), 5)), np.zeros(len(truth), dtype=np.bool_)
    pose, ranges, sensed, broadcast = robots_sense(odometry, ranges, readings, fresh, alive,
                                                   lapse, memory, sensing, exploring, explorer)
    senders, sent = robots_hear(heard, sensed, broadcast, air_sender, payload, ids, memory)
    origin = beacon_origins(truth, alive, senders)  # World.transmit
    _radii, _range, _angles, _stream, _std, parallel = rays  # parallel: also the controller's
    v, omega = robots_move(pose, ranges, heard, air_sender, payload, ids, memory, state,
                           control, body, parallel, exploring, explorer, seed_keys, robot_keys,
                           step, _NO_GOALS)
    new_truth, new_odometry, new_distance, wall, robot, finder = world_advance(
        grid, motion, body, target, truth, odometry, v, omega, alive, reach, pairs,
        seed_keys, robot_keys, step_key, distance, runs)
    return (heard, sensed, senders, origin, sent, new_truth, new_odometry, new_distance, wall,
            robot, finder)


class _Robots:
    """Every robot's localiser, fusion, exploration and controller for :func:`simulate_runs`,
    as the compiled robots' step takes them (:mod:`swarm_sim.batch.robot_step`): one step in
    one compiled call with the world's (:meth:`step_whole`), or part by part through the
    world's methods, each part timed (:meth:`step_parts`). The same robots' step both ways."""

    def __init__(self, world: World, memory: FusionMemory, state: MotionState,
                 explore: Explorer | None = None, plugin: PluginRobots | None = None) -> None:
        s = world.scenario
        self.world = world
        self.explore = explore
        self.plugin = plugin
        self.explorer = NOT_EXPLORING if explore is None else explore.kernel_args()
        # A plug-in strategy that localises: the localiser's part of the exploration's bundle.
        self.localising = plugin is not None and plugin.localiser is not None
        if plugin is not None and plugin.localiser is not None:
            self.explorer = plugin.localiser
        nb = memory.neighbourhood
        self.memory = tuple(a.copy() for a in (
            memory.code, memory.normalised, memory.fusion, memory.position, memory.personal_best,
            memory.personal_best_fusion, nb.position, nb.fusion, nb.robot_id, memory.bound,
            memory.gas))  # the engine's own, written in place
        self.sensing = sense_settings(s.fusion)
        self.state = tuple(getattr(state, name) for name in STATE_FIELDS)
        self.generations = state.generations  # the state's own array, updated in place
        self.control = step_settings(s.pso, s.motion)
        self.lapse = False  # the last step sensed: this step's bound and gas reading lapse
        n = world.n
        self.no_reading, self.no_fresh = np.zeros((n, 5)), np.zeros(n, dtype=bool)

    def step_whole(self) -> None:
        """One step of the world and every robot in one compiled call (a plug-in strategy's
        runs part by part: its step is Python)."""
        if self.plugin is not None:
            self.step_parts(Phases())
            return
        self.world.step_whole(self._compute)

    def _compute(self, i: StepInputs) -> StepOutputs:
        (heard, self.lapse, senders, origin, payload, truth, odometry, distance, wall, robot,
         finder) = lockstep_kernel(
            i.constants, i.truth, i.odometry, i.distance, i.alive, i.runs, i.flight,
            self.memory, i.sampling, i.period_key, i.roadway, self.lapse, self.sensing, i.ids,
            i.robot_keys, i.seed_keys, i.step, i.step_key, self.state, self.control,
            self.explore is not None, self.explorer)
        self._count_generations()
        return StepOutputs(heard, senders, origin, payload, truth, odometry, distance, wall,
                           robot, finder)

    def step_parts(self, phases: Phases) -> None:
        """One step through the world's observe, transmit and advance, the robots' parts
        timed as ``fusion``, ``radio`` and ``pso_apf`` (the world times its own)."""
        w = self.world
        obs = w.observe()
        if obs.readings is None:  # not a sampling step
            readings, fresh = self.no_reading, self.no_fresh
        else:
            readings, fresh = obs.readings, w.alive & obs.reading_ok
        plugin = self.plugin
        payload = (_NO_PAYLOAD if plugin is None else _NO_PLUGIN_PAYLOAD) \
            if obs.inbox is None else obs.inbox
        heard_payload = payload[:5]  # the project's kernels take the fusion's parts
        exploring = self.explore is not None
        with phases('fusion'):
            pose, ranges, sensed, broadcast = robots_sense(
                obs.odometry, obs.ranges, readings, fresh, w.alive, self.lapse, self.memory,
                self.sensing, exploring or self.localising, self.explorer)
            self.lapse = sensed
        with phases('radio'):
            senders, sent = robots_hear(obs.heard, sensed, broadcast, obs.sender,
                                        heard_payload, w.ids, self.memory)
            if plugin is not None:  # its beacons carry the step's raw readings too
                raw = raw_readings(readings, fresh, pose[:, 2])
                sent = (*sent, *(a[senders] for a in raw))
            w.transmit(senders, sent)
        with phases('pso_apf'):
            goals = _NO_GOALS if plugin is None else plugin.goals(
                w.step, pose, ranges, self.memory, raw, obs.heard, obs.sender, payload)
            c = w.kernel_constants
            _radii, _range, _angles, _stream, _std, parallel = c.rays
            v, omega = robots_move(pose, ranges, obs.heard, obs.sender, heard_payload, w.ids,
                                   self.memory, self.state, self.control, c.body, parallel,
                                   exploring, self.explorer, w.seed_keys, w.robot_keys,
                                   np.uint64(w.step), goals)
        self._count_generations()
        w.advance(v, omega)

    def _count_generations(self) -> None:
        """The robots' count of iterations, as the graph's controllers report it."""
        self.world.generations = self.generations if self.explore is None \
            else self.explore.generations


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
                other.strategy != scenario.strategy or other.world != scenario.world:
            msg = 'simulate_runs: runs stepped together must share their scenario'
            raise SimError(msg)
    if len(scenarios) > 1 and scenario.world != 'nominal':
        msg = 'simulate_runs: runs in worlds not as believed (each its own truth) step alone'
        raise SimError(msg)
    return scenario

def simulate_runs(scenarios: Sequence[Scenario], seeds: Sequence[int],
                  faults: Faults | None = None,
                  on_step: Callable[[World], None] | None = None,
                  phases: Phases | None = None) -> list[RunResult]:
    """Several runs of one scenario stepped together, in one world whose runs cannot see each
    other (:class:`World`): each run's outcome, each the one :func:`simulate` gives it alone.

    ``scenarios`` differ in their seed (and so their start poses) only: one per run, with
    ``seeds`` the runs' seeds. With ``phases`` enabled the step is taken part by part, each
    part timed, else in one compiled call (:class:`_Robots`).
    """
    scenario = _shared_scenario(scenarios, seeds)
    phases = phases or Phases()
    keep_freed_memory()
    starts = None if len(scenarios) == 1 else np.stack([s.start_poses for s in scenarios])
    world = World(scenario, int(seeds[0]), faults or Faults(), phases=phases,
                  seeds=tuple(int(v) for v in seeds), starts=starts)
    start = world.odometry.copy()
    start[:, 2] = through_quaternion(start[:, 2])  # as the first odom message has it
    explore = Explorer(scenario, start, world.body.radius) \
        if scenario.motion.search == 'explore' else None
    plugin = PluginRobots(world, start) if scenario.motion.search == 'external' else None
    robots = _Robots(world, initial_memory(world.odometry),
                     initial_state(world.odometry, scenario.pso), explore, plugin)
    if on_step is not None:
        on_step(world)
    while not world.done:
        if phases.enabled:
            robots.step_parts(phases)
        else:
            robots.step_whole()
        if on_step is not None:
            on_step(world)
    return world.results()
