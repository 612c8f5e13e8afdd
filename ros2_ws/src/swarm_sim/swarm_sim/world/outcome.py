"""What a run is asked to suffer and what it gives: the injected :class:`Faults`, one step's
:class:`Observation` of every robot, and the run's outcome, :class:`RunResult` (the one that
``summary.json``, ``runs.csv`` and every summary print).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarm_sim.errors import SimError

__all__ = ['Faults', 'Observation', 'RunResult']


@dataclass(frozen=True)
class Faults:
    """Injected faults: beacon loss, occlusion, dropped-out sensors, robots that die.

    Attributes:
        beacon_loss: probability that one beacon misses one receiver (-).
        occlusion: walls between sender and receiver block beacons.
        sensor_dropout: probability that a robot's signal reading is missing (-).
        kill: robots that die (stop, hear and send nothing) at ``kill_at_step``.
        kill_at_step: the first step the killed robots do not take part in (0: never start).
    """

    beacon_loss: float = 0.0
    occlusion: bool = False
    sensor_dropout: float = 0.0
    kill: tuple[int, ...] = ()
    kill_at_step: int = 0

    def __post_init__(self) -> None:
        for name in ('beacon_loss', 'sensor_dropout'):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0.0 <= value <= 1.0):
                msg = f'{name} must be in [0, 1], got {value}'
                raise SimError(msg)
        object.__setattr__(self, 'kill', tuple(int(k) for k in self.kill))
        if any(k < 0 for k in self.kill):
            msg = f'kill: robot ids are >= 0, got {list(self.kill)}'
            raise SimError(msg)
        if self.kill_at_step < 0:
            msg = f'kill_at_step must be >= 0, got {self.kill_at_step}'
            raise SimError(msg)

    def check(self, robots: int) -> None:
        """Raise SimError unless every robot to kill is one of ``robots`` robots."""
        bad = [k for k in self.kill if k >= robots]
        if bad:
            msg = f'kill: no robot {bad[0]} in a swarm of {robots} (ids 0..{robots - 1})'
            raise SimError(msg)

@dataclass(frozen=True)
class Observation:
    """What every robot senses at one step, (N, ...) each, and the beacons it hears.

    Attributes:
        heard: (P, 2) pairs (receiver, beacon): beacon ``b`` of ``inbox`` (sent at the step
            before) reaches robot ``receiver``; sorted by receiver, then beacon.
        sender: (M,) the sender of each beacon in ``inbox``.
        inbox: the beacons sent at the step before, as the driver gave them to
            :meth:`World.transmit` (None when none were sent).
    """

    step: int
    odometry: NDArray[np.float64]  # (N, 3) each robot's own pose estimate
    ranges: NDArray[np.float64]  # (N, 16) proximity readings (m), +inf for no return
    readings: NDArray[np.float64] | None  # (N, 5) gas, RSSI, sound, wind x, y (signals.
    #                                       READING_COLUMNS); None off sampling steps
    reading_ok: NDArray[np.bool_]  # (N,) the robot's reading arrived (sensor dropout)
    heard: NDArray[np.intp]
    sender: NDArray[np.int64]
    inbox: Any

@dataclass(frozen=True)
class RunResult:
    """The outcome of one run, whichever driver ran it (``summary.json``, ``runs.csv``)."""

    scenario: str
    strategy: str
    seed: int
    robots: int
    found: bool
    finder: int  # -1 if not found
    steps: int
    sim_time_s: float
    total_distance_m: float
    contacts: int
    wall_contacts: int
    robot_contacts: int
    first_detection_step: int  # -1 if no robot ever sent a beacon (sensed anything)
    beacons_sent: int
    beacons_delivered: int
    robots_lost: tuple[int, ...]
    generations: float  # PSO iterations (the paper's "iterative generations") per robot, mean
    oracle_steps: float  # T*: the fewest steps any robot could reach the miner in (-1: none)
    efficiency: float  # steps / T* (a miss: the step limit / T*); -1 when T* is -1
    world: str = 'nominal'  # or 'mismatch': the truth below drawn around the belief
    # The truth the run was in (swarm_sim.scenario.mismatch.RANGES): drawn with --world
    # mismatch, the scenario's signals otherwise.
    tag_power_dbm: float = math.nan  # the tag's RSSI at 1 m
    path_loss_exponent: float = math.nan
    shadowing_db: float = math.nan
    burst_interval_s: float = math.nan  # the tag's mean time between bursts
    release_kg_s: float = math.nan  # the miner's gas release
    diffusivity_m2_s: float = math.nan
    call_energy: float = math.nan  # g s of Eq. 10

    def as_dict(self) -> dict[str, Any]:
        """Plain data (JSON): tuples as lists."""
        out = asdict(self)
        out['robots_lost'] = list(self.robots_lost)
        return out
