"""Helpers for the tests that start the ROS graph: run `swarm`, find leftover processes; and the
scenario of the robots starting in a mine's plume, which the engine's tests use too."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
from swarm_sim.analysis.bag import read_bag


def in_the_plume(tmp_path: Path) -> Path:
    """mine_roadway_filaments (every model of a mine's signals on: filaments, the gas sensor's
    response, correlated shadowing with fading, call bouts, anemometers) with the robots
    starting in the plume downstream of the miner, so that they sense from the first steps."""
    import yaml
    from swarm_sim.scenario.scenario import find_scenario

    path = find_scenario('mine_roadway_filaments')
    data = yaml.safe_load(path.read_text())
    data['map']['file'] = str((path.parent / data['map']['file']).resolve())
    data['robots']['start_region'] = [66.0, 28.5, 74.0, 31.5]
    out = tmp_path / 'plume.yaml'
    out.write_text(yaml.safe_dump(data))
    return out


def installed(package: str, executable: str) -> str:
    """The path of an installed executable (``lib/<package>/<executable>``, as ``ros2 run``
    finds it) on the AMENT_PREFIX_PATH."""
    for prefix in os.environ['AMENT_PREFIX_PATH'].split(':'):
        exe = Path(prefix) / 'lib' / package / executable
        if exe.exists():
            return str(exe)
    raise AssertionError(f'{package} {executable} not installed')


def swarm(*args: str, timeout: float = 240.0) -> subprocess.CompletedProcess[str]:
    """Run the swarm command in this test run's ROS domain."""
    return subprocess.run(['swarm', *args], capture_output=True, text=True, timeout=timeout,
                          env=dict(os.environ))


def start_run(run_dir: Path, processes: bool) -> subprocess.Popen[str]:
    """``swarm run fig10_mine`` recorded into ``run_dir`` (no plot), composed or
    ``--processes``, started in this test run's ROS domain and left running."""
    argv = ['swarm', 'run', 'fig10_mine', '--record', str(run_dir), '--no-plot']
    if processes:
        argv.append('--processes')
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))


def our_processes(marker: str) -> list[str]:
    """Command lines of live processes whose arguments mention ``marker``."""
    out = subprocess.run(['pgrep', '-af', marker], capture_output=True, text=True)
    return [line for line in out.stdout.splitlines() if 'pgrep' not in line]


def engine_ground_truth(s: Any, faults: Any = None) -> str:
    """The ground_truth.csv text of scenario ``s`` run through the batch engine."""
    from swarm_sim.analysis.ground_truth import GroundTruthLog, ground_truth_text
    from swarm_sim.batch.engine import simulate

    log = GroundTruthLog()
    simulate(s, faults=faults, on_step=log)
    return ground_truth_text(log.rows)


def trajectories(bag: Path) -> np.ndarray:
    """(K, N, 3) ground-truth x, y, yaw of every robot from a bag."""
    run = read_bag(bag)
    k = min(len(t) for t in run.truth.values())
    return np.stack([run.truth[i][:k, 1:4] for i in sorted(run.truth)], axis=1)


def wait_for_step(step: int, timeout: float = 120.0) -> None:
    """Block until this test run's world publishes a status at ``step`` or later."""
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from swarm_fusion.ros.qos import STEP
    from swarm_msgs.msg import SearchStatus

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = rclpy.create_node('test_status_watch', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    seen = [-1]
    node.create_subscription(SearchStatus, '/swarm/status',
                             lambda m: seen.__setitem__(0, max(seen[0], int(m.step))), STEP)
    deadline = time.monotonic() + timeout
    try:
        while seen[0] < step:
            if time.monotonic() > deadline:
                raise AssertionError(f'no status at step {step} within {timeout} s')
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def fusion_inputs(probe: Any, executor: Any, subs: list[Any], ns: str = '/robot_3',
                  timeout: float = 10.0) -> dict[str, Any]:
    """A probe node's publishers of a fusion node's three inputs (signals, odom, neighbours),
    once they and the probe's subscriptions ``subs`` are matched (or ``timeout`` s passed)."""
    import time

    from nav_msgs.msg import Odometry
    from swarm_fusion.ros.qos import STEP
    from swarm_msgs.msg import BeaconArray, SignalReadings

    pubs = {t: probe.create_publisher(kind, f'{ns}/{t}', STEP) for t, kind in
            (('signals', SignalReadings), ('odom', Odometry), ('neighbours', BeaconArray))}
    deadline = time.monotonic() + timeout
    while (any(p.get_subscription_count() == 0 for p in pubs.values())
           or any(s.get_publisher_count() == 0 for s in subs)) \
            and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return pubs
