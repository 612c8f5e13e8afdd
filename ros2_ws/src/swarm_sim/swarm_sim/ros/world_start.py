"""What the ``world`` node waits for before step 0: every robot's nodes (lockstep) and, when
asked, the recorder, as the world sees them in the graph (publishers and subscribers matched)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from rclpy.node import Node

from swarm_sim.topics import robot_ns

__all__ = ['recorder_missing', 'robots_missing']


def robots_missing(node: Node, n: int, localised: bool) -> list[str]:
    """The robots of ``n`` (``robot_<i>``) whose nodes ``node`` does not see yet: the fusion
    and controller answering, the odometry taken and, when each robot has a localiser
    (``localised``), its pose sent and taken by both."""
    out = []
    for i in range(n):
        ns = robot_ns(i)
        if (node.count_publishers(f'{ns}/cmd_vel') < 1
                or node.count_publishers(f'{ns}/fusion') < 1
                or node.count_subscribers(f'{ns}/odom') < 1
                or (localised and (
                    node.count_publishers(f'{ns}/localised') < 1
                    # the robot's fusion and controller take the localiser's pose: a
                    # step-0 pose sent before they are matched is lost, and the robot
                    # never answers step 0 (seen now and then with --processes)
                    or node.count_subscribers(f'{ns}/localised') < 2))):
            out.append(f'robot_{i}')
    return out


def recorder_missing(node: Node, n: int, mine: Iterable[Any], ready: bool) -> bool:
    """Whether the recorder is not there yet for a run of ``n`` robots: it has not said it is
    ``ready``, or ``node`` does not see it among the subscribers of its own publishers
    ``mine`` and the robots' answers."""
    # The recorder must be matched to everything, or the first steps go unrecorded:
    # it says when it has matched every publisher (recorder_ready), and the world
    # sees it among the subscribers of its own and the robots' topics.
    theirs = [f'{robot_ns(i)}/{t}' for i in range(n)
              for t in ('cmd_vel', 'fusion', 'controller_state')]
    return not ready or any(p.get_subscription_count() < 1 for p in mine) \
        or any(node.count_subscribers(t) < 2 for t in theirs)
