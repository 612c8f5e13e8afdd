"""``swarm run``: the whole node graph of one run, recorded, composed or one process per robot.

Composed (default): the world, the recorder and every robot's fusion and controller nodes (and
with robust-fusion its localiser) in this process, on one executor. ``--processes``: the
``world`` and ``recorder`` executables and one ``robot`` executable (its fusion and controller)
per robot, and with robust-fusion one ``localiser`` per robot, started as installed, the way
``ros2 run`` would start them, with the run's parameters in ``<run>/params.yaml``.

Every run gets a ROS domain of its own (unless ROS_DOMAIN_ID is set) and localhost-only
discovery (unless ROS_AUTOMATIC_DISCOVERY_RANGE is set). Ctrl-C or SIGTERM stops every child,
closes the bag, and leaves no process behind.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from swarm_sim.analysis.ground_truth import (
    FILE as GROUND_TRUTH,
)
from swarm_sim.analysis.ground_truth import (
    ground_truth_of_bag,
    write_ground_truth,
)
from swarm_sim.errors import SimError
from swarm_sim.progress import progress
from swarm_sim.scenario.scenario import Scenario, robot_node_parameters
from swarm_sim.topics import robot_ns
from swarm_sim.world.outcome import Faults

__all__ = ['RunOptions', 'node_parameters', 'prepare_run', 'run']


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """What ``swarm run`` (``world``, ``robot``) was asked for, beyond the scenario."""

    mode: str = 'lockstep'
    processes: bool = False
    engine: bool = False  # the batch engine instead of the graph, into the same run folder
    record: Path | None = None
    faults: Faults = dataclasses.field(default_factory=Faults)
    lost_timeout: float = 5.0
    quiet: bool = False
    part: str = 'all'  # 'all'; 'world' (world and recorder only); 'robot' (robot_id only)
    robot_id: int = 0
    start_timeout: float = 60.0  # how long the world waits for the robots to appear (s)
    plot: bool = True  # draw <run>/trajectories.png
    foxglove: int | None = None  # serve the run live to Foxglove on this port
    foxglove_host: str = '127.0.0.1'
    key: Path | None = None  # the fleet's key file: signed beacons (swarm keygen)

    def __post_init__(self) -> None:
        if self.mode not in ('lockstep', 'realtime'):
            msg = f"mode must be 'lockstep' or 'realtime', got {self.mode!r}"
            raise SimError(msg)
        if self.engine and self.foxglove is not None:
            msg = '--foxglove shows a ROS graph: not with --engine'
            raise SimError(msg)
        if self.engine and (self.processes or self.mode != 'lockstep' or self.part != 'all'):
            msg = '--engine runs the lockstep run headless: not with --processes or realtime'
            raise SimError(msg)
        for name in ('lost_timeout', 'start_timeout'):
            if not getattr(self, name) > 0:
                msg = f'{name} must be positive, got {getattr(self, name)}'
                raise SimError(msg)


class _NoAliases(yaml.SafeDumper):
    """rcl's parameter-file parser does not support YAML aliases: never write them."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def node_parameters(s: Scenario, opts: RunOptions, run_dir: Path) -> dict[str, dict[str, Any]]:
    """Parameters of every node of the run, by fully qualified node name."""
    n = s.robots.count
    f = opts.faults
    out: dict[str, dict[str, Any]] = {
        '/world': {
            'scenario': str(s.path), 'robots': n, 'seed': s.seed, 'strategy': s.strategy,
            'mode': opts.mode, 'max_steps': s.run.max_steps, 'lost_timeout': opts.lost_timeout,
            'wait_for_recorder': opts.record is not None,
            'summary_file': str(run_dir / 'summary.json'),
            'beacon_loss': f.beacon_loss, 'occlusion': f.occlusion,
            'sensor_dropout': f.sensor_dropout,
            'kill': list(f.kill) or [-1], 'kill_at_step': f.kill_at_step,
            'start_timeout': opts.start_timeout,
        },
        '/recorder': {'output': str(run_dir / 'bag'), 'robots': n},
    }
    for i in range(n):
        for node, params in robot_node_parameters(s, i, opts.mode == 'lockstep').items():
            out[f'{robot_ns(i)}/{node}'] = params
    if opts.key is not None:  # the path only: the key itself is never written anywhere
        for name in [k for k in out if k == '/world' or k.endswith('/fusion')]:
            out[name]['key_file'] = str(opts.key.resolve())
    return out


def _pick_domain() -> None:
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if 'ROS_DOMAIN_ID' not in os.environ:
        os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 100))


def _overrides(params: dict[str, Any]) -> list[Any]:
    from rclpy.parameter import Parameter
    return [Parameter(k, value=v) for k, v in params.items()]


def prepare_run(s: Scenario, opts: RunOptions) -> tuple[Path, RunOptions,
                                                        dict[str, dict[str, Any]]]:
    """The run folder of a run (``opts.record``, or ``runs/<scenario>-<time>``), made and
    holding ``params.yaml``, with the options that name it and every node's parameters; a
    :class:`SimError` when it holds a run already."""
    opts.faults.check(s.robots.count)
    if opts.key is not None:
        from swarm_fusion.signing import load_key

        load_key(opts.key)  # a bad key file is one line before anything starts
    run_dir = opts.record or Path('runs') / f'{s.name}-{time.strftime("%Y%m%d-%H%M%S")}'
    for name in ('bag', GROUND_TRUTH):
        if (run_dir / name).exists():
            msg = f'{run_dir / name} already exists: choose another --record folder'
            raise SimError(msg)
    run_dir.mkdir(parents=True, exist_ok=True)
    opts = dataclasses.replace(opts, record=run_dir)
    params = node_parameters(s, opts, run_dir)
    (run_dir / 'params.yaml').write_text(yaml.dump(
        {name: {'ros__parameters': p} for name, p in params.items()}, Dumper=_NoAliases,
        sort_keys=False))
    return run_dir, opts, params


def run(s: Scenario, opts: RunOptions) -> dict[str, Any]:
    """Run the graph to the end; returns the summary, also in ``<run>/summary.json``, beside
    ``ground_truth.csv`` and ``params.yaml``. (``opts.engine``: see
    :func:`swarm_sim.batch.engine_run.run_engine`.)

    ``opts.part`` 'world' runs the world and the recorder only (the robots run elsewhere:
    ``swarm robot``); 'robot' runs one robot's fusion and controller and returns when the run
    is over. Both take the domain and discovery settings from the environment, as any ROS
    process does, instead of picking a private domain.
    """
    if opts.engine:
        msg = 'the engine runs through swarm_sim.batch.engine_run.run_engine, not the launcher'
        raise SimError(msg)
    if opts.part == 'robot':
        opts.faults.check(s.robots.count)
        if opts.key is not None:
            from swarm_fusion.signing import load_key

            load_key(opts.key)
        with batch_scheduling(opts.mode == 'lockstep'):
            return _run_robot(s, opts)
    run_dir, opts, params = prepare_run(s, opts)
    if opts.part == 'all':
        _pick_domain()
    else:
        os.environ.setdefault('ROS_DOMAIN_ID', '0')
    if not opts.quiet:
        how = 'processes' if opts.processes else 'composed'
        if opts.part == 'world':
            how = 'world only (robots join with swarm robot)'
        print(f'swarm run: {s.name}, {s.robots.count} robots, seed {s.seed}, {opts.mode}, '
              f'{how}, ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}, recording to '
              f'{run_dir / "bag"}', flush=True)
    with batch_scheduling(opts.mode == 'lockstep' and opts.processes):
        if opts.processes:
            interrupted = _run_processes(s, opts, run_dir, params)
        else:
            interrupted = _run_composed(s, opts, params)
    summary_path = run_dir / 'summary.json'
    summary: dict[str, Any] = json.loads(summary_path.read_text()) if summary_path.exists() \
        else {'scenario': s.name, 'seed': s.seed, 'robots': s.robots.count,
              'summary_missing': 'the world process wrote no summary (killed?)'}
    summary['driver'] = 'processes' if opts.processes else 'composed'
    summary['interrupted'] = interrupted
    summary['bag'] = str(run_dir / 'bag')
    summary['domain_id'] = int(os.environ['ROS_DOMAIN_ID'])
    summary_path.write_text(json.dumps(summary, indent=2) + '\n')
    bag = run_dir / 'bag'
    if (bag / 'metadata.yaml').exists():
        write_ground_truth(run_dir / GROUND_TRUTH, ground_truth_of_bag(bag, s.run.dt))
        if opts.plot:
            from swarm_sim.analysis.plots import plot_bag
            plot_bag(bag, run_dir / 'trajectories.png')
    return summary


@contextlib.contextmanager
def batch_scheduling(enabled: bool) -> Iterator[bool]:
    """Run the block (and every process and thread it starts, which inherit it) under Linux's
    ``SCHED_BATCH`` policy; yields whether it is in force. A lockstep run of many processes
    is a batch job: a dozen processes pass a message along every few tens of microseconds,
    and under the default policy each woken reader preempts the sender (the world, half-way
    through its step's messages) for a few microseconds of work. ``SCHED_BATCH`` lets each
    run on until it waits, which on two cores gave 10-robot ``--processes`` runs some 20 %
    more steps a second (docs/performance.md). The composed graph (one process) gains
    nothing from it (no consistent effect in repeated pairs) and does not use it; nor do
    realtime runs (deadlines). Only a thread on the normal policy is moved, and it is moved
    back at the end. A user starting the nodes by hand gets the same with
    ``chrt -b 0 ros2 run ...``."""
    if not enabled or not hasattr(os, 'SCHED_BATCH') \
            or os.sched_getscheduler(0) != os.SCHED_OTHER:
        yield False
        return
    try:
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    except OSError:  # not allowed here (a container's seccomp policy): run as it is
        yield False
        return
    try:
        yield True
    finally:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def _run_composed(s: Scenario, opts: RunOptions, params: dict[str, dict[str, Any]]) -> bool:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.task import Future
    from swarm_fusion.ros.fusion_node import FusionNode
    from swarm_fusion.ros.node_tools import executor_of
    from swarm_pso_apf.ros.controller_node import ControllerNode
    from swarm_pso_apf.ros.localiser_node import LocaliserNode

    from swarm_sim.ros.recorder_node import RecorderNode
    from swarm_sim.ros.world_node import WorldNode

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']),
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    nodes: list[Any] = []
    recorder = None
    view: Any = None
    interrupted = False
    stop = {'flag': False}

    def on_signal(signum: int, frame: Any) -> None:
        stop['flag'] = True

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        recorder = RecorderNode(context=context, parameter_overrides=_overrides(
            params['/recorder']))
        nodes.append(recorder)
        for i in range(s.robots.count if opts.part == 'all' else 0):
            ns = robot_ns(i).lstrip('/')
            nodes.append(FusionNode(context=context, namespace=ns, parameter_overrides=_overrides(
                params[f'/{ns}/fusion'])))
            nodes.append(ControllerNode(context=context, namespace=ns,
                                        parameter_overrides=_overrides(
                                            params[f'/{ns}/controller'])))
            if f'/{ns}/localiser' in params:
                nodes.append(LocaliserNode(context=context, namespace=ns,
                                           parameter_overrides=_overrides(
                                               params[f'/{ns}/localiser'])))
        world = WorldNode(scenario=s, context=context,
                          parameter_overrides=_overrides(params['/world']))
        nodes.append(world)
        if opts.foxglove is not None:
            from swarm_sim.ros.foxglove_view import FoxgloveView
            from swarm_sim.topics import run_topics

            nodes.append(rclpy.create_node('swarm_view', context=context))
            view = FoxgloveView(nodes[-1], opts.foxglove, opts.foxglove_host,
                                topics=run_topics(s.robots.count))
            if not opts.quiet:
                print(f'swarm run: live view on ws://{opts.foxglove_host}:{view.port} '
                      '(Foxglove: Open connection > Foxglove WebSocket)', flush=True)
        executor = executor_of(nodes, context)
        with progress(total=s.run.max_steps, desc='steps', unit='step',
                      disable=opts.quiet or not sys.stderr.isatty()) as bar:
            # The executor's own loop runs until the world is finished or a signal came; a
            # wall-clock timer looks at both and moves the progress bar.
            over = Future()

            def watch() -> None:
                bar.update(world.world.step - bar.n)
                if (world.finished or stop['flag']) and not over.done():
                    over.set_result(True)

            watcher = world.create_timer(0.05, watch, clock=world.wall)
            while not over.done():
                executor.spin_until_future_complete(over, timeout_sec=0.5)
            world.destroy_timer(watcher)
        interrupted = stop['flag']
        world.finished = True  # no more steps; the run as far as it went is summarised
        world.flush()  # robots elsewhere hear the last status before the world leaves
        _drain(executor, recorder)
        if interrupted:
            world.write_summary()
    except (KeyboardInterrupt, ExternalShutdownException):
        interrupted = True
    finally:
        if recorder is not None:
            recorder.close()
        if view is not None:
            view.close()
        _tear_down(nodes, context, old)
    return interrupted


def _tear_down(nodes: list[Any], context: Any, handlers: dict[int, Any]) -> None:
    """Destroy the nodes, shut the context down, give the signals their old handlers, and
    hand what ``node_tools.executor_of`` froze back to the garbage collector (a process can run
    many runs, as the tests do)."""
    import gc

    import rclpy

    for n in nodes:
        n.destroy_node()
    rclpy.try_shutdown(context=context)
    gc.unfreeze()
    for sig, handler in handlers.items():
        signal.signal(sig, handler)


def _run_robot(s: Scenario, opts: RunOptions) -> dict[str, Any]:
    """One robot's fusion and controller nodes, until the world's status says the run is over,
    the robot is marked lost, the world has left the graph, or Ctrl-C / SIGTERM."""
    import rclpy
    from rclpy.task import Future
    from swarm_fusion.ros.fusion_node import FusionNode
    from swarm_fusion.ros.node_tools import executor_of
    from swarm_fusion.ros.qos import STEP
    from swarm_msgs.msg import SearchStatus
    from swarm_pso_apf.ros.controller_node import ControllerNode
    from swarm_pso_apf.ros.localiser_node import LocaliserNode

    i = opts.robot_id
    if not 0 <= i < s.robots.count:
        msg = f'--id: no robot {i} in {s.name} (robots are 0..{s.robots.count - 1})'
        raise SimError(msg)
    params = node_parameters(s, opts, Path('.'))
    ns = robot_ns(i).lstrip('/')
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')),
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    over: Future = Future()
    result: dict[str, Any] = {'robot': i, 'steps': 0, 'found': False, 'lost': False,
                              'interrupted': False, 'world_gone': False, 'heard': False}

    def on_status(msg: Any) -> None:
        # The world says when the run is over: its step limit, not this process's, counts.
        result['steps'], result['found'] = int(msg.step), bool(msg.found)
        result['lost'] = i in list(msg.robots_lost)
        if not result['heard'] and not opts.quiet:
            print(f'swarm robot: robot_{i}: the world is at step {msg.step}', flush=True)
        result['heard'] = True
        if (msg.finished or msg.found or result['lost']) and not over.done():
            over.set_result(True)

    def on_signal(signum: int, frame: Any) -> None:
        result['interrupted'] = True
        if not over.done():
            over.set_result(True)

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    nodes: list[Any] = []
    try:
        nodes = [FusionNode(context=context, namespace=ns,
                            parameter_overrides=_overrides(params[f'/{ns}/fusion'])),
                 ControllerNode(context=context, namespace=ns,
                                parameter_overrides=_overrides(params[f'/{ns}/controller']))]
        if f'/{ns}/localiser' in params:
            nodes.append(LocaliserNode(context=context, namespace=ns,
                                       parameter_overrides=_overrides(params[f'/{ns}/localiser'])))
        nodes[0].create_subscription(SearchStatus, '/swarm/status', on_status, STEP)
        executor = executor_of(nodes, context)
        if not opts.quiet:
            print(f'swarm robot: robot_{i} of {s.name}, ROS_DOMAIN_ID='
                  f'{os.environ.get("ROS_DOMAIN_ID", "0")}, waiting for the world', flush=True)
        world_seen = False
        while not over.done():
            executor.spin_until_future_complete(over, timeout_sec=0.5)
            # The world is gone (stopped, or its host unreachable) once its status publisher
            # is: also for a robot that saw the world but never heard a status (it joined as
            # the run ended), which would otherwise wait for ever.
            present = nodes[0].count_publishers('/swarm/status') > 0
            world_seen = world_seen or present or result['heard']
            if world_seen and not present:
                result['world_gone'] = True
                break
        for _ in range(5):  # the last answers go out
            executor.spin_once(timeout_sec=0.02)
    finally:
        _tear_down(nodes, context, old)
    return result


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


def _drain(executor: Any, recorder: Any, quiet_for: float = 0.3, limit: float = 5.0) -> None:
    """Spin until the recorder has received nothing new for ``quiet_for`` seconds."""
    end = time.monotonic() + limit
    last, since = -1, time.monotonic()
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
        total = sum(recorder.counts.values())
        if total != last:
            last, since = total, time.monotonic()
        elif time.monotonic() - since > quiet_for:
            return


def _executable(package: str, name: str) -> str:
    prefix = os.environ.get('AMENT_PREFIX_PATH', '').split(':')
    for p in prefix:
        exe = Path(p) / 'lib' / package / name
        if exe.exists():
            return str(exe)
    msg = f'executable {package}/{name} not found in AMENT_PREFIX_PATH (run scripts/setup)'
    raise SimError(msg)


def _run_processes(s: Scenario, opts: RunOptions, run_dir: Path,
                   params: dict[str, dict[str, Any]]) -> bool:
    params_file = str(run_dir / 'params.yaml')
    logs = run_dir / 'logs'
    logs.mkdir(exist_ok=True)
    env = dict(os.environ)
    children: list[tuple[str, subprocess.Popen[bytes]]] = []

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
        world = start('world', [_executable('swarm_sim', 'world'), '--ros-args',
                                '--params-file', params_file])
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
                    if name.startswith(('robot_', 'localiser_')):  # the world marks it lost
                        dead.add(name)
                        if not opts.quiet:
                            print(f'swarm run: {name} exited with code {code}; the world will '
                                  'mark it lost', flush=True)
        if world.returncode not in (None, 0):
            msg = f'world exited with code {world.returncode} (see {logs / "world.log"})'
            raise SimError(msg)
        interrupted = stop['flag'] and not summary.exists()
        if world.poll() is None:
            world.send_signal(signal.SIGINT)
        time.sleep(0.5)  # the recorder takes the last messages
    finally:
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
        for sig, handler in old.items():
            signal.signal(sig, handler)
        if watcher is not None:
            watcher.close()
    return interrupted
