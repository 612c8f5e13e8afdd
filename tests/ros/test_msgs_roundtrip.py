"""Every swarm_msgs type goes through a real publisher and subscriber and arrives equal."""

from __future__ import annotations

import math
import os
import time

import pytest
import rclpy
from geometry_msgs.msg import Point
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Header
from swarm_msgs.msg import Beacon, BeaconArray, FusionState, SearchStatus, SignalReadings


def _header(sec: int) -> Header:
    h = Header()
    h.stamp.sec, h.stamp.nanosec = sec, 400_000_000
    h.frame_id = 'map'
    return h


def _beacon(robot: int) -> Beacon:
    return Beacon(header=_header(7), robot_id=robot, step=70,
                  position=Point(x=1.5, y=-2.25, z=0.0), fusion=0.75,
                  event_code=Beacon.EVENT_GAS | Beacon.EVENT_RF,
                  personal_best=Point(x=3.0, y=4.0, z=0.0), personal_best_fusion=1.25)


def _samples() -> list[object]:
    return [
        _beacon(3),
        BeaconArray(header=_header(8), step=80, beacons=[_beacon(1), _beacon(4)]),
        SignalReadings(header=_header(9), robot_id=2, sample_period=0.4,
                       gas_concentration=0.0123, rf_rssi=-71.5, sound_energy=0.004),
        FusionState(header=_header(10), robot_id=5, step=100, event_code=6,
                    normalised=[0.5, 0.25, 0.0], weights=[0.0087, 1.805, 0.188], fusion=0.455,
                    position=Point(x=1.0, y=2.0), personal_best=Point(x=3.0, y=4.0),
                    personal_best_fusion=0.9, neighbourhood_best=Point(x=5.0, y=6.0),
                    neighbourhood_best_fusion=1.1, neighbourhood_best_id=2, broadcast=True,
                    beacons_heard=3, beacons_rejected=1),
        SearchStatus(header=_header(11), step=110, sim_time=11.0, robots=5, found=True,
                     finder_id=4, robots_lost=[1, 3], collisions=2, wall_contacts=1,
                     robot_contacts=1, total_distance=123.5),
    ]


@pytest.fixture
def node():
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    n = rclpy.create_node('roundtrip', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(n)
    yield n, executor
    executor.shutdown()
    n.destroy_node()
    rclpy.try_shutdown(context=context)


@pytest.mark.parametrize('message', _samples(), ids=lambda m: type(m).__name__)
def test_message_round_trip_arrives_equal(node, message) -> None:
    n, executor = node
    kind = type(message)
    topic = f'/roundtrip/{kind.__name__.lower()}'
    received: list[object] = []
    n.create_subscription(kind, topic, received.append, 10)
    pub = n.create_publisher(kind, topic, 10)
    deadline = time.monotonic() + 15.0
    while not received and time.monotonic() < deadline:
        pub.publish(message)
        executor.spin_once(timeout_sec=0.05)
    assert received, f'no {kind.__name__} arrived within 15 s'
    assert received[0] == message
    if isinstance(message, SignalReadings):
        assert math.isclose(received[0].rf_rssi, -71.5)
