"""Messages a node sends every step, as bytes: serialised once, then only their changing fields
written into a copy.

Before it serialises a message, rclpy converts it field by field from Python into C: an Odometry
costs 13 us here, a FusionState 11.5 us, a Twist 5.6 us, of a publish that costs 2.4 us once the
message is bytes (``Publisher.publish`` takes the serialised bytes as they are). A message sent
every step with the same layout (the same frame ids, the same sequence lengths) is the same
bytes but for a few numbers: a :class:`Template` keeps its serialised form and where each
changing field lies in it, and gives the bytes of the message with new values in some 2 us.

Where a field lies is found by rclpy's own serializer, not by rules of CDR written here: the
message is serialised with the field set to two marker values whose every byte differs, and the
bytes that differ are the field's. A template holds exactly for the layout it was made with
(a string or a sequence of another length moves what follows): whoever changes one makes a new
template. ``tests/fusion/test_templates.py`` checks, for every message the nodes send this way,
that the bytes are as long as ``serialize_message``'s and read back as the same message; they
are the same bytes but for CDR's padding, which rclpy's serializer leaves as it finds it in
memory (two serialisations of one message can differ there).

Node layer (rclpy); the pure modules never import this.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Any

from rclpy.serialization import deserialize_message, serialize_message

__all__ = ['Template']

#: struct codes of the fields a template writes, and their size in bytes
_SIZES = {'d': 8, 'f': 4, 'i': 4, 'I': 4, 'B': 1, '?': 1}


def _marker(code: str, byte: int) -> Any:
    """A value of type ``code`` whose every byte is ``byte`` (bool: ``byte`` odd or not)."""
    if code == '?':
        return bool(byte & 1)
    return struct.unpack(f'<{code}', bytes([byte]) * _SIZES[code])[0]


def _set(msg: Any, path: str, value: Any) -> None:
    *parents, name = path.split('.')
    for p in parents:
        msg = msg[int(p)] if p.isdigit() else getattr(msg, p)
    setattr(msg, name, value)


class Template:
    """The serialised bytes of ``msg`` with ``fields`` to fill in: ``(dotted path, code)``,
    ``code`` a struct code (``d`` float64, ``f`` float32, ``i`` int32, ``I`` uint32, ``B``
    uint8, ``?`` bool), or a count and a code (``16f``) for an array or a sequence of that many
    numbers. ``msg`` gives every other field, and the layout."""

    def __init__(self, msg: Any, fields: Sequence[tuple[str, str]]) -> None:
        self.kind = type(msg)
        self.base = serialize_message(msg)
        if self.base[:2] != b'\x00\x01':  # CDR, little-endian: what struct '<' writes
            msg_ = f'{self.kind.__name__}: not little-endian CDR ({self.base[:4].hex()})'
            raise ValueError(msg_)
        self.fields = tuple(fields)
        self._writes: list[tuple[struct.Struct, int, bool]] = []
        for path, code in self.fields:
            many = len(code) > 1  # an array: a count, then the code
            count, kind = int(code[:-1]) if many else 1, code[-1]
            one, two = (deserialize_message(self.base, self.kind) for _ in range(2))
            a, b = _marker(kind, 0x11), _marker(kind, 0x22)
            _set(one, path, [a] * count if many else a)
            _set(two, path, [b] * count if many else b)
            x, y = serialize_message(one), serialize_message(two)
            where = [i for i in range(min(len(x), len(y))) if x[i] != y[i]]
            size = _SIZES[kind] * count
            if len(x) != len(self.base) or len(y) != len(self.base) or len(where) != size \
                    or where[-1] - where[0] != size - 1:
                msg_ = f'{self.kind.__name__}.{path}: not one fixed place of {size} bytes'
                raise ValueError(msg_)
            self._writes.append((struct.Struct(f'<{count}{kind}'), where[0], many))

    def fill(self, *values: Any) -> bytes:
        """The message's bytes with ``values``, one for each field in order (a sequence for
        an array field): the message ``serialize_message`` gives with those values."""
        buf = bytearray(self.base)
        for (packer, offset, many), v in zip(self._writes, values, strict=True):
            if many:
                packer.pack_into(buf, offset, *v)
            else:
                packer.pack_into(buf, offset, v)
        return bytes(buf)
