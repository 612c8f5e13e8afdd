"""The headless batch engine: one run of the whole swarm, stepped without ROS.

Every model is the one the nodes call: :class:`swarm_sim.world.world.World` for the world side (what
the ``world`` node runs), :mod:`swarm_fusion.fusion` for each robot's fusion (what the
``fusion`` node runs) and :func:`swarm_pso_apf.motion.motion_step` for its controller (what
the ``controller`` node runs), called for all robots at once. The order within a step is the
lockstep graph's: observe, deliver the beacons of the previous step, sense, broadcast, hear,
move; so the same scenario and seed give the same run as ``swarm run`` in lockstep.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from swarm_fusion.fusion import hear_pairs, initial_memory, is_blind, sense
from swarm_pso_apf.control import through_quaternion
from swarm_pso_apf.motion import initial_state, motion_step

from swarm_sim.scenario.scenario import Scenario
from swarm_sim.world.timing import Phases
from swarm_sim.world.world import Faults, Observation, World

__all__ = ['RunResult', 'as_transported', 'simulate']


@dataclass
class RunResult:
    """Outcome and metrics of one run."""

    found: bool
    finder: int
    steps: int
    sim_time_s: float
    total_distance_m: float
    contacts: int
    wall_contacts: int
    robot_contacts: int
    first_detection_step: int  # -1 if no robot ever sensed anything
    beacons_sent: int
    beacons_delivered: int
    robots_lost: list[int]
    trajectory: NDArray[np.float64] | None = field(default=None, repr=False)  # (K+1, N, 3)


def as_transported(obs: Observation) -> Observation:
    """The observation as the robots' nodes receive it: ranges as float32 (LaserScan) and
    headings through the Odometry quaternion; so that batch and graph runs agree exactly."""
    odom = obs.odometry.copy()
    odom[:, 2] = through_quaternion(odom[:, 2])
    ranges = obs.ranges.astype(np.float32).astype(np.float64)
    return Observation(obs.step, odom, ranges, obs.readings, obs.reading_ok)


def simulate(scenario: Scenario, seed: int | None = None, faults: Faults | None = None,
             keep_trajectory: bool = False, kill: dict[int, int] | None = None,
             on_step: Callable[[World], None] | None = None,
             phases: Phases | None = None) -> RunResult:
    """Run one search to the end (found, all lost, or the step limit).

    Args:
        seed: the run's seed (default: the scenario's).
        faults: beacon loss, occlusion, sensor dropout.
        kill: {robot: step} robots that die (stop answering) at a step.
        on_step: called with the world after every step (progress bars).
        phases: an enabled :class:`Phases` collects the wall time of each part of a step
            (rays, signals, radio, fusion, pso_apf, kinematics).
    """
    seed = scenario.seed if seed is None else seed
    phases = phases or Phases()
    world = World(scenario, seed, faults or Faults(), phases=phases)
    n = world.n
    ids = world.ids
    memory = initial_memory(world.odometry)
    state = initial_state(world.odometry, scenario.pso)
    senders = np.zeros(0, dtype=np.int64)
    sent_from = np.zeros((0, 2))
    sent_best = np.zeros((0, 2))
    sent_fusion = np.zeros(0)
    first_detection = -1
    beacons_sent = beacons_delivered = 0
    trajectory = [world.truth.copy()] if keep_trajectory else []
    kill = kill or {}
    while not world.done:
        for robot, at in kill.items():
            if at == world.step:
                world.mark_lost(robot)
        obs = as_transported(world.observe())
        with phases('radio'):
            heard = world.deliver(senders, sent_from)
        beacons_delivered += len(heard)
        with phases('fusion'):
            fresh = world.alive & obs.reading_ok & (obs.readings is not None)
            readings = obs.readings if obs.readings is not None else np.zeros((n, 3))
            memory, broadcast = sense(memory, readings, obs.odometry, fresh, scenario.fusion)
            broadcast &= world.alive
        if first_detection < 0 and broadcast.any():
            first_detection = world.step
        with phases('radio'):
            receiver, beacon = heard[:, 0], heard[:, 1]
            memory = hear_pairs(memory, ids, receiver, sent_best[beacon], sent_fusion[beacon],
                                senders[beacon])
            senders = ids[broadcast]
            sent_from = world.truth[broadcast, :2].copy()
            sent_best = memory.personal_best[broadcast].copy()
            sent_fusion = memory.personal_best_fusion[broadcast].copy()
        beacons_sent += len(senders)
        with phases('pso_apf'):
            blind = is_blind(memory.personal_best_fusion, memory.neighbourhood.robot_id)
            out = motion_step(state, obs.odometry, obs.ranges, memory.personal_best,
                              memory.neighbourhood.position, blind, scenario.pso,
                              scenario.motion, seed, ids, world.step)
        state = out.state
        world.apply(out.v, out.omega)
        if keep_trajectory:
            trajectory.append(world.truth.copy())
        if on_step is not None:
            on_step(world)
    return RunResult(
        found=world.found, finder=world.finder, steps=world.step,
        sim_time_s=round(world.sim_time, 6), total_distance_m=float(world.distance.sum()),
        contacts=world.wall_contacts + world.robot_contacts, wall_contacts=world.wall_contacts,
        robot_contacts=world.robot_contacts, first_detection_step=first_detection,
        beacons_sent=beacons_sent, beacons_delivered=beacons_delivered,
        robots_lost=[int(i) for i in np.flatnonzero(~world.alive)],
        trajectory=np.asarray(trajectory) if keep_trajectory else None)
