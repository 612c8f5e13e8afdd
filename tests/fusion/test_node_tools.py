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


def test_step_time_counts_sim_time_from_zero_and_the_wall_clock_from_its_first_stamp() -> None:
    from builtin_interfaces.msg import Time
    from swarm_fusion.ros.node_tools import StepTime

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    sim = rclpy.create_node('sim', context=context,
                            parameter_overrides=[Parameter('use_sim_time', value=True)])
    wall = rclpy.create_node('wall', context=context)
    try:
        on_sim = StepTime(sim, 0.1)
        assert on_sim.step(Time(sec=12, nanosec=500_000_000)) == 125
        assert on_sim.seconds(125) == 12.5
        # A fleet's stamps (2026): step 0 at the whole second of the first stamp; 1.77e10
        # steps would not fit a uint32 step field.
        on_wall = StepTime(wall, 0.1)
        assert on_wall.step(Time(sec=1_797_000_000, nanosec=330_000_000)) == 3
        assert on_wall.step(Time(sec=1_797_000_002, nanosec=0)) == 20
        assert on_wall.step(Time(sec=1_796_999_999, nanosec=0)) == -10  # older: before 0
        assert on_wall.seconds(20) == 1_797_000_002.0
    finally:
        for n in (sim, wall):
            n.destroy_node()
        rclpy.try_shutdown(context=context)


def test_diagnostics_levels_follow_the_inputs_ages() -> None:
    from swarm_fusion.ros.diagnostics import ERROR, OK, WARN, Diagnostics

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = rclpy.create_node('controller', namespace='/robot_4', context=context,
                             parameter_overrides=[Parameter('diagnostics_period', value=0.0)])
    now = [100.0]
    problems: list[str] = []
    try:
        d = Diagnostics(node, ['odom', 'signals'], lambda: ([('mode', 'PSO')], problems),
                        clock=lambda: now[0])
        assert d.pub is None  # period 0: nothing published
        s = d.status()
        assert (s.name, s.hardware_id) == ('robot_4/controller', 'robot_4')
        assert s.level[0] == WARN and s.message == 'no odom yet; no signals yet'
        for k in range(20):  # 2 s: odom at 10 Hz, signals every 0.4 s
            now[0] += 0.1
            d.seen('odom')
            if k % 4 == 0:
                d.seen('signals')
        s = d.status()
        values = {kv.key: kv.value for kv in s.values}
        assert s.level[0] == OK and s.message == 'OK'
        assert values['odom rate (Hz)'] == '10.0'  # 20 in the 2 s since the last status
        assert values['signals age (s)'] == '0.30' and values['mode'] == 'PSO'
        now[0] += 1.5  # odom 1.5 s old (stale after 1 s), signals 1.9 s old (after 2 s)
        s = d.status()
        assert s.level[0] == WARN and s.message == 'odom stale'
        problems.append('3 inputs dropped')  # the node's own problem of the period
        now[0] += 10.0
        s = d.status()
        assert s.level[0] == ERROR and s.message == 'odom stale; signals stale; 3 inputs dropped'
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
