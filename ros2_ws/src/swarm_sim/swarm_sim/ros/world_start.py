"""What the ``world`` node waits for before step 0: every robot's nodes (lockstep) and, when
asked, the recorder, as the world sees them in the graph (publishers and subscribers matched)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from rclpy.node import Node

from swarm_sim.topics import robot_ns

__all__ = ['recorder_missing', 'robot_inputs', 'robots_missing', 'taken']


def robot_inputs(localised: bool, exploring: bool) -> dict[str, int]:
    """How many subscriptions each of a robot's input topics needs from the robot's own nodes
    before its step 0 may go out: ``signals`` (the fusion), ``neighbours`` (the fusion, and the
    controller of an exploring strategy), ``scan`` (the controller, and the localiser),
    ``fusion`` (the controller), the pose it drives on (the fusion and the controller: ``odom``,
    or with a localiser its ``localised``, and then ``odom`` by the localiser)."""
    pose = 'localised' if localised else 'odom'
    need = {'signals': 1, 'neighbours': 1 + int(exploring), 'scan': 1 + int(localised),
            'fusion': 1, pose: 2}
    if localised:
        need['odom'] = 1
    return need


def taken(node: Node, topic: str, namespace: str) -> int:
    """How many subscriptions to ``topic`` the nodes of ``namespace`` hold, as ``node`` sees
    the graph (the recorder's and the world's own, outside the robot's namespace, do not
    count: a recorder matched first must not let a robot's step 0 go out unheard)."""
    return sum(1 for info in node.get_subscriptions_info_by_topic(topic)
               if info.node_namespace == namespace)


def robots_missing(node: Node, n: int, localised: bool, exploring: bool = False) -> list[str]:
    """The robots of ``n`` (``robot_<i>``) whose nodes ``node`` does not see ready yet: their
    answers published (``cmd_vel``, ``fusion``, with a localiser ``localised``) and every
    input of every one of their nodes subscribed by the robot's own nodes
    (:func:`robot_inputs`), so that no observation of step 0 goes out before its reader is
    there."""
    need = robot_inputs(localised, exploring)
    out = []
    for i in range(n):
        ns = robot_ns(i)
        answers = ('cmd_vel', 'fusion', 'localised') if localised else ('cmd_vel', 'fusion')
        if any(node.count_publishers(f'{ns}/{t}') < 1 for t in answers) or any(
                taken(node, f'{ns}/{t}', ns) < count for t, count in need.items()):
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
