"""The messages the ``world`` node sends every step, made once (swarm_fusion.ros.templates).

Each robot's scan, odometry, signal readings and beacons heard, /clock, the ground truth, /tf
and the status are kept as templates of their bytes, the fields that change from step to step
listed here, and a template is made again only when its layout changes (a robot is lost). The
map is one message, sent once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import LaserScan
from swarm_fusion.ros.templates import STAMP_FIELDS, Template
from swarm_msgs.msg import BeaconArray, GroundTruth, SearchStatus, SignalReadings
from swarm_pso_apf.geometry import SENSOR_ANGLES, odom_in_map, quaternions_of
from tf2_msgs.msg import TFMessage

from swarm_sim.scenario.scenario import Scenario
from swarm_sim.sim.world import World
from swarm_sim.world.maps import OccupancyMap

__all__ = ['CLOCK_FIELDS', 'NO_BEACONS_FIELDS', 'N_RAYS', 'ODOM_FIELDS', 'SCAN_FIELDS',
           'SIGNALS_FIELDS', 'STATUS_FIELDS', 'TF_FIELDS', 'RobotMsgs', 'StepMessages',
           'map_msg', 'truth_fields']

#: The rays of a scan (Table 1's 16 sensors) and the fields of the scan and the odometry that
#: change from step to step, in the order :meth:`WorldNode._publish_step` gives them.
N_RAYS = len(SENSOR_ANGLES)
SCAN_FIELDS = (*STAMP_FIELDS, ('ranges', f'{N_RAYS}f'))
ODOM_FIELDS = (*STAMP_FIELDS,
               ('pose.pose.position.x', 'd'), ('pose.pose.position.y', 'd'),
               ('pose.pose.orientation.z', 'd'), ('pose.pose.orientation.w', 'd'),
               ('twist.twist.linear.x', 'd'), ('twist.twist.angular.z', 'd'))


#: The fields of the other messages sent every step that change from step to step: a robot's
#: beacons when it heard none (else the message is built), its signal readings, /clock and the
#: status (one template for each set of robots lost).
NO_BEACONS_FIELDS = (*STAMP_FIELDS, ('step', 'I'))
SIGNALS_FIELDS = (*STAMP_FIELDS, ('gas_concentration', 'd'), ('rf_rssi', 'd'),
                  ('sound_energy', 'd'), ('wind.x', 'd'), ('wind.y', 'd'))
CLOCK_FIELDS = (('clock.sec', 'i'), ('clock.nanosec', 'I'))
STATUS_FIELDS = (*STAMP_FIELDS, ('step', 'I'), ('sim_time', 'd'), ('found', '?'),
                 ('finder_id', 'i'), ('collisions', 'I'), ('wall_contacts', 'I'),
                 ('robot_contacts', 'I'), ('total_distance', 'd'), ('finished', '?'))


def truth_fields(n: int) -> tuple[tuple[str, str], ...]:
    """The fields of the ground truth of ``n`` robots that change from step to step."""
    return (*STAMP_FIELDS, ('step', 'I'), ('x', f'{n}d'), ('y', f'{n}d'), ('yaw', f'{n}d'))


#: The fields of each transform of /tf that change from step to step.
TF_FIELDS = (*STAMP_FIELDS,
             ('transform.translation.x', 'd'), ('transform.translation.y', 'd'),
             ('transform.rotation.z', 'd'), ('transform.rotation.w', 'd'))


@dataclass
class RobotMsgs:
    """The messages the world sends one robot every step, made once: templates of their bytes
    (the beacons it heard as a message refilled, a template when it heard none)."""

    scan: Template
    odom: Template
    neighbours: BeaconArray
    no_neighbours: Template
    signals: Template


class StepMessages:
    """The templates of what the world sends every step: each robot's messages, /clock, the
    ground truth, /tf and the status. Every template is made now, not in step 0 (some 40 ms
    for 30 robots: a realtime run's first ticks would be late)."""

    def __init__(self, scenario: Scenario, n: int) -> None:
        self.scenario = scenario
        self.dt = scenario.run.dt
        self._kept: dict[int, RobotMsgs] = {}
        self.clock_bytes = Template(ClockMsg(), CLOCK_FIELDS)
        self.truth_msg = GroundTruth()
        self.truth_msg.header.frame_id = 'map'
        self.status_msg = SearchStatus(robots=n)
        self.status_msg.header.frame_id = 'map'
        self._status_bytes = Template(self.status_msg, STATUS_FIELDS)
        self._status_lost: list[int] = []
        self._tf_bytes: Template | None = None
        self._tf_ids: tuple[int, ...] = ()
        self._truth_bytes: Template | None = None
        self._truth_ids: tuple[int, ...] = ()
        for i in range(n):
            self.robot(i)
        everyone = tuple(range(n))
        self._tf_template(everyone)
        self._truth_template(everyone)

    def robot(self, i: int) -> RobotMsgs:
        """Robot i's messages, their constant fields set (made once)."""
        if i not in self._kept:
            ns = f'robot_{i}'
            scan = LaserScan(angle_min=-7 * math.pi / 8, angle_max=math.pi,
                             angle_increment=math.pi / 8, time_increment=0.0,
                             scan_time=self.dt, range_min=0.0,
                             range_max=float(self.scenario.robots.sensor_range),
                             ranges=[0.0] * N_RAYS)
            scan.header.frame_id = f'{ns}/base_link'
            odom = Odometry()
            odom.header.frame_id, odom.child_frame_id = f'{ns}/odom', f'{ns}/base_link'
            arr = BeaconArray()
            arr.header.frame_id = 'map'
            sig = SignalReadings(robot_id=i, sample_period=self.scenario.signals.sample_period)
            sig.header.frame_id = f'{ns}/base_link'
            self._kept[i] = RobotMsgs(Template(scan, SCAN_FIELDS), Template(odom, ODOM_FIELDS),
                                      arr, Template(arr, NO_BEACONS_FIELDS),
                                      Template(sig, SIGNALS_FIELDS))
        return self._kept[i]

    def tf(self, live: np.ndarray, truth: np.ndarray, odometry: np.ndarray, stamp: Any
           ) -> bytes | TFMessage:
        """/tf of one step: each live robot's map -> odom (the drift) and odom -> base_link
        (its odometry), as bytes from a template made once (again when a robot is lost)."""
        ids = tuple(live.tolist())
        if not ids:
            return TFMessage()
        if self._tf_bytes is None or self._tf_ids != ids:
            self._tf_template(ids)
        assert self._tf_bytes is not None
        # rows: robot 0's map -> odom, robot 0's odom -> base_link, robot 1's ...
        poses = np.stack([odom_in_map(truth, odometry), odometry], axis=1).reshape(-1, 3)
        qz, qw = quaternions_of(poses[:, 2])
        values: list[Any] = []
        for (x, y, _), z, w in zip(poses.tolist(), qz, qw, strict=True):
            values += (stamp.sec, stamp.nanosec, x, y, z, w)
        return self._tf_bytes.fill(*values)

    def _tf_template(self, ids: tuple[int, ...]) -> None:
        """The template of /tf with the robots ``ids`` (none: no template)."""
        msg = TFMessage()
        for i in ids:
            ns = f'robot_{i}'
            frames = (TransformStamped(), TransformStamped())
            frames[0].header.frame_id, frames[0].child_frame_id = 'map', f'{ns}/odom'
            frames[1].header.frame_id, frames[1].child_frame_id = f'{ns}/odom', \
                f'{ns}/base_link'
            msg.transforms.extend(frames)
        self._tf_bytes = Template(msg, [(f'transforms.{t}.{path}', code)
                                        for t in range(2 * len(ids)) for path, code in TF_FIELDS]
                                  ) if ids else None
        self._tf_ids = ids

    def _truth_template(self, ids: tuple[int, ...]) -> None:
        """The template of the ground truth with the robots ``ids`` (none: no template)."""
        n, truth = len(ids), self.truth_msg
        truth.robot_id, truth.x, truth.y, truth.yaw = list(ids), [0.0] * n, [0.0] * n, \
            [0.0] * n
        self._truth_bytes = Template(truth, truth_fields(n)) if ids else None
        self._truth_ids = ids

    def truth(self, live: np.ndarray, pose: np.ndarray, stamp: Any, step: int
              ) -> bytes | GroundTruth:
        """/swarm/ground_truth of step ``step``, as bytes from a template made once (again
        when a robot is lost)."""
        ids = tuple(live.tolist())
        truth = self.truth_msg
        if not ids:
            truth.header.stamp, truth.step = stamp, step
            truth.robot_id, truth.x, truth.y, truth.yaw = [], [], [], []
            return truth
        if self._truth_bytes is None or self._truth_ids != ids:
            self._truth_template(ids)
        assert self._truth_bytes is not None
        return self._truth_bytes.fill(stamp.sec, stamp.nanosec, step,
                                      pose[:, 0].tolist(), pose[:, 1].tolist(),
                                      pose[:, 2].tolist())

    def status(self, w: World, stamp: Any) -> bytes:
        """The run's status, as bytes from a template (a new one when a robot is lost: the
        robots lost are a sequence of the layout)."""
        lost = np.flatnonzero(~w.alive).tolist()
        if lost != self._status_lost:
            self.status_msg.robots_lost = lost
            self._status_bytes = Template(self.status_msg, STATUS_FIELDS)
            self._status_lost = lost
        return self._status_bytes.fill(
            stamp.sec, stamp.nanosec, w.step, w.sim_time, bool(w.found), int(w.finder),
            int(w.contacts.total), int(w.contacts.wall), int(w.contacts.robot),
            float(w.distance.sum()), bool(w.done))


def map_msg(g: OccupancyMap) -> OccupancyGrid:
    """/map: the scenario's occupancy grid as a nav_msgs/OccupancyGrid in the map frame."""
    m = OccupancyGrid()
    m.header.frame_id = 'map'
    m.info.resolution = float(g.resolution)
    m.info.height, m.info.width = g.shape
    m.info.origin.position.x, m.info.origin.position.y = g.origin
    m.info.origin.orientation.w = 1.0
    m.data = g.values.astype(np.int8).ravel().tolist()
    return m
