"""The node graph end to end: world, radio, robots, recorder, in lockstep and real time."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Twist, TwistStamped
from graph_helpers import (
    installed,
    our_processes,
    start_run,
    swarm,
    trajectories,
    wait_for_step,
)
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import LaserScan
from swarm_fusion.ros.qos import LATCHED, STEP
from swarm_sim.analysis.bag import read_bag
from tf2_msgs.msg import TFMessage


def _check_recorded_run(run_dir: Path, robots: int) -> dict:
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert summary['found'] is True, summary
    steps = summary['steps']
    bag = run_dir / 'bag'
    # rosbags: counts per topic agree with the steps run (steps 0..K are published).
    run = read_bag(bag)
    for i in range(robots):
        assert run.topics[f'/robot_{i}/odom'] == steps + 1
        assert len(run.truth[i]) == steps + 1  # from /swarm/ground_truth, one a step
        assert run.topics[f'/robot_{i}/scan'] == steps + 1
        # One answer per step; the answer to the final step may come after the world stopped.
        assert run.topics[f'/robot_{i}/cmd_vel'] in (steps, steps + 1)
        assert run.topics[f'/robot_{i}/fusion'] in (steps, steps + 1)
        assert run.topics[f'/robot_{i}/signals'] == steps // 4 + 1  # every 0.4 s
    assert run.topics['/clock'] == steps + 1
    assert run.topics['/swarm/ground_truth'] == steps + 1
    assert run.topics['/map'] == 1 and run.topics['/swarm/manifest'] == 1
    assert run.status[-1].found and run.status[-1].step == steps
    assert run.manifest['robots'] == robots and 'scenario' in run.manifest
    # The mcap reader decodes the swarm_msgs types from the schemas stored in the file.
    (mcap_file,) = bag.glob('*.mcap')
    with mcap_file.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        seen = {}
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=['/robot_0/fusion', '/swarm/status', '/robot_0/signals']):
            seen[channel.topic] = msg
    assert seen['/swarm/status'].robots == robots
    assert len(seen['/robot_0/fusion'].weights) == 3
    assert seen['/robot_0/signals'].sample_period == pytest.approx(0.4)
    return summary


def test_composed_graph_finds_the_target_and_records_it(tmp_path: Path) -> None:
    out = swarm('run', 'open_field', '--robots', '3', '--record', str(tmp_path / 'run'))
    assert out.returncode == 0, out.stderr
    assert 'found:          yes' in out.stdout
    _check_recorded_run(tmp_path / 'run', 3)
    assert (tmp_path / 'run' / 'trajectories.png').stat().st_size > 10_000


def test_processes_graph_finds_the_target_and_records_it(tmp_path: Path) -> None:
    out = swarm('run', 'open_field', '--robots', '3', '--processes', '--record',
                str(tmp_path / 'run'))
    assert out.returncode == 0, out.stderr
    summary = _check_recorded_run(tmp_path / 'run', 3)
    assert sorted(p.name for p in (tmp_path / 'run' / 'logs').iterdir()) == [
        'recorder.log', 'robot_0.log', 'robot_1.log', 'robot_2.log', 'world.log']
    assert not our_processes(str(tmp_path))
    assert summary['robots_lost'] == []


def test_world_and_robots_started_apart_run_as_one_graph(tmp_path: Path) -> None:
    # swarm world and one swarm robot per robot, as on separate machines (same domain).
    world = subprocess.Popen(['swarm', 'world', 'open_field', '--record', str(tmp_path / 'run'),
                              '--no-plot'], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, env=dict(os.environ))
    robots = [subprocess.Popen(['swarm', 'robot', 'open_field', '--id', str(i)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=dict(os.environ)) for i in range(3)]
    try:
        _, err = world.communicate(timeout=180)
        answers = [r.communicate(timeout=30) for r in robots]
    finally:
        for p in (world, *robots):
            if p.poll() is None:
                p.kill()
    assert world.returncode == 0, err
    assert all(r.returncode == 0 for r in robots), answers
    assert all('done at step' in a[0] for a in answers)
    summary = _check_recorded_run(tmp_path / 'run', 3)
    assert summary['robots_lost'] == []


def test_a_robot_leaves_when_the_world_goes_away(tmp_path: Path) -> None:
    world = subprocess.Popen(['swarm', 'world', 'open_field', '--robots', '1', '--record',
                              str(tmp_path / 'run'), '--no-plot', '--mode', 'realtime'],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=dict(os.environ))
    robot = subprocess.Popen(['swarm', 'robot', 'open_field', '--robots', '1', '--id', '0',
                              '--mode', 'realtime'],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=dict(os.environ))
    try:
        wait_for_step(10)
        # The robot must have seen the world before it goes (on a loaded machine its nodes
        # can take longer to come up than the world's first second of realtime steps).
        seen = _read_until(robot, 'the world is at step', 120.0)
        world.send_signal(signal.SIGINT)  # long before the run's end (realtime: 300 s of it)
        world.communicate(timeout=60)
        out, err = robot.communicate(timeout=60)
        out = seen + out
    finally:
        for p in (world, robot):
            if p.poll() is None:
                p.kill()
    assert world.returncode == 130
    assert robot.returncode == 0, err
    assert 'robot_0 done at step' in out and '(the world is gone)' in out


def test_a_robot_with_a_world_timeout_gives_up_when_no_world_comes(tmp_path: Path) -> None:
    """No world in the test's domain: after --world-timeout the robot says so in one line and
    exits 1 (without it, it waits: a robot may be started before its world); a timeout that
    is not positive is bad input."""
    robot = subprocess.run(['swarm', 'robot', 'open_field', '--robots', '1', '--id', '0',
                            '--world-timeout', '2'], capture_output=True, text=True,
                           env=dict(os.environ), timeout=120)
    assert robot.returncode == 1, robot.stderr
    lines = [line for line in robot.stderr.splitlines() if not line.startswith('[')]
    assert lines == [f'swarm robot: robot_0: no world appeared in ROS_DOMAIN_ID='
                     f'{os.environ["ROS_DOMAIN_ID"]} within 2 s (is it running, in this '
                     'domain, and reachable?)'], robot.stderr
    assert 'waiting for the world' in robot.stdout
    bad = subprocess.run(['swarm', 'robot', 'open_field', '--id', '0', '--world-timeout', '0'],
                         capture_output=True, text=True, env=dict(os.environ), timeout=60)
    assert bad.returncode == 2 and 'Traceback' not in bad.stderr, bad.stderr
    assert bad.stderr.strip().splitlines() == \
        ['swarm: error: world_timeout must be positive, got 0.0'], bad.stderr
    assert not our_processes('--world-timeout')


def _read_until(p: subprocess.Popen[str], text: str, timeout: float) -> str:
    """What process ``p`` writes to its stdout up to and with the first line that holds
    ``text`` (read from the pipe itself, so that ``communicate`` gets the rest)."""
    import selectors
    import time

    assert p.stdout is not None
    fd = p.stdout.fileno()
    got = b''
    with selectors.DefaultSelector() as sel:
        sel.register(fd, selectors.EVENT_READ)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if not sel.select(timeout=0.5):
                continue
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            got += chunk
            if text.encode() in got:
                return got.decode()
    msg = f'no {text!r} from {p.args} within {timeout} s: {got.decode()!r}'
    raise AssertionError(msg)


def test_a_world_without_robots_names_who_is_missing(tmp_path: Path) -> None:
    out = swarm('world', 'open_field', '--start-timeout', '2', '--max-steps', '5', '--record',
                str(tmp_path / 'run'), '--no-plot', timeout=60)
    assert out.returncode == 0, out.stderr
    assert 'still missing: robot_0, robot_1, robot_2' in out.stderr
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    assert summary['robots_lost'] == [0, 1, 2]


def test_lockstep_runs_are_deterministic(tmp_path: Path) -> None:
    for name in ('a', 'b'):
        out = swarm('run', 'fig10_mine', '--robots', '4', '--seed', '7', '--max-steps', '250',
                    '--record', str(tmp_path / name), '--no-plot')
        assert out.returncode == 0, out.stderr
    a, b = trajectories(tmp_path / 'a' / 'bag'), trajectories(tmp_path / 'b' / 'bag')
    assert a.shape == b.shape == (251, 4, 3)
    assert np.array_equal(a, b)
    assert np.ptp(a[:, :, :2], axis=0).max() > 1.0  # the robots really moved


@pytest.mark.parametrize('processes', [False, True], ids=['composed', 'processes'])
def test_sigint_mid_run_leaves_a_readable_bag_and_no_process(tmp_path: Path,
                                                             processes: bool) -> None:
    run_dir = tmp_path / 'run'
    proc = start_run(run_dir, processes)
    wait_for_step(30)  # the run is under way: interrupt it
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert 'interrupted' in out
    summary = json.loads((run_dir / 'summary.json').read_text())
    steps = summary['steps']
    assert steps > 0 and summary['interrupted'] is True
    run = read_bag(run_dir / 'bag')
    counts = [len(run.truth[i]) for i in range(5)]
    # Everything up to the signal: every step the world finished is in the bag.
    assert min(counts) >= steps and max(counts) <= steps + 1
    assert not our_processes(str(run_dir))


def test_a_plain_rclpy_client_drives_a_robot_in_realtime(tmp_path: Path) -> None:
    """How an existing fleet would use the world: standard messages only, no swarm nodes."""
    world = subprocess.Popen(
        [installed('swarm_sim', 'world'), '--ros-args', '-p', 'scenario:=open_field', '-p',
         'robots:=1',
         '-p', 'mode:=realtime', '-p', 'max_steps:=100000'],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=dict(os.environ))
    odoms: list[Odometry] = []
    scans: list[LaserScan] = []
    with _fleet_client(world, 10) as (node, executor, _err):
        node.create_subscription(Odometry, '/robot_0/odom', odoms.append, qos_profile_sensor_data)
        node.create_subscription(LaserScan, '/robot_0/scan', scans.append,
                                 qos_profile_sensor_data)
        pub = node.create_publisher(Twist, '/robot_0/cmd_vel', 10)
        deadline = time.monotonic() + 30
        while len(odoms) < 5 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert odoms and scans, 'no odom or scan from the world'
        x0 = odoms[-1].pose.pose.position.x
        cmd = Twist()
        cmd.linear.x = 0.5
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            pub.publish(cmd)
            executor.spin_once(timeout_sec=0.05)
        moved = math.hypot(odoms[-1].pose.pose.position.x - x0,
                           odoms[-1].pose.pose.position.y)
        assert moved > 0.3  # 0.5 m/s for about 3 s of wall time, stepped in real time
        scan = scans[-1]
        assert len(scan.ranges) == 16
        assert scan.angle_min == pytest.approx(-7 * math.pi / 8)
        assert scan.angle_increment == pytest.approx(math.pi / 8)


@pytest.mark.parametrize('kind', [Twist, TwistStamped])
def test_a_realtime_world_with_its_recorder_serves_a_twist_client_at_once(
        tmp_path: Path, kind: type) -> None:
    """``swarm world --mode realtime`` (world and recorder, no robot nodes) as a fleet meets
    it: a client that publishes only Twist (or only TwistStamped, as nav2 and ros2_control
    do) on cmd_vel gets odom at once and moves."""
    run_dir = tmp_path / 'run'
    world = subprocess.Popen(['swarm', 'world', 'open_field', '--robots', '1', '--record',
                              str(run_dir), '--no-plot', '--mode', 'realtime'],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=dict(os.environ))
    odoms: list[tuple[float, Odometry]] = []
    edges: set[tuple[str, str]] = set()
    first_map: list[float] = []
    with _fleet_client(world, 60) as (node, executor, ended):
        node.create_subscription(Odometry, '/robot_0/odom',
                                 lambda m: odoms.append((time.monotonic(), m)),
                                 qos_profile_sensor_data)
        node.create_subscription(TFMessage, '/tf', lambda m: edges.update(
            (t.header.frame_id, t.child_frame_id) for t in m.transforms), STEP)
        node.create_subscription(OccupancyGrid, '/map', lambda m: first_map.append(
            time.monotonic()), LATCHED)
        pub = node.create_publisher(kind, '/robot_0/cmd_vel', 10)
        deadline = time.monotonic() + 60
        while not (odoms and first_map) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert odoms, 'no odom from a realtime world in 60 s'
        # Within 5 s of the world's start (its /map, published as the node comes up), whether
        # or not any robot is there (the latched map may reach this client after the first
        # odom: then sooner still).
        assert first_map and odoms[0][0] - first_map[0] < 5.0, odoms[0][0] - first_map[0]
        cmd = kind()
        if kind is TwistStamped:
            cmd.header.frame_id = 'robot_0/base_link'
            cmd.twist.linear.x = 0.4
        else:
            cmd.linear.x = 0.4
        start = len(odoms)
        end = time.monotonic() + 4.0
        while time.monotonic() < end:
            pub.publish(cmd)
            executor.spin_once(timeout_sec=0.02)
        # After a second to speed up, the odometry's speed: about 0.4 m/s of sim time (the
        # world steps dt of wall time per step).
        a = next(m for t, m in odoms[start:] if t > odoms[start][0] + 1.0)
        b = odoms[-1][1]
        dt = (b.header.stamp.sec + b.header.stamp.nanosec * 1e-9) - \
            (a.header.stamp.sec + a.header.stamp.nanosec * 1e-9)
        moved = math.hypot(b.pose.pose.position.x - a.pose.pose.position.x,
                           b.pose.pose.position.y - a.pose.pose.position.y)
        assert dt > 2.0 and moved / dt == pytest.approx(0.4, rel=0.15), (moved, dt)
        assert ('map', 'robot_0/odom') in edges and ('robot_0/odom', 'robot_0/base_link') in edges
    err = ended[0]
    assert world.returncode == 130, err
    assert 'waiting for recorder' not in err
    # What existed is recorded: the client's commands and the world's odometry.
    run = read_bag(run_dir / 'bag')
    assert run.topics['/robot_0/cmd_vel'] > 10 and run.topics['/robot_0/odom'] > 10
    with Reader(run_dir / 'bag') as bag:  # in a connection of the type the client sent
        kinds = {c.msgtype for c in bag.connections
                 if c.topic == '/robot_0/cmd_vel' and c.msgcount > 0}
    assert kinds == {f'geometry_msgs/msg/{kind.__name__}'}
    assert not our_processes(str(run_dir))


@contextmanager
def _fleet_client(world: subprocess.Popen[str] | subprocess.Popen[bytes],
                  timeout: float) -> Iterator[tuple[Node, SingleThreadedExecutor, list[str]]]:
    """A plain rclpy node (and its executor) in the test's domain, for as long as the block
    runs; then the node goes, and ``world`` is interrupted (Ctrl-C), waited for ``timeout``
    seconds (its pipes read: the list yielded gets its stderr, if piped) and killed if it has
    not ended."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = rclpy.create_node('fleet_client', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    err: list[str] = []
    try:
        yield node, executor, err
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        world.send_signal(signal.SIGINT)
        try:
            _out, text = world.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            world.kill()
            _out, text = world.communicate()
        err.append(str(text or ''))


