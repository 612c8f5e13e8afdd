"""Templates of the messages the nodes send every step as bytes: byte for byte what rclpy's
serializer makes of the same message, for every field list the nodes use."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import TransformStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from swarm_fusion.ros.fusion_node import STATE_FIELDS as FUSION_FIELDS
from swarm_fusion.ros.templates import Template
from swarm_msgs.msg import (
    BeaconArray,
    ControllerState,
    FusionState,
    GroundTruth,
    SearchStatus,
    SignalReadings,
)
from swarm_pso_apf.ros.controller_node import CMD_FIELDS
from swarm_pso_apf.ros.controller_node import STATE_FIELDS as CONTROLLER_FIELDS
from swarm_sim.ros.world_messages import (
    CLOCK_FIELDS,
    NO_BEACONS_FIELDS,
    ODOM_FIELDS,
    SCAN_FIELDS,
    SIGNALS_FIELDS,
    STATUS_FIELDS,
    TF_FIELDS,
    truth_fields,
)
from tf2_msgs.msg import TFMessage

RNG = np.random.default_rng(17)


def _value(code: str) -> Any:
    many = len(code) > 1
    count, kind = int(code[:-1]) if many else 1, code[-1]
    pick: dict[str, Any] = {
        'd': lambda: float(RNG.choice([RNG.normal(0, 1e3), math.inf, -math.inf, math.nan, 0.0,
                                       -0.0, 5e-324])),
        'f': lambda: float(np.float32(RNG.choice([RNG.normal(0, 3.0), math.inf]))),
        'i': lambda: int(RNG.integers(-2**31, 2**31)),
        'I': lambda: int(RNG.integers(0, 2**32)),
        'B': lambda: int(RNG.integers(0, 256)),
        '?': lambda: bool(RNG.integers(0, 2)),
    }
    values = [pick[kind]() for _ in range(count)]
    return values if many else values[0]


def _at(msg: Any, path: str) -> Any:
    for p in path.split('.'):
        msg = msg[int(p)] if p.isdigit() else getattr(msg, p)
    return msg


def _put(msg: Any, path: str, value: Any) -> None:
    parent, _, name = path.rpartition('.')
    setattr(_at(msg, parent) if parent else msg, name, value)


def _scan() -> LaserScan:
    scan = LaserScan(angle_min=-7 * math.pi / 8, angle_max=math.pi, angle_increment=math.pi / 8,
                     range_max=1.5, scan_time=0.1, ranges=[0.0] * 16)
    scan.header.frame_id = 'robot_12/base_link'
    return scan


def _odom() -> Odometry:
    odom = Odometry()
    odom.header.frame_id, odom.child_frame_id = 'robot_3/odom', 'robot_3/base_link'
    return odom


def _fusion(reasons: tuple[str, ...]) -> FusionState:
    s = FusionState(robot_id=4, weights=[0.2, 0.3, 0.5])
    s.header.frame_id = 'map'
    s.rejected_reasons, s.rejected_counts = list(reasons), [0] * len(reasons)
    return s


def _tf() -> TFMessage:
    msg = TFMessage()
    for i in (0, 4, 11):
        for parent, child in (('map', f'robot_{i}/odom'),
                              (f'robot_{i}/odom', f'robot_{i}/base_link')):
            t = TransformStamped(child_frame_id=child)
            t.header.frame_id = parent
            msg.transforms.append(t)
    return msg


def _truth() -> GroundTruth:
    g = GroundTruth(robot_id=[0, 4, 11], x=[0.0] * 3, y=[0.0] * 3, yaw=[0.0] * 3)
    g.header.frame_id = 'map'
    return g


def _status(lost: list[int]) -> SearchStatus:
    s = SearchStatus(robots=12, robots_lost=lost)
    s.header.frame_id = 'map'
    return s


def _signals() -> SignalReadings:
    s = SignalReadings(robot_id=7, sample_period=0.4)
    s.header.frame_id = 'robot_7/base_link'
    return s


def _no_beacons() -> BeaconArray:
    a = BeaconArray()
    a.header.frame_id = 'map'
    return a



CASES = [
    ('tf', _tf, [(f'transforms.{t}.{p}', c) for t in range(6) for p, c in TF_FIELDS]),
    ('ground truth', _truth, truth_fields(3)),
    ('odometry, fields out of their order', _odom, ODOM_FIELDS[::-1]),
    ('odometry', _odom, ODOM_FIELDS),
    ('scan', _scan, SCAN_FIELDS),
    ('cmd_vel', Twist, CMD_FIELDS),
    ('clock', Clock, CLOCK_FIELDS),
    ('signals', _signals, SIGNALS_FIELDS),
    ('no beacons heard', _no_beacons, NO_BEACONS_FIELDS),
    ('status', lambda: _status([]), STATUS_FIELDS),
    ('status, robots lost', lambda: _status([3, 11]), STATUS_FIELDS),
    ('controller state', lambda: ControllerState(robot_id=9), CONTROLLER_FIELDS),
    ('fusion state', lambda: _fusion(()), FUSION_FIELDS),
    ('fusion state, rejections', lambda: _fusion(('unsigned', 'jump')),
     (*FUSION_FIELDS, ('rejected_counts', '2I'))),
    ('fusion state, one reason', lambda: _fusion(('forged',)),
     (*FUSION_FIELDS, ('rejected_counts', '1I'))),
]


def _same(a: Any, b: Any) -> bool:
    """Every field of two rclpy messages alike (NaN alike, nested messages and sequences of
    them field by field)."""
    if hasattr(a, 'get_fields_and_field_types'):
        return all(_same(getattr(a, f), getattr(b, f)) for f in a.get_fields_and_field_types())
    if isinstance(a, list) and a and hasattr(a[0], 'get_fields_and_field_types'):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, str) or (isinstance(a, list) and a and isinstance(a[0], str)):
        return bool(a == b)
    return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)


@pytest.mark.parametrize(('name', 'make', 'fields'), CASES, ids=[c[0] for c in CASES])
def test_template_bytes_are_rclpys(name: str, make: Any, fields: Any) -> None:
    """The template's bytes read back as the message rclpy serialises, field for field, with
    the same length (the bytes themselves differ only in CDR's padding, which rclpy leaves as
    it finds it in memory: two serialisations of one message can differ there)."""
    template = Template(make(), fields)
    for _ in range(200):
        values = [_value(code) for _, code in fields]
        want = make()
        for (path, _), v in zip(fields, values, strict=True):
            _put(want, path, v)
        got = template.fill(*values)
        assert len(got) == len(serialize_message(want)), name
        back = deserialize_message(got, type(want))
        # as rclpy carries it (float32 fields rounded), against the template's reading
        assert _same(back, deserialize_message(serialize_message(want), type(want))), name
        for (path, _), v in zip(fields, values, strict=True):  # each value where it belongs
            read = _at(back, path)
            assert np.array_equal(np.asarray(read), np.asarray(v), equal_nan=True), (name, path)


def test_a_field_that_moves_is_refused() -> None:
    scan = _scan()
    scan.ranges = []  # 16 ranges would lengthen the message: not one fixed place
    with pytest.raises(ValueError, match='ranges'):
        Template(scan, SCAN_FIELDS)
    with pytest.raises(ValueError, match='fixed place'):  # more numbers than the field has
        Template(FusionState(), (('normalised', '4d'),))
