"""Across hosts: the world on one network host, the robots on two others, DDS over UDP only.

The hosts are Linux network namespaces made by the test (``ip netns``), each with one end of
a veth pair whose other end is on a bridge of the test's own; nothing but that bridge connects
them. Fast DDS runs with its UDPv4 transport alone (no shared memory), discovery by multicast
on the bridge (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET). Every namespace, veth and bridge is
removed afterwards, also when a test fails. Needs root (CAP_NET_ADMIN); skipped without it.
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import shutil
import signal
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from graph_helpers import engine_ground_truth
from swarm_sim.analysis.bag import read_bag
from swarm_sim.batch.engine import simulate
from swarm_sim.scenario.scenario import load_scenario


def _can_make_namespaces() -> str | None:
    if os.geteuid() != 0 or shutil.which('ip') is None:
        return 'needs root and iproute2 (ip netns)'
    name = f'swprobe{os.getpid()}'
    made = subprocess.run(['ip', 'netns', 'add', name], capture_output=True, text=True)
    if made.returncode != 0:
        return f'ip netns add failed: {made.stderr.strip()}'
    subprocess.run(['ip', 'netns', 'del', name], capture_output=True)
    return None


_WHY_NOT = _can_make_namespaces()
pytestmark = pytest.mark.skipif(_WHY_NOT is not None, reason=_WHY_NOT or '')


@dataclass
class Hosts:
    """Three network hosts on one bridge: world, a, b (namespace names and addresses)."""

    names: dict[str, str]
    addresses: dict[str, str]
    links: dict[str, str]  # the host-side end of each host's veth, on the bridge
    bridge: str
    env: dict[str, str]

    def start(self, host: str, *args: str, log: Path) -> subprocess.Popen[bytes]:
        """A process on a host, in its own process group."""
        with log.open('wb') as out:
            return subprocess.Popen(['ip', 'netns', 'exec', self.names[host], *args],
                                    stdout=out, stderr=subprocess.STDOUT, env=self.env,
                                    start_new_session=True)

    def link_down(self, host: str) -> None:
        """Pull the host's cable: its veth end on the bridge goes down."""
        subprocess.run(['ip', 'link', 'set', self.links[host], 'down'], check=True)


def _sh(*cmd: str) -> None:
    subprocess.run(cmd, check=True, capture_output=True)


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    tag = f'{os.getpid() % 10000}{random.SystemRandom().randint(0, 99):02d}'
    net = random.SystemRandom().randint(0, 255)
    names = {h: f'sw{tag}{h[0]}' for h in ('world', 'a', 'b')}
    bridge = f'swbr{tag}'
    links, addresses = {}, {}
    try:
        _sh('ip', 'link', 'add', bridge, 'type', 'bridge')
        _sh('ip', 'link', 'set', bridge, 'up')
        for k, (host, ns) in enumerate(names.items()):
            outer, inner = f'sw{tag}{host[0]}o', f'sw{tag}{host[0]}i'
            addresses[host] = f'10.231.{net}.{k + 1}'
            _sh('ip', 'netns', 'add', ns)
            _sh('ip', 'link', 'add', outer, 'type', 'veth', 'peer', 'name', inner)
            _sh('ip', 'link', 'set', inner, 'netns', ns)
            _sh('ip', 'link', 'set', outer, 'master', bridge, 'up')
            _sh('ip', '-n', ns, 'addr', 'add', f'{addresses[host]}/24', 'dev', inner)
            _sh('ip', '-n', ns, 'link', 'set', inner, 'up')
            _sh('ip', '-n', ns, 'link', 'set', 'lo', 'up')
            _sh('ip', '-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', inner)  # discovery
            links[host] = outer
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
                   FASTDDS_BUILTIN_TRANSPORTS='UDPv4', RMW_IMPLEMENTATION='rmw_fastrtps_cpp')
        yield Hosts(names, addresses, links, bridge, env)
    finally:
        for ns in names.values():
            pids = subprocess.run(['ip', 'netns', 'pids', ns], capture_output=True, text=True)
            for pid in pids.stdout.split():
                with contextlib.suppress(ProcessLookupError):
                    os.kill(int(pid), signal.SIGKILL)
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True)
        subprocess.run(['ip', 'link', 'del', bridge], capture_output=True)
        left = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True).stdout
        assert not any(ns in left for ns in names.values()), 'namespaces left behind'


def _finish(procs: dict[str, subprocess.Popen[bytes]], timeout: float) -> dict[str, int]:
    deadline = time.monotonic() + timeout
    codes = {}
    for name, p in procs.items():
        try:
            codes[name] = p.wait(timeout=max(1.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            codes[name] = -9
    return codes


def _logs(tmp: Path) -> str:
    return '\n'.join(f'--- {f.name}\n{f.read_text(errors="replace")[-1500:]}'
                     for f in sorted(tmp.glob('*.log')))


def test_world_and_robots_on_three_hosts_equal_the_one_process_run(hosts: Hosts,
                                                                    tmp_path: Path) -> None:
    run_dir = tmp_path / 'run'
    common = ('open_field', '--robots', '3', '--seed', '1')
    procs = {'world': hosts.start('world', 'swarm', 'world', *common, '--record', str(run_dir),
                                  '--no-plot', '--start-timeout', '60',
                                  log=tmp_path / 'world.log')}
    for robot, host in ((0, 'a'), (1, 'a'), (2, 'b')):
        procs[f'robot_{robot}'] = hosts.start(host, 'swarm', 'robot', *common, '--id', str(robot),
                                              log=tmp_path / f'robot_{robot}.log')
    codes = _finish(procs, 180)
    assert all(c == 0 for c in codes.values()), (codes, _logs(tmp_path))
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert summary['found'] and summary['robots_lost'] == [], summary
    s = load_scenario('open_field').with_overrides(robots=3, seed=1)
    batch = simulate(s)
    assert (summary['steps'], summary['finder']) == (batch.steps, batch.finder)
    # step for step, bit for bit
    assert (run_dir / 'ground_truth.csv').read_text() == engine_ground_truth(s)
    assert 'done at step' in (tmp_path / 'robot_2.log').read_text()


def test_a_host_whose_link_goes_down_loses_its_robot_and_the_rest_finish(
        hosts: Hosts, tmp_path: Path) -> None:
    run_dir = tmp_path / 'run'
    common = ('fig10_mine', '--robots', '3', '--seed', '1', '--max-steps', '400')
    procs = {'world': hosts.start('world', 'swarm', 'world', *common, '--record', str(run_dir),
                                  '--no-plot', '--lost-timeout', '3', log=tmp_path / 'world.log')}
    for robot, host in ((0, 'a'), (1, 'a'), (2, 'b')):
        procs[f'robot_{robot}'] = hosts.start(host, 'swarm', 'robot', *common, '--id', str(robot),
                                              log=tmp_path / f'robot_{robot}.log')
    # Wait until robot 2 has heard the world step (the run is under way), then cut b.
    deadline = time.monotonic() + 90
    log_2 = tmp_path / 'robot_2.log'
    while 'the world is at step' not in (log_2.read_text() if log_2.exists() else ''):
        assert time.monotonic() < deadline, _logs(tmp_path)
        time.sleep(0.1)
    time.sleep(0.3)
    hosts.link_down('b')
    cut_at = time.monotonic()
    procs_b = procs.pop('robot_2')
    codes = _finish(procs, 240)
    assert all(c == 0 for c in codes.values()), (codes, _logs(tmp_path))
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert summary['robots_lost'] == [2], (summary, _logs(tmp_path))
    assert not summary['found'] and summary['steps'] == 400  # the others went on to the limit
    run = read_bag(run_dir / 'bag')
    lost_at = next(st.step for st in run.status if 2 in st.robots_lost)
    assert 0 < lost_at < 400
    assert len(run.truth[0]) == summary['steps'] + 1  # 0 went on to the end
    assert time.monotonic() - cut_at < 240
    os.killpg(procs_b.pid, signal.SIGKILL)  # robot 2 never hears the end of the run
    procs_b.wait(timeout=10)


def _netem_available() -> str | None:
    if _WHY_NOT is not None:
        return _WHY_NOT
    name = f'swnetem{os.getpid()}'
    try:
        subprocess.run(['ip', 'netns', 'add', name], check=True, capture_output=True)
        subprocess.run(['ip', '-n', name, 'link', 'set', 'lo', 'up'], check=True,
                       capture_output=True)
        out = subprocess.run(['ip', 'netns', 'exec', name, 'tc', 'qdisc', 'add', 'dev', 'lo',
                              'root', 'netem', 'delay', '1ms'], capture_output=True, text=True)
        return None if out.returncode == 0 else f'tc netem: {out.stderr.strip()}'
    finally:
        subprocess.run(['ip', 'netns', 'del', name], capture_output=True)


@pytest.mark.skipif(_netem_available() is not None,
                    reason=f'this kernel has no netem ({_netem_available()})')
def test_delay_and_loss_on_a_link_slow_lockstep_but_do_not_break_it(hosts: Hosts,
                                                                     tmp_path: Path) -> None:
    inner = f'{hosts.links["b"][:-1]}i'
    subprocess.run(['ip', 'netns', 'exec', hosts.names['b'], 'tc', 'qdisc', 'add', 'dev', inner,
                    'root', 'netem', 'delay', '20ms', 'loss', '5%'], check=True)
    run_dir = tmp_path / 'run'
    common = ('open_field', '--robots', '3', '--seed', '1')
    procs = {'world': hosts.start('world', 'swarm', 'world', *common, '--record', str(run_dir),
                                  '--no-plot', '--lost-timeout', '20', log=tmp_path / 'world.log')}
    for robot, host in ((0, 'a'), (1, 'a'), (2, 'b')):
        procs[f'robot_{robot}'] = hosts.start(host, 'swarm', 'robot', *common, '--id', str(robot),
                                              log=tmp_path / f'robot_{robot}.log')
    codes = _finish(procs, 400)
    assert all(c == 0 for c in codes.values()), (codes, _logs(tmp_path))
    s = load_scenario('open_field').with_overrides(robots=3, seed=1)
    assert (run_dir / 'ground_truth.csv').read_text() == engine_ground_truth(s)
