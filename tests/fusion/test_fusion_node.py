"""The fusion node in a private ROS domain: readings and a beacon in, state and beacon out."""

from __future__ import annotations

import contextlib
import math
import os
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Point
from graph_helpers import fusion_inputs
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from swarm_fusion.fusion import FusionParams, hear, initial_memory, sense, weights
from swarm_fusion.ros.fusion_node import FusionNode, _Step
from swarm_fusion.ros.node_tools import time_msg
from swarm_fusion.ros.qos import STEP
from swarm_msgs.msg import Beacon, BeaconArray, FusionState, SignalReadings


@contextlib.contextmanager
def _fusion_graph(*params: Parameter) -> Iterator[tuple[FusionNode, Any, Any]]:
    """robot_3's fusion node and a probe node in one executor, in the test's domain."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = FusionNode(context=context, namespace='robot_3',
                      parameter_overrides=[Parameter('robot_id', value=3), *params])
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    try:
        yield node, probe, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.fixture
def graph():
    with _fusion_graph() as g:
        yield g


def _beacon(robot: int, best_fusion: float, x: float = 5.0) -> Beacon:
    b = Beacon()
    b.header.stamp, b.header.frame_id = time_msg(0.0), 'map'
    b.robot_id, b.step = robot, 0
    b.position, b.personal_best = Point(x=x, y=5.0), Point(x=x, y=5.0)
    b.fusion, b.personal_best_fusion, b.event_code = best_fusion, best_fusion, 6
    return b


def _inputs(k: int, x: float, gas: float = 0.0, rssi: float = -90.0
            ) -> tuple[SignalReadings, Odometry, BeaconArray]:
    """robot_3's step-k inputs: a reading, its odometry at (x, 2), no beacons heard."""
    sig = SignalReadings(robot_id=3, sample_period=0.4, gas_concentration=gas, rf_rssi=rssi,
                         sound_energy=0.0)
    sig.header.stamp = time_msg(0.1 * k)
    odom = Odometry()
    odom.header.stamp, odom.header.frame_id = time_msg(0.1 * k), 'robot_3/odom'
    odom.pose.pose.position.x, odom.pose.pose.position.y = x, 2.0
    arr = BeaconArray(step=k)
    arr.header.stamp = time_msg(0.1 * k)
    return sig, odom, arr


def test_fusion_node_publishes_state_and_beacon(graph) -> None:
    _node, probe, executor = graph
    states: list[FusionState] = []
    beacons: list[Beacon] = []
    subs = [probe.create_subscription(FusionState, '/robot_3/fusion', states.append, STEP),
            probe.create_subscription(Beacon, '/swarm/neighbourhood', beacons.append, STEP)]
    pub_sig = probe.create_publisher(SignalReadings, '/robot_3/signals', STEP)
    pub_odom = probe.create_publisher(Odometry, '/robot_3/odom', STEP)
    pub_nb = probe.create_publisher(BeaconArray, '/robot_3/neighbours', STEP)
    deadline = time.monotonic() + 10
    while (pub_nb.get_subscription_count() == 0 or pub_odom.get_subscription_count() == 0
           or pub_sig.get_subscription_count() == 0
           or any(s.get_publisher_count() == 0 for s in subs)) \
            and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)

    sig = SignalReadings(robot_id=3, sample_period=0.4, gas_concentration=0.0032,
                         rf_rssi=-80.0, sound_energy=0.0)
    sig.header.stamp = time_msg(0.0)
    odom = Odometry()
    odom.header.stamp, odom.header.frame_id = time_msg(0.0), 'robot_3/odom'
    odom.pose.pose.position.x, odom.pose.pose.position.y = 1.0, 2.0
    bad = _beacon(8, math.nan)
    arr = BeaconArray(step=0, beacons=[_beacon(7, 1.9), bad])
    arr.header.stamp = time_msg(0.0)
    # Out of order on purpose: lockstep waits for all three inputs of step 0.
    pub_nb.publish(arr)
    pub_odom.publish(odom)
    for _ in range(20):
        executor.spin_once(timeout_sec=0.02)
    assert not states  # the sampling step's reading has not arrived yet
    pub_sig.publish(sig)
    deadline = time.monotonic() + 10
    while (not states or not beacons) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert states and beacons
    s = states[0]
    w = weights(FusionParams())
    expected = 0.5 * w[0] + 0.9 * w[1]  # Nm_GAS = 1 - 0.0016/0.0032, Nm_RF = 1 - 10^-1
    assert s.event_code == 0b110 and s.broadcast
    assert s.fusion == pytest.approx(expected)
    assert list(s.normalised) == pytest.approx([0.5, 0.9, 0.0])
    assert (s.personal_best.x, s.personal_best.y) == (1.0, 2.0)
    assert s.neighbourhood_best_id == 7  # 1.9 beats the own best
    assert (s.neighbourhood_best.x, s.neighbourhood_best.y) == (5.0, 5.0)
    assert s.beacons_heard == 1 and s.beacons_rejected == 1  # the NaN beacon was dropped
    b = beacons[0]
    assert b.robot_id == 3 and b.event_code == 0b110 and b.fusion == pytest.approx(expected)
    assert (b.position.x, b.position.y) == (1.0, 2.0)
    assert np.isclose(b.personal_best_fusion, expected)


def test_a_lockstep_beacon_is_sent_again_until_the_world_steps() -> None:
    """A beacon lost on the way (a flood can make DDS drop it from the radio's full reader)
    must not leave the world waiting: the robot sends the same beacon again every
    beacon_resend_s until its next step's inputs come, and not after."""
    with _fusion_graph(Parameter('beacon_resend_s', value=0.3)) as (_node, probe, executor):
        states: list[FusionState] = []
        beacons: list[tuple[float, Beacon]] = []
        subs = [probe.create_subscription(FusionState, '/robot_3/fusion', states.append, STEP),
                probe.create_subscription(Beacon, '/swarm/neighbourhood',
                                          lambda b: beacons.append((time.monotonic(), b)), STEP)]
        pubs = fusion_inputs(probe, executor, subs)

        def step(k: int) -> None:
            sig, odom, arr = _inputs(k, 1.0 + 0.01 * k, gas=0.0032, rssi=-80.0)
            if k == 0:
                pubs['signals'].publish(sig)
            pubs['neighbours'].publish(arr)
            pubs['odom'].publish(odom)

        def spin(seconds: float) -> None:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.02)

        step(0)
        spin(1.2)
        assert len(states) == 1 and states[0].broadcast
        first = beacons[0][1]
        copies = [b for _, b in beacons[1:]]
        assert len(copies) >= 2, len(copies)  # 0.3 s apart over 1.2 s: three, or two on a
        for b in copies:                        # busy machine
            assert (b.step, b.timestamp_ns, b.fusion, b.position.x) == \
                (first.step, first.timestamp_ns, first.fusion, first.position.x)
        gaps = np.diff([t for t, _ in beacons])
        assert gaps.min() >= 0.29, gaps
        step(1)
        deadline = time.monotonic() + 10
        while len(states) < 2 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        assert len(states) == 2
        at_step_1 = len([b for _, b in beacons if b.step == 0])
        spin(1.0)
        assert len([b for _, b in beacons if b.step == 0]) == at_step_1  # no more of step 0


def test_a_message_that_does_not_decode_is_dropped_and_counted() -> None:
    """The node takes its inputs raw and decodes them itself (swarm_fusion.ros.cdr): bytes
    that are no Odometry or BeaconArray (cut short, or not CDR at all) are dropped and counted,
    and the node goes on to fuse the next good step."""
    from rclpy.serialization import serialize_message

    with _fusion_graph() as (node, probe, executor):
        states: list[FusionState] = []
        sub = probe.create_subscription(FusionState, '/robot_3/fusion', states.append, STEP)
        pubs = fusion_inputs(probe, executor, [sub])
        sig, odom, arr = _inputs(0, 1.0)
        whole = serialize_message(odom)
        pubs['odom'].publish(whole[:len(whole) // 2])  # cut short
        pubs['neighbours'].publish(b'not a CDR message at all')
        deadline = time.monotonic() + 5
        while node.undecodable < 2 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert node.undecodable == 2
        assert not states
        pubs['neighbours'].publish(arr)
        pubs['signals'].publish(sig)
        pubs['odom'].publish(odom)
        deadline = time.monotonic() + 10
        while not states and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert [s.step for s in states] == [0]
        assert (states[0].personal_best.x, states[0].personal_best.y) == (1.0, 2.0)


def test_skipped_sensing_and_election_leave_the_memory_as_every_step_would() -> None:
    """Without a fresh reading the node calls sense() only to lapse the last step's bound, and
    elects only after it sensed or heard a beacon: after every step its memory is the one that
    sense() and the election called at every step give (the pure layer, nothing skipped), over
    readings that detect, readings that do not, dropped-out sensors and steps between periods."""
    rng = np.random.default_rng(11)
    with _fusion_graph() as (node, _, _):
        params, ref, bounded = node.params, None, 0
        th = np.asarray(params.thresholds, dtype=np.float64)
        for step in range(60):
            sampling = step % node.samples_every == 0
            pos = (1.0 + 0.05 * step, 2.0 + 0.02 * step)
            missing = sampling and rng.random() < 0.2
            readings = None
            if sampling:
                above = rng.random(3) < 0.5  # each signal detected or not, at random
                readings = tuple(float(v) for v in np.where(
                    above, th + np.abs(th) * rng.uniform(0.1, 2.0, 3) + 1.0,
                    th - np.abs(th) * rng.uniform(0.1, 0.9, 3) - 1.0))
                if missing:
                    readings = (math.nan,) * 3
            node._process(step, _Step(position=pos, readings=readings, missing=missing,
                                      beacons=[]), sampling)
            p = np.array([pos])
            ref = initial_memory(p) if ref is None else ref
            fresh = readings is not None and not missing
            r = np.array([readings if fresh else (0.0, -math.inf, 0.0)])
            ref, _ = sense(ref, r, p, np.array([fresh]), params)
            ref = hear(ref, np.array([3]), np.zeros((1, 0, 2)), np.zeros((1, 0)),
                       np.zeros((1, 0), dtype=np.int64))
            got = node.memory
            for name in ('code', 'normalised', 'fusion', 'position', 'personal_best',
                         'personal_best_fusion', 'bound', 'gas'):
                assert np.array_equal(getattr(got, name), getattr(ref, name), equal_nan=True), \
                    (step, name)
            for name in ('position', 'fusion', 'robot_id'):
                assert np.array_equal(getattr(got.neighbourhood, name),
                                      getattr(ref.neighbourhood, name), equal_nan=True), \
                    (step, 'neighbourhood', name)
            bounded += int(np.isfinite(ref.bound[0]))
        # the run sensed (a best) and had bounds to lapse
        assert node.memory.personal_best_fusion[0] > 0 and bounded > 0
