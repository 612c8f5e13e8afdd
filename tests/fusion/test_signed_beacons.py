"""Signed beacons at a fusion node: the first-contact spoof, replays and other keys are
rejected and counted, and never become the neighbourhood best; genuine beacons are taken."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
import rclpy
from geometry_msgs.msg import Point
from graph_helpers import fusion_inputs
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from swarm_fusion.ros.beacons import BeaconSigner
from swarm_fusion.ros.fusion_node import FusionNode
from swarm_fusion.ros.node_tools import time_msg
from swarm_fusion.ros.qos import STEP
from swarm_fusion.signing import write_key
from swarm_msgs.msg import Beacon, BeaconArray, FusionState, SignalReadings

DT = 0.1


@pytest.fixture
def keys(tmp_path: Path) -> tuple[Path, bytes, bytes]:
    fleet, other = tmp_path / 'fleet.key', tmp_path / 'other.key'
    return fleet, write_key(fleet), write_key(other)


@pytest.fixture
def robot(keys: tuple[Path, bytes, bytes]):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = FusionNode(context=context, namespace='robot_3', parameter_overrides=[
        Parameter('robot_id', value=3), Parameter('key_file', value=str(keys[0]))])
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    states: list[FusionState] = []
    sub = probe.create_subscription(FusionState, '/robot_3/fusion', states.append, STEP)
    pubs = fusion_inputs(probe, executor, [sub])

    def step(k: int, beacons: list[Beacon]) -> FusionState:
        """Feed step k (no signal sensed) with these beacons heard; the state it publishes."""
        stamp = time_msg(k * DT)
        if k % 4 == 0:
            sig = SignalReadings(robot_id=3, sample_period=0.4, gas_concentration=0.0,
                                 rf_rssi=-120.0, sound_energy=0.0)
            sig.header.stamp = stamp
            pubs['signals'].publish(sig)
        arr = BeaconArray(step=k, beacons=beacons)
        arr.header.stamp = stamp
        pubs['neighbours'].publish(arr)
        odom = Odometry()
        odom.header.stamp, odom.header.frame_id = stamp, 'robot_3/odom'
        odom.pose.pose.position.x, odom.pose.pose.position.y = 1.0, 2.0
        pubs['odom'].publish(odom)
        before = len(states)
        end = time.monotonic() + 10
        while len(states) == before and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        assert len(states) > before, f'no state for step {k}'
        return states[-1]

    yield step
    executor.shutdown()
    node.destroy_node()
    probe.destroy_node()
    rclpy.try_shutdown(context=context)


def _beacon(robot: int, step: int, x: float, fusion: float, key: bytes | None) -> Beacon:
    b = Beacon()
    b.header.stamp, b.header.frame_id = time_msg(step * DT), 'map'
    b.robot_id, b.step, b.event_code = robot, step, 6
    b.position = b.personal_best = Point(x=x, y=5.0)
    b.fusion = b.personal_best_fusion = fusion
    b.range_bound, b.gas_concentration = float('inf'), 0.0
    BeaconSigner(key).seal(b, step * DT)
    return b


def _reasons(s: FusionState) -> dict[str, int]:
    return dict(zip(s.rejected_reasons, s.rejected_counts, strict=True))


def test_spoofs_replays_and_other_keys_are_rejected_and_never_the_best(robot, keys) -> None:
    _, fleet, other = keys
    # (a) the first-contact spoof: robot 1's id, a plausible position and fusion 1.7, before
    # robot 1's first genuine beacon; unsigned, and signed with the rogue's own key.
    s = robot(0, [_beacon(1, 0, 6.0, 1.7, None), _beacon(1, 0, 6.0, 1.7, other)])
    assert s.beacons_heard == 0 and s.neighbourhood_best_id == -1
    assert _reasons(s) == {'unsigned': 1, 'wrong key': 1}
    # Robot 1's first genuine beacon (step 1): taken, and the best.
    genuine = _beacon(1, 1, 4.0, 0.9, fleet)
    s = robot(1, [genuine])
    assert s.beacons_heard == 1 and s.neighbourhood_best_id == 1
    assert (s.neighbourhood_best.x, s.neighbourhood_best.y) == (4.0, 5.0)
    # (b) the genuine beacon replayed, and a tampered copy of it (fusion raised).
    tampered = _beacon(1, 1, 4.0, 0.9, fleet)
    tampered.personal_best_fusion = tampered.fusion = 2.5
    s = robot(2, [genuine, tampered])
    assert s.beacons_heard == 0
    assert _reasons(s) == {'unsigned': 1, 'wrong key': 1, 'replayed': 1, 'forged': 1}
    # (c) a beacon of another key claiming a better best at a newer step.
    s = robot(3, [_beacon(1, 3, 8.0, 2.9, other)])
    assert s.beacons_heard == 0 and _reasons(s)['wrong key'] == 2
    assert s.beacons_rejected == 5
    # The best never moved to a rejected beacon's position; a newer genuine one is taken.
    assert (s.neighbourhood_best.x, s.neighbourhood_best.y) == (4.0, 5.0)
    assert s.neighbourhood_best_fusion == pytest.approx(0.9)
    s = robot(4, [_beacon(1, 4, 4.5, 1.0, fleet)])
    assert s.beacons_heard == 1 and s.neighbourhood_best_fusion == pytest.approx(1.0)


def test_a_sealed_beacon_verifies_with_its_key_only(keys) -> None:
    _, fleet, other = keys
    b = _beacon(3, 7, 1.0, 0.5, fleet)
    assert len(bytes(b.signature)) == 32 and b.timestamp_ns == 700_000_000
    assert BeaconSigner(fleet).rejection(b) is None
    assert BeaconSigner(other).rejection(b) == 'wrong key'
    assert BeaconSigner(fleet).rejection(_beacon(3, 7, 1.0, 0.5, None)) == 'unsigned'


# Frame ids of 0 to 7 characters end the header at every offset mod 8 (the padding of the
# fields after it differs for each), and a long one.
@pytest.mark.parametrize('frame', ['', 'm', 'ma', 'map', 'robot', 'robot_', 'robot_1',
                                   'robot_12/odom', 'x' * 29])
def test_a_raw_beacon_reads_as_the_message_does(keys, frame: str) -> None:
    from rclpy.serialization import serialize_message
    from swarm_fusion.ros.beacons import parse_beacon
    from swarm_fusion.signing import beacon_payload

    _, fleet, _ = keys
    for key in (fleet, None):
        b = _beacon(9, 13, -2.5, 1.25, None)
        b.header.frame_id = frame
        b.position.z, b.personal_best.y, b.range_bound, b.gas_concentration = 7.0, -1e300, 3.5, \
            float('nan')
        b.rf_rssi, b.sound_energy, b.wind.x, b.wind.y, b.wind.z = -float('inf'), 2e-3, 0.5, \
            -1.25, 9.0
        BeaconSigner(key).seal(b, 1.3)
        raw = parse_beacon(serialize_message(b))
        assert raw is not None
        assert (raw.robot_id, raw.step, raw.timestamp_ns, raw.key_id) == \
            (9, 13, 1_300_000_000, b.key_id)
        assert raw.signature == bytes(b.signature)
        assert raw.payload == beacon_payload(
            9, 13, 1_300_000_000, frame, b.position.x, b.position.y, b.fusion, b.event_code,
            b.personal_best.x, b.personal_best.y, b.personal_best_fusion, b.range_bound,
            b.gas_concentration, -float('inf'), 2e-3, 0.5, -1.25)
        # The raw check and the message check agree.
        assert BeaconSigner(fleet).raw_rejection(raw) == BeaconSigner(fleet).rejection(b)
    assert parse_beacon(b'') is None and parse_beacon(b'\x00\x01\x00\x00\x01') is None
