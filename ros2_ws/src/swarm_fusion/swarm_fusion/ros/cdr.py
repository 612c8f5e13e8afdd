"""Messages as bytes: the rosbags typestore of the swarm, and subscriptions that decode with it.

rclpy turns every message it takes into Python message objects, each nested message built
twice (defaults first, then the values) through property setters: an Odometry costs 58 us
on this project's 2-core machine, a five-beacon BeaconArray 110 us. rosbags' generated CDR
decoder gives the same fields, with the same names, as plain dataclasses in 12 and 40 us. A
lockstep robot takes seven messages a step and the world forty at N = 10: the nodes subscribe
raw (:func:`subscribe_decoded`) and read what they take with rosbags. Sequences of numbers
come as numpy arrays (rclpy: ``array.array`` or numpy): the nodes read them through
``np.asarray``, ``bytes(...)`` or indexing, which both give alike.

Node layer (rclpy); the pure modules never import this.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

from swarm_fusion.typestore import swarm_typestore

__all__ = ['subscribe_decoded', 'type_name']


def type_name(cls: type) -> str:
    """``package/msg/Name`` of a generated rclpy message class (``nav_msgs/msg/Odometry``)."""
    return f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}'


#: The last message decoded on each topic in this process, with its bytes: several nodes of one
#: process that take the same topic (a robot's fusion and controller its odom; in a composed
#: run the world and the controller each fusion state) decode each message once. The nodes
#: only read what they take (rosbags' sequences of numbers are read-only views already).
_last_decoded: dict[tuple[str, str], tuple[bytes, Any]] = {}


def subscribe_decoded(node: Node, cls: type, topic: str, callback: Callable[[Any], None],
                      qos: QoSProfile) -> Subscription:
    """Subscribe ``topic`` (type ``cls``) raw and call ``callback`` with each message decoded
    by rosbags (once per process, :data:`_last_decoded`). A message that does not decode as
    ``cls`` is dropped with a warning (counted in the node's ``undecodable`` attribute): no
    node dies from one bad message. Callbacks must not change the message they are given."""
    name = type_name(cls)
    store = swarm_typestore()
    store.get_msgdef(name)  # generate the decoder now, not on the first message
    decode = store.deserialize_cdr
    key = (node.resolve_topic_name(topic), name)

    def on_raw(raw: bytes) -> None:
        last = _last_decoded.get(key)
        if last is not None and last[0] == raw:
            callback(last[1])
            return
        try:
            msg = decode(raw, name)
        except Exception as err:  # a truncated or foreign payload: drop it, keep spinning
            count = getattr(node, 'undecodable', 0) + 1
            node.undecodable = count  # type: ignore[attr-defined]
            node.get_logger().warning(f'{topic}: a message that is no {name} dropped ({err}; '
                                      f'{count} so far)', throttle_duration_sec=5.0)
            return
        _last_decoded[key] = (raw, msg)
        callback(msg)

    return node.create_subscription(cls, topic, on_raw, qos, raw=True)
