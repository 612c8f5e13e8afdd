"""The processes driver of ``swarm run --processes``: the ``world`` and ``recorder`` executables
and one ``robot`` executable (its fusion and controller) per robot, and with robust-fusion one
``localiser`` per robot, started as installed, the way ``ros2 run`` would start them, with the
run's parameters in ``<run>/params.yaml`` and each one's output in ``<run>/logs/``.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from swarm_sim.errors import SimError
from swarm_sim.progress import progress
from swarm_sim.ros.recorder_node import DRAIN_LIMIT_S
from swarm_sim.ros.run_folder import RunOptions
from swarm_sim.scenario.scenario import Scenario
from swarm_sim.topics import robot_ns

__all__ = ['run_processes']

_Children = list[tuple[str, subprocess.Popen[bytes]]]


def run_processes(s: Scenario, opts: RunOptions, run_dir: Path,
                  params: dict[str, dict[str, Any]]) -> bool:
    """Run the graph of a run as processes, until the world exits or a signal came; every
    child is stopped at the end. Returns whether the run was interrupted before the world
    wrote its summary."""
    params_file = str(run_dir / 'params.yaml')
    logs = run_dir / 'logs'
    logs.mkdir(exist_ok=True)
    env = dict(os.environ)
    children: _Children = []

    def start(name: str, argv: list[str]) -> subprocess.Popen[bytes]:
        log = (logs / f'{name}.log').open('wb')
        proc = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)
        children.append((name, proc))
        return proc

    stop = {'flag': False}

    def on_signal(signum: int, frame: Any) -> None:
        stop['flag'] = True

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    watcher: _StatusWatcher | None = None
    try:
        world = _start_graph(start, s, opts, params, params_file, logs)
        summary = run_dir / 'summary.json'
        shown = not (opts.quiet or not sys.stderr.isatty())
        # The progress bar follows /swarm/status; with no bar to show, nothing subscribes (a
        # subscriber costs the world a send and this process a callback every step).
        watcher = _StatusWatcher() if shown else None
        dead: set[str] = set()
        with progress(total=s.run.max_steps, desc='steps', unit='step', disable=not shown) as bar:
            while world.poll() is None and not stop['flag']:
                if watcher is None:
                    time.sleep(0.1)
                else:
                    watcher.spin_for(0.1)
                    bar.update(max(0, watcher.step - bar.n))
                _check_children(children, dead, opts, logs)
        if world.returncode not in (None, 0):
            msg = f'world exited with code {world.returncode} (see {logs / "world.log"})'
            raise SimError(msg)
        interrupted = stop['flag'] and not summary.exists()
        if world.poll() is None:
            world.send_signal(signal.SIGINT)
            time.sleep(0.5)  # the recorder takes the last messages
        else:  # the recorder exits by itself once the run's last messages are in the bag
            with contextlib.suppress(subprocess.TimeoutExpired):
                children[0][1].wait(timeout=DRAIN_LIMIT_S + 2.0)
    finally:
        _stop_children(children)
        for sig, handler in old.items():
            signal.signal(sig, handler)
        if watcher is not None:
            watcher.close()
    return interrupted


def _start_graph(start: Callable[[str, list[str]], subprocess.Popen[bytes]], s: Scenario,
                 opts: RunOptions, params: dict[str, dict[str, Any]], params_file: str,
                 logs: Path) -> subprocess.Popen[bytes]:
    """Start the recorder, each robot (and its localiser), the live view if asked for, and
    last the world, with ``start``; returns the world's process."""
    start('recorder', [_executable('swarm_sim', 'recorder'), '--ros-args',
                       '--params-file', params_file])
    for i in range(s.robots.count):
        start(f'robot_{i}', [_executable('swarm_pso_apf', 'robot'), '--ros-args',
                             '-r', f'__ns:={robot_ns(i)}', '--params-file', params_file])
        if f'{robot_ns(i)}/localiser' in params:
            start(f'localiser_{i}', [_executable('swarm_pso_apf', 'localiser'), '--ros-args',
                                     '-r', f'__ns:={robot_ns(i)}', '--params-file',
                                     params_file])
    if opts.foxglove is not None:
        start('view', [_executable('swarm_sim', 'swarm'), 'view', str(opts.foxglove),
                       '--host', opts.foxglove_host])
        if not opts.quiet:
            print(f'swarm run: live view on ws://{opts.foxglove_host}:{opts.foxglove} '
                  f'(process view, log {logs / "view.log"})', flush=True)
    return start('world', [_executable('swarm_sim', 'world'), '--ros-args',
                           '--params-file', params_file])


def _check_children(children: _Children, dead: set[str], opts: RunOptions, logs: Path) -> None:
    """Look at the children that exited with an error since the last look (``dead``: those
    seen already): a recorder gone stops the run (SimError), as does a robot whose plug-in
    strategy failed (exit 3: StrategyError, its one line); a robot or the live view that exits
    otherwise does not."""
    for name, p in children:
        code = p.poll()
        if code in (None, 0) or name in dead:
            continue
        if name == 'recorder':  # without a recorder nothing is kept: stop
            msg = f'recorder exited with code {code} (see {logs / "recorder.log"})'
            raise SimError(msg)
        if name == 'view':  # the run goes on without its live view
            dead.add(name)
            print(f'swarm run: the live view exited with code {code} (see '
                  f'{logs / "view.log"})', flush=True)
        if name.startswith('robot_') and code == 3:  # its plug-in strategy failed: stop
            from swarm_pso_apf.strategy import StrategyError

            lines = (logs / f'{name}.log').read_text(errors='replace').strip().splitlines()
            raise StrategyError(lines[-1].split(': ', 1)[-1] if lines else
                                f'{name} exited with code 3 (its strategy failed)')
        if name.startswith(('robot_', 'localiser_')):  # the world marks it lost
            dead.add(name)
            if not opts.quiet:
                print(f'swarm run: {name} exited with code {code}; the world will '
                      'mark it lost', flush=True)


def _stop_children(children: _Children) -> None:
    """SIGINT to every child still running, then wait for each (10 s in all; then killed)."""
    for _, proc in children:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + 10.0
    for _, proc in children:
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


class _StatusWatcher:
    """Follows /swarm/status from the launcher's process, for the progress bar."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from swarm_fusion.ros.qos import STEP
        from swarm_msgs.msg import SearchStatus

        self.step = 0
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(os.environ['ROS_DOMAIN_ID']),
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node('swarm_run_progress', context=self.context)
        self.node.create_subscription(SearchStatus, '/swarm/status', self._on_status, STEP)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_status(self, msg: Any) -> None:
        self.step = int(msg.step)

    def spin_for(self, seconds: float) -> None:
        """Take the status messages that come in the next ``seconds``."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=left)

    def close(self) -> None:
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _executable(package: str, name: str) -> str:
    prefix = os.environ.get('AMENT_PREFIX_PATH', '').split(':')
    for p in prefix:
        exe = Path(p) / 'lib' / package / name
        if exe.exists():
            return str(exe)
    msg = f'executable {package}/{name} not found in AMENT_PREFIX_PATH (run scripts/setup)'
    raise SimError(msg)
