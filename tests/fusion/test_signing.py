"""Signed beacons: keys on disk, the HMAC, and a receiver's four reasons to reject."""

from __future__ import annotations

import math
import os
import stat
from pathlib import Path

import pytest
from swarm_fusion.signing import (
    KEY_BYTES,
    SigningError,
    beacon_payload,
    check,
    key_id,
    load_key,
    sign,
    timestamp_of,
    write_key,
)

FIELDS = dict(robot_id=1, step=40, timestamp_ns=4_000_000_000, frame_id='map', x=12.5, y=-3.25,
              fusion=1.7, event_code=6, best_x=12.0, best_y=-3.0, best_fusion=1.8,
              range_bound=math.inf, gas=math.nan, rssi=-math.inf, sound=0.002, wind_x=0.75,
              wind_y=math.nan)


def test_sign_is_hmac_sha256() -> None:
    # RFC 4231, test case 1.
    assert sign(b'\x0b' * 20, b'Hi There').hex() == (
        'b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7')


def test_a_new_key_is_owner_only_and_reads_back(tmp_path: Path) -> None:
    path = tmp_path / 'fleet.key'
    key = write_key(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert len(key) == KEY_BYTES and load_key(path) == key
    assert path.read_text() == key.hex() + '\n'
    with pytest.raises(SigningError, match='already exists'):
        write_key(path)  # never overwritten
    assert load_key(path) == key


@pytest.mark.parametrize(('content', 'mode', 'problem'), [
    (None, 0o600, 'no such key file'),
    ('ab' * KEY_BYTES, 0o644, 'readable by others'),
    ('ab' * KEY_BYTES, 0o640, 'readable by others'),
    ('ab' * 16, 0o600, 'this one is 16'),
    ('not hex at all', 0o600, 'not a key'),
])
def test_a_bad_key_file_is_named(tmp_path: Path, content: str | None, mode: int,
                                 problem: str) -> None:
    path = tmp_path / 'k'
    if content is not None:
        path.write_text(content + '\n')
        os.chmod(path, mode)
    with pytest.raises(SigningError, match=problem) as err:
        load_key(path)
    assert str(err.value).startswith(str(path)) and '\n' not in str(err.value)


def test_the_payload_covers_every_field() -> None:
    base = beacon_payload(**FIELDS)
    assert len(base) == 8 + 4 + 4 + 8 + 2 + 3 + 3 * 8 + 1 + 9 * 8
    changed = {'robot_id': 2, 'step': 41, 'timestamp_ns': 4_000_000_001, 'frame_id': 'odom',
               'x': 12.5000001, 'y': -3.0, 'fusion': 1.6, 'event_code': 7, 'best_x': 0.0,
               'best_y': 0.0, 'best_fusion': 1.7, 'range_bound': 5.0, 'gas': 0.0,
               'rssi': -80.0, 'sound': 0.0, 'wind_x': -0.75, 'wind_y': 0.0}
    for name, value in changed.items():
        assert beacon_payload(**{**FIELDS, name: value}) != base, name


def test_a_receiver_rejects_each_kind_of_bad_beacon() -> None:
    key, other = b'k' * 32, b'o' * 32
    payload = beacon_payload(**FIELDS)
    good = sign(key, payload)
    ts = FIELDS['timestamp_ns']
    assert check(key, payload, good, key_id(key), ts, None) is None
    assert check(key, payload, good, key_id(key), ts, ts - 1) is None  # newer than the last
    assert check(key, payload, b'', 0, ts, None) == 'unsigned'
    assert check(key, payload, sign(other, payload), key_id(other), ts, None) == 'wrong key'
    # The fleet's key id with another key's signature, or a field changed after signing.
    assert check(key, payload, sign(other, payload), key_id(key), ts, None) == 'forged'
    tampered = beacon_payload(**{**FIELDS, 'fusion': 2.9})
    assert check(key, tampered, good, key_id(key), ts, None) == 'forged'
    assert check(key, payload, good[:-1] + bytes([good[-1] ^ 1]), key_id(key), ts,
                 None) == 'forged'
    # A genuine beacon again, or an older one: a replay.
    assert check(key, payload, good, key_id(key), ts, ts) == 'replayed'
    assert check(key, payload, good, key_id(key), ts, ts + 100_000_000) == 'replayed'
    assert key_id(key) != key_id(other)


def test_the_payload_is_made_only_for_a_beacon_of_this_key() -> None:
    key, other = b'k' * 32, b'o' * 32
    payload = beacon_payload(**FIELDS)
    ts, made = FIELDS['timestamp_ns'], []

    def lazily() -> bytes:
        made.append(1)
        return payload

    assert check(key, lazily, b'', 0, ts, None) == 'unsigned'
    assert check(key, lazily, sign(other, payload), key_id(other), ts, None) == 'wrong key'
    assert made == []  # a flood of those costs no payload
    assert check(key, lazily, sign(key, payload), key_id(key), ts, None) is None
    assert check(key, lazily, sign(other, payload), key_id(key), ts, None) == 'forged'
    assert made == [1, 1]


def test_timestamps_grow_with_the_step() -> None:
    assert [timestamp_of(k * 0.1) for k in (0, 1, 2, 30)] == [0, 100_000_000, 200_000_000,
                                                                3_000_000_000]
