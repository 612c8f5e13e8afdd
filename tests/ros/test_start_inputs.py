"""Before step 0 the world waits for every input of every robot's nodes, taken by the robot's
own nodes: a recorder that took them all first does not count (it let a robot's step 0 go out
before its controller had matched, and the robot was marked lost)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from swarm_fusion.ros.qos import STEP
from swarm_msgs.msg import BeaconArray, FusionState, SignalReadings
from swarm_sim.ros.world_start import robot_inputs, robots_missing

TYPES = {'odom': Odometry, 'scan': LaserScan, 'signals': SignalReadings,
         'neighbours': BeaconArray, 'fusion': FusionState, 'localised': Odometry}


def _take(node: Node, topics: list[str]) -> None:
    for t in topics:
        node.create_subscription(TYPES[t], f'/robot_0/{t}', lambda _m: None, STEP)


def _until(executor: SingleThreadedExecutor, ok: Callable[[], bool], seconds: float = 10) -> bool:
    deadline = time.monotonic() + seconds
    while not ok() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return ok()


def test_inputs_each_robot_needs_by_hand() -> None:
    assert robot_inputs(False, False) == {'signals': 1, 'neighbours': 1, 'scan': 1,
                                          'fusion': 1, 'odom': 2}
    assert robot_inputs(True, True) == {'signals': 1, 'neighbours': 2, 'scan': 2, 'fusion': 1,
                                        'localised': 2, 'odom': 1}


def test_a_robot_is_ready_only_when_its_own_nodes_take_its_inputs() -> None:
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    world = rclpy.create_node('world', context=context)
    recorder = rclpy.create_node('recorder', context=context)
    fusion = rclpy.create_node('fusion', namespace='/robot_0', context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes = [world, recorder, fusion]
    for n in nodes:
        executor.add_node(n)
    try:
        _take(recorder, ['odom', 'scan', 'signals', 'neighbours', 'fusion'])  # all of them
        fusion.create_publisher(FusionState, '/robot_0/fusion', STEP)
        _take(fusion, ['signals', 'neighbours', 'odom'])
        # The recorder holds a subscription of every input, the fusion node its own: the
        # controller is not there, so the robot is not ready (a count of subscribers was).
        assert _until(executor, lambda: world.count_subscribers('/robot_0/scan') >= 1)
        assert _until(executor, lambda: world.count_subscribers('/robot_0/odom') >= 2)
        assert robots_missing(world, 1, localised=False) == ['robot_0']
        controller = rclpy.create_node('controller', namespace='/robot_0', context=context)
        nodes.append(controller)
        executor.add_node(controller)
        controller.create_publisher(Twist, '/robot_0/cmd_vel', STEP)
        _take(controller, ['scan', 'fusion'])  # not the odometry yet
        assert _until(executor, lambda: world.count_publishers('/robot_0/cmd_vel') >= 1)
        assert _until(executor, lambda: world.count_subscribers('/robot_0/fusion') >= 2)
        assert robots_missing(world, 1, localised=False) == ['robot_0']
        _take(controller, ['odom'])
        assert _until(executor, lambda: robots_missing(world, 1, localised=False) == [])
        # An exploring controller also takes the neighbours' beacons.
        assert robots_missing(world, 1, localised=False, exploring=True) == ['robot_0']
        _take(controller, ['neighbours'])
        assert _until(executor, lambda: not robots_missing(world, 1, False, exploring=True))
    finally:
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=context)
