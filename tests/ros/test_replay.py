"""swarm play (a bag republished into a fresh domain) and swarm rerun (a fresh node fed one
robot's recorded inputs, its outputs compared with the recorded ones)."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest
import rclpy
from conftest import DOMAIN
from graph_helpers import our_processes, swarm
from rclpy.executors import SingleThreadedExecutor
from rosbags.rosbag2 import Reader
from swarm_fusion.typestore import swarm_typestore


@pytest.fixture(scope='module')
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = tmp_path_factory.mktemp('replay') / 'run'
    out = swarm('run', 'fig10_mine', '--robots', '3', '--max-steps', '60', '--no-plot',
                '--record', str(run))
    assert out.returncode == 0, out.stderr
    return run / 'bag'


def _raw(bag: Path, topic: str) -> list[bytes]:
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic == topic]
        return [bytes(raw) for _, _, raw in r.messages(connections=conns)]


def test_play_delivers_every_recorded_message_in_order(recorded: Path) -> None:
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from swarm_fusion.ros.qos import STEP

    fresh = DOMAIN % 100 + 101  # not the domain the run was recorded in (1-100)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=fresh)
    node = rclpy.create_node('test_play_listener', context=context)
    got: dict[str, list[bytes]] = {'/robot_0/odom': [], '/clock': []}
    for topic, kind in (('/robot_0/odom', Odometry), ('/clock', Clock)):
        node.create_subscription(kind, topic, lambda raw, t=topic: got[t].append(bytes(raw)),
                                 STEP, raw=True)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        # --wait-for: discovery on a busy machine takes seconds; the first message must not
        # go out before the listener is matched.
        proc = subprocess.Popen(['swarm', 'play', str(recorded), '--rate', '20', '--wait-for',
                                 '/robot_0/odom,/clock'],
                                env=dict(os.environ, ROS_DOMAIN_ID=str(fresh)),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        while proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        out, err = proc.communicate()
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert proc.returncode == 0, err
    assert 'played:' in out
    for topic in got:
        want = _raw(recorded, topic)
        assert len(want) == 61  # steps 0..60
        assert got[topic] == want, topic  # every message, byte for byte, in order
    assert not our_processes(str(recorded))


def test_play_rejects_bad_options(recorded: Path) -> None:
    out = swarm('play', str(recorded), '--rate', '0')
    assert out.returncode == 2 and out.stderr.count('\n') == 1, out.stderr
    assert '--rate' in out.stderr
    out = swarm('play', str(recorded), '--topics', 'nothing_like_this')
    assert out.returncode == 2 and 'matches no topic' in out.stderr


def _recorded_outputs(bag: Path, node: str, robot: int) -> int:
    store = swarm_typestore()
    if node == 'controller':
        return len(_raw(bag, f'/robot_{robot}/controller_state')) + \
            len(_raw(bag, f'/robot_{robot}/cmd_vel'))
    own = [raw for raw in _raw(bag, '/swarm/neighbourhood')
           if store.deserialize_cdr(raw, 'swarm_msgs/msg/Beacon').robot_id == robot]
    assert own, 'the run should have beacons of robot 1 to compare'
    return len(_raw(bag, f'/robot_{robot}/fusion')) + len(own)


@pytest.mark.parametrize('node', ['fusion', 'controller'])
def test_rerun_of_an_unchanged_node_is_identical(recorded: Path, node: str) -> None:
    out = swarm('rerun', str(recorded), '--node', node, '--robot', '1')
    assert out.returncode == 0, out.stdout + out.stderr
    k = _recorded_outputs(recorded, node, 1)
    assert out.stdout.startswith(f'identical: {k} of {k} messages'), out.stdout


def test_rerun_names_the_first_step_a_changed_parameter_changes(recorded: Path,
                                                                tmp_path: Path) -> None:
    # Eq. 16's entropy coefficient a enters the weights, which every fusion state carries:
    # the very first state (step 0) differs, in its weights.
    params = tmp_path / 'params.yaml'
    params.write_text('/robot_1/fusion:\n  ros__parameters:\n    a: 0.5\n')
    out = swarm('rerun', str(recorded), '--node', 'fusion', '--robot', '1', '--params',
                str(params))
    assert out.returncode == 1, out.stdout + out.stderr
    first = out.stdout.splitlines()[0]
    assert first.startswith('differs at step 0: /robot_1/fusion: field weights['), first


def test_rerun_bad_input_is_one_line(recorded: Path, tmp_path: Path) -> None:
    bad = tmp_path / 'bad.yaml'
    bad.write_text('no_such_parameter: 1\n')
    for args in (['--node', 'fusion', '--robot', '1', '--params', str(bad)],
                 ['--node', 'fusion', '--robot', '9'],
                 ['--node', 'planner', '--robot', '1']):
        out = swarm('rerun', str(recorded), *args)
        assert out.returncode == 2, (args, out.stderr)
        assert out.stderr.count('\n') == 1 and 'Traceback' not in out.stderr, out.stderr


def test_rerun_of_a_bag_alone_rebuilds_the_parameters_from_its_manifest(
        recorded: Path, tmp_path: Path) -> None:
    import shutil

    alone = tmp_path / 'bag'
    shutil.copytree(recorded, alone)  # no params.yaml beside it: the manifest's scenario
    assert not (tmp_path / 'params.yaml').exists()
    out = swarm('rerun', str(alone), '--node', 'fusion', '--robot', '2')
    assert out.returncode == 0, out.stdout + out.stderr
    k = _recorded_outputs(recorded, 'fusion', 2)
    assert out.stdout.startswith(f'identical: {k} of {k} messages'), out.stdout
