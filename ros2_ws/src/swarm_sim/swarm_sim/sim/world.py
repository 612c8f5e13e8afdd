"""The world of one run: ground truth, sensors, the radio, faults, contacts and the outcome.

One object owns a whole step, and the batch engine and the ``world`` node are two thin drivers
of it (docs/design.md, "One step, two drivers")::

    obs = world.observe()              # step k: every robot's odometry, 16 rays, (every
                                       # sampling period) signal readings, and the beacons of
                                       # step k - 1 each robot hears: obs.heard into obs.inbox
    ...                                # the robots answer: fusion, beacons, commands
    world.transmit(senders, payload)   # the beacons sent at step k (delivered at k + 1)
    world.advance(v, omega)            # dt of motion, contacts, found, faults: step k + 1

The engine calls it with every robot's answers computed in-process; the node converts
messages to arrays, calls the same methods, and converts back. What a beacon carries is the
driver's business (arrays for the engine, the messages themselves for the node): the world
keeps it as it was given and says who hears which one. :meth:`World.result` is the run's
outcome, the one :class:`RunResult` that ``summary.json``, ``runs.csv`` and every summary print.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray
from swarm_pso_apf.compiled import MOTION_FACTOR, parallel_for
from swarm_pso_apf.geometry import SENSOR_ANGLES
from swarm_pso_apf.keyed_random import Stream, key_array
from swarm_pso_apf.motion import Body

from swarm_sim.errors import SimError
from swarm_sim.scenario.mismatch import truth_values
from swarm_sim.scenario.scenario import Scenario
from swarm_sim.sim.step import StepInputs, StepOutputs
from swarm_sim.world.kernels import world_advance, world_deliver, world_rays
from swarm_sim.world.mine_signals import MineSignals
from swarm_sim.world.motion_kernels import first_within
from swarm_sim.world.oracle import oracle_distances, oracle_steps
from swarm_sim.world.outcome import Faults, Observation, RunResult
from swarm_sim.world.radio_kernels import beacon_origins
from swarm_sim.world.robots import TOLERANCE, Contacts
from swarm_sim.world.signals import NO_MINE, roadway_inputs, signal_constants, world_readings
from swarm_sim.world.timing import Phases

__all__ = ['World']


class KernelConstants(NamedTuple):
    """A world's constants, grouped as its compiled parts take them (``kernels.world_rays``,
    ``world_deliver``, ``world_advance``; the engine's compiled step too)."""

    grid: tuple[NDArray[np.bool_], float, float, float]  # the map's kernel_args
    rays: tuple[Any, ...]  # radii, sensor range, angles, noise stream, noise std, parallel
    radio: tuple[Any, ...]  # comm range, loss stream, beacon loss, occlusion
    motion: tuple[Any, ...]  # dt, tolerance, axle, odometry stream, its noise, the two parallels
    body: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]  # r, v, omega
    target: tuple[float, float, float]  # x, y, capture radius
    signals: tuple[Any, ...]  # the models' constants, source, walls, dropout, its stream, parallel

@dataclass
class _InFlight:
    """Beacons sent at one step, delivered at the next."""

    sender: NDArray[np.int64]  # (M,)
    origin: NDArray[np.float64]  # (M, 2) the senders' true positions when they sent (m)
    payload: Any = None

_NO_PAIRS = np.zeros((0, 2), dtype=np.intp)

_RAY_NOISE = np.array([Stream.RAY_NOISE], dtype=np.uint64)

_ODOMETRY = np.array([Stream.ODOMETRY], dtype=np.uint64)

_NO_ORIGINS = np.zeros((0, 2))

#: No beacon in flight, and no roadway inputs, as a compiled step takes them.
_NO_FLIGHT = (np.zeros(0, dtype=np.int64), np.zeros((0, 2)),
              (np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), np.zeros(0), np.zeros(0)))
_NO_ROADWAY = (np.zeros(0), np.zeros(0), NO_MINE)

def _nothing_in_flight() -> _InFlight:
    return _InFlight(np.zeros(0, dtype=np.int64), np.zeros((0, 2)))

# Shared by every run, never written to (not flagged read-only: the compiled kernels would
# compile a second time for read-only arrays).
_NOTHING_IN_FLIGHT = _nothing_in_flight()

@dataclass
class World:
    """Mutable state of one run, or of several runs of one scenario stepped together; every
    random draw is keyed by (seed, robot, step, stream).

    Runs packed into one world (``seeds``, one per run, with ``starts``, each run's start
    poses) cannot see each other: each robot senses, hears and touches the robots of its own run
    only, draws with its run's seed and its id in the run, and each run keeps its own outcome
    (:meth:`results`) and ends on its own (its robots then stop). Each run is the run it would be
    alone, bit for bit. ``robots`` of the world is then runs x robots of the scenario: run r
    owns ``runs[r]:runs[r + 1]``; ``ids`` are the robots' ids within their run. The outcome
    attributes (``found``, ``finder``, ...) are those of run 0.
    """

    scenario: Scenario
    seed: int
    faults: Faults = field(default_factory=Faults)
    phases: Phases = field(default_factory=Phases)  # enable to time the parts of a step
    seeds: tuple[int, ...] = ()  # one per run (default: the one run of ``seed``)
    starts: NDArray[np.float64] | None = None  # (R, N, 3) each run's start poses
    step: int = field(init=False, default=0)
    truth: NDArray[np.float64] = field(init=False)
    odometry: NDArray[np.float64] = field(init=False)
    alive: NDArray[np.bool_] = field(init=False)
    distance: NDArray[np.float64] = field(init=False)
    contacts: Contacts = field(init=False)
    generations: NDArray[np.int64] = field(init=False)  # (N,) PSO iterations, as reported
    _air: _InFlight = field(init=False, default_factory=_nothing_in_flight)
    _near: tuple[int, float, NDArray[np.intp]] | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        s = self.scenario
        self.faults.check(s.robots.count)
        self.seeds = tuple(int(v) for v in self.seeds) or (int(self.seed),)
        count, per_run = len(self.seeds), s.robots.count
        poses = s.start_poses if self.starts is None else np.asarray(
            self.starts, dtype=np.float64).reshape(-1, 3)
        if len(poses) != count * per_run:
            msg = f'World: {count} runs of {per_run} robots need {count * per_run} start poses'
            raise SimError(msg)
        self.truth = poses.copy()
        self._start_poses = poses.copy()
        self._oracle: list[float] | None = None
        self.odometry = poses.copy()  # odom starts aligned with map at deployment (REP 105)
        n = len(poses)
        self.runs = np.arange(count + 1, dtype=np.intp) * per_run
        self.run_of = np.repeat(np.arange(count), per_run)
        self.ids = np.tile(np.arange(per_run, dtype=np.int64), count)
        self.robot_seeds = np.repeat(np.asarray(self.seeds, dtype=np.int64), per_run)
        # The draws' seed as the kernels take it: the run's (1,), or each robot's run's (N,).
        self.seed_keys = key_array(self.seed) if count == 1 else self.robot_seeds.view(np.uint64)
        self.robot_keys = self.ids.view(np.uint64)
        self._step_array = np.zeros(1, dtype=np.uint64)
        self.body = s.body if count == 1 else Body(
            np.tile(s.body.radius, count), np.tile(s.body.v_max, count),
            np.tile(s.body.omega_max, count))
        self._radii = np.tile(s.radii, count)
        self.alive = np.ones(n, dtype=bool)
        self.distance = np.zeros(n)
        self.generations = np.zeros(n, dtype=np.int64)
        self._contacts = [Contacts(per_run) for _ in range(count)]
        self.contacts = self._contacts[0]
        self._found = np.zeros(count, dtype=bool)
        self._all_found = False
        self._finder = np.full(count, -1, dtype=np.int64)
        self._first_detection = np.full(count, -1, dtype=np.int64)
        self._sent = np.zeros(count, dtype=np.int64)
        self._delivered = np.zeros(count, dtype=np.int64)
        self._results: list[RunResult | None] = [None] * count
        self.samples_every = max(1, round(s.signals.sample_period / s.run.dt))
        self._all_ok = np.ones(n, dtype=bool)  # every reading arrived (never written to)
        self._parallel = parallel_for(n)
        self._target = (float(s.target.position[0]), float(s.target.position[1]),
                        float(s.target.capture_radius))
        # The world's constants as its compiled parts take them (kernels.world_rays, ...).
        self.kernel_constants = KernelConstants(
            grid=s.grid.kernel_args,
            rays=(self._radii, float(s.robots.sensor_range), SENSOR_ANGLES, _RAY_NOISE,
                  float(s.robots.ray_noise_std), self._parallel),
            radio=(float(s.comm_range), np.uint64(Stream.CHANNEL_LOSS),
                   float(self.faults.beacon_loss), bool(self.faults.occlusion)),
            motion=(float(s.run.dt), TOLERANCE, float(s.robots.axle_length), _ODOMETRY,
                    float(s.robots.odometry_noise), self._parallel,
                    parallel_for(n, MOTION_FACTOR)),
            body=(self.body.radius, self.body.v_max, self.body.omega_max), target=self._target,
            signals=(signal_constants(s.signals), np.asarray(s.signals.target, dtype=np.float64),
                     s.signals.counts_walls,
                     float(self.faults.sensor_dropout), np.uint64(Stream.SENSOR_DROPOUT),
                     self._parallel))
        # A plain tuple for the compiled step: numba types a named tuple argument on every
        # call (slow).
        self._constants = tuple(self.kernel_constants)
        self._period_array = np.zeros(1, dtype=np.uint64)
        #: The mine models' state (filaments, sensors, shadowing, bouts, anemometers), or None
        #: when the scenario's signals are the paper's and the steady roadway ones.
        self.mine = MineSignals(
            s.signals, s.fields, s.grid,
            np.asarray(self.seeds, dtype=np.int64).view(np.uint64), self.run_of,
            self.robot_keys, self.seed_keys, self.samples_every, s.run.max_steps) \
            if s.signals.as_a_mine else None
        self._check_found()
        self._apply_kills()

    @property
    def n(self) -> int:
        """Number of robots (of every run)."""
        return len(self.truth)

    @property
    def found(self) -> bool:
        """Run 0: a robot came within the capture radius of the target."""
        return bool(self._found[0])

    @property
    def finder(self) -> int:
        """Run 0: the robot that found the target, -1 while none."""
        return int(self._finder[0])

    @property
    def first_detection_step(self) -> int:
        """Run 0: the step of the first beacon sent, -1 while none."""
        return int(self._first_detection[0])

    @property
    def beacons_sent(self) -> int:
        """Run 0: beacons sent so far."""
        return int(self._sent[0])

    @property
    def beacons_delivered(self) -> int:
        """Run 0: beacons delivered so far (one per receiver)."""
        return int(self._delivered[0])

    @property
    def sim_time(self) -> float:
        """Simulated time of the current step (s)."""
        return self.step * self.scenario.run.dt

    def is_sampling_step(self, step: int | None = None) -> bool:
        """True when the step starts a sampling period (every sample_period / dt steps)."""
        return (self.step if step is None else step) % self.samples_every == 0

    # --- the step ---------------------------------------------------------------------------

    def observe(self) -> Observation:
        """Step k's sensors, and the beacons of step k - 1 each robot hears."""
        c, k = self.kernel_constants, self.step
        with self.phases('rays'):
            # The pairs that the rays test serve the contacts of this step's motion too.
            reach, pairs, ranges = world_rays(
                c.grid, c.rays, self.truth, self.seed_keys, self.robot_keys, self._step_key(k),
                self.runs)
            self._near = (k, reach, pairs)
        readings, ok = self.readings()
        air = self._take_air()
        with self.phases('radio'):
            heard = self._deliver(air.sender, air.origin)
        self._count_delivered(heard)
        return Observation(k, self.odometry.copy(), ranges, readings, ok, heard, air.sender,
                           air.payload)

    def transmit(self, senders: NDArray[np.int64], payload: Any = None) -> None:
        """The beacons robots ``senders`` (M,) sent at this step, to be heard at the next.

        ``payload`` is whatever the driver's beacons are (indexable by beacon, in the order of
        ``senders``); :meth:`observe` hands it back as ``inbox`` with who hears which. A beacon
        from a robot that is not alive is not sent. ``senders`` are robots of the world (their
        index, ascending when runs are stepped together), not ids within a run.
        """
        senders = np.asarray(senders, dtype=np.int64).reshape(-1)
        if len(senders) == 0:  # nothing sent (most steps)
            self._air = _InFlight(senders, _NO_ORIGINS, payload)
            return
        if not np.all((senders >= 0) & (senders < self.n)):
            msg = f'transmit: sender ids must be robots of the run (0..{self.n - 1})'
            raise SimError(msg)
        if len(self.seeds) > 1 and np.any(np.diff(senders) < 0):
            msg = 'transmit: the senders of runs stepped together must be in ascending order'
            raise SimError(msg)
        self._put_air(senders, beacon_origins(self.truth, self.alive, senders), payload)

    def readings(self) -> tuple[NDArray[np.float64] | None, NDArray[np.bool_]]:
        """This step's signal readings (N, 3) and which of them arrived (sensor dropout); off
        the sampling steps (None, all arrived)."""
        k = self.step
        return self._sample(k) if k % self.samples_every == 0 else (None, self._all_ok)

    def step_whole(self, compute: Callable[[StepInputs], StepOutputs]) -> None:
        """A whole step computed in one call (the batch engine's compiled step,
        :func:`swarm_sim.batch.engine.lockstep_kernel`): ``compute`` takes this step's inputs
        (:class:`StepInputs`) and returns what :meth:`observe`, :meth:`transmit` and
        :meth:`advance` would have made of them (:class:`StepOutputs`); the world keeps its
        books as those three do (beacons delivered and sent, contacts, found, kills)."""
        k = self.step
        sampling = self.is_sampling_step(k)
        air = self._take_air()
        flight = _NO_FLIGHT if len(air.sender) == 0 else (air.sender, air.origin, air.payload)
        out = compute(StepInputs(
            self._constants, self.truth, self.odometry, self.distance, self.alive, self.runs,
            flight, sampling, self.period_key(k), self.signal_inputs() if sampling
            else _NO_ROADWAY, self.ids, self.robot_keys, self.seed_keys, np.uint64(k),
            self._step_key(k)))
        self._count_delivered(out.heard)
        self._put_air(out.senders, out.origin, out.payload)
        self._moved(out.truth, out.odometry, out.distance, out.wall, out.robot, out.finder)

    # The world's books of a step, as observe, transmit, advance and step_whole keep them.

    def _take_air(self) -> _InFlight:
        """The beacons in flight, handed over once (to be delivered at this step)."""
        air, self._air = self._air, _NOTHING_IN_FLIGHT
        return air

    def _count_delivered(self, heard: NDArray[np.intp]) -> None:
        """Count the (receiver, beacon) pairs delivered at this step."""
        if len(self.seeds) == 1:
            self._delivered[0] += len(heard)
        elif len(heard):
            self._delivered += np.bincount(self.run_of[heard[:, 0]], minlength=len(self.seeds))

    def _put_air(self, senders: NDArray[np.int64], origin: NDArray[np.float64],
                payload: Any) -> None:
        """The beacons of :meth:`transmit`, checked, sent from ``origin`` (M, 2) (NaN: a dead
        sender's, heard by nobody): counted, and in flight to the next step."""
        live = senders[self.alive[senders]]
        if len(self.seeds) == 1:  # one run: no array operations
            if len(live) and self._first_detection[0] < 0:
                self._first_detection[0] = self.step
            self._sent[0] += len(live)
        else:
            sent = np.bincount(self.run_of[live], minlength=len(self.seeds))
            self._first_detection[(sent > 0) & (self._first_detection < 0)] = self.step
            self._sent += sent
        self._air = _InFlight(senders, origin, payload)

    def advance(self, v: NDArray[np.float64], omega: NDArray[np.float64]) -> None:
        """Move every live robot by its command for dt; step k + 1 begins (found, kills; with
        runs stepped together, a run that is over keeps its outcome and its robots stop)."""
        with self.phases('kinematics'):
            moved = self._move(v, omega)
        self._moved(*moved)

    def _moved(self, truth: NDArray[np.float64], odometry: NDArray[np.float64],
              distance: NDArray[np.float64], wall: NDArray[np.bool_],
              robot: NDArray[np.bool_], finder: NDArray[np.intp] | None = None) -> None:
        """The motion of :meth:`advance` done: the new poses, odometry and distances, who was
        stopped by a wall or a robot, and (when known) each run's first robot within the
        capture radius (:func:`first_within` of the new poses); step k + 1 begins."""
        self.truth, self.odometry, self.distance = truth, odometry, distance
        if len(self.seeds) == 1:
            self.contacts.add(wall, robot)
        else:
            for r, contacts in enumerate(self._contacts):
                a, b = self.runs[r], self.runs[r + 1]
                contacts.add(wall[a:b], robot[a:b])
        self.step += 1
        self._check_found(finder)
        self._apply_kills()
        if len(self.seeds) > 1:
            for over in np.flatnonzero(self._over()):
                if self._results[over] is None:
                    self._results[over] = self._result(int(over))
                    self.alive[self.runs[over]:self.runs[over + 1]] = False

    def mark_lost(self, robot: int) -> None:
        """A robot that stopped answering: it stops, and hears and moves no more."""
        self.alive[robot] = False

    def _over(self) -> NDArray[np.bool_]:
        """(R,) each run is over: found, every robot lost, or the step limit reached."""
        if self.step >= self.scenario.run.max_steps:
            return np.ones(len(self.seeds), dtype=bool)
        return self._found | ~np.logical_or.reduceat(self.alive, self.runs[:-1])

    @property
    def done(self) -> bool:
        """The run is over (every run): found, every robot lost, or the step limit reached."""
        if len(self.seeds) == 1:
            return bool(self._found[0]) or not np.count_nonzero(self.alive) \
                or self.step >= self.scenario.run.max_steps
        return all(r is not None for r in self._results)

    def run_over(self, r: int) -> bool:
        """Run ``r`` is over (its outcome is kept; with one run: :attr:`done`)."""
        return self.done if len(self.seeds) == 1 else self._results[r] is not None

    def result(self) -> RunResult:
        """The run's outcome as it stands (at the end: the run's); of run 0."""
        return self.results()[0]

    def results(self) -> list[RunResult]:
        """Each run's outcome: at its end for a run that is over, else as it stands."""
        return [r if r is not None else self._result(i) for i, r in enumerate(self._results)]

    def _result(self, r: int) -> RunResult:
        s = self.scenario
        a, b = self.runs[r], self.runs[r + 1]
        contacts = self._contacts[r]
        return RunResult(
            scenario=s.name, strategy=s.strategy, seed=self.seeds[r], robots=int(b - a),
            found=bool(self._found[r]), finder=int(self._finder[r]), steps=self.step,
            sim_time_s=round(self.sim_time, 6), total_distance_m=float(self.distance[a:b].sum()),
            contacts=contacts.total, wall_contacts=contacts.wall, robot_contacts=contacts.robot,
            first_detection_step=int(self._first_detection[r]), beacons_sent=int(self._sent[r]),
            beacons_delivered=int(self._delivered[r]),
            robots_lost=tuple(int(i) for i in np.flatnonzero(~self.alive[a:b])),
            generations=round(float(self.generations[a:b].mean()), 3),
            oracle_steps=(oracle := self.t_star()[r]),
            efficiency=-1.0 if oracle < 0 else round(
                (self.step if self._found[r] else s.run.max_steps) / max(oracle, 1.0), 3),
            world=s.world, **truth_values(s.signals))

    def t_star(self) -> list[float]:
        """Each run's T*: the fewest steps in which one of its robots, driving at full speed
        along the shortest free path from its start, could come within the capture radius of
        the miner (:mod:`swarm_sim.world.oracle`); -1 when none can."""
        if self._oracle is None:
            s = self.scenario
            x, y, capture = self._target
            dist = oracle_distances(~s.grid.occupied, s.grid.origin, s.grid.resolution,
                                    self._radii, self._start_poses, (x, y),
                                    capture)
            self._oracle = [oracle_steps(dist[a:b], self.body.v_max[a:b], s.run.dt)
                            for a, b in zip(self.runs[:-1], self.runs[1:], strict=True)]
        return self._oracle

    # --- parts of the step ------------------------------------------------------------------

    def _sample(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        c = self.kernel_constants
        with self.phases('signals'):
            gas_road, road, mine = self.signal_inputs()
            return world_readings(  # type: ignore[no-any-return]
                c.grid, c.signals, self.truth, self.seed_keys, self.robot_keys,
                self.period_key(k), np.uint64(k), gas_road, road, mine)

    def signal_inputs(self) -> tuple[NDArray[np.float64], NDArray[np.float64], Any]:
        """What the signal models take at the robots' true positions at this (sampling) step:
        from the scenario's solved fields the roadway gas and the roadway distances
        (:func:`swarm_sim.world.signals.roadway_inputs`; (0,) each for the other models) and,
        with a mine's models on, the gas as the sensors give it and their other inputs
        (:meth:`MineSignals.inputs`, the models one period on: once per sampling step)."""
        s = self.scenario
        gas_road, road = roadway_inputs(np.ascontiguousarray(self.truth[:, :2]), s.signals,
                                        s.fields)
        if self.mine is None:
            return gas_road, road, NO_MINE
        gas, mine = self.mine.inputs(self.step, self.truth, gas_road)
        return gas, road, mine

    def period_key(self, k: int) -> NDArray[np.uint64]:
        """The sampling period of step ``k`` as the signal kernels' keys take it (one array,
        rewritten: it is not kept)."""
        self._period_array[0] = k // self.samples_every
        return self._period_array

    def _deliver(self, senders: NDArray[np.int64], origin: NDArray[np.float64]
                 ) -> NDArray[np.intp]:
        """(P, 2) (receiver, beacon) pairs: live receivers within comm range of where the
        beacon was sent, not its sender, not lost, not occluded (when occlusion is on)."""
        if len(senders) == 0:
            return _NO_PAIRS
        c = self.kernel_constants
        return world_deliver(  # type: ignore[no-any-return]
            c.grid, c.radio, self.truth, self.alive, senders, origin, self.runs,
            self.seed_keys, self.robot_keys, np.uint64(self.step))

    def _move(self, v: NDArray[np.float64], omega: NDArray[np.float64]
              ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                         NDArray[np.bool_], NDArray[np.bool_], NDArray[np.intp]]:
        c = self.kernel_constants
        near_reach, near = (self._near[1], self._near[2]) \
            if self._near is not None and self._near[0] == self.step else (-1.0, _NO_PAIRS)
        return world_advance(  # type: ignore[no-any-return]
            c.grid, c.motion, c.body, c.target, self.truth, self.odometry,
            np.ascontiguousarray(v, dtype=np.float64).reshape(-1),
            np.ascontiguousarray(omega, dtype=np.float64).reshape(-1), self.alive, near_reach,
            near, self.seed_keys, self.robot_keys, self._step_key(self.step), self.distance,
            self.runs)

    def _check_found(self, finder: NDArray[np.intp] | None = None) -> None:
        if self._all_found:
            return
        if finder is None:
            finder = first_within(self.truth, self.alive, *self._target, self.runs)
        if len(finder) == 1:  # one run (the common case: no array operations)
            if finder[0] >= 0:
                self._found[0], self._finder[0], self._all_found = True, finder[0], True
            return
        new = (finder >= 0) & ~self._found
        self._found |= new
        self._finder[new] = finder[new]
        self._all_found = bool(self._found.all())

    def _apply_kills(self) -> None:
        f = self.faults
        if f.kill and self.step >= f.kill_at_step:
            self.alive[(self.runs[:-1, None] + np.asarray(f.kill)).reshape(-1)] = False

    def _step_key(self, step: int) -> NDArray[np.uint64]:
        """The step as the kernels' keys take it (one array, rewritten: it is not kept)."""
        self._step_array[0] = step
        return self._step_array
