"""Messages of an older layout in a bag, taken as today's: what ``swarm play`` and ``swarm
rerun`` publish is always of the layout the nodes decode.

``swarm_msgs/SignalReadings`` version 1 had no anemometer: its messages come out as version 2
with a wind of NaN (no anemometer). A bag's connections whose embedded definition is today's
are left as they are. Pure: rosbags only, no rclpy.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ['upgrades']

SIGNALS = 'swarm_msgs/msg/SignalReadings'


def _is_old_signals(connection: Any) -> bool:
    """Whether ``connection`` carries SignalReadings of version 1 (no ``wind`` field in the
    definition the bag embeds)."""
    if connection.msgtype != SIGNALS:
        return False
    definition = getattr(getattr(connection, 'msgdef', None), 'data', '') or ''
    first = definition.split('\n====')[0]  # the message's own part, before its dependencies
    return bool(first) and not any(line.split('#')[0].split()[1:2] == ['wind']
                                   for line in first.splitlines() if line.split('#')[0].strip())


def upgrades(bag: Path, connections: list[Any]) -> dict[int, Callable[[bytes], bytes]]:
    """For each of ``connections`` (of the rosbag2 directory ``bag``) whose messages are of an
    older layout, by connection id: the function that turns one's bytes into today's."""
    old = [c for c in connections if _is_old_signals(c)]
    if not old:
        return {}
    from rosbags.highlevel import AnyReader
    from swarm_fusion.typestore import swarm_typestore

    with AnyReader([bag]) as reader:  # its typestore holds the bag's own definitions
        theirs = reader.typestore
    ours = swarm_typestore()
    now = ours.types[SIGNALS]
    vector = ours.types['geometry_msgs/msg/Vector3']
    nan = float('nan')

    def upgrade(raw: bytes) -> bytes:
        m = theirs.deserialize_cdr(raw, SIGNALS)
        fields = {k: getattr(m, k) for k in ('header', 'robot_id', 'sample_period',
                                              'gas_concentration', 'rf_rssi', 'sound_energy')}
        header = ours.types['std_msgs/msg/Header'](
            stamp=ours.types['builtin_interfaces/msg/Time'](sec=m.header.stamp.sec,
                                                            nanosec=m.header.stamp.nanosec),
            frame_id=m.header.frame_id)
        msg = now(**{**fields, 'header': header}, wind=vector(x=nan, y=nan, z=0.0))
        return bytes(ours.serialize_cdr(msg, SIGNALS))

    return {c.id: upgrade for c in old}
