"""Faults: a robot process killed with SIGKILL, and a rogue node spoofing beacons."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import rclpy
from graph_helpers import our_processes, wait_for_step
from rclpy.executors import SingleThreadedExecutor
from swarm_fusion.ros.node_tools import time_msg
from swarm_fusion.ros.qos import STEP
from swarm_msgs.msg import Beacon, SearchStatus
from swarm_sim.analysis.bag import read_bag


def _robot_pid(run_dir: Path, robot: int) -> int | None:
    for line in our_processes(str(run_dir)):
        if f'__ns:=/robot_{robot} ' in line + ' ':
            return int(line.split()[0])
    return None


def test_a_killed_robot_process_is_marked_lost_and_the_run_goes_on(tmp_path: Path) -> None:
    run_dir = tmp_path / 'run'
    proc = subprocess.Popen(['swarm', 'run', 'fig10_mine', '--robots', '5', '--processes',
                             '--max-steps', '1500', '--record', str(run_dir), '--no-plot'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))
    try:
        wait_for_step(50)  # well into the run
        pid = _robot_pid(run_dir, 2)
        assert pid is not None, 'robot_2 process not found'
        os.kill(pid, signal.SIGKILL)
        out, err = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert 'robot_2 exited' in out
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert summary['robots_lost'] == [2]
    # The others went on to the step limit (or found the miner).
    assert summary['steps'] == 1500 or summary['found']
    run = read_bag(run_dir / 'bag')
    assert list(run.status[-1].robots_lost) == [2]
    assert len(run.truth[0]) == summary['steps'] + 1
    assert len(run.truth[2]) < summary['steps'] + 1  # none once lost
    assert not our_processes(str(run_dir))


def test_spoofed_beacons_never_become_a_neighbourhood_best(tmp_path: Path) -> None:
    # The world first, then the rogue, then the robots: the world steps only once every robot
    # is there, and the rogue has found the world by then, so it hears the run from step 0
    # whatever the machine's speed (a composed run could be over before the rogue found it).
    run_dir = tmp_path / 'run'
    common = ['fig10_mine', '--robots', '3']
    world = subprocess.Popen(['swarm', 'world', *common, '--max-steps', '250',
                              '--record', str(run_dir), '--no-plot'],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=dict(os.environ))
    robots: list[subprocess.Popen[str]] = []
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    rogue = rclpy.create_node('rogue', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(rogue)
    pub = rogue.create_publisher(Beacon, '/swarm/neighbourhood', STEP)
    sent = 0
    spoofs = [  # (claimed sender, position, fusion): each implausible in one way
        (1, (29.0, 29.0), 50.0),  # fusion beyond the largest possible
        (1, (500.0, -400.0), 1.9),  # far outside the map
        (7, (20.0, 20.0), 1.9),  # a robot id that is not in the run
    ]
    # Not here: a spoof with a plausible fusion and position in the map, claiming a real
    # robot's id before that robot's first genuine beacon. The speed check has nothing to
    # compare it with then, and it gets in (a known gap, see the README, Known gaps).

    def on_status(msg: SearchStatus) -> None:
        nonlocal sent
        for robot, (x, y), f in spoofs:
            b = Beacon(robot_id=robot, step=msg.step, fusion=f, personal_best_fusion=f,
                       event_code=6)
            b.header.stamp, b.header.frame_id = time_msg(msg.step * 0.1), 'map'
            b.position.x, b.position.y = x, y
            b.personal_best.x, b.personal_best.y = x, y
            pub.publish(b)
            sent += 1

    rogue.create_subscription(SearchStatus, '/swarm/status', on_status, STEP)
    try:
        deadline = time.monotonic() + 60
        while (rogue.count_publishers('/swarm/status') == 0
               or rogue.count_subscribers('/swarm/neighbourhood') == 0):
            assert time.monotonic() < deadline and world.poll() is None, 'world not found'
            executor.spin_once(timeout_sec=0.05)
        robots = [subprocess.Popen(['swarm', 'robot', *common, '--id', str(i)],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                   env=dict(os.environ)) for i in range(3)]
        while world.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        _out, err = world.communicate(timeout=60)
        answers = [r.communicate(timeout=30) for r in robots]
    finally:
        executor.shutdown()
        rogue.destroy_node()
        rclpy.try_shutdown(context=context)
        for p in (world, *robots):
            if p.poll() is None:
                p.kill()
    assert world.returncode == 0, err
    assert all(r.returncode == 0 for r in robots), answers
    # The robots were given no step limit: they stopped when the world said the run was over.
    assert all('done at step 250 (step limit reached)' in a[0] for a in answers), answers
    assert sent > 100
    run = read_bag(run_dir / 'bag', fusion=True)
    spoofed = {(x, y) for _, (x, y), _ in spoofs}
    rejected = 0
    for states in run.fusion.values():
        for s in states:
            assert (s.neighbourhood_best.x, s.neighbourhood_best.y) not in spoofed
            assert s.neighbourhood_best_fusion <= 1.0 + 0.002 + 1.0
            assert s.neighbourhood_best_id in (-1, 0, 1, 2)
        rejected += states[-1].beacons_rejected
    assert rejected > 0  # the fusion nodes saw the spoofs and threw them out


def test_two_runs_at_once_never_see_each_other(tmp_path: Path) -> None:
    base = int(os.environ['ROS_DOMAIN_ID'])
    domains = (base, base % 100 + 1)  # two private domains of this test run
    procs = []
    for name, domain, robots in (('a', domains[0], 3), ('b', domains[1], 2)):
        env = {**os.environ, 'ROS_DOMAIN_ID': str(domain)}
        procs.append(subprocess.Popen(
            ['swarm', 'run', 'fig10_mine', '--robots', str(robots), '--max-steps', '150',
             '--record', str(tmp_path / name), '--no-plot'],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env))
    for p in procs:
        _, err = p.communicate(timeout=240)
        assert p.returncode == 0, err
    a, b = read_bag(tmp_path / 'a' / 'bag'), read_bag(tmp_path / 'b' / 'bag')
    assert sorted(a.truth) == [0, 1, 2] and sorted(b.truth) == [0, 1]
    for run in (a, b):
        # Had the runs seen each other, robot_0's topics would carry both runs' messages.
        assert run.topics['/clock'] == 151 and run.topics['/robot_0/odom'] == 151
        assert run.topics['/robot_0/cmd_vel'] in (150, 151)
        assert all(s.robots == len(run.truth) for s in run.status)
    # And each is exactly the run it would have been alone (the batch engine's).
    from graph_helpers import engine_ground_truth
    from swarm_sim.scenario.scenario import load_scenario

    for name, robots in (('a', 3), ('b', 2)):
        alone = engine_ground_truth(load_scenario('fig10_mine').with_overrides(
            robots=robots, max_steps=150))
        assert (tmp_path / name / 'ground_truth.csv').read_text() == alone
