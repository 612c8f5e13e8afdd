"""Bags of an older message layout are still read: SignalReadings of version 1 (no anemometer)
come out of ``swarm play`` and ``swarm rerun`` as version 2, with a wind of NaN."""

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
