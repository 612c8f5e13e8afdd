"""Signed beacons: a per-fleet key, HMAC-SHA256 over a beacon's content, sender and timestamp,
and the checks a receiver makes (MAVLink 2 message signing is the model: a shared secret key,
a timestamp that must grow per sender, the signature over all of it).

Pure: the standard library's ``hmac``, ``hashlib`` and ``secrets`` only; no home-made
cryptography. A key file holds the 32-byte key as 64 hexadecimal digits and a newline, readable
by its owner only (as an ssh key). The key is never logged, recorded or put into parameters:
nodes are given the file's path.
"""

from __future__ import annotations

import functools
import hashlib
import hmac
import math
import os
import secrets
import stat
import struct
from collections.abc import Callable
from pathlib import Path

from swarm_fusion.errors import FusionError

__all__ = ['KEY_BYTES', 'REJECTIONS', 'SigningError', 'beacon_payload', 'check', 'key_id',
           'load_key', 'sign', 'timestamp_of', 'write_key']

KEY_BYTES = 32
#: What a receiver with a key rejects, by reason (counted in FusionState and the summary).
REJECTIONS = ('unsigned', 'wrong key', 'forged', 'replayed')
_MAGIC = b'SWBEACN1'


class SigningError(FusionError):
    """A key file that cannot be used (missing, readable by others, wrong length)."""


@functools.lru_cache(maxsize=8)
def key_id(key: bytes) -> int:
    """A 32-bit name of the key (the first four bytes of a SHA-256 over it): carried in every
    beacon, so that a receiver tells a beacon signed with another key from a forged one. It
    says nothing about the key."""
    return int.from_bytes(hashlib.sha256(b'swarm-search key id\0' + key).digest()[:4], 'little')


def write_key(path: Path) -> bytes:
    """Write a new random key to ``path`` (created with permissions 0600, never overwritten)."""
    key = secrets.token_bytes(KEY_BYTES)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        msg = f'{path}: already exists (a key is never overwritten; remove it first)'
        raise SigningError(msg) from None
    except OSError as err:
        msg = f'{path}: cannot create the key file ({err.strerror})'
        raise SigningError(msg) from None
    with os.fdopen(fd, 'w') as f:
        f.write(key.hex() + '\n')
    return key


def load_key(path: Path) -> bytes:
    """The key in ``path``, after checking that only its owner can read it and that it holds
    exactly :data:`KEY_BYTES` bytes; :class:`SigningError` names the problem otherwise."""
    try:
        info = path.stat()
    except FileNotFoundError:
        msg = f'{path}: no such key file (make one with: swarm keygen {path})'
        raise SigningError(msg) from None
    except OSError as err:
        msg = f'{path}: cannot read the key file ({err.strerror})'
        raise SigningError(msg) from None
    if not stat.S_ISREG(info.st_mode):
        msg = f'{path}: not a regular file'
        raise SigningError(msg)
    if info.st_mode & 0o077:
        msg = (f'{path}: readable by others (permissions {stat.S_IMODE(info.st_mode):04o}); '
               f"a key must be its owner's only: chmod 600 {path}")
        raise SigningError(msg)
    text = path.read_text(errors='replace').strip()
    try:
        key = bytes.fromhex(text)
    except ValueError:
        msg = f'{path}: not a key (expected {2 * KEY_BYTES} hexadecimal digits)'
        raise SigningError(msg) from None
    if len(key) != KEY_BYTES:
        msg = f'{path}: a key is {KEY_BYTES} bytes ({2 * KEY_BYTES} hexadecimal digits), ' \
              f'this one is {len(key)}'
        raise SigningError(msg)
    return key


def beacon_payload(robot_id: int, step: int, timestamp_ns: int, frame_id: str, x: float,
                   y: float, fusion: float, event_code: int, best_x: float, best_y: float,
                   best_fusion: float, range_bound: float, gas: float, rssi: float,
                   sound: float, wind_x: float, wind_y: float) -> bytes:
    """The bytes a beacon's signature covers: every field of its content, the sender and the
    timestamp, in a fixed little-endian layout (floats by their IEEE bits)."""
    frame = frame_id.encode()
    return struct.pack(f'<8sIIQH{len(frame)}sdddBddddddddd', _MAGIC, robot_id & 0xFFFFFFFF,
                       step & 0xFFFFFFFF, timestamp_ns & 0xFFFFFFFFFFFFFFFF, len(frame), frame,
                       x, y, fusion, event_code & 0xFF, best_x, best_y, best_fusion,
                       range_bound, gas, rssi, sound, wind_x, wind_y)


def sign(key: bytes, payload: bytes) -> bytes:
    """The HMAC-SHA256 of ``payload`` under ``key`` (32 bytes)."""
    return hmac.new(key, payload, hashlib.sha256).digest()


def check(key: bytes, payload: bytes | Callable[[], bytes], signature: bytes,
          beacon_key_id: int, timestamp_ns: int, last_ns: int | None) -> str | None:
    """Why a received beacon is rejected (one of :data:`REJECTIONS`), or None when it is
    genuine and newer than ``last_ns``, the timestamp of the last beacon accepted from that
    sender. The signature is compared in constant time. ``payload`` may be a function that
    makes it: it is called only for a beacon signed with this key's id."""
    if not signature:
        return REJECTIONS[0]
    if beacon_key_id != key_id(key):
        return REJECTIONS[1]
    if callable(payload):
        payload = payload()
    if not hmac.compare_digest(sign(key, payload), bytes(signature)):
        return REJECTIONS[2]
    if last_ns is not None and timestamp_ns <= last_ns:
        return REJECTIONS[3]
    return None


def timestamp_of(seconds: float) -> int:
    """A beacon's timestamp (ns) from its step's time: strictly growing with the step, the same
    in every run of the same step (so that reruns compare equal)."""
    return round(seconds * 1e9) if math.isfinite(seconds) and seconds >= 0 else 0
