"""The ``recorder`` node: every topic of a run, raw, into a rosbag2 directory (MCAP storage).

Subscribes with raw (serialized) subscriptions, so messages are stored byte for byte as they
crossed DDS, and writes them with rosbags into ``<output>/`` (``metadata.yaml`` and an
``.mcap`` file with every message definition embedded, so that rosbags, the mcap reader and
Foxglove decode the bag without this workspace). Each message is handed to the writer as it
arrives; on Ctrl-C or SIGTERM the bag is closed properly, so everything received is kept.

A run's end: the robots' last messages come after the world's last status, and a recorder
behind (a flood on the radio, two busy cores) takes them later still; the last step's ground
truth, published just before that status on another topic, can come after it too (in one
process, behind a robot's long callback). The recorder counts as drained once the run's last
status and the ground truth of its step came and it has taken nothing for ``QUIET_S`` (or
``DRAIN_LIMIT_S`` after that status, whatever still comes: :func:`run_drained`); with
``exit_after_run`` it then closes the bag and exits by itself (the processes driver), and the
composed driver spins until the same.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from std_msgs.msg import Empty
from swarm_fusion.ros.node_tools import declare, run_nodes
from swarm_fusion.ros.qos import LATCHED, STEP
from swarm_fusion.typestore import swarm_typestore
from swarm_msgs.msg import GroundTruth, SearchStatus

from swarm_sim.ros.cmd_vel import CmdVelInputs
from swarm_sim.topics import LATCHED_TOPICS, READY_TOPIC, message_class, robot_ns, run_topics

__all__ = ['DRAIN_LIMIT_S', 'QUIET_S', 'RecorderNode', 'main', 'run_drained']

#: Seconds with nothing taken after the run's last status: the run's end is in the bag.
QUIET_S = 0.3
#: Seconds after the run's last status the recorder waits at most (a flood that goes on).
DRAIN_LIMIT_S = 5.0


def run_drained(ended_at: float | None, end_step: int, truth_step: int, idle: float,
                now: float) -> bool:
    """Whether a run's end is in the bag: its last status (of step ``end_step``) was taken at
    ``ended_at`` (None: not yet), the ground truth of that step too (``truth_step``: the last
    step whose ground truth was taken), and nothing since for ``QUIET_S`` (``idle`` s); or
    ``DRAIN_LIMIT_S`` went by since that status (``now``, the same clock)."""
    if ended_at is None:
        return False
    return (truth_step >= end_step and idle > QUIET_S) or now - ended_at > DRAIN_LIMIT_S


class _Connections(list):  # type: ignore[type-arg]
    """rosbags' ``Writer`` keeps its connections in a list and checks each message's connection
    against it (``connection not in self.connections``): a scan over every topic of the run
    for each message (7.5 us a message at 50 robots, 400 connections). This list answers that
    check for the connections the writer made (the very objects, which are what the recorder
    writes with) by identity in O(1), any other by the list's own comparison; everything else
    is the list."""

    def __init__(self) -> None:
        super().__init__()
        self._ids: set[int] = set()

    def append(self, connection: Any) -> None:
        super().append(connection)
        self._ids.add(id(connection))  # kept alive by the list itself

    def __contains__(self, connection: object) -> bool:
        return id(connection) in self._ids or super().__contains__(connection)


class RecorderNode(Node):
    """Records a run's topics into a rosbag2 MCAP directory."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        out = str(declare(self, 'output', 'bag', 'rosbag2 directory to create (must not exist)'))
        robots = int(declare(self, 'robots', 1, 'robot count of the run', 1, 100000))
        self.stamped = bool(declare(self, 'cmd_vel_stamped', False, "the robots' cmd_vel is "
                                    'TwistStamped at first (each robot then as it advertises '
                                    'it, in a connection of that type)'))
        self.exit_after_run = bool(declare(self, 'exit_after_run', False, 'close the bag and '
                                           "exit once the run's last status came and nothing "
                                           f'more for {QUIET_S} s (at most {DRAIN_LIMIT_S} s)'))
        self.path = Path(out)
        if self.path.exists():
            msg = f'recorder: output {self.path} already exists'
            raise ValueError(msg)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if type(self.writer.connections) is list and not self.writer.connections:
            self.writer.connections = _Connections()
        self.writer.open()
        self.closed = False
        self.last_taken = time.monotonic()
        self.ended_at: float | None = None  # when the run's last status was taken
        self.end_step = 0  # its step
        self.truth_step = -1  # the last step whose ground truth was taken
        try:
            self._subscribe(robots)
        except BaseException:  # Ctrl-C or an error half-way: the bag still closes
            self.close()
            raise

    def _subscribe(self, robots: int) -> None:
        """A connection in the bag and a raw subscription for every topic of the run, and the
        recorder_ready announcement."""
        store = swarm_typestore()
        self.counts: dict[str, int] = {}
        self.connections: dict[str, Any] = {}
        self.subscriptions_: list[Any] = []
        cmd_topics = [f'{robot_ns(i)}/cmd_vel' for i in range(robots)]
        for topic, kind in run_topics(robots, self.stamped).items():
            self.connections[topic] = self.writer.add_connection(topic, kind, typestore=store)
            self.counts[topic] = 0
            if topic not in cmd_topics:
                self.subscriptions_.append(self._raw(topic, kind))

        made = {(c.topic, c.msgtype): c for c in self.connections.values()}

        def subscribe(i: int, kind: str) -> Any:
            topic = cmd_topics[i]
            if (topic, kind) not in made:  # a connection of the new type, once
                made[topic, kind] = self.writer.add_connection(topic, kind, typestore=store)
            sub = self._raw(topic, kind)
            self.connections[topic] = made[topic, kind]
            return sub

        self.cmd_inputs = CmdVelInputs(self, cmd_topics, self.stamped, subscribe)
        # Ready once every one of its subscriptions has matched a publisher of the run (seen
        # from the recorder's own side: the world's view of the graph is a third process's).
        self.pub_ready = self.create_publisher(Empty, READY_TOPIC, LATCHED)
        self.ready = False
        self.ready_timer = self.create_timer(0.05, self._check_ready)

    def _raw(self, topic: str, kind: str) -> Any:
        """A raw subscription to ``topic`` (of type ``kind``) that writes what it takes."""
        return self.create_subscription(
            message_class(kind), topic, lambda data, t=topic: self._on_message(t, data),
            LATCHED if topic in LATCHED_TOPICS else STEP, raw=True)

    def _check_ready(self) -> None:
        if not self.ready and all(s is not None and s.get_publisher_count() > 0 for s in
                                  [*self.subscriptions_, *self.cmd_inputs.subs]):
            self.ready = True
            self.pub_ready.publish(Empty())
            self.ready_timer.cancel()  # said once (latched): no need to look again

    def _on_message(self, topic: str, data: bytes) -> None:
        if self.closed:
            return
        self.writer.write(self.connections[topic], time.time_ns(), data)
        self.counts[topic] += 1
        self.last_taken = time.monotonic()
        if topic == '/swarm/ground_truth':
            self.truth_step = max(self.truth_step, deserialize_message(data, GroundTruth).step)
        elif topic == '/swarm/status' and self.ended_at is None:
            status = deserialize_message(data, SearchStatus)
            if status.finished:
                self.ended_at, self.end_step = self.last_taken, status.step
        if topic == '/swarm/manifest':  # also into metadata.yaml (custom_data)
            text = swarm_typestore().deserialize_cdr(data, 'std_msgs/msg/String').data
            self.writer.set_custom_data('swarm.manifest', text)

    def idle_for(self) -> float:
        """Seconds since the recorder last took a message."""
        return time.monotonic() - self.last_taken

    def drained(self) -> bool:
        """Whether the run has ended and its last messages are in the bag
        (:func:`run_drained`)."""
        return run_drained(self.ended_at, self.end_step, self.truth_step, self.idle_for(),
                           time.monotonic())

    def destroy_node(self) -> None:
        inputs = getattr(self, 'cmd_inputs', None)
        if inputs is not None:
            inputs.close()
        super().destroy_node()

    def close(self) -> None:
        """Finish the bag (metadata.yaml, MCAP summary); safe to call twice."""
        if not self.closed:
            self.closed = True
            self.writer.close()


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``recorder`` executable: records until Ctrl-C or SIGTERM (or, with
    ``exit_after_run``, until the run's end is in the bag)."""
    return run_nodes([RecorderNode], args, on_exit=lambda nodes: nodes[0].close(),
                     done=lambda nodes: nodes[0].exit_after_run and nodes[0].drained(),
                     name='recorder: error')
