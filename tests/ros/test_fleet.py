"""The robot nodes on a fleet robot the project did not write: no world node, no lockstep, no
sim time. A fake robot written against standard messages only (its own unicycle kinematics, a
best-effort 360-beam LaserScan at 10 Hz in its own ``base_scan`` frame, Odometry at 20 Hz,
TwistStamped commands) is driven by the project's ``robot`` executable (fusion and controller),
started as a fleet starts it: installed executable, namespace remap, a params file."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped
from graph_helpers import installed, our_processes
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from swarm_msgs.msg import Beacon, SignalReadings

#: The wall in front of the robot: a segment from (3, -4) to (3, 0.8) (m); the robot starts at
#: the origin facing +x, and its goal (a neighbour's best, beyond the wall) is at (7, 1).
WALL = ((3.0, -4.0), (3.0, 0.8))
GOAL = (7.0, 1.0)
RADIUS = 0.3  # as the example params file gives it
BEAMS = 360


def _ray_to_wall(x: float, y: float, angle: float) -> float:
    """Distance along a ray from (x, y) at ``angle`` to the wall segment (inf: it misses)."""
    (ax, ay), (bx, by) = WALL
    dx, dy = math.cos(angle), math.sin(angle)
    ex, ey = bx - ax, by - ay
    den = dx * ey - dy * ex
    if abs(den) < 1e-12:
        return math.inf
    t = ((ax - x) * ey - (ay - y) * ex) / den  # along the ray
    u = ((ax - x) * dy - (ay - y) * dx) / den  # along the wall, 0..1
    return t if t > 0 and 0 <= u <= 1 else math.inf


def _wall_distance(x: float, y: float) -> float:
    """Distance from (x, y) to the wall segment (m)."""
    (ax, ay), (bx, by) = WALL
    ex, ey = bx - ax, by - ay
    u = min(1.0, max(0.0, ((x - ax) * ex + (y - ay) * ey) / (ex * ex + ey * ey)))
    return math.hypot(x - ax - u * ex, y - ay - u * ey)


class FakeFleetRobot(Node):
    """A differential-drive robot with its own drivers: unicycle kinematics at 50 Hz, Odometry
    at 20 Hz (frame odom, child base_link), a 360-beam best-effort LaserScan at 10 Hz (frame
    base_scan, range 0.05-12 m), TwistStamped on cmd_vel (stopping when commands cease)."""

    def __init__(self, context: rclpy.Context) -> None:
        super().__init__('fake_robot', namespace='/robot_0', context=context)
        self.x = self.y = self.yaw = 0.0
        self.v = self.w = 0.0
        self.cmd_time = 0.0
        self.frames: set[str] = set()
        self.lidar_on = True
        self.last = time.monotonic()
        self.track: list[tuple[float, float, float, float]] = []  # (t, x, y, yaw)
        self.pub_odom = self.create_publisher(Odometry, 'odom', qos_profile_sensor_data)
        self.pub_scan = self.create_publisher(LaserScan, 'scan', qos_profile_sensor_data)
        self.create_subscription(TwistStamped, 'cmd_vel', self._on_cmd, 10)
        self.create_timer(0.02, self._integrate)
        self.create_timer(0.05, self._odom)
        self.create_timer(0.1, self._scan)

    def _on_cmd(self, msg: TwistStamped) -> None:
        self.v = max(-0.5, min(0.5, msg.twist.linear.x))
        self.w = max(-2.0, min(2.0, msg.twist.angular.z))
        self.cmd_time = time.monotonic()
        self.frames.add(msg.header.frame_id)

    def _integrate(self) -> None:
        now = time.monotonic()
        dt, self.last = now - self.last, now
        if now - self.cmd_time > 0.5:  # the driver's own watchdog
            self.v = self.w = 0.0
        self.x += self.v * math.cos(self.yaw) * dt
        self.y += self.v * math.sin(self.yaw) * dt
        self.yaw = math.atan2(math.sin(self.yaw + self.w * dt), math.cos(self.yaw + self.w * dt))
        self.track.append((now, self.x, self.y, self.yaw))

    def _stamp(self) -> Time:
        return self.get_clock().now().to_msg()

    def _odom(self) -> None:
        msg = Odometry()
        msg.header.stamp, msg.header.frame_id = self._stamp(), 'robot_0/odom'
        msg.child_frame_id = 'robot_0/base_link'
        msg.pose.pose.position.x, msg.pose.pose.position.y = self.x, self.y
        msg.pose.pose.orientation.z = math.sin(self.yaw / 2)
        msg.pose.pose.orientation.w = math.cos(self.yaw / 2)
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = self.v, self.w
        self.pub_odom.publish(msg)

    def _scan(self) -> None:
        if not self.lidar_on:
            return
        msg = LaserScan()
        msg.header.stamp, msg.header.frame_id = self._stamp(), 'robot_0/base_scan'
        msg.angle_min, msg.angle_increment = -math.pi, 2 * math.pi / BEAMS
        msg.angle_max = msg.angle_min + (BEAMS - 1) * msg.angle_increment
        msg.range_min, msg.range_max = 0.05, 12.0
        msg.scan_time, msg.time_increment = 0.1, 0.1 / BEAMS
        ranges = [_ray_to_wall(self.x, self.y, self.yaw + msg.angle_min + k * msg.angle_increment)
                  for k in range(BEAMS)]
        msg.ranges = [r if r <= msg.range_max else math.inf for r in ranges]
        self.pub_scan.publish(msg)




#: Over the shipped example: robot 0, its seed, and no pull back to its own best (c1 0: having
#: sensed nothing, its goal is the neighbour's best).
OVERRIDES = ['-p', 'robot_id:=0', '-p', 'seed:=3', '-p', 'c1:=0.0']


def test_the_robot_nodes_drive_a_fleet_robot_they_did_not_write(root: Path) -> None:
    """Started with the shipped example params file (docs/examples/fleet-robot.yaml)."""
    example = root / 'docs' / 'examples' / 'fleet-robot.yaml'
    robot = subprocess.Popen([installed('swarm_pso_apf', 'robot'), '--ros-args', '-r',
                              '__ns:=/robot_0',
                              '--params-file', str(example), *OVERRIDES],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             env=dict(os.environ))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    fake = FakeFleetRobot(context)
    # The rest of the fleet: the robot's signal sensors (nothing sensed) and a neighbour, robot
    # 1, whose beacon gives the swarm's best beyond the wall.
    side = Node('fleet', context=context)
    pub_signals = side.create_publisher(SignalReadings, '/robot_0/signals', 10)
    pub_beacon = side.create_publisher(Beacon, '/swarm/neighbourhood', 10)
    statuses: list[tuple[float, DiagnosticStatus]] = []
    side.create_subscription(DiagnosticArray, '/diagnostics', lambda m: statuses.extend(
        (time.monotonic(), s) for s in m.status), 10)

    def sense() -> None:
        msg = SignalReadings(robot_id=0, sample_period=0.4, gas_concentration=0.0,
                             rf_rssi=-math.inf, sound_energy=0.0)
        msg.header.stamp, msg.header.frame_id = fake._stamp(), 'robot_0/base_link'
        pub_signals.publish(msg)
        b = Beacon(robot_id=1, fusion=0.8, event_code=Beacon.EVENT_GAS,
                   personal_best_fusion=0.8, range_bound=math.inf, gas_concentration=math.nan)
        b.header.stamp, b.header.frame_id = fake._stamp(), 'map'
        b.position.x, b.position.y = GOAL[0] + 0.5, GOAL[1]
        b.personal_best.x, b.personal_best.y = GOAL
        b.timestamp_ns = time.time_ns()
        pub_beacon.publish(b)

    side.create_timer(0.4, sense)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(fake)
    executor.add_node(side)

    def spin(seconds: float, until: object = None) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (callable(until) and until()):
            executor.spin_once(timeout_sec=0.01)

    def levels(name: str, since: float) -> list[int]:
        return [s.level[0] for t, s in statuses if s.name == name and t >= since]

    try:
        # PSO swings round its goal as it closes in (inertia): at the goal is 1.5 m from it.
        spin(120.0, lambda: math.hypot(fake.x - GOAL[0], fake.y - GOAL[1]) < 1.5)
        track = np.array(fake.track)
        clearance = min(_wall_distance(x, y) for _, x, y, _ in fake.track) - RADIUS
        assert clearance > 0.05, f'touched the wall: clearance {clearance:.3f} m'
        # It turned away from the wall (it started facing it) and went round it to its goal.
        assert np.abs(track[:, 3]).max() > 0.5
        assert math.hypot(fake.x - GOAL[0], fake.y - GOAL[1]) < 1.5, (fake.x, fake.y)
        assert fake.frames == {'robot_0/base_link'}
        # /diagnostics: every input fresh, OK (and the frames of the status as named).
        t_ok = time.monotonic()
        spin(3.0)
        assert levels('robot_0/controller', t_ok) and set(levels('robot_0/controller', t_ok)) \
            == {0}, [s.message for _, s in statuses[-4:]]
        assert set(levels('robot_0/fusion', t_ok)) == {0}
        # The lidar stops: WARN, and the robot holds still instead of driving blind.
        fake.lidar_on = False
        t_off = time.monotonic()
        spin(4.0)
        warned = [s for t, s in statuses if s.name == 'robot_0/controller' and t > t_off + 1.5]
        assert warned and all(s.level[0] == 1 for s in warned), [s.message for s in warned]
        assert 'scan stale' in warned[-1].message
        assert abs(fake.v) < 1e-9 and abs(fake.w) < 1e-9
    finally:
        executor.shutdown()
        fake.destroy_node()
        side.destroy_node()
        rclpy.try_shutdown(context=context)
        robot.send_signal(signal.SIGINT)
        try:
            _out, err = robot.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            robot.kill()
            _out, err = robot.communicate()
    assert robot.returncode == 0, err
    assert 'Traceback' not in err
    assert not our_processes(str(example))
