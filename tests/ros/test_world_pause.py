"""A pause of the world's own process (a kernel compiled in it, swapping, a stopped terminal)
is not a silence of its robots: a world stopped with a robot for longer than the lost timeout
marks no robot lost when both run again, and the run goes on to its end."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

from graph_helpers import our_processes


def _pids(run: Path, timeout: float = 120.0) -> tuple[int, int]:
    """The pids of the run's world and robot_0 processes, once the run is stepping (its bag
    holds some steps)."""
    bag = run / 'bag' / 'bag.mcap'
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if bag.exists() and bag.stat().st_size > 300_000:
            found: dict[str, int] = {}
            for line in our_processes(str(run)):
                pid, command = line.split(' ', 1)
                program = command.split(' --ros-args')[0]
                if program.endswith('/world'):
                    found['world'] = int(pid)
                elif program.endswith('/robot') and '__ns:=/robot_0 ' in command:
                    found['robot'] = int(pid)
            if len(found) == 2:
                return found['world'], found['robot']
        time.sleep(0.2)
    raise AssertionError(f'the run in {run} did not start stepping')


def test_a_world_paused_longer_than_the_lost_timeout_loses_no_robot(tmp_path: Path) -> None:
    run = tmp_path / 'run'
    proc = subprocess.Popen(
        ['swarm', 'run', 'fig10_mine', '--robots', '3', '--max-steps', '3000', '--processes',
         '--no-plot', '--lost-timeout', '4', '--record', str(run)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    try:
        world, robot = _pids(run)
        time.sleep(0.5)
        # the world and a robot stand still together, as in one process that compiles a
        # kernel (the robot first: it owes the world an answer), then run again, the robot a
        # moment after the world: the world is not to blame the robot for the pause
        os.kill(robot, signal.SIGSTOP)
        time.sleep(0.1)
        os.kill(world, signal.SIGSTOP)
        time.sleep(9.0)  # twice the lost timeout and more
        os.kill(world, signal.SIGCONT)
        time.sleep(0.3)
        os.kill(robot, signal.SIGCONT)
        _out, err = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    summary = json.loads((run / 'summary.json').read_text())
    assert summary['robots_lost'] == [], (summary, err)
    assert summary['found'] or summary['steps'] == 3000
    assert 'marked lost' not in (run / 'logs' / 'world.log').read_text()
    assert not our_processes(str(tmp_path))
