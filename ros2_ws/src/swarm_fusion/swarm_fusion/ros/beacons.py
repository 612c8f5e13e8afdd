"""Signing and checking Beacon messages with a fleet key (node layer; the cryptography is
:mod:`swarm_fusion.signing`): the fusion nodes sign what they send and check what they hear,
the world node, as the radio, checks what it relays."""

from __future__ import annotations

import struct
from dataclasses import dataclass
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
                          b.range_bound, b.gas_concentration)


@dataclass(frozen=True)
class RawBeacon:
    """What a receiver needs of a serialized Beacon to check it, read without building the
    message (a flood of bad beacons costs a receiver a few microseconds each)."""

    robot_id: int
    step: int
    payload: bytes  # what the signature covers (signing.beacon_payload)
    timestamp_ns: int
    key_id: int
    signature: bytes


def parse_beacon(raw: bytes) -> RawBeacon | None:
    """The fields of a CDR-serialized swarm_msgs/Beacon (as rclpy delivers it to a raw
    subscription: the 4-byte encapsulation header, then XCDR1, little or big endian, each
    field aligned to its size up to 8 from the start of the body), or None when the bytes
    are not one."""
    try:
        if len(raw) < 4 or raw[0] != 0 or raw[1] not in (0, 1):
            return None
        e = '<' if raw[1] == 1 else '>'
        body = memoryview(raw)[4:]
        at = 0

        def take(fmt: str, size: int) -> tuple[Any, ...]:
            nonlocal at
            at += -at % min(size, 8)
            out = struct.unpack_from(e + fmt, body, at)
            at += struct.calcsize(e + fmt)
            return out

        sec, nsec, n = take('iII', 4)
        frame = bytes(body[at:at + n]).rstrip(b'\0').decode()
        at += n
        robot_id, step = take('II', 4)
        x, y, _ = take('ddd', 8)
        (fusion,) = take('d', 8)
        (code,) = take('B', 1)
        bx, by, _ = take('ddd', 8)
        best, bound, gas = take('ddd', 8)
        (ts,) = take('Q', 8)
        (kid, length) = take('II', 4)
        signature = bytes(body[at:at + length])
        if len(signature) != length:
            return None
    except (struct.error, UnicodeDecodeError):
        return None
    del sec, nsec
    return RawBeacon(robot_id, step, beacon_payload(robot_id, step, ts, frame, x, y, fusion,
                                                    code, bx, by, best, bound, gas),
                     ts, kid, signature)


class BeaconSigner:
    """Signs beacons and checks them, keeping each sender's last accepted timestamp."""

    def __init__(self, key: bytes | None) -> None:
        self.key = key
        self.last_ns: dict[int, int] = {}

    @property
    def signing(self) -> bool:
        """True when beacons are signed and checked."""
        return self.key is not None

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
        return check(self.key, _payload(b), bytes(b.signature), int(b.key_id),
                     int(b.timestamp_ns), self.last_ns.get(int(b.robot_id)))

    def accept(self, b: Beacon) -> None:
        """``b`` was accepted: a later beacon of its sender must be newer."""
        if self.key is not None:
            self.last_ns[int(b.robot_id)] = int(b.timestamp_ns)

    def raw_rejection(self, b: RawBeacon) -> str | None:
        """:meth:`rejection` of a beacon read by :func:`parse_beacon`."""
        if self.key is None:
            return None
        return check(self.key, b.payload, b.signature, b.key_id, b.timestamp_ns,
                     self.last_ns.get(b.robot_id))
