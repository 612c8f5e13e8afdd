"""Messages a node sends every step, as bytes: serialised once, then only their changing fields
written into a copy.

Before it serialises a message, rclpy converts it field by field from Python into C: an Odometry
costs 13 us here, a FusionState 11.5 us, a Twist 5.6 us, of a publish that costs 2.4 us once the
message is bytes (``Publisher.publish`` takes the serialised bytes as they are). A message sent
every step with the same layout (the same frame ids, the same sequence lengths) is the same
bytes but for a few numbers: a :class:`Template` keeps its serialised form and where each
changing field lies in it, and gives the bytes of the message with new values in some 2 us.

Where a field lies is found by rclpy's own serializer, not by rules of CDR written here: the
message is serialised three times with the field set to a marker value made of one byte
(0x11, 0x22, 0x33), and the bytes that carry all three markers are the field's (not merely the
bytes that differ: CDR's padding can differ too, below); all fields at once when they are given
in the order they are serialised in, checked by reading back a message with a value of its own
in each, else one field at a time. A template holds exactly for the layout it was made with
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

__all__ = ['STAMP_FIELDS', 'Template']

#: The fields of a message's header stamp (sec, nanosec), in a field list of a template.
STAMP_FIELDS = (('header.stamp.sec', 'i'), ('header.stamp.nanosec', 'I'))

#: struct codes of the fields a template writes, and their size in bytes
_SIZES = {'d': 8, 'f': 4, 'i': 4, 'I': 4, 'B': 1, '?': 1}


#: The bytes the marker values are made of (every byte of one marker the same).
MARKERS = (0x11, 0x22, 0x33)


def _marker_byte(code: str, byte: int) -> int:
    """The byte a marker of type ``code`` made of ``byte`` is serialised as."""
    return struct.pack(f'<{code}', _marker(code, byte))[0]


def _marker(code: str, byte: int) -> Any:
    """A value of type ``code`` whose every byte is ``byte`` (bool: ``byte`` odd or not)."""
    if code == '?':
        return bool(byte & 1)
    return struct.unpack(f'<{code}', bytes([byte]) * _SIZES[code])[0]


def _walk(msg: Any, parents: Sequence[str]) -> Any:
    for p in parents:
        msg = msg[int(p)] if p.isdigit() else getattr(msg, p)
    return msg


def _set(msg: Any, path: str, value: Any) -> None:
    *parents, name = path.split('.')
    setattr(_walk(msg, parents), name, value)


def _get(msg: Any, path: str) -> Any:
    *parents, name = path.split('.')
    return getattr(_walk(msg, parents), name)


class Template:
    """The serialised bytes of ``msg`` with ``fields`` to fill in: ``(dotted path, code)``,
    ``code`` a struct code (``d`` float64, ``f`` float32, ``i`` int32, ``I`` uint32, ``B``
    uint8, ``?`` bool), or a count and a code (``16f``) for an array or a sequence of that many
    numbers; a number in a path is an index (``transforms.3.header.stamp.sec``). ``msg`` gives
    every other field, and the layout."""

    def __init__(self, msg: Any, fields: Sequence[tuple[str, str]]) -> None:
        self.kind = type(msg)
        self.base = serialize_message(msg)
        if self.base[:2] != b'\x00\x01':  # CDR, little-endian: what struct '<' writes
            msg_ = f'{self.kind.__name__}: not little-endian CDR ({self.base[:4].hex()})'
            raise ValueError(msg_)
        self.fields = tuple(fields)
        self._shapes = [(len(code) > 1, int(code[:-1]) if len(code) > 1 else 1, code[-1])
                        for _, code in self.fields]
        self._copy = deserialize_message(self.base, self.kind)  # the message's own values
        places = self._places_together() or self._places_one_by_one()
        del self._copy
        # Fields whose places touch are written by one struct (a stamp's two numbers, x and y).
        self._writes: list[tuple[struct.Struct, int, int, int, bool]] = []
        k = 0
        while k < len(self.fields):
            many, count, kind = self._shapes[k]
            end, codes = k + 1, f'{count}{kind}'
            while not many and end < len(self.fields) and not self._shapes[end][0] \
                    and places[end] == places[end - 1] + _SIZES[self._shapes[end - 1][2]]:
                codes += self._shapes[end][2]
                end += 1
            self._writes.append((struct.Struct(f'<{codes}'), places[k], k, end, many))
            k = end

    def _with(self, values: Sequence[Any]) -> bytes:
        msg = deserialize_message(self.base, self.kind)
        for (path, _), v in zip(self.fields, values, strict=True):
            _set(msg, path, v)
        return serialize_message(msg)

    def _marked(self, fields: Sequence[int]) -> list[int]:
        """The bytes of ``fields`` in the message: those that carry each of three marker
        values in three serialisations of it (rclpy's serializer leaves CDR's padding as it
        finds it in memory, so bytes that merely differ can be padding)."""
        runs = []
        for byte in MARKERS:
            values = [_get(self._copy, path) for path, _ in self.fields]
            for k in fields:
                many, count, kind = self._shapes[k]
                values[k] = [_marker(kind, byte)] * count if many else _marker(kind, byte)
            x = self._with(values)
            if len(x) != len(self.base):
                return []
            runs.append(x)
        want = {tuple(_marker_byte(kind, byte) for byte in MARKERS)
                for k in fields for kind in self._shapes[k][2]}
        return [i for i in range(len(self.base)) if tuple(r[i] for r in runs) in want]

    def _places_together(self) -> list[int] | None:
        """Every field's place from one set of serialisations: the marked bytes, in the
        fields' order, each field the next bytes of its size; checked by reading back a
        message with a value of its own in every field. None where that does not hold
        (fields not in the order they are serialised in)."""
        where = self._marked(range(len(self.fields)))
        places, at = [], 0
        for _, count, kind in self._shapes:
            size = _SIZES[kind] * count
            run = where[at:at + size]
            if len(run) != size or run[-1] - run[0] != size - 1:
                return None
            places.append(run[0])
            at += size
        if at != len(where):
            return None
        own = [[_own(kind, k, j) for j in range(count)] if many else _own(kind, k, 0)
               for k, (many, count, kind) in enumerate(self._shapes)]
        buf = bytearray(self.base)
        for (many, count, kind), place, v in zip(self._shapes, places, own, strict=True):
            struct.pack_into(f'<{count}{kind}', buf, place, *(v if many else [v]))
        back = deserialize_message(bytes(buf), self.kind)
        for (path, _), v in zip(self.fields, own, strict=True):
            got = _get(back, path)
            if (list(got) if isinstance(v, list) else got) != v:
                return None
        return places

    def _places_one_by_one(self) -> list[int]:
        """Each field's place from serialisations of its own."""
        places = []
        for k, (path, _) in enumerate(self.fields):
            _, count, kind = self._shapes[k]
            where = self._marked([k])
            size = _SIZES[kind] * count
            if len(where) != size or where[-1] - where[0] != size - 1:
                msg_ = f'{self.kind.__name__}.{path}: not one fixed place of {size} bytes'
                raise ValueError(msg_)
            places.append(where[0])
        return places

    def fill(self, *values: Any) -> bytes:
        """The message's bytes with ``values``, one for each field in order (a sequence for
        an array field): the message ``serialize_message`` gives with those values."""
        if len(values) != len(self.fields):
            msg_ = f'{self.kind.__name__}: {len(values)} values for {len(self.fields)} fields'
            raise ValueError(msg_)
        buf = bytearray(self.base)
        for packer, offset, first, end, many in self._writes:
            if many:
                packer.pack_into(buf, offset, *values[first])
            else:
                packer.pack_into(buf, offset, *values[first:end])
        return bytes(buf)


def _own(kind: str, field: int, element: int) -> Any:
    """A value of type ``kind`` that tells field ``field``'s element ``element`` from the
    others (as far as the type allows: a bool has two)."""
    if kind == '?':
        return bool((field + element) % 2)
    if kind == 'B':
        return (field * 31 + element * 7 + 1) % 256
    if kind in 'iI':
        return field * 1000 + element + 1
    return float(field * 100 + element) + 0.5  # exact in float32 too
