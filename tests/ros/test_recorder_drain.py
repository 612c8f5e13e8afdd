"""When the recorder counts a run's end as in the bag: the last status, the ground truth of its
step (published just before it on another topic, and in one process possibly taken after a
robot's long callback), then a quiet spell; or a limit after that status."""

from __future__ import annotations

import os
from pathlib import Path

import rclpy
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from swarm_msgs.msg import GroundTruth, SearchStatus
from swarm_sim.ros.recorder_node import DRAIN_LIMIT_S, QUIET_S, RecorderNode, run_drained


def test_the_end_needs_the_last_steps_ground_truth_then_quiet() -> None:
    quiet, t0 = QUIET_S + 0.01, 100.0
    assert not run_drained(None, 0, 300, 10.0, t0)  # no last status yet
    # The last status of step 300 at t0; the truth of 299 only: not drained, however quiet...
    assert not run_drained(t0, 300, 299, quiet, t0 + quiet)
    # ... until the limit after that status.
    assert run_drained(t0, 300, 299, DRAIN_LIMIT_S + 0.01, t0 + DRAIN_LIMIT_S + 0.01)
    # The truth of step 300 taken: drained once nothing came for QUIET_S.
    assert not run_drained(t0, 300, 300, QUIET_S - 0.01, t0 + 1.0)
    assert run_drained(t0, 300, 300, quiet, t0 + 1.0)


def test_the_recorder_tracks_the_last_status_and_truth(tmp_path: Path) -> None:
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = RecorderNode(context=context, parameter_overrides=[
        Parameter('output', value=str(tmp_path / 'bag')), Parameter('robots', value=2)])
    try:
        status = SearchStatus(step=6)
        node._on_message('/swarm/status', serialize_message(status))
        assert node.ended_at is None  # not the last one
        node._on_message('/swarm/ground_truth', serialize_message(GroundTruth(step=6)))
        status.step, status.finished = 7, True
        node._on_message('/swarm/status', serialize_message(status))  # before step 7's truth
        assert node.ended_at is not None and (node.end_step, node.truth_step) == (7, 6)
        assert not run_drained(node.ended_at, node.end_step, node.truth_step, 1.0,
                               node.ended_at + 1.0)
        node._on_message('/swarm/ground_truth', serialize_message(GroundTruth(step=7)))
        assert node.truth_step == 7
        assert run_drained(node.ended_at, node.end_step, node.truth_step, 1.0,
                           node.ended_at + 1.0)
        node.close()
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
