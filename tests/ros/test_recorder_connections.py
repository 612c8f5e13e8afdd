"""The recorder's index of its bag's connections: rosbags' writer checks each message's
connection against its list of them, which the recorder answers in O(1) for the connections
the writer made, and as the list would for any other (rosbags' own check keeps working)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import rclpy
from geometry_msgs.msg import Twist
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection
from rosbags.rosbag2 import WriterError
from std_msgs.msg import String
from swarm_sim.ros.recorder_node import RecorderNode, _Connections
from swarm_sim.topics import run_topics


def _connection(i: int) -> Connection:
    return Connection(i, f'/t{i}', 'std_msgs/msg/String', None, '', 0, None, None)  # type: ignore[arg-type]


def test_membership_by_identity_then_by_equality() -> None:
    conns = _Connections()
    made = [_connection(i) for i in range(5)]
    for c in made:
        conns.append(c)
    assert all(c in conns for c in made)
    assert _connection(3) in conns  # equal, not the same object: the list's own comparison
    assert _connection(9) not in conns
    assert list(conns) == made and len(conns) == 5


def test_a_bag_recorded_through_the_index(tmp_path: Path) -> None:
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    bag = tmp_path / 'bag'
    node = RecorderNode(context=context, parameter_overrides=[
        Parameter('output', value=str(bag)), Parameter('robots', value=3)])
    try:
        assert isinstance(node.writer.connections, _Connections)
        assert len(node.writer.connections) == len(run_topics(3))
        for k in range(4):
            node._on_message('/robot_2/cmd_vel', serialize_message(_twist(k)))
        node._on_message('/swarm/manifest', serialize_message(String(data='m')))
        foreign = _connection(999)  # never added: rosbags still refuses it
        with pytest.raises(WriterError):
            node.writer.write(foreign, 1, b'')
        node.close()
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
    with AnyReader([bag]) as reader:
        counts: dict[str, int] = {}
        for conn, _, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == '/robot_2/cmd_vel':
                assert reader.deserialize(raw, conn.msgtype).linear.x in (0.0, 1.0, 2.0, 3.0)
    assert counts == {'/robot_2/cmd_vel': 4, '/swarm/manifest': 1}


def _twist(k: int) -> Twist:
    t = Twist()
    t.linear.x = float(k)
    return t
