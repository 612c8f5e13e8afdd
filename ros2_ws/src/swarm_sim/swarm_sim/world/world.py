"""The world of one run: ground truth, sensors, the radio channel and motion, stepped in time.

This is the simulator's single model of a run. The ``world`` node publishes what
:meth:`World.observe` returns and applies the commands it receives with :meth:`World.apply`;
the headless batch engine calls the same methods with the robots' answers computed in-process.

Step k: :meth:`observe` gives every robot its odometry, 16 rays and (every sampling period)
its signal readings at the step's ground truth, and :meth:`deliver` hands each robot the
beacons sent at step k - 1 by senders within ``comm_range`` (and not lost, nor occluded when
occlusion is on). The robots answer; :meth:`apply` moves them for dt (stopping at contact),
integrates their odometry and checks whether one is within the capture radius of the target.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from swarm_pso_apf.keyed_random import Stream, normal, uniform, uniform_at

from swarm_sim.scenario.scenario import Scenario
from swarm_sim.world.rays import add_range_noise, cast_rays, ray_pairs
from swarm_sim.world.robots import clip_commands, move_robots, odometry_update
from swarm_sim.world.signals import sample_signals, walls_crossed
from swarm_sim.world.spatial import pairs_between
from swarm_sim.world.timing import Phases

__all__ = ['Faults', 'Observation', 'World']


@dataclass(frozen=True)
class Faults:
    """Injected faults: beacon loss, occlusion, dropped-out sensors."""

    beacon_loss: float = 0.0  # probability that one beacon misses one receiver (-)
    occlusion: bool = False  # walls between sender and receiver block beacons
    sensor_dropout: float = 0.0  # probability that a robot's signal reading is missing (-)


@dataclass(frozen=True)
class Observation:
    """What every robot senses at one step, (N, ...) each."""

    step: int
    odometry: NDArray[np.float64]  # (N, 3) each robot's own pose estimate
    ranges: NDArray[np.float64]  # (N, 16) proximity readings (m), +inf for no return
    readings: NDArray[np.float64] | None  # (N, 3) gas, RSSI, sound; None off sampling steps
    reading_ok: NDArray[np.bool_]  # (N,) the robot's reading arrived (sensor dropout)


@dataclass
class World:
    """Mutable state of one run; every random draw is keyed by (seed, robot, step, stream)."""

    scenario: Scenario
    seed: int
    faults: Faults = field(default_factory=Faults)
    step: int = 0
    truth: NDArray[np.float64] = field(init=False)
    odometry: NDArray[np.float64] = field(init=False)
    alive: NDArray[np.bool_] = field(init=False)
    distance: NDArray[np.float64] = field(init=False)
    wall_contacts: int = 0
    robot_contacts: int = 0
    found: bool = False
    finder: int = -1
    phases: Phases = field(default_factory=Phases)  # enable to time rays and signals
    _in_wall: NDArray[np.bool_] = field(init=False)
    _in_robot: NDArray[np.bool_] = field(init=False)
    _near: tuple[int, float, NDArray[np.intp]] | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        poses = self.scenario.start_poses
        self.truth = poses.copy()
        self.odometry = poses.copy()  # odom starts aligned with map at deployment (REP 105)
        n = len(poses)
        self.alive = np.ones(n, dtype=bool)
        self.distance = np.zeros(n)
        self._in_wall = np.zeros(n, dtype=bool)
        self._in_robot = np.zeros(n, dtype=bool)
        self.ids = np.arange(n, dtype=np.int64)
        self.samples_every = max(1, round(self.scenario.signals.sample_period
                                          / self.scenario.run.dt))
        self._check_found()

    @property
    def n(self) -> int:
        """Number of robots."""
        return len(self.truth)

    @property
    def sim_time(self) -> float:
        """Simulated time of the current step (s)."""
        return self.step * self.scenario.run.dt

    def is_sampling_step(self, step: int | None = None) -> bool:
        """True when the step starts a sampling period (every sample_period / dt steps)."""
        return (self.step if step is None else step) % self.samples_every == 0

    def observe(self) -> Observation:
        """The sensors of every robot at the current step."""
        s, k = self.scenario, self.step
        rob = s.robots
        with self.phases('rays'):
            # The pairs that the rays test serve the contacts of this step's motion too.
            self._near = (self.step, *ray_pairs(self.truth, s.radii, rob.sensor_range))
            clean = cast_rays(s.grid, self.truth, s.radii, rob.sensor_range,
                              others=self._near[2])
            noise = normal(self.seed, self.ids, k, Stream.RAY_NOISE, 16)
            ranges = add_range_noise(clean, noise, rob.ray_noise_std, rob.sensor_range)
        if self.is_sampling_step():
            return Observation(k, self.odometry.copy(), ranges, *self._sample(k))
        return Observation(k, self.odometry.copy(), ranges, None, np.ones(self.n, dtype=bool))

    def _sample(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        s = self.scenario
        ok = np.ones(self.n, dtype=bool)
        with self.phases('signals'):
            period = k // self.samples_every
            walls = None
            if s.signals.rf.wall_loss > 0 or s.signals.call.wall_factor < 1:
                walls = walls_crossed(s.grid, self.truth[:, :2], s.signals.target)
            sample = sample_signals(self.truth[:, :2], self.ids, period, self.seed, s.signals,
                                    walls)
            readings = np.stack([sample.gas, sample.rf_rssi, sample.sound], axis=-1)
            if self.faults.sensor_dropout > 0:
                u = uniform(self.seed, self.ids, k, Stream.SENSOR_DROPOUT)[:, 0]
                ok = u >= self.faults.sensor_dropout
        return readings, ok

    def deliver(self, senders: NDArray[np.int64], sent_from: NDArray[np.float64]
                ) -> NDArray[np.intp]:
        """Who hears which beacon: pairs (P, 2) (receiver, beacon) for the M beacons sent at
        the previous step, sorted by receiver, then beacon.

        Args:
            senders: (M,) sender ids.
            sent_from: (M, 2) the senders' true positions when they sent (m).
        """
        comm = self.scenario.comm_range
        pairs = pairs_between(self.truth[:, :2], sent_from, comm * (1 + 1e-9))
        r, b = pairs[:, 0], pairs[:, 1]
        d = np.hypot(*(self.truth[r, :2] - sent_from[b]).T)
        heard = (d <= comm) & (self.ids[r] != senders[b]) & self.alive[r]
        if self.faults.beacon_loss > 0:
            u = uniform_at(self.seed, self.ids[r], self.step, Stream.CHANNEL_LOSS, senders[b])
            heard &= u >= self.faults.beacon_loss
        if self.faults.occlusion and heard.any():
            k = np.flatnonzero(heard)
            heard[k] = walls_crossed(self.scenario.grid, self.truth[r[k], :2],
                                     sent_from[b[k]]) == 0
        return np.asarray(pairs[heard])

    def apply(self, v: NDArray[np.float64], omega: NDArray[np.float64]) -> None:
        """Move every live robot by its command for dt and advance to the next step."""
        with self.phases('kinematics'):
            self._apply(v, omega)

    def _apply(self, v: NDArray[np.float64], omega: NDArray[np.float64]) -> None:
        s = self.scenario
        rob = s.robots
        v, omega = clip_commands(v, omega, rob.v_max, rob.omega_max)
        v = np.where(self.alive, v, 0.0)
        omega = np.where(self.alive, omega, 0.0)
        near = self._near[1:] if self._near is not None and self._near[0] == self.step else None
        moved = move_robots(s.grid, self.truth, s.radii, v, omega, s.run.dt, alive=self.alive,
                            near=near)
        travelled = moved.fraction * v * s.run.dt
        turned = moved.fraction * omega * s.run.dt
        noise = normal(self.seed, self.ids, self.step, Stream.ODOMETRY, 2)
        self.odometry = odometry_update(self.odometry, travelled, turned, rob.axle_length,
                                        noise, rob.odometry_noise)
        self.distance += np.hypot(*(moved.poses[:, :2] - self.truth[:, :2]).T)
        self.truth = moved.poses
        self.wall_contacts += int(np.sum(moved.wall_contact & ~self._in_wall))
        self.robot_contacts += int(np.sum(moved.robot_contact & ~self._in_robot))
        self._in_wall, self._in_robot = moved.wall_contact, moved.robot_contact
        self.step += 1
        self._check_found()

    def _check_found(self) -> None:
        if self.found:
            return
        d = np.hypot(*(self.truth[:, :2] - np.asarray(self.scenario.target.position)).T)
        inside = self.alive & (d <= self.scenario.target.capture_radius)
        if inside.any():
            self.found = True
            self.finder = int(np.flatnonzero(inside)[0])

    def mark_lost(self, robot: int) -> None:
        """A robot that stopped answering: it stops, and hears and moves no more."""
        self.alive[robot] = False

    @property
    def done(self) -> bool:
        """The run is over: found, every robot lost, or the step limit reached."""
        return self.found or not self.alive.any() or self.step >= self.scenario.run.max_steps
