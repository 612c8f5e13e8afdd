"""Signing and checking Beacon messages with a fleet key (node layer; the cryptography is
:mod:`swarm_fusion.signing`): the fusion nodes sign what they send and check what they hear,
the world node, as the radio, checks what it relays."""

from __future__ import annotations

from pathlib import Path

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

__all__ = ['BeaconSigner', 'key_of_parameter']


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
