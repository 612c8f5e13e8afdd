"""subscribe_decoded: two nodes of one process taking one topic decode each message once, and
still each get every message, the right one, in a private ROS domain."""

from __future__ import annotations

import os
import time
from typing import Any

import rclpy
from geometry_msgs.msg import Twist
from rclpy.executors import SingleThreadedExecutor
from swarm_fusion.ros import cdr
from swarm_fusion.ros.cdr import subscribe_decoded
from swarm_fusion.ros.node_tools import stamp_of, time_msg
from swarm_fusion.ros.qos import STEP


def test_one_decode_for_two_nodes_of_one_process(monkeypatch: Any) -> None:
    decoded: list[str] = []
    plain = cdr.swarm_typestore().deserialize_cdr

    def counting(raw: bytes, name: str) -> Any:
        decoded.append(name)
        return plain(raw, name)

    monkeypatch.setattr(cdr.swarm_typestore(), 'deserialize_cdr', counting)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    a = rclpy.create_node('a', context=context, namespace='robot_7')
    b = rclpy.create_node('b', context=context, namespace='robot_7')
    probe = rclpy.create_node('probe', context=context)
    got: dict[str, list[Any]] = {'a': [], 'b': []}
    subscribe_decoded(a, Twist, 'cmd_vel', got['a'].append, STEP)
    subscribe_decoded(b, Twist, 'cmd_vel', got['b'].append, STEP)
    pub = probe.create_publisher(Twist, '/robot_7/cmd_vel', STEP)
    executor = SingleThreadedExecutor(context=context)
    for n in (a, b, probe):
        executor.add_node(n)
    try:
        deadline = time.monotonic() + 10
        while pub.get_subscription_count() < 2 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for v in (0.5, 0.5, -0.25):  # the second is the same bytes again: still delivered
            msg = Twist()
            msg.linear.x = v
            pub.publish(msg)
            deadline = time.monotonic() + 5
            while (len(got['a']) < 3 or len(got['b']) < 3) and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
        assert [m.linear.x for m in got['a']] == [0.5, 0.5, -0.25]
        assert [m.linear.x for m in got['b']] == [0.5, 0.5, -0.25]
        # each distinct message decoded once for both nodes (the repeat not at all)
        assert decoded == ['geometry_msgs/msg/Twist'] * 2
        assert got['a'][2] is got['b'][2]
    finally:
        executor.shutdown()
        for n in (a, b, probe):
            n.destroy_node()
        rclpy.try_shutdown(context=context)


def test_stamp_of_and_time_msg() -> None:
    for seconds, want in ((0.0, (0, 0)), (1.5, (1, 500_000_000)), (12.3, (12, 300_000_000))):
        assert stamp_of(seconds) == want
        assert (time_msg(seconds).sec, time_msg(seconds).nanosec) == want
