"""The ``localiser`` node: one per robot, in its namespace (the robust-fusion strategy).

Subscribes ``odom`` (nav_msgs/Odometry: the wheels' dead reckoning, Eq. 5), ``scan``
(sensor_msgs/LaserScan: the 16 proximity rays, or any planar scan, resampled) and ``/map``
(nav_msgs/OccupancyGrid, the known map); publishes ``localised`` (nav_msgs/Odometry, header
frame ``frame_id``, child frame ``child_frame_id``): the odometry corrected against the map's
walls with the rays (with ``free_range`` > 0 the rays that returned nothing too: no wall
within that range along them; :func:`swarm_pso_apf.localise.track`, the same pure tracker the
batch engine runs for all robots), with the odometry's twist. The robot's fusion and controller
nodes take it as their pose (their ``odom_topic: localised``), so the positions in its beacons,
its range bounds and its gas samples are where the robot is, not where its wheels say it is.

In lockstep step k is published once its odom, its scan and the map are in; otherwise every
odom gives an estimate with the latest scan (dead reckoning alone until the first scan).
Non-finite odometry is dropped with a warning (and the tracker restarts from the odometry
where an estimate would not be finite); the node never dies of a message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from swarm_fusion.ieee_math import hypot
from swarm_fusion.ros.diagnostics import Diagnostics
from swarm_fusion.ros.node_tools import StepSlots, StepTime, base_frame_of, declare, run_nodes
from swarm_fusion.ros.qos import LATCHED, ROBOT_LINK, sensor_qos

from swarm_pso_apf.geometry import quaternion_of, wrap
from swarm_pso_apf.localise import WallField, track
from swarm_pso_apf.ros.messages import free_of, pose_of, sensors_of

__all__ = ['LocaliserNode', 'main']


@dataclass
class _Step:
    odom: Odometry | None = None
    ranges: np.ndarray | None = None


class LocaliserNode(Node):
    """Odometry corrected against the known map with the proximity rays, for one robot."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('localiser', **kwargs)
        self.lockstep = bool(declare(self, 'lockstep', True,
                                     "wait for a step's odom and scan before answering it"))
        self.frame_id = str(declare(self, 'frame_id', 'map', 'frame of the corrected pose'))
        self.child_frame_id = base_frame_of(self, str(declare(
            self, 'child_frame_id', '', "the robot's body frame ('': <namespace>/base_link)")))
        self.dt = float(declare(self, 'dt', 0.1, 'control period (s)', 1e-3, 10.0))
        qos_name = str(declare(self, 'sensor_qos', 'reliable',
                               'QoS of the odom and scan subscriptions: reliable|best_effort'))
        self.scan_yaw = float(declare(self, 'scan_yaw', 0.0, "yaw of the scan's frame in the "
                                      "robot's base frame (rad)", -7.0, 7.0))
        self.free_range = float(declare(
            self, 'free_range', 0.0, 'a ray with no return (+inf) says no wall lies within '
            'this along it (m; 0: such rays say nothing)', 0.0, 100.0))
        self.clock_steps = StepTime(self, self.dt)
        self.walls: WallField | None = None
        self.estimate: np.ndarray | None = None  # (1, 3) the corrected pose
        self.last_odometry: np.ndarray | None = None  # (1, 3) the odometry it came from
        self.latest_ranges: np.ndarray | None = None
        self.steps: StepSlots[_Step] = StepSlots(_Step)
        self.dropped = 0
        self.pub = self.create_publisher(Odometry, 'localised', ROBOT_LINK)
        self.create_subscription(OccupancyGrid, '/map', self._on_map, LATCHED)
        self.create_subscription(LaserScan, 'scan', self._on_scan, sensor_qos(qos_name))
        self.create_subscription(Odometry, 'odom', self._on_odom, sensor_qos(qos_name))
        self.diagnostics = Diagnostics(self, ['odom', 'scan'], self._diagnosed)

    def _diagnosed(self) -> tuple[list[tuple[str, str]], list[str]]:
        """The localiser's own figures for /diagnostics: how far its pose lies from the
        odometry's (the correction so far), and the problems of the period."""
        values = [('map', 'received' if self.walls is not None else 'none'),
                  ('odom dropped', str(self.dropped))]
        if self.estimate is not None and self.last_odometry is not None:
            d = self.estimate[0] - self.last_odometry[0]
            values += [('correction (m)', f'{hypot(float(d[0]), float(d[1])):.3f}'),
                       ('heading correction (rad)', f'{float(wrap(d[2])):.4f}')]
        return values, [] if self.walls is not None else ['no map yet']

    def _on_map(self, msg: OccupancyGrid) -> None:
        try:
            self.walls = WallField.shared(*free_of(msg))  # (one per map in a process)
        except ValueError as err:
            self.get_logger().error(f'map not usable for localisation: {err}')
            return
        for step in sorted(self.steps.pending()):  # steps that waited for the map
            self._try(step)

    def _on_odom(self, msg: Odometry) -> None:
        self.diagnostics.seen('odom')
        if not all(math.isfinite(v) for v in pose_of(msg)):
            self.dropped += 1
            self.get_logger().warning(f'odom with a non-finite pose dropped ({self.dropped} so '
                                      'far)', throttle_duration_sec=5.0)
            return
        step = self.clock_steps.step(msg.header.stamp)
        if self.steps.fill(step, odom=msg):
            self._try(step)

    def _on_scan(self, msg: LaserScan) -> None:
        self.diagnostics.seen('scan')
        ranges = sensors_of(msg, self.scan_yaw)
        self.latest_ranges = ranges
        step = self.clock_steps.step(msg.header.stamp)
        if self.steps.fill(step, ranges=ranges):
            self._try(step)

    def _try(self, step: int) -> None:
        slot = self.steps.get(step)
        if slot is None or slot.odom is None or self.walls is None:
            return
        if self.lockstep and slot.ranges is None:
            return
        ranges = slot.ranges if slot.ranges is not None else self.latest_ranges
        try:
            self._answer(slot.odom, ranges)
        except Exception as err:  # never let a callback kill the spin loop
            self.get_logger().error(f'step {step}: no pose estimated: {err}')
        self.steps.finish(step)

    def _answer(self, odom: Odometry, ranges: np.ndarray | None) -> None:
        assert self.walls is not None
        p = np.array([pose_of(odom)])
        if self.estimate is None or self.last_odometry is None:  # deployed where odom says
            self.estimate, self.last_odometry = p.copy(), p.copy()
        rays = ranges[None, :] if ranges is not None else np.full((1, 16), np.nan)  # no scan
        self.estimate = track(self.estimate, self.last_odometry, p, rays, self.walls,
                              self.free_range)
        self.last_odometry = p
        out = Odometry()
        out.header.stamp, out.header.frame_id = odom.header.stamp, self.frame_id
        out.child_frame_id = self.child_frame_id
        out.pose.pose.position.x = float(self.estimate[0, 0])
        out.pose.pose.position.y = float(self.estimate[0, 1])
        out.pose.pose.orientation.z, out.pose.pose.orientation.w = \
            quaternion_of(float(self.estimate[0, 2]))
        out.twist = odom.twist
        self.pub.publish(out)


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``localiser`` executable."""
    return run_nodes([LocaliserNode], args, name='localiser: error')
