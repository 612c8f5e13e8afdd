"""The world's /swarm/markers: made once and refilled, so every call must show the run as it is
then (positions, who is lost, expected positions, bests, stamp), never the first call's."""

from __future__ import annotations

import math
import os

import rclpy
from rclpy.parameter import Parameter
from swarm_fusion.ros.node_tools import time_msg
from swarm_msgs.msg import FusionState
from swarm_sim.ros.world_node import WorldNode
from swarm_sim.scenario.scenario import load_scenario


def test_markers_follow_the_run_from_call_to_call() -> None:
    s = load_scenario('fig10_mine')
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = WorldNode(scenario=s, context=context, parameter_overrides=[
        Parameter('robots', value=3)])
    try:
        first = node._markers(time_msg(0.0))
        by_ns: dict[str, list] = {}
        for mk in first.markers:
            by_ns.setdefault(mk.ns, []).append(mk)
        assert len(by_ns['robots']) == 3 and len(by_ns['ranges']) == 3
        tx, ty = s.target.position
        for ring, radius in zip(by_ns['ranges'], (s.target.capture_radius,
                                                 s.signals.rf.detection_range,
                                                 s.signals.call.detection_range), strict=True):
            assert len(ring.points) == 73
            assert all(math.isclose(math.hypot(p.x - tx, p.y - ty), radius, abs_tol=1e-9)
                       for p in ring.points)
        truth = node.world.truth
        for i, mk in enumerate(by_ns['robots']):
            assert (mk.pose.position.x, mk.pose.position.y) == (truth[i, 0], truth[i, 1])
            assert (mk.color.r, mk.color.g, mk.color.b) == (0.1, 0.4, 0.9)
        assert not by_ns['expected_positions'][0].points  # nobody has told it anything yet
        assert not by_ns['personal_bests'][0].points

        # The run moves on: robot 0 is elsewhere, robot 1 lost, robot 2 sent its state.
        node.world.truth[0, :2] = (3.25, 4.5)
        node.world.mark_lost(1)
        node.expected[2] = (7.0, 8.0)
        state = FusionState(robot_id=2)
        state.personal_best.x, state.personal_best.y = 5.0, 6.0
        state.neighbourhood_best.x, state.neighbourhood_best.y = 9.0, 10.0
        node.bests[2] = state
        later = node._markers(time_msg(1.5))
        robots = [mk for mk in later.markers if mk.ns == 'robots']
        assert (robots[0].pose.position.x, robots[0].pose.position.y) == (3.25, 4.5)
        assert (robots[1].color.r, robots[1].color.g, robots[1].color.b) == (0.5, 0.5, 0.5)
        assert (robots[2].color.r, robots[2].color.g, robots[2].color.b) == (0.1, 0.4, 0.9)
        points = {mk.ns: [(p.x, p.y) for p in mk.points] for mk in later.markers
                  if mk.type == mk.SPHERE_LIST}
        assert points == {'expected_positions': [(7.0, 8.0)], 'personal_bests': [(5.0, 6.0)],
                          'neighbourhood_bests': [(9.0, 10.0)]}
        assert {(mk.header.stamp.sec, mk.header.stamp.nanosec) for mk in later.markers} == \
            {(1, 500_000_000)}
        assert all(mk.header.frame_id == 'map' for mk in later.markers)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)

