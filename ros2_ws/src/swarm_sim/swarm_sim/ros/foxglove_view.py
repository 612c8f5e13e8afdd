"""A live view of a ROS graph over the Foxglove WebSocket protocol (foxglove-sdk), as
``foxglove_bridge`` serves one: ``swarm run --foxglove``, ``swarm world --foxglove``,
``swarm view``.

Every topic of the graph whose type this workspace knows (ROS 2 Jazzy's and swarm_msgs) is
advertised as a channel with its ROS 2 message definition (schema encoding ``ros2msg``, the
definition the recorder writes into the MCAP) and message encoding ``cdr``; the payloads are
the serialized messages as they crossed DDS. A ROS subscription is made only while a Foxglove
client subscribes to the channel (best effort for the per-step streams, so that a slow viewer
never holds the run back; transient local for the map and the manifest, which a client joining
late still gets). Sim time from ``/clock`` is the channels' log time and is broadcast as the
server's time.
"""

from __future__ import annotations

import queue
import time
from typing import Any

from swarm_sim.errors import SimError
from swarm_sim.topics import LATCHED_TOPICS, READY_TOPIC

__all__ = ['DEFAULT_PORT', 'FoxgloveView', 'definition_of']

DEFAULT_PORT = 8765

#: Topics never advertised: the recorder's internal handshake.
_HIDDEN = frozenset({READY_TOPIC})


def definition_of(kind: str) -> str | None:
    """The ROS 2 message definition (``ros2msg``: the type's own fields, then every type it
    uses) of a type name such as ``nav_msgs/msg/Odometry``, as the recorder writes it into
    MCAP files; None for a type this workspace does not know."""
    from swarm_fusion.typestore import swarm_typestore

    store = swarm_typestore()
    if kind not in store.fielddefs:
        return None
    return str(store.generate_msgdef(kind, ros_version=2)[0])


class FoxgloveView:
    """Serves the graph that ``node`` sees (its context's domain) on ``host:port``."""

    def __init__(self, node: Any, port: int = DEFAULT_PORT, host: str = '127.0.0.1',
                 topics: dict[str, str] | None = None, discover_every: float = 1.0) -> None:
        import foxglove

        self.node = node
        self.channels: dict[str, Any] = {}
        self.kinds: dict[str, str] = {}
        self.subscriptions: dict[str, Any] = {}
        self.wanted: dict[str, int] = {}
        self.requests: queue.SimpleQueue[tuple[str, int]] = queue.SimpleQueue()
        self.sim_ns = 0
        self.skipped: set[str] = set()
        self.context = foxglove.Context()
        view = self

        class Listener(foxglove.ServerListener):
            # Called on the server's thread: only queue; the node's timer acts on it.
            def on_subscribe(self, client: Any, channel: Any) -> None:
                view.requests.put((channel.topic, 1))

            def on_unsubscribe(self, client: Any, channel: Any) -> None:
                view.requests.put((channel.topic, -1))

        try:
            self.server = foxglove.start_server(
                name='swarm-search', host=host, port=port, server_listener=Listener(),
                capabilities=[foxglove.Capability.Time], context=self.context)
        except RuntimeError as err:
            msg = f'--foxglove: cannot serve on {host}:{port} ({err})'
            raise SimError(msg) from None
        for topic, kind in (topics or {}).items():
            self._advertise(topic, kind)
        from rosgraph_msgs.msg import Clock
        from swarm_fusion.ros.qos import SENSOR_BEST_EFFORT

        node.create_subscription(Clock, '/clock', self._on_clock, SENSOR_BEST_EFFORT)
        self.timer = node.create_timer(0.05, self._apply_requests)
        self.discover_timer = node.create_timer(discover_every, self.discover) \
            if discover_every > 0 else None

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self.server.port)

    def discover(self) -> None:
        """Advertise the graph's topics that have appeared since the last look."""
        for topic, kinds in self.node.get_topic_names_and_types():
            if topic not in self.channels and kinds:
                self._advertise(topic, kinds[0])

    def _advertise(self, topic: str, kind: str) -> None:
        import foxglove

        if topic in self.channels or topic in _HIDDEN or topic in self.skipped:
            return
        text = definition_of(kind)
        if text is None:
            self.skipped.add(topic)
            self.node.get_logger().info(f'foxglove: {topic} ({kind}) not served: no '
                                        'definition of its type here')
            return
        self.channels[topic] = foxglove.Channel(
            topic, schema=foxglove.Schema(name=kind, encoding='ros2msg', data=text.encode()),
            message_encoding='cdr', context=self.context)
        self.kinds[topic] = kind

    def _on_clock(self, msg: Any) -> None:
        ns = int(msg.clock.sec) * 1_000_000_000 + int(msg.clock.nanosec)
        if ns != self.sim_ns:
            self.sim_ns = ns
            self.server.broadcast_time(ns)

    def _apply_requests(self) -> None:
        from swarm_fusion.ros.qos import LATCHED, SENSOR_BEST_EFFORT

        from swarm_sim.topics import message_class

        while True:
            try:
                topic, change = self.requests.get_nowait()
            except queue.Empty:
                return
            count = max(0, self.wanted.get(topic, 0) + change)
            self.wanted[topic] = count
            if count and topic not in self.subscriptions and topic in self.channels:
                channel = self.channels[topic]
                qos = LATCHED if topic in LATCHED_TOPICS or topic == '/tf_static' \
                    else SENSOR_BEST_EFFORT
                try:
                    kind = message_class(self.kinds[topic])
                except (ImportError, AttributeError, ValueError):
                    self.node.get_logger().warning(
                        f'foxglove: {topic}: type {self.kinds[topic]} not installed here')
                    self.skipped.add(topic)
                    continue
                self.subscriptions[topic] = self.node.create_subscription(
                    kind, topic,
                    lambda raw, c=channel: c.log(bytes(raw), log_time=self.sim_ns or
                                                 time.time_ns()),
                    qos, raw=True)
            elif not count and topic in self.subscriptions:
                self.node.destroy_subscription(self.subscriptions.pop(topic))

    def close(self) -> None:
        """Stop serving: clients are disconnected, the ROS subscriptions go."""
        for sub in self.subscriptions.values():
            self.node.destroy_subscription(sub)
        self.subscriptions.clear()
        for timer in (self.timer, self.discover_timer):
            if timer is not None:
                self.node.destroy_timer(timer)
        self.server.stop()
        for channel in self.channels.values():
            channel.close()
