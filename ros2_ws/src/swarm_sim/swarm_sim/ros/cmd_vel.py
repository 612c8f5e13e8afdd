"""The robots' ``cmd_vel`` as the world and the recorder take it: ``geometry_msgs/Twist`` or
``geometry_msgs/TwistStamped`` (nav2 and ros2_control's diff-drive controller), one type per
robot, as the robot advertises it.

A DDS participant (one per process) holds one type per topic name, so the nodes of one process
must agree on it: the world and the recorder subscribe with the type the run's parameters name
(``cmd_vel_stamped``), and every :data:`WATCH_PERIOD` seconds look at the publishers of each
robot's ``cmd_vel`` in the graph; when all of them advertise the other type (a robot of another
process, a fleet's driver) every subscription of the process to that topic is dropped, and
made again with that type at the next look (rclpy lets a subscription go once the executor has
let it go: the topic's old type is held until then).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from geometry_msgs.msg import Twist, TwistStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

__all__ = ['STAMPED', 'TWIST', 'WATCH_PERIOD', 'CmdVelInputs', 'velocity_of']

TWIST = 'geometry_msgs/msg/Twist'
STAMPED = 'geometry_msgs/msg/TwistStamped'
CLASSES = {TWIST: Twist, STAMPED: TwistStamped}

#: Seconds (wall time) between two looks at the types the robots advertise.
WATCH_PERIOD = 0.5

#: Every watcher of this process: a switch of one topic's type is made in all at once.
_WATCHERS: list[CmdVelInputs] = []


def velocity_of(msg: Any) -> tuple[float, float]:
    """(linear x, angular z) of a Twist or a TwistStamped (either decoder's message)."""
    twist = getattr(msg, 'twist', msg)
    return float(twist.linear.x), float(twist.angular.z)


class CmdVelInputs:
    """One subscription per robot's ``cmd_vel`` topic, of the type its publishers advertise.

    It looks every :data:`WATCH_PERIOD` seconds of wall time (a timer of ``node``).
    ``subscribe(i, kind)`` makes robot ``i``'s subscription of type ``kind`` (:data:`TWIST` or
    :data:`STAMPED`) and returns it; ``switched(i, kind)``, when given, is told each change.
    """

    def __init__(self, node: Node, topics: list[str], stamped: bool,
                 subscribe: Callable[[int, str], Any],
                 switched: Callable[[int, str], None] | None = None) -> None:
        self.node, self.topics, self.subscribe, self.switched = node, topics, subscribe, switched
        first = STAMPED if stamped else TWIST
        self.kinds = [first] * len(topics)
        self.subs: list[Any] = [subscribe(i, first) for i in range(len(topics))]
        self.pending: dict[int, str] = {}  # robot -> the type to subscribe it with next
        _WATCHERS.append(self)
        node.create_timer(WATCH_PERIOD, self.check, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def close(self) -> None:
        """Stop taking part in switches (the node is going)."""
        if self in _WATCHERS:
            _WATCHERS.remove(self)

    def advertised(self, i: int) -> str | None:
        """The one type robot ``i``'s cmd_vel publishers advertise (None: no publisher, or
        types that disagree or are neither)."""
        kinds = {info.topic_type for info in self.node.get_publishers_info_by_topic(
            self.topics[i])}
        if len(kinds) == 1:
            (kind,) = kinds
            return kind if kind in CLASSES else None
        return None

    def check(self) -> None:
        """Subscribe again every robot whose publishers advertise the other type: drop the
        subscription in every watcher of this process that takes the topic, then (at the next
        look of each) make it again."""
        pending, self.pending = self.pending, {}
        for i, kind in pending.items():
            self.take(i, kind)
        for i, topic in enumerate(self.topics):
            kind = self.advertised(i)
            if kind is None or kind == self.kinds[i] or i in pending:
                continue
            for w in _WATCHERS:
                if w.node.context is self.node.context and topic in w.topics:
                    j = w.topics.index(topic)
                    if j not in w.pending and w.subs[j] is not None:
                        w.node.destroy_subscription(w.subs[j])
                        w.subs[j] = None
                        w.pending[j] = kind

    def take(self, i: int, kind: str) -> None:
        """Subscribe robot ``i``'s cmd_vel as ``kind`` (its old subscription gone already);
        tried again at the next look while the process still holds the old type."""
        try:
            self.subs[i] = self.subscribe(i, kind)
        except Exception as err:  # the old type is still held in this process
            self.node.get_logger().warning(f'{self.topics[i]}: cannot take {kind} yet ({err}); '
                                           'trying again', throttle_duration_sec=5.0)
            self.pending[i] = kind
            return
        self.kinds[i] = kind
        self.node.get_logger().info(f'{self.topics[i]}: taken as {kind}, as advertised')
        if self.switched is not None:
            self.switched(i, kind)
