"""The controller node in a private ROS domain: odom, scan and fusion in, cmd_vel out."""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import LaserScan
from swarm_fusion.ros.node_tools import time_msg
from swarm_fusion.ros.qos import STEP
from swarm_msgs.msg import ControllerState, FusionState
from swarm_pso_apf.ros.controller_node import ControllerNode


@pytest.fixture
def graph():
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = ControllerNode(context=context, namespace='robot_2',
                          parameter_overrides=[Parameter('robot_id', value=2),
                                               Parameter('v_max', value=0.5)])
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    yield probe, executor
    executor.shutdown()
    node.destroy_node()
    probe.destroy_node()
    rclpy.try_shutdown(context=context)


def _inputs(step: int, x: float, ranges: list[float]):
    odom = Odometry()
    odom.header.stamp = time_msg(step * 0.1)
    odom.pose.pose.position.x, odom.pose.pose.orientation.w = x, 1.0
    scan = LaserScan(angle_min=-7 * math.pi / 8, angle_max=math.pi,
                     angle_increment=math.pi / 8, range_min=0.0, range_max=1.5, ranges=ranges)
    scan.header.stamp = odom.header.stamp
    fusion = FusionState(step=step, robot_id=2, personal_best_fusion=0.5,
                         neighbourhood_best_fusion=0.7, neighbourhood_best_id=1)
    fusion.header.stamp = odom.header.stamp
    fusion.neighbourhood_best.x = 10.0  # the swarm's best is far ahead along +x
    return odom, scan, fusion


def test_controller_answers_each_step_and_never_sends_non_finite(graph) -> None:
    probe, executor = graph
    cmds: list[Twist] = []
    expected: list[ControllerState] = []
    subs = [probe.create_subscription(Twist, '/robot_2/cmd_vel', cmds.append, STEP),
            probe.create_subscription(ControllerState, '/robot_2/controller_state',
                                      expected.append, STEP)]
    pubs = [probe.create_publisher(t, f'/robot_2/{n}', STEP)
            for t, n in ((Odometry, 'odom'), (LaserScan, 'scan'), (FusionState, 'fusion'))]
    deadline = time.monotonic() + 10
    # Both ways matched before the first message (a reliable, volatile message sent before
    # its reader is matched is gone).
    while (any(p.get_subscription_count() == 0 for p in pubs)
           or any(s.get_publisher_count() == 0 for s in subs)) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)

    bad_odom, scan, fusion = _inputs(0, math.nan, [math.nan] * 16)
    for pub, msg in zip(pubs, (bad_odom, scan, fusion), strict=True):
        pub.publish(msg)
    for _ in range(30):
        executor.spin_once(timeout_sec=0.02)
    assert not cmds  # the NaN pose was dropped: no command from it

    for step in (1, 2, 3):
        msgs = _inputs(step, 0.1 * step, [math.inf] * 16)
        for pub, msg in zip(pubs, msgs, strict=True):
            pub.publish(msg)
        deadline = time.monotonic() + 10
        while (len(cmds) < step or len(expected) < step) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    assert len(cmds) == 3
    for c in cmds:
        assert math.isfinite(c.linear.x) and math.isfinite(c.angular.z)
        assert 0.0 <= c.linear.x <= 0.5 and abs(c.angular.z) <= 2.0
    assert cmds[-1].linear.x > 0  # heading +x towards the best at x = 10: drives forward
    assert expected and expected[-1].header.frame_id == 'map'
    # Step 1 starts the first PSO iteration (the best is known): one generation by step 3.
    assert [s.step for s in expected] == [1, 2, 3] and expected[-1].generations >= 1
    assert expected[-1].robot_id == 2 and not expected[-1].blind


def test_an_exploring_controller_answers_a_step_whose_map_came_last() -> None:
    # robust-fusion's controller plans on /map: when a step's odom, scan, fusion state and
    # neighbours are all in before the map (latched, and the last to arrive now and then in a
    # busy --processes run), the step is answered once the map comes, not dropped.
    from nav_msgs.msg import OccupancyGrid
    from swarm_fusion.ros.qos import LATCHED
    from swarm_msgs.msg import BeaconArray

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = ControllerNode(context=context, namespace='robot_2', parameter_overrides=[
        Parameter('robot_id', value=2), Parameter('search', value='explore'),
        Parameter('swarm_size', value=3)])
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    try:
        cmds: list[Twist] = []
        sub = probe.create_subscription(Twist, '/robot_2/cmd_vel', cmds.append, STEP)
        pubs = [probe.create_publisher(t, f'/robot_2/{n}', STEP)
                for t, n in ((Odometry, 'odom'), (LaserScan, 'scan'), (FusionState, 'fusion'),
                             (BeaconArray, 'neighbours'))]
        map_pub = probe.create_publisher(OccupancyGrid, '/map', LATCHED)
        deadline = time.monotonic() + 10
        while (any(p.get_subscription_count() == 0 for p in [*pubs, map_pub])
               or sub.get_publisher_count() == 0) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        odom, scan, fusion = _inputs(0, 2.0, [math.inf] * 16)
        odom.pose.pose.position.y = 2.0
        beacons = BeaconArray(step=0)
        beacons.header.stamp = odom.header.stamp
        for pub, msg in zip(pubs, (odom, scan, fusion, beacons), strict=True):
            pub.publish(msg)
        for _ in range(40):
            executor.spin_once(timeout_sec=0.02)
        assert not cmds  # no map yet: nothing to plan on
        grid = OccupancyGrid()
        grid.header.frame_id = 'map'
        grid.info.resolution, grid.info.width, grid.info.height = 0.5, 20, 20
        grid.info.origin.orientation.w = 1.0
        grid.data = [100 if r in (0, 19) or c in (0, 19) else 0
                     for r in range(20) for c in range(20)]  # a 10 m room, walls round it
        map_pub.publish(grid)
        deadline = time.monotonic() + 20
        while not cmds and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert len(cmds) == 1 and math.isfinite(cmds[0].linear.x)
    finally:
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_lidar_that_sees_farther_than_the_sensors_gives_no_return_beyond_them() -> None:
    from swarm_pso_apf.ros.messages import sensors_of

    ranges = [5.0] * 360
    ranges[180], ranges[270] = 1.2, 1.6  # ahead, and to the left (+pi/2)
    lidar = LaserScan(angle_min=-math.pi, angle_increment=math.pi / 180, range_min=0.05,
                      range_max=12.0, ranges=ranges)
    out = sensors_of(lidar, 0.0, 1.5)
    assert out[7] == np.float32(1.2)  # sensor 7 looks ahead (-7 pi / 8 + 7 pi / 8)
    assert np.isinf(np.delete(out, 7)).all()  # 1.6 and 5 m lie beyond S_R = 1.5 m
    # Mounted backwards (scan_yaw pi): what the lidar sees ahead lies behind the robot.
    back = sensors_of(lidar, math.pi, 1.5)
    assert back[15] == np.float32(1.2) and np.isinf(np.delete(back, 15)).all()
    # The world's own 16 rays, range_max S_R as float32 (as it arrives, decoded): a return at
    # S_R itself stays.
    table1 = LaserScan(angle_min=-7 * math.pi / 8, angle_increment=math.pi / 8,
                       range_min=0.0, range_max=float(np.float32(2.2)),
                       ranges=[2.2] + [math.inf] * 15)
    assert sensors_of(table1, 0.0, 2.2)[0] == np.float32(2.2)
