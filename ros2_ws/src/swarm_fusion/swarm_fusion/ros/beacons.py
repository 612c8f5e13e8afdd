"""Signing and checking Beacon messages with a fleet key (node layer; the cryptography is
:mod:`swarm_fusion.signing`): the fusion nodes sign what they send and check what they hear,
the world node, as the radio, checks what it relays."""

from __future__ import annotations

import functools
import struct
from pathlib import Path
from typing import Any

from swarm_msgs.msg import Beacon

from swarm_fusion.signing import (
    SigningError,
    beacon_payload,
    check,
    key_id,
    load_key,
    sign,
    timestamp_of,
)

__all__ = ['BeaconSigner', 'RawBeacon', 'key_of_parameter', 'parse_beacon']


def key_of_parameter(path: str) -> bytes | None:
    """The key of a node's ``key_file`` parameter ('' : none); a bad file raises ValueError
    with one line naming it (what a bad parameter gives)."""
    if not path:
        return None
    try:
        return load_key(Path(path))
    except SigningError as err:
        raise ValueError(str(err)) from None


def _payload(b: Beacon) -> bytes:
    return beacon_payload(int(b.robot_id), int(b.step), int(b.timestamp_ns), b.header.frame_id,
                          b.position.x, b.position.y, b.fusion, int(b.event_code),
                          b.personal_best.x, b.personal_best.y, b.personal_best_fusion,
                          b.range_bound, b.gas_concentration, b.rf_rssi, b.sound_energy,
                          b.wind.x, b.wind.y)


class RawBeacon:
    """What a receiver needs of a serialized Beacon to check it, read without building the
    message (a flood of bad beacons costs a receiver a few microseconds each). The bytes the
    signature covers are built only when they are asked for: a beacon with no signature or
    another key's is rejected without them."""

    __slots__ = ('_fields', 'key_id', 'robot_id', 'signature', 'step', 'timestamp_ns')

    def __init__(self, robot_id: int, step: int, timestamp_ns: int, key_id: int,
                 signature: bytes, fields: tuple[Any, ...]) -> None:
        self.robot_id, self.step, self.timestamp_ns = robot_id, step, timestamp_ns
        self.key_id, self.signature, self._fields = key_id, signature, fields

    @property
    def payload(self) -> bytes:
        """What the signature covers (:func:`swarm_fusion.signing.beacon_payload`)."""
        return beacon_payload(self.robot_id, self.step, self.timestamp_ns, *self._fields)


# The fields after the header (which ends with the frame id, a string of any length) in the
# order of Beacon.msg, with the size each is aligned to: robot_id, step, position (x, y, z),
# fusion, event_code, personal_best (x, y, z), personal_best_fusion, range_bound,
# gas_concentration, rf_rssi, sound_energy, wind (x, y, z), timestamp_ns, key_id, and the
# signature's length.
_AFTER_FRAME = (('I', 4), ('I', 4), ('ddd', 8), ('d', 8), ('B', 1), ('ddd', 8), ('ddd', 8),
                ('dd', 8), ('ddd', 8), ('Q', 8), ('I', 4), ('I', 4))
_HEADER = {e: struct.Struct(e + 'iII') for e in '<>'}  # stamp (sec, nanosec), frame id length


@functools.lru_cache(maxsize=16)
def _after_frame(endian: str, start: int) -> struct.Struct:
    """One Struct for every field after the frame id, when that field starts ``start`` (mod 8)
    bytes into the body: XCDR1 aligns each field to its size (up to 8) from the body's start,
    so the padding depends on where the frame id ended."""
    fmt, at = endian, start
    for code, size in _AFTER_FRAME:
        pad = -at % size
        fmt += 'x' * pad + code
        at += pad + struct.calcsize('<' + code)
    return struct.Struct(fmt)


def parse_beacon(raw: bytes) -> RawBeacon | None:
    """The fields of a serialized Beacon (the bytes as they came over DDS, as from a raw
    subscription: the 4-byte encapsulation header, then XCDR1, little or big endian, each
    field aligned to its size up to 8 from the start of the body), or None when the bytes
    are not one. Two struct reads: the header, then every field after the frame id."""
    try:
        if len(raw) < 4 or raw[0] != 0 or raw[1] not in (0, 1):
            return None
        e = '<' if raw[1] == 1 else '>'
        body = memoryview(raw)[4:]
        n = _HEADER[e].unpack_from(body, 0)[2]
        at = 12 + n
        after = _after_frame(e, at % 8)
        (robot_id, step, x, y, _, fusion, code, bx, by, _, best, bound, gas, rssi, sound, wx,
         wy, _, ts, kid, length) = after.unpack_from(body, at)
        raw_frame = bytes(body[12:at])
        at += after.size
        signature = bytes(body[at:at + length])
        if len(raw_frame) != n or len(signature) != length:
            return None
        frame = raw_frame.rstrip(b'\0').decode()
    except (struct.error, UnicodeDecodeError):
        return None
    return RawBeacon(robot_id, step, ts, kid, signature,
                     (frame, x, y, fusion, code, bx, by, best, bound, gas, rssi, sound, wx,
                      wy))


class BeaconSigner:
    """Signs beacons and checks them, keeping each sender's last accepted timestamp."""

    def __init__(self, key: bytes | None) -> None:
        self.key = key
        self.last_ns: dict[int, int] = {}

    def describe(self) -> str:
        """One line for logs and summaries (never the key itself)."""
        if self.key is None:
            return 'off: beacons are unsigned, any node in the domain can speak for a robot'
        return f'HMAC-SHA256, key id {key_id(self.key):08x}'

    def seal(self, b: Beacon, seconds: float) -> None:
        """Stamp ``b`` with its timestamp (the step's time ``seconds``) and, with a key, sign
        it (after every other field is set)."""
        b.timestamp_ns = timestamp_of(seconds)
        if self.key is not None:
            b.key_id = key_id(self.key)
            b.signature = sign(self.key, _payload(b))

    def rejection(self, b: Beacon) -> str | None:
        """Why ``b`` is rejected by signature or timestamp (None: genuine and new, or no key).
        Does not accept it: call :meth:`accept` once every other check has passed too."""
        if self.key is None:
            return None
        return check(self.key, lambda: _payload(b), bytes(b.signature), int(b.key_id),
                     int(b.timestamp_ns), self.last_ns.get(int(b.robot_id)))

    def accept(self, b: Beacon) -> None:
        """``b`` was accepted: a later beacon of its sender must be newer."""
        if self.key is not None:
            self.last_ns[int(b.robot_id)] = int(b.timestamp_ns)

    def raw_rejection(self, b: RawBeacon) -> str | None:
        """:meth:`rejection` of a beacon read by :func:`parse_beacon`."""
        if self.key is None:
            return None
        return check(self.key, lambda: b.payload, b.signature, b.key_id, b.timestamp_ns,
                     self.last_ns.get(b.robot_id))
