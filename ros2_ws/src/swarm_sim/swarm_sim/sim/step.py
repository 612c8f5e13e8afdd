"""What a step computed in one call takes from the world and gives back
(:meth:`swarm_sim.sim.world.World.step_whole`, the batch engine's compiled step)."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ['StepInputs', 'StepOutputs']


class StepInputs(NamedTuple):
    """What a step computed in one call (:meth:`World.step_whole`) takes from the world."""

    constants: tuple[Any, ...]  # the world's KernelConstants, as a plain tuple
    truth: NDArray[np.float64]  # (N, 3) true poses
    odometry: NDArray[np.float64]  # (N, 3)
    distance: NDArray[np.float64]  # (N,) driven so far (m)
    alive: NDArray[np.bool_]  # (N,)
    runs: NDArray[np.intp]  # (R + 1,) the runs' first robots
    flight: tuple[Any, ...]  # the beacons in flight: (sender, origin, payload)
    sampling: bool  # a sampling step: signal readings are taken
    period_key: NDArray[np.uint64]  # the sampling period's key
    roadway: tuple[Any, ...]  # the signal models' inputs (World.signal_inputs)
    ids: NDArray[np.int64]  # (N,) the robots' ids within their runs
    robot_keys: NDArray[np.uint64]  # (N,) the ids as the draws' keys
    seed_keys: NDArray[np.uint64]  # the run's seed, or each robot's run's
    step: np.uint64
    step_key: NDArray[np.uint64]  # (1,) the step, as the draws' key


class StepOutputs(NamedTuple):
    """What a step computed in one call gives back (:meth:`World.step_whole`)."""

    heard: NDArray[np.intp]  # (P, 2) (receiver, beacon) pairs delivered
    senders: NDArray[np.int64]  # (M,) the beacons sent at this step
    origin: NDArray[np.float64]  # (M, 2) where from (NaN: a dead sender's)
    payload: Any  # the beacons' contents
    truth: NDArray[np.float64]  # (N, 3) the new poses
    odometry: NDArray[np.float64]
    distance: NDArray[np.float64]
    wall: NDArray[np.bool_]  # (N,) stopped by a wall
    robot: NDArray[np.bool_]  # (N,) stopped by a robot
    finder: NDArray[np.intp] | None  # each run's first robot within the capture radius
