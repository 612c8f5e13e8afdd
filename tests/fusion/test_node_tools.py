"""The nodes of one process share one /clock subscription (node_tools.share_clock)."""

from __future__ import annotations

import os
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from swarm_fusion.ros.node_tools import share_clock, time_msg
from swarm_fusion.ros.qos import STEP


def test_nodes_of_one_process_share_one_clock_subscription() -> None:
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    sim = [Parameter('use_sim_time', value=True)]
    a = rclpy.create_node('a', context=context, parameter_overrides=sim)
    b = rclpy.create_node('b', context=context, parameter_overrides=sim)
    wall = rclpy.create_node('wall', context=context)  # not on sim time: left alone
    source = rclpy.create_node('source', context=context)
    executor = SingleThreadedExecutor(context=context)
    for n in (a, b, wall, source):
        executor.add_node(n)
    try:
        assert source.count_subscribers('/clock') == 2
        assert share_clock([a, b, wall]) == 1
        assert source.count_subscribers('/clock') == 1
        pub = source.create_publisher(Clock, '/clock', STEP)
        deadline = time.monotonic() + 10
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        pub.publish(Clock(clock=time_msg(12.5)))
        deadline = time.monotonic() + 10
        while b.get_clock().now().nanoseconds != 12_500_000_000 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        # Both sim-time nodes read the published time; the wall-clock node does not.
        assert a.get_clock().now().nanoseconds == 12_500_000_000
        assert b.get_clock().now().nanoseconds == 12_500_000_000
        assert wall.get_clock().now().nanoseconds > 1_000_000_000_000_000_000  # after 2001
        assert b.get_parameter('use_sim_time').value is True
        # b's use_sim_time set to false: b goes back to the system time, a stays on /clock.
        b.set_parameters([Parameter('use_sim_time', value=False)])
        assert b.get_clock().now().nanoseconds > 1_000_000_000_000_000_000
        assert a.get_clock().now().nanoseconds == 12_500_000_000
        assert source.count_subscribers('/clock') == 1
    finally:
        executor.shutdown()
        for n in (a, b, wall, source):
            n.destroy_node()
        rclpy.try_shutdown(context=context)
