"""/tf: the world's transforms (REP 105), recorded, readable without this workspace."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from graph_helpers import swarm
from swarm_pso_apf.geometry import odom_in_map
from swarm_sim.analysis.bag import read_bag


def test_odom_in_map_by_hand() -> None:
    # Odometry (1, 0, 0) while the robot truly is at (2, 3) facing +y: the odom frame is
    # rotated by +pi/2 and its origin at (2, 3) - R(pi/2) (1, 0) = (2, 2).
    t = odom_in_map(np.array([[2.0, 3.0, math.pi / 2], [5.0, -1.0, 0.3]]),
                    np.array([[1.0, 0.0, 0.0], [5.0, -1.0, 0.3]]))
    assert t[0] == pytest.approx([2.0, 2.0, math.pi / 2])
    assert t[1] == pytest.approx([0.0, 0.0, 0.0])  # no drift: the identity
    # Wrapped: truth at yaw 3, odometry at -3 gives 6 - 2 pi.
    t = odom_in_map(np.array([[0.0, 0.0, 3.0]]), np.array([[0.0, 0.0, -3.0]]))
    assert t[0, 2] == pytest.approx(6.0 - 2 * math.pi)


# Runs with only the venv: no ROS overlay on the path, so no tf2_msgs, no workspace types.
_READ = r"""
import json, sys
try:
    import tf2_msgs  # noqa: F401
    sys.exit('tf2_msgs importable: not a clean environment')
except ImportError:
    pass
from pathlib import Path
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

bag = Path(sys.argv[1])
out = {'mcap': [], 'rosbags': []}
with next(bag.glob('*.mcap')).open('rb') as f:
    for schema, channel, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]) \
            .iter_decoded_messages(topics=['/tf']):
        out['schema'] = schema.name
        out['mcap'].append([[t.header.stamp.sec, t.header.stamp.nanosec, t.header.frame_id,
                             t.child_frame_id, t.transform.translation.x,
                             t.transform.translation.y, t.transform.rotation.z,
                             t.transform.rotation.w] for t in msg.transforms])
store = get_typestore(Stores.ROS2_JAZZY)
with Reader(bag) as r:
    conns = [c for c in r.connections if c.topic == '/tf']
    out['type'] = conns[0].msgtype
    for c, _, raw in r.messages(connections=conns):
        m = store.deserialize_cdr(raw, c.msgtype)
        out['rosbags'].append([[t.header.stamp.sec, t.header.stamp.nanosec, t.header.frame_id,
                                t.child_frame_id, t.transform.translation.x,
                                t.transform.translation.y, t.transform.rotation.z,
                                t.transform.rotation.w] for t in m.transforms])
    odoms = [c for c in r.connections if c.topic.endswith('/odom')]
    out['odom'] = {}
    for c, _, raw in r.messages(connections=odoms):
        p = store.deserialize_cdr(raw, c.msgtype).pose.pose
        out['odom'].setdefault(c.topic, []).append(
            [p.position.x, p.position.y, p.orientation.z, p.orientation.w])
print(json.dumps(out))
"""


def test_the_bag_holds_tf_as_rep_105_says(tmp_path: Path) -> None:
    out = swarm('run', 'fig10_mine', '--robots', '3', '--max-steps', '40', '--no-plot',
                '--record', str(tmp_path / 'run'))
    assert out.returncode == 0, out.stderr
    clean = {k: v for k, v in os.environ.items()
             if k in ('PATH', 'HOME', 'LANG', 'TMPDIR')}
    read = subprocess.run([sys.executable, '-I', '-c', _READ, str(tmp_path / 'run' / 'bag')],
                          capture_output=True, text=True, env=clean, timeout=120)
    assert read.returncode == 0, read.stderr
    got = json.loads(read.stdout)
    assert got['type'] == 'tf2_msgs/msg/TFMessage' == got['schema']
    assert got['mcap'] == got['rosbags']
    tf = got['mcap']
    assert len(tf) == 41  # one a step, steps 0..40
    run = read_bag(tmp_path / 'run' / 'bag')
    for k, transforms in enumerate(tf):
        assert [t[2:4] for t in transforms] == [
            [parent, child] for i in range(3)
            for parent, child in (('map', f'robot_{i}/odom'),
                                  (f'robot_{i}/odom', f'robot_{i}/base_link'))]
        assert {(t[0], t[1]) for t in transforms} == {(k // 10, (k % 10) * 100_000_000)}
        for i in range(3):
            (mx, my, mz, mw), (ox, oy, oz, ow) = (transforms[2 * i + j][4:] for j in (0, 1))
            a, b = 2 * math.atan2(mz, mw), 2 * math.atan2(oz, ow)
            # map -> odom composed with odom -> base_link is the true pose at that step.
            x = mx + math.cos(a) * ox - math.sin(a) * oy
            y = my + math.sin(a) * ox + math.cos(a) * oy
            _, tx, ty, tyaw = run.truth[i][k][:4]
            assert (x, y) == pytest.approx((tx, ty), abs=1e-9)
            assert math.remainder(a + b - tyaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
            # odom -> base_link is the robot's odometry, as its odom topic says.
            assert [ox, oy, oz, ow] == got['odom'][f'/robot_{i}/odom'][k]
            if k == 0:  # the odometry starts at the true pose: the frames coincide
                assert (mx, my, a) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
