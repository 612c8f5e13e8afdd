"""Messages of an older layout in a bag, taken as today's: what ``swarm play`` and ``swarm
rerun`` publish is always of the layout the nodes decode.

``swarm_msgs/SignalReadings`` version 1 had no anemometer: its messages come out as version 2
with a wind of NaN (no anemometer). ``Beacon`` and ``FusionState`` version 1 had no raw
readings besides the gas: they come out with an RSSI, sound and wind of NaN (no reading). A
bag's connections whose embedded definition is today's are left as they are. Pure: rosbags
only, no rclpy.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ['ADDED', 'upgrades']

SIGNALS = 'swarm_msgs/msg/SignalReadings'
BEACON = 'swarm_msgs/msg/Beacon'
STATE = 'swarm_msgs/msg/FusionState'

#: The fields each message's version 2 added (its version 1 had none of them), and what an
#: older message is taken to have had: no reading (NaN), no anemometer (a wind of NaN).
ADDED: dict[str, tuple[str, ...]] = {
    SIGNALS: ('wind',),
    BEACON: ('rf_rssi', 'sound_energy', 'wind'),
    STATE: ('rf_rssi', 'sound_energy', 'wind'),
}


def _is_old(connection: Any) -> bool:
    """Whether ``connection`` carries one of :data:`ADDED`'s messages of version 1 (no
    ``wind`` field in the definition the bag embeds)."""
    if connection.msgtype not in ADDED:
        return False
    definition = getattr(getattr(connection, 'msgdef', None), 'data', '') or ''
    first = definition.split('\n====')[0]  # the message's own part, before its dependencies
    return bool(first) and not any(line.split('#')[0].split()[1:2] == ['wind']
                                   for line in first.splitlines() if line.split('#')[0].strip())


def _data_fields(cls: Any) -> list[str]:
    """A rosbags message class's data fields (its constants, such as ``VERSION``, are fields
    with a default)."""
    return [f.name for f in dataclasses.fields(cls)
            if f.name != '__msgtype__' and f.default is dataclasses.MISSING]


def _ours(value: Any, store: Any) -> Any:
    """A message value deserialized by another typestore, rebuilt with ``store``'s classes."""
    kind = getattr(value, '__msgtype__', None)
    if kind is None:
        return [_ours(v, store) for v in value] if isinstance(value, list) else value
    cls = store.types[kind]
    return cls(**{name: _ours(getattr(value, name), store) for name in _data_fields(cls)})


def upgrades(bag: Path, connections: list[Any]) -> dict[int, Callable[[bytes], bytes]]:
    """For each of ``connections`` (of the rosbag2 directory ``bag``) whose messages are of an
    older layout, by connection id: the function that turns one's bytes into today's."""
    old = [c for c in connections if _is_old(c)]
    if not old:
        return {}
    from rosbags.highlevel import AnyReader
    from swarm_fusion.typestore import swarm_typestore

    with AnyReader([bag]) as reader:  # its typestore holds the bag's own definitions
        theirs = reader.typestore
    ours = swarm_typestore()
    vector = ours.types['geometry_msgs/msg/Vector3']
    nan = float('nan')

    def upgrader(kind: str) -> Callable[[bytes], bytes]:
        now = ours.types[kind]
        names = _data_fields(now)

        def upgrade(raw: bytes) -> bytes:
            m = theirs.deserialize_cdr(raw, kind)
            values = {k: _ours(getattr(m, k), ours) for k in names if k not in ADDED[kind]}
            added = {k: vector(x=nan, y=nan, z=0.0) if k == 'wind' else nan
                     for k in ADDED[kind]}
            return bytes(ours.serialize_cdr(now(**values, **added), kind))

        return upgrade

    return {c.id: upgrader(c.msgtype) for c in old}
