"""Ground truth read from bags: the swarm's one message a step, and the per-robot Odometry of
bags recorded by earlier versions, give the same rows."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from swarm_fusion.typestore import swarm_typestore
from swarm_sim.analysis.bag import read_bag
from swarm_sim.analysis.ground_truth import ground_truth_of_bag

# (step, robot, x, y, yaw): robot 1 is gone from step 1 on (lost).
ROWS = [(0, 0, 1.0, 2.0, 0.5), (0, 1, 4.0, -1.0, -3.0), (1, 0, 1.25, 2.5, 0.75)]
DT = 0.1


def _header(store: Any, step: int) -> Any:
    ns = round(step * DT * 1e9)
    stamp = store.types['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9)
    return store.types['std_msgs/msg/Header'](stamp=stamp, frame_id='map')


def _write(path: Path, legacy: bool) -> None:
    store = swarm_typestore()
    t = store.types
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        if legacy:
            conns = {i: w.add_connection(f'/robot_{i}/ground_truth', 'nav_msgs/msg/Odometry',
                                         typestore=store) for i in (0, 1)}
            for k, i, x, y, yaw in ROWS:
                pose = t['geometry_msgs/msg/Pose'](
                    position=t['geometry_msgs/msg/Point'](x=x, y=y, z=0.0),
                    orientation=t['geometry_msgs/msg/Quaternion'](
                        x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))
                cov = t['geometry_msgs/msg/PoseWithCovariance'](pose=pose,
                                                                covariance=np.zeros(36))
                zero = t['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0)
                twist = t['geometry_msgs/msg/TwistWithCovariance'](
                    twist=t['geometry_msgs/msg/Twist'](linear=zero, angular=zero),
                    covariance=np.zeros(36))
                msg = t['nav_msgs/msg/Odometry'](header=_header(store, k), child_frame_id='b',
                                                 pose=cov, twist=twist)
                w.write(conns[i], k, store.serialize_cdr(msg, 'nav_msgs/msg/Odometry'))
        else:
            conn = w.add_connection('/swarm/ground_truth', 'swarm_msgs/msg/GroundTruth',
                                    typestore=store)
            for k in (0, 1):
                rows = [r for r in ROWS if r[0] == k]
                msg = t['swarm_msgs/msg/GroundTruth'](
                    header=_header(store, k), step=k,
                    robot_id=np.array([r[1] for r in rows], dtype=np.uint32),
                    x=np.array([r[2] for r in rows]), y=np.array([r[3] for r in rows]),
                    yaw=np.array([r[4] for r in rows]))
                w.write(conn, k, store.serialize_cdr(msg, 'swarm_msgs/msg/GroundTruth'))


def test_the_swarm_message_and_legacy_per_robot_odometry_give_the_same_rows(tmp_path: Path
                                                                             ) -> None:
    for legacy in (False, True):
        bag = tmp_path / ('legacy' if legacy else 'swarm')
        _write(bag, legacy)
        rows = ground_truth_of_bag(bag, DT)
        assert [r[:2] for r in rows] == [(0, 0), (0, 1), (1, 0)], legacy
        for got, want in zip(rows, ROWS, strict=True):
            # the new message carries the doubles as they are; the quaternion round trip of
            # the legacy Odometry rounds the heading in its last bits
            assert got[2:4] == want[2:4]
            assert math.isclose(got[4], want[4], abs_tol=1e-12) if legacy else got[4] == want[4]
        run = read_bag(bag)
        assert sorted(run.truth) == [0, 1] and len(run.truth[0]) == 2 and len(run.truth[1]) == 1
        assert run.truth[0][1].tolist()[1:3] == [1.25, 2.5]


def test_fusion_is_set_against_the_true_distance_not_the_estimate() -> None:
    from types import SimpleNamespace

    from swarm_sim.analysis.bag import BagRun, fusion_against_distance, metrics

    def state(step: int, x: float, y: float, fusion: float) -> Any:
        ns = round(step * DT * 1e9)
        return SimpleNamespace(step=step, fusion=fusion, event_code=1 if fusion else 0,
                               position=SimpleNamespace(x=x, y=y), beacons_rejected=0,
                               header=SimpleNamespace(stamp=SimpleNamespace(
                                   sec=ns // 10**9, nanosec=ns % 10**9)))

    # Target at the origin; the robot truly at (3, 4), (6, 8), (0, 1) at steps 0, 1, 2, while
    # its drifting estimate (the state's position) says (30, 40) and so on.
    truth = np.array([[0.0, 3.0, 4.0, 0.0], [0.1, 6.0, 8.0, 0.0], [0.2, 0.0, 1.0, 0.0]])
    run = BagRun(topics={}, truth={0: truth},
                 manifest={'scenario': 'target: {position: [0.0, 0.0]}'},
                 fusion={0: [state(0, 30.0, 40.0, 0.5), state(1, 60.0, 80.0, 0.25),
                             state(2, 0.0, 10.0, 0.0), state(3, 1.0, 1.0, 0.9)]})
    rows = fusion_against_distance(run)[0]
    # Step 2 has no detection; step 3 has no ground truth: both left out.
    assert rows.tolist() == [[0.0, 5.0, 0.5], [1.0, 10.0, 0.25]]
    assert metrics(run)['fusion_distance_rank_correlation'] is None  # two pairs only
