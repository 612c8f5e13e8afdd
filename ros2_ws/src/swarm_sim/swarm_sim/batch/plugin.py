"""A plug-in strategy (:mod:`swarm_pso_apf.strategy`) for every robot of the batch engine:
its inputs made from the engine's arrays as the controller node makes them from its messages,
its goals checked (:func:`swarm_pso_apf.strategy.run_step`)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from swarm_pso_apf.strategy import (
    StrategyInputs,
    StrategyMap,
    StrategySetup,
    load_strategy,
    run_step,
    started,
)

from swarm_sim.batch.explorer import localiser_only
from swarm_sim.scenario.mismatch import belief_of
from swarm_sim.sim.world import World

__all__ = ['PluginRobots', 'strategy_inputs']


def strategy_inputs(step: int, pose: NDArray[np.float64], ranges: NDArray[np.float64],
                    memory: tuple[NDArray[Any], ...], raw: tuple[NDArray[np.float64], ...],
                    heard: NDArray[np.intp], sender: NDArray[np.int64],
                    payload: tuple[NDArray[np.float64], ...],
                    ids: NDArray[np.int64]) -> StrategyInputs:
    """A step's :class:`StrategyInputs` from the engine's: the pose and ranges as the nodes
    receive them, the fusion's arrays (``memory``, in :class:`swarm_sim.batch.engine._Robots`'
    order), the step's raw readings (RSSI, sound, wind in the map frame:
    :func:`swarm_fusion.frames.raw_readings`), the (receiver, beacon) pairs delivered and the
    beacons in flight (sender index, payload: the fusion's parts, then the raw readings)."""
    _code, _normalised, _fusion, position, pb, _pbf, nb_pos, nb_fusion, _nb_id, bound, gas = \
        memory
    (_air_best, _air_fusion, air_position, air_bound, air_gas, air_rssi, air_sound,
     air_wind) = payload
    rssi, sound, wind = raw
    beacon = heard[:, 1]
    return StrategyInputs(
        step=int(step), pose=pose, ranges=ranges, personal_best=pb.copy(),
        neighbourhood_best=nb_pos.copy(), evidence=nb_fusion > 0, position=position.copy(),
        bound=bound.copy(), gas=gas.copy(), heard_by=heard[:, 0].astype(np.int64),
        heard_id=ids[sender[beacon]].astype(np.int64),
        heard_position=np.ascontiguousarray(air_position[beacon]).reshape(-1, 2),
        heard_bound=np.ascontiguousarray(air_bound[beacon]),
        heard_gas=np.ascontiguousarray(air_gas[beacon]), rssi=rssi, sound=sound, wind=wind,
        heard_rssi=np.ascontiguousarray(air_rssi[beacon]),
        heard_sound=np.ascontiguousarray(air_sound[beacon]),
        heard_wind=np.ascontiguousarray(air_wind[beacon]).reshape(-1, 2))


class PluginRobots:
    """The world's plug-in strategy (``motion.plugin``) for all its robots: one state for
    all of them (runs stepped together are rows of it, as robots of one run are), started on
    step 0's poses."""

    def __init__(self, world: World, start: NDArray[np.float64]) -> None:
        s = world.scenario
        self.world = world
        self.name = s.motion.plugin
        self.strategy = load_strategy(self.name)
        self.state: Any = None
        #: The localiser's bundle (from ``start``, the first odometry as the nodes have it)
        #: when the strategy localises, else None.
        self.localiser = localiser_only(s, start) if s.motion.localise else None

    def _setup(self, pose: NDArray[np.float64]) -> StrategySetup:
        s, w = self.world.scenario, self.world
        known = StrategyMap(~s.grid.occupied, (float(s.grid.origin[0]), float(s.grid.origin[1])),
                            float(s.grid.resolution)) if self.strategy.needs_map else None
        return StrategySetup(ids=w.ids.copy(), pose=pose.copy(), map=known,
                             swarm_size=s.robots.count, seed=w.robot_seeds.copy(), dt=s.run.dt,
                             v_max=w.body.v_max.copy(), radius=w.body.radius.copy(),
                             sensor_range=s.motion.sensor_range, belief=belief_of(s.told))

    def goals(self, step: int, pose: NDArray[np.float64], ranges: NDArray[np.float64],
              memory: tuple[NDArray[Any], ...], raw: tuple[NDArray[np.float64], ...],
              heard: NDArray[np.intp], sender: NDArray[np.int64],
              payload: tuple[NDArray[np.float64], ...]) -> NDArray[np.float64]:
        """Every robot's expected position this step."""
        if self.state is None:
            self.state = started(self.name, self.strategy, self._setup(pose))
        inputs = strategy_inputs(step, pose, ranges, memory, raw, heard, sender, payload,
                                 self.world.ids)
        return run_step(self.name, self.strategy, self.state, inputs)
