"""The ``controller`` node: one per robot (Algorithm 2).

Subscribes ``odom`` (nav_msgs/Odometry, the robot's own estimate; ``odom_topic`` names
another, such as the ``localised`` pose of the robust-fusion strategy's localiser node), ``scan``
(sensor_msgs/LaserScan: the 16 proximity rays of Table 1, or any planar scan, resampled; its
frame turned by ``scan_yaw`` from the base) and ``fusion`` (swarm_msgs/FusionState: personal
and neighbourhood bests); publishes ``cmd_vel`` (geometry_msgs/Twist, or with
``cmd_vel_stamped`` geometry_msgs/TwistStamped in ``base_frame``, as nav2 and ros2_control's
diff-drive controller take it), ``controller_state`` (swarm_msgs/ControllerState: the expected
position, the mode, the PSO iterations run and the pose it drives on) and ``/diagnostics``.

With ``search: explore`` (the robust-fusion strategy) it also takes ``/map`` (the known map:
coverage and planned paths) and ``neighbours`` (the beacons this robot heard: the others'
positions, range bounds and gas readings), and waits for the map before its first step. With
``search: external`` the plug-in strategy ``plugin`` (:mod:`swarm_pso_apf.strategy`) gives the
expected positions from the same inputs (``/map`` if it asks for it); a plug-in that fails
stops the node: its one line is logged, kept in ``failure``, and the executable exits 3.

In lockstep step k is computed once its odom, scan and fusion state have all arrived; otherwise
every odom triggers a step with the latest scan and fusion, and while no scan has come for
``scan_timeout`` seconds (wall time) the command is zero: the node never drives blind.
Non-finite inputs never reach cmd_vel: they are dropped, and the commands are clipped to the
limits of Eq. 2.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from swarm_fusion.fusion import is_blind
from swarm_fusion.ros.cdr import subscribe_decoded
from swarm_fusion.ros.diagnostics import Diagnostics
from swarm_fusion.ros.node_tools import (
    StepSlots,
    StepTime,
    run_nodes,
    stamp_of,
)
from swarm_fusion.ros.qos import LATCHED, STEP, pose_qos, sensor_qos
from swarm_fusion.ros.templates import Template
from swarm_msgs.msg import Beacon, BeaconArray, ControllerState, FusionState

from swarm_pso_apf.control import clip_one
from swarm_pso_apf.errors import MotionError
from swarm_pso_apf.explore import (
    Climb,
    Coverage,
    ExploreMap,
    ExploreState,
    explore_step,
    initial_explore,
    shared_map,
)
from swarm_pso_apf.keyed_random import key_array
from swarm_pso_apf.motion import (
    MotionState,
    initial_state,
    motion_step,
    warm_up,
)
from swarm_pso_apf.planner import FreeGrid
from swarm_pso_apf.ros.controller_params import (
    CMD_FIELDS,
    STAMPED_FIELDS,
    STATE_FIELDS,
    declare_controller,
)
from swarm_pso_apf.ros.messages import free_of, pose_of, sensors_of
from swarm_pso_apf.strategy import (
    StrategyError,
    StrategyInputs,
    StrategyMap,
    StrategySetup,
    load_strategy,
    run_step,
    started,
)

__all__ = ['CMD_FIELDS', 'STATE_FIELDS', 'ControllerNode', 'main']

#: The names of ControllerState's modes, for /diagnostics.
MODE_NAMES = {0: 'PSO', 1: 'escaping a local minimum'}


@dataclass
class _Step:
    pose: tuple[float, float, float] | None = None
    ranges: np.ndarray | None = None
    fusion: FusionState | None = None
    beacons: list[Beacon] | None = None  # explore mode: the beacons this robot heard


class ControllerNode(Node):
    """Extended PSO, sensor-based APF and kinematic control for one robot."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('controller', **kwargs)
        warm_up()  # the compiled kernels loaded before the node's topics announce it
        c = declare_controller(self)
        self.robot_id, self.seed, self.lockstep = c.robot_id, c.seed, c.lockstep
        self.seed_key = key_array(self.seed)  # as motion_step takes it (made once, not per step)
        self.frame_id, self.base_frame, self.scan_yaw = c.frame_id, c.base_frame, c.scan_yaw
        self.scan_timeout = c.scan_timeout
        self.motion, self.body, self.pso, self.swarm_size = c.motion, c.body, c.pso, c.swarm_size
        self.belief = c.belief
        self.state: MotionState | None = None
        self.explore: ExploreState | None = None
        self.grids: list[FreeGrid] | None = None
        self.coverage: Coverage | None = None
        self.explore_map: ExploreMap | None = None
        self.failure: str | None = None  # a plug-in strategy's failure: the node stops
        self.plugin = None
        self.plugin_state: Any = None
        self.strategy_map: StrategyMap | None = None
        if self.motion.search == 'external':
            try:
                self.plugin = load_strategy(self.motion.plugin)
            except StrategyError as err:
                raise ValueError(str(err)) from err
        # The known map: robust-fusion's, or a plug-in's that asks for it.
        self.uses_map = self.motion.search == 'explore' or (
            self.plugin is not None and self.plugin.needs_map)
        self.uses_beacons = self.motion.search in ('explore', 'external')
        self.steps: StepSlots[_Step] = StepSlots(_Step)
        self.latest_ranges: np.ndarray | None = None
        self.latest_fusion: FusionState | None = None
        self.dropped = 0
        self.undecodable = 0  # inputs that were no message of their type (cdr.py)
        self.clock_steps = StepTime(self, self.motion.dt)
        self.scan_time: float | None = None  # when the last scan came (monotonic s)
        self.held = 0  # commands held at zero for want of a scan
        self.stamped = c.stamped
        self._open_publishers()
        self.pose_input = self._open_subscriptions(c.qos_name, c.odom_topic)
        self.mode = 0
        self.dropped_before = self.held_before = 0
        self.diagnostics = Diagnostics(
            self, [self.pose_input, 'scan', 'fusion',
                   *(('neighbours',) if self.uses_beacons and self.lockstep else ())],
            self._diagnosed)

    def _open_publishers(self) -> None:
        """cmd_vel and controller_state, and what they send every step as bytes with the
        step's values (swarm_fusion.ros.templates)."""
        stamped = self.stamped
        self.pub_cmd = self.create_publisher(TwistStamped if stamped else Twist, 'cmd_vel', STEP)
        if stamped:
            cmd = TwistStamped()
            cmd.header.frame_id = self.base_frame
            self.cmd_bytes = Template(cmd, STAMPED_FIELDS)
        else:
            self.cmd_bytes = Template(Twist(), CMD_FIELDS)
        state = ControllerState(robot_id=self.robot_id)
        state.header.frame_id = self.frame_id
        self.state_bytes = Template(state, STATE_FIELDS)
        self.pub_state = self.create_publisher(ControllerState, 'controller_state', STEP)

    def _open_subscriptions(self, qos_name: str, odom_topic: str) -> str:
        """The inputs, taken raw and decoded by rosbags (swarm_fusion.ros.cdr); returns the
        topic of the pose it drives on."""
        subscribe_decoded(self, LaserScan, 'scan', self._on_scan, sensor_qos(qos_name))
        subscribe_decoded(self, FusionState, 'fusion', self._on_fusion, STEP)
        if self.uses_map:
            self.create_subscription(OccupancyGrid, '/map', self._on_map, LATCHED)
        if self.uses_beacons:
            subscribe_decoded(self, BeaconArray, 'neighbours', self._on_neighbours, STEP)
        if self.motion.localise and odom_topic == 'odom':
            self.get_logger().warning('localise is set but odom_topic is odom: driving on the '
                                      'raw odometry (start a localiser and set odom_topic: '
                                      'localised)')
        subscribe_decoded(self, Odometry, odom_topic, self._on_odom,
                          pose_qos(odom_topic, qos_name))
        return odom_topic

    def _diagnosed(self) -> tuple[list[tuple[str, str]], list[str]]:
        """The controller's own figures for /diagnostics, and the problems of the period."""
        values = [('mode', MODE_NAMES.get(self.mode, str(self.mode))),
                  ('search', self.motion.search),
                  ('inputs dropped', str(self.dropped)),
                  ('commands held at zero (no scan)', str(self.held)),
                  ('undecodable', str(self.undecodable))]
        problems = []
        if self.motion.search == 'external':
            values.append(('plugin', self.motion.plugin))
            if self.failure is not None:
                problems.append(self.failure)
        if self.uses_map:
            values.append(('map', 'received' if self._map_ready() else 'none'))
            if not self._map_ready():
                problems.append('no map yet')
        if self.dropped > self.dropped_before:
            problems.append(f'{self.dropped - self.dropped_before} inputs dropped')
        if self.held > self.held_before:
            problems.append(f'{self.held - self.held_before} commands held at zero: no scan')
        self.dropped_before, self.held_before = self.dropped, self.held
        return values, problems

    def _command(self, step: int, v: float, w: float) -> None:
        """Publish step ``step``'s command (Twist, or TwistStamped with the step's stamp)."""
        if self.stamped:
            self.pub_cmd.publish(self.cmd_bytes.fill(
                *stamp_of(self.clock_steps.seconds(step)), v, w))
        else:
            self.pub_cmd.publish(self.cmd_bytes.fill(v, w))

    def _drop(self, what: str) -> None:
        self.dropped += 1
        self.get_logger().warning(f'{what} dropped ({self.dropped} so far)',
                                  throttle_duration_sec=5.0)

    def _on_odom(self, msg: Odometry) -> None:
        self.diagnostics.seen(self.pose_input)
        pose = pose_of(msg)
        if not all(math.isfinite(v) for v in pose):
            self._drop('odom with a non-finite pose')
            return
        step = self.clock_steps.step(msg.header.stamp)
        slot = self.steps.slot(step)
        if slot is not None:
            slot.pose = pose
            self._try(step)

    def _on_scan(self, msg: LaserScan) -> None:
        self.diagnostics.seen('scan')
        self.scan_time = time.monotonic()
        ranges = sensors_of(msg, self.scan_yaw, self.motion.sensor_range)
        self.latest_ranges = ranges
        step = self.clock_steps.step(msg.header.stamp)
        slot = self.steps.slot(step)
        if slot is not None:
            slot.ranges = ranges
            self._try(step)

    def _on_fusion(self, msg: FusionState) -> None:
        self.diagnostics.seen('fusion')
        values = (msg.personal_best.x, msg.personal_best.y, msg.neighbourhood_best.x,
                  msg.neighbourhood_best.y, msg.personal_best_fusion)
        if not all(math.isfinite(v) for v in values):
            self._drop('fusion state with a non-finite best')
            return
        self.latest_fusion = msg
        slot = self.steps.slot(int(msg.step))
        if slot is not None:
            slot.fusion = msg
            self._try(int(msg.step))

    def _map_ready(self) -> bool:
        """Whether the map this node's strategy plans on has come."""
        return self.explore is not None or self.strategy_map is not None

    def _on_map(self, msg: OccupancyGrid) -> None:
        if self.plugin is not None:  # a plug-in's map, as the engine gives it
            free, origin, resolution = free_of(msg)
            if free.size == 0:
                self.get_logger().error('map not usable: it has no cell')
                return
            self.strategy_map = StrategyMap(free, origin, resolution)
            for step in sorted(self.steps.pending()):
                self._try(step)
            return
        try:
            free, origin, resolution = free_of(msg)
            # (The robots of one process share what they make of one map.)
            self.grids, self.coverage, self.explore_map = shared_map(
                free, origin, resolution, self.body.radius, self.motion.explore_cell)
            self.explore = initial_explore(self.coverage, 1, self.swarm_size,
                                           self.grids[0].free.size)
        except (ValueError, MotionError) as err:
            self.get_logger().error(f'map not usable for planning: {err}')
            return
        # Steps whose other inputs all came before the map (the map is latched and can be
        # the last to arrive, or take long to plan on): answered now, or never.
        for step in sorted(self.steps.pending()):
            self._try(step)

    def _on_neighbours(self, msg: BeaconArray) -> None:
        self.diagnostics.seen('neighbours')
        if self.steps.fill(int(msg.step), beacons=list(msg.beacons)):
            self._try(int(msg.step))

    def _try(self, step: int) -> None:
        slot = self.steps.get(step)
        if slot is None or slot.pose is None or self.failure is not None:
            return
        if self.lockstep and (slot.ranges is None or slot.fusion is None):
            return
        if (self.uses_map and not self._map_ready()) or (
                self.uses_beacons and self.lockstep and slot.beacons is None):
            return  # no map yet, or this step's beacons still to come
        ranges = slot.ranges if slot.ranges is not None else self.latest_ranges
        fusion = slot.fusion if slot.fusion is not None else self.latest_fusion
        if not self.lockstep and self.scan_timeout > 0 and (
                self.scan_time is None or time.monotonic() - self.scan_time > self.scan_timeout):
            self.held += 1
            self.get_logger().warning(f'no scan for {self.scan_timeout:g} s: holding still '
                                      f'({self.held} commands held so far)',
                                      throttle_duration_sec=5.0)
            self._command(step, 0.0, 0.0)
            self.steps.finish(step)
            return
        try:
            self._answer(step, slot.pose, ranges, fusion, slot.beacons or [])
        except StrategyError as err:  # the plug-in failed: the robot stops, said in one line;
            self.failure = str(err)     # no command for this step, so that the world takes no
            self.get_logger().error(self.failure)  # step past it (a run ends at step k)
        except Exception as err:  # never let a callback kill the spin loop
            self.get_logger().error(f'step {step}: no command computed: {err}')
            self._command(step, 0.0, 0.0)
        self.steps.finish(step)

    def _answer(self, step: int, pose: tuple[float, float, float], ranges: np.ndarray | None,
                fusion: FusionState | None, beacons: list[Beacon]) -> None:
        p = np.array([pose])
        if self.state is None:
            self.state = initial_state(p, self.pso)
        r = np.full((1, 16), np.inf) if ranges is None else ranges[None, :]
        if fusion is None:
            pb = nb = p[:, :2]
            blind = np.array([True])
        else:
            pb = np.array([[fusion.personal_best.x, fusion.personal_best.y]])
            nb = np.array([[fusion.neighbourhood_best.x, fusion.neighbourhood_best.y]])
            blind = is_blind(np.array([fusion.personal_best_fusion]),
                             np.array([fusion.neighbourhood_best_id]))
        ids = np.array([self.robot_id], dtype=np.int64)
        goal = None
        if self.explore is not None and self.grids is not None and self.coverage is not None:
            # (explore_step itself passes over non-finite positions, bounds and readings.)
            m = len(beacons)
            evidence = np.array([fusion.neighbourhood_best_fusion > 0]) if fusion is not None \
                else np.array([False])
            goal, self.explore = explore_step(
                self.explore, self.grids, self.coverage, p[:, :2], ids,
                np.zeros(m, dtype=np.intp), np.array([b.robot_id for b in beacons],
                                                     dtype=np.int64),
                np.array([(b.position.x, b.position.y) for b in beacons]).reshape(m, 2),
                nb, evidence, self.motion,
                np.array([[fusion.position.x, fusion.position.y]]) if fusion is not None
                else p[:, :2],
                # this step's own bound only (a fusion state reused out of lockstep is not)
                np.array([fusion.range_bound if fusion is not None and fusion.step == step
                          else math.inf]),
                np.array([b.range_bound for b in beacons], dtype=np.float64),
                Climb(step, np.array([fusion.gas_concentration if fusion is not None
                                      and fusion.step == step else math.nan]),
                      np.array([b.gas_concentration for b in beacons], dtype=np.float64)),
                in_place=True, explore_map=self.explore_map)
        if self.plugin is not None:
            goal = self._plugin_goal(step, p, r, pb, nb, fusion, beacons)
        # in place: the node keeps no old state (as the batch engine; the same numbers)
        out = motion_step(self.state, p, r, pb, nb, blind, self.pso, self.motion, self.body,
                          self.seed_key, ids, step, goal=goal, in_place=True)
        self.state = out.state
        v, w = float(out.v[0]), float(out.omega[0])
        if math.isfinite(v) and math.isfinite(w):
            v, w = clip_one(v, w, float(self.body.v_max[0]), float(self.body.omega_max[0]))
        else:
            v, w = 0.0, 0.0  # non-finite: stop
        sec, nanosec = stamp_of(self.clock_steps.seconds(step))
        self.mode = int(out.state.mode[0])
        self.pub_state.publish(self.state_bytes.fill(
            sec, nanosec, step, float(out.expected[0, 0]), float(out.expected[0, 1]),
            int(out.state.mode[0]), bool(blind[0]),
            int(out.state.generations[0] if self.explore is None
                else self.explore.goals_chosen[0]),
            float(p[0, 0]), float(p[0, 1]), float(p[0, 2])))
        self._command(step, v, w)

    def _plugin_goal(self, step: int, p: np.ndarray, r: np.ndarray, pb: np.ndarray,
                     nb: np.ndarray, fusion: FusionState | None, beacons: list[Beacon]
                     ) -> np.ndarray:
        """The plug-in strategy's expected position for this robot (1, 2), from the inputs
        the engine gives it (:func:`swarm_sim.batch.plugin.strategy_inputs`)."""
        assert self.plugin is not None
        name = self.motion.plugin
        ids = np.array([self.robot_id], dtype=np.int64)
        if self.plugin_state is None:
            self.plugin_state = started(name, self.plugin, StrategySetup(
                ids=ids, pose=p.copy(), map=self.strategy_map, swarm_size=self.swarm_size,
                seed=np.array([self.seed], dtype=np.int64), dt=self.motion.dt,
                v_max=self.body.v_max.copy(), radius=self.body.radius.copy(),
                sensor_range=self.motion.sensor_range, belief=self.belief))
        current = fusion is not None and fusion.step == step
        now = fusion if current else None  # this step's raw readings, else none (NaN)
        nan = math.nan
        m = len(beacons)
        inputs = StrategyInputs(
            step=step, pose=p, ranges=r, personal_best=pb, neighbourhood_best=nb,
            evidence=np.array([fusion is not None and fusion.neighbourhood_best_fusion > 0]),
            position=np.array([[fusion.position.x, fusion.position.y]]) if fusion is not None
            else p[:, :2].copy(),
            bound=np.array([fusion.range_bound if current else math.inf]),
            gas=np.array([fusion.gas_concentration if current else math.nan]),
            heard_by=np.zeros(m, dtype=np.int64),
            heard_id=np.array([b.robot_id for b in beacons], dtype=np.int64),
            heard_position=np.array([(b.position.x, b.position.y) for b in beacons],
                                    dtype=np.float64).reshape(m, 2),
            heard_bound=np.array([b.range_bound for b in beacons], dtype=np.float64),
            heard_gas=np.array([b.gas_concentration for b in beacons], dtype=np.float64),
            rssi=np.array([nan if now is None else now.rf_rssi]),
            sound=np.array([nan if now is None else now.sound_energy]),
            wind=np.array([(nan, nan) if now is None else (now.wind.x, now.wind.y)]),
            heard_rssi=np.array([b.rf_rssi for b in beacons], dtype=np.float64),
            heard_sound=np.array([b.sound_energy for b in beacons], dtype=np.float64),
            heard_wind=np.array([(b.wind.x, b.wind.y) for b in beacons],
                                dtype=np.float64).reshape(m, 2))
        return run_step(name, self.plugin, self.plugin_state, inputs)


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``controller`` executable."""
    return run_nodes([ControllerNode], args, name='controller: error')
