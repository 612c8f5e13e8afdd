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
        places = self._places_together() or self._places_one_by_one()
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

    def _markers(self, byte: int) -> list[Any]:
        return [[_marker(kind, byte)] * count if many else _marker(kind, byte)
                for many, count, kind in self._shapes]

    def _places_together(self) -> list[int] | None:
        """Every field's place from one pair of serialisations: the bytes that differ, in the
        fields' order, each field the next bytes of its size; checked by reading a message
        with a value of its own in every field back. None where that does not hold (fields not
        in the order they are serialised in, or not fixed)."""
        x, y = self._with(self._markers(0x11)), self._with(self._markers(0x22))
        if len(x) != len(self.base) or len(y) != len(self.base):
            return None
        where = [i for i in range(len(x)) if x[i] != y[i]]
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
        """Each field's place from a pair of serialisations of its own."""
        places = []
        for (path, _), (many, count, kind) in zip(self.fields, self._shapes, strict=True):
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
