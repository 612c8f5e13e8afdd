"""The world takes the robots' answers raw and decodes them itself (swarm_fusion.ros.cdr): bytes
that are no message of the topic's type are dropped, counted in the run's summary, and the
next good answer is taken."""

from __future__ import annotations

import os
import time

import rclpy
from geometry_msgs.msg import Twist
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from swarm_fusion.ros.qos import STEP
from swarm_sim.ros.world_node import WorldNode
from swarm_sim.scenario.scenario import load_scenario


def test_an_answer_that_does_not_decode_is_counted_in_the_summary() -> None:
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    world = WorldNode(scenario=load_scenario('fig10_mine'), context=context,
                      parameter_overrides=[Parameter('robots', value=2)])
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    for n in (world, probe):
        executor.add_node(n)
    try:
        pub = probe.create_publisher(Twist, '/robot_1/cmd_vel', STEP)
        deadline = time.monotonic() + 10
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert world.summary()['answers_undecodable'] == 0
        good = Twist()
        good.linear.x, good.angular.z = 0.25, -0.5
        pub.publish(serialize_message(good)[:10])  # cut short
        deadline = time.monotonic() + 5
        while world.undecodable < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert world.summary()['answers_undecodable'] == 1
        assert tuple(world.latest_cmd[1]) == (0.0, 0.0)
        pub.publish(good)
        deadline = time.monotonic() + 5
        while not world.fresh_cmd[1] and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert tuple(world.latest_cmd[1]) == (0.25, -0.5)
        assert world.summary()['answers_undecodable'] == 1
    finally:
        executor.shutdown()
        probe.destroy_node()
        world.destroy_node()
        rclpy.try_shutdown(context=context)
