"""Bags of an older message layout are still read: SignalReadings of version 1 (no anemometer)
come out of ``swarm play`` and ``swarm rerun`` as version 2, with a wind of NaN; Beacon and
FusionState of version 1 (no raw readings besides the gas) with an RSSI, sound and wind of
NaN, every field they had kept."""

from __future__ import annotations

import math
from pathlib import Path

from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from swarm_fusion.typestore import swarm_typestore
from swarm_sim.ros.old_messages import upgrades

#: SignalReadings as version 1 had it.
V1 = """std_msgs/Header header
uint32 robot_id
float64 sample_period
float64 gas_concentration
float64 rf_rssi
float64 sound_energy
"""
NAME = 'swarm_msgs/msg/SignalReadings'


def _v1_bag(path: Path) -> bytes:
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(V1, NAME))
    kind, header, stamp = store.types[NAME], store.types['std_msgs/msg/Header'], \
        store.types['builtin_interfaces/msg/Time']
    msg = kind(header=header(stamp=stamp(sec=12, nanosec=400_000_000),
                             frame_id='robot_2/base_link'), robot_id=2, sample_period=0.4,
               gas_concentration=0.0031, rf_rssi=-77.5, sound_energy=0.0)
    raw = bytes(store.serialize_cdr(msg, NAME))
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/robot_2/signals', NAME, typestore=store)
        w.write(c, 12_400_000_000, raw)
    return raw


def test_a_version_1_reading_comes_out_as_version_2_with_no_wind(tmp_path: Path) -> None:
    old = _v1_bag(tmp_path / 'bag')
    with Reader(tmp_path / 'bag') as reader:
        fix = upgrades(tmp_path / 'bag', list(reader.connections))
        assert len(fix) == 1
        (conn,) = reader.connections
        (raw,) = [bytes(r) for _, _, r in reader.messages()]
    assert raw == old
    new = swarm_typestore().deserialize_cdr(fix[conn.id](raw), NAME)
    assert (new.robot_id, new.sample_period, new.gas_concentration, new.rf_rssi) == \
        (2, 0.4, 0.0031, -77.5)
    assert (new.header.stamp.sec, new.header.stamp.nanosec, new.header.frame_id) == \
        (12, 400_000_000, 'robot_2/base_link')
    assert math.isnan(new.wind.x) and math.isnan(new.wind.y) and new.wind.z == 0.0


def test_a_bag_of_todays_layout_is_left_as_it_is(tmp_path: Path) -> None:
    store = swarm_typestore()
    with Writer(tmp_path / 'bag', version=8, storage_plugin=StoragePlugin.MCAP) as w:
        w.add_connection('/robot_0/signals', NAME, typestore=store)
    with Reader(tmp_path / 'bag') as reader:
        assert upgrades(tmp_path / 'bag', list(reader.connections)) == {}


#: Beacon as version 1 had it (no rf_rssi, sound_energy, wind).
BEACON_V1 = """uint8 EVENT_GAS = 4
uint8 EVENT_RF = 2
uint8 EVENT_CALL = 1
std_msgs/Header header
uint32 robot_id
uint32 step
geometry_msgs/Point position
float64 fusion
uint8 event_code
geometry_msgs/Point personal_best
float64 personal_best_fusion
float64 range_bound
float64 gas_concentration
uint64 timestamp_ns
uint32 key_id
uint8[] signature
"""
BEACON = 'swarm_msgs/msg/Beacon'


def test_a_version_1_beacon_comes_out_with_no_raw_readings(tmp_path: Path) -> None:
    import numpy as np

    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(BEACON_V1, BEACON))
    t = store.types
    msg = t[BEACON](header=t['std_msgs/msg/Header'](
        stamp=t['builtin_interfaces/msg/Time'](sec=3, nanosec=200_000_000), frame_id='map'),
        robot_id=4, step=32, position=t['geometry_msgs/msg/Point'](x=1.5, y=-2.0, z=0.0),
        fusion=0.75, event_code=4,
        personal_best=t['geometry_msgs/msg/Point'](x=1.0, y=-2.5, z=0.0),
        personal_best_fusion=0.8, range_bound=math.inf, gas_concentration=0.002,
        timestamp_ns=3_200_000_000, key_id=7, signature=np.arange(32, dtype=np.uint8))
    raw = bytes(store.serialize_cdr(msg, BEACON))
    with Writer(tmp_path / 'bag', version=8, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/swarm/neighbourhood', BEACON, typestore=store)
        w.write(c, 3_200_000_000, raw)
    with Reader(tmp_path / 'bag') as reader:
        (conn,) = reader.connections
        fix = upgrades(tmp_path / 'bag', [conn])
    new = swarm_typestore().deserialize_cdr(fix[conn.id](raw), BEACON)
    assert (new.robot_id, new.step, new.position.x, new.position.y, new.fusion,
            new.event_code, new.personal_best.y, new.personal_best_fusion, new.gas_concentration,
            new.timestamp_ns, new.key_id) == (4, 32, 1.5, -2.0, 0.75, 4, -2.5, 0.8, 0.002,
                                              3_200_000_000, 7)
    assert new.range_bound == math.inf and list(new.signature) == list(range(32))
    assert new.header.frame_id == 'map' and new.header.stamp.nanosec == 200_000_000
    assert math.isnan(new.rf_rssi) and math.isnan(new.sound_energy)
    assert math.isnan(new.wind.x) and math.isnan(new.wind.y) and new.wind.z == 0.0
