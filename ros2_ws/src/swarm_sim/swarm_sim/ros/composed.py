"""The graph in this process: the composed driver of ``swarm run`` (the world, the recorder and
every robot's fusion and controller nodes, and with robust-fusion its localiser, on one
executor) and ``swarm robot`` (one robot's nodes, joining a world elsewhere).
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

from swarm_sim.errors import SimError
from swarm_sim.progress import progress
from swarm_sim.ros.run_folder import RunOptions, node_parameters
from swarm_sim.scenario.scenario import Scenario
from swarm_sim.topics import robot_ns

__all__ = ['run_composed', 'run_robot']


def _overrides(params: dict[str, Any]) -> list[Any]:
    from rclpy.parameter import Parameter
    return [Parameter(k, value=v) for k, v in params.items()]


def run_composed(s: Scenario, opts: RunOptions, params: dict[str, dict[str, Any]]) -> bool:
    """Run the graph of a run in this process, its nodes made with ``params``, until the world
    is finished or a signal came (``opts.part`` 'world': the world and the recorder only);
    returns whether it was interrupted."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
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
            view = _live_view(nodes, s, opts, context)
        executor = executor_of(nodes, context)
        _spin_to_end(executor, world, s, opts, stop, nodes)
        interrupted = stop['flag'] or _failure(nodes) is not None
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
        failure = _failure(nodes)
        _tear_down(nodes, context, old)
    if failure is not None:  # a plug-in strategy failed: the run folder is made whole, then
        from swarm_pso_apf.strategy import StrategyError  # the run says it in one line

        raise StrategyError(failure)
    return interrupted


def _failure(nodes: list[Any]) -> str | None:
    """The first node's ``failure`` (a plug-in strategy failed), or None."""
    return next((f for f in (getattr(n, 'failure', None) for n in nodes) if f), None)


def _live_view(nodes: list[Any], s: Scenario, opts: RunOptions, context: Any) -> Any:
    """Serve the run live to Foxglove on ``opts.foxglove`` from a node of its own (added to
    ``nodes``); returns the view."""
    import rclpy

    from swarm_sim.ros.foxglove_view import FoxgloveView
    from swarm_sim.topics import run_topics

    nodes.append(rclpy.create_node('swarm_view', context=context))
    view = FoxgloveView(nodes[-1], opts.foxglove, opts.foxglove_host,
                        topics=run_topics(s.robots.count))
    if not opts.quiet:
        print(f'swarm run: live view on ws://{opts.foxglove_host}:{view.port} '
              '(Foxglove: Open connection > Foxglove WebSocket)', flush=True)
    return view


def _spin_to_end(executor: Any, world: Any, s: Scenario, opts: RunOptions,
                 stop: dict[str, bool], nodes: list[Any]) -> None:
    """Spin until the world is finished, a signal came (``stop``) or a node failed, with a
    progress bar of the world's steps."""
    from rclpy.task import Future

    with progress(total=s.run.max_steps, desc='steps', unit='step',
                  disable=opts.quiet or not sys.stderr.isatty()) as bar:
        # The executor's own loop runs until the world is finished or a signal came; a
        # wall-clock timer looks at both and moves the progress bar.
        over = Future()

        def watch() -> None:
            bar.update(world.world.step - bar.n)
            if (world.finished or stop['flag'] or _failure(nodes)) and not over.done():
                over.set_result(True)

        watcher = world.create_timer(0.05, watch, clock=world.wall)
        while not over.done():
            executor.spin_until_future_complete(over, timeout_sec=0.5)
        world.destroy_timer(watcher)


def _drain(executor: Any, recorder: Any) -> None:
    """Spin until the recorder has the run's last messages (``RecorderNode.drained``); for a
    run that never sent its last status (interrupted), until it has taken nothing for
    ``QUIET_S``; ``DRAIN_LIMIT_S`` at most."""
    from swarm_sim.ros.recorder_node import DRAIN_LIMIT_S, QUIET_S

    end = time.monotonic() + DRAIN_LIMIT_S
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
        if recorder.drained() or (recorder.ended_at is None and recorder.idle_for() > QUIET_S):
            return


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


def _robot_nodes(context: Any, ns: str, params: dict[str, dict[str, Any]]) -> list[Any]:
    """Robot ``ns``'s fusion and controller nodes (and localiser, when its parameters are
    there), in ``context``."""
    from swarm_fusion.ros.fusion_node import FusionNode
    from swarm_pso_apf.ros.controller_node import ControllerNode
    from swarm_pso_apf.ros.localiser_node import LocaliserNode

    kinds = [('fusion', FusionNode), ('controller', ControllerNode),
             ('localiser', LocaliserNode)]
    return [kind(context=context, namespace=ns,
                 parameter_overrides=_overrides(params[f'/{ns}/{name}']))
            for name, kind in kinds if f'/{ns}/{name}' in params]


def _spin_to_the_end(executor: Any, nodes: list[Any], over: Any, result: dict[str, Any],
                     world_timeout: float | None) -> None:
    """Spin until ``over`` (the world's status said so, or a signal), the world has left
    the graph, none came within ``world_timeout`` s, or a plug-in strategy failed."""
    world_seen = False
    deadline = None if world_timeout is None else time.monotonic() + world_timeout
    while not over.done():
        executor.spin_until_future_complete(over, timeout_sec=0.5)
        # The world is gone (stopped, or its host unreachable) once its status publisher is:
        # also for a robot that saw the world but never heard a status (it joined as the run
        # ended), which would otherwise wait for ever.
        present = nodes[0].count_publishers('/swarm/status') > 0
        world_seen = world_seen or present or result['heard']
        if world_seen and not present:
            result['world_gone'] = True
            return
        if not world_seen and deadline is not None and time.monotonic() > deadline:
            result['no_world'] = True  # none came (--world-timeout)
            return
        if _failure(nodes) is not None:  # its plug-in strategy failed: the robot stops
            return


def run_robot(s: Scenario, opts: RunOptions) -> dict[str, Any]:
    """One robot's fusion and controller nodes, until the world's status says the run is over,
    the robot is marked lost, the world has left the graph, Ctrl-C / SIGTERM, or its plug-in
    strategy failed (then a StrategyError, its one line)."""
    import rclpy
    from rclpy.task import Future
    from swarm_fusion.ros.node_tools import executor_of
    from swarm_fusion.ros.qos import STEP
    from swarm_msgs.msg import SearchStatus

    i = opts.robot_id
    if not 0 <= i < s.robots.count:
        msg = f'--id: no robot {i} in {s.name} (robots are 0..{s.robots.count - 1})'
        raise SimError(msg)
    params = node_parameters(s, opts, Path('.'))
    ns = robot_ns(i).lstrip('/')
    context = rclpy.Context()
    domain = int(os.environ.get('ROS_DOMAIN_ID', '0'))
    rclpy.init(context=context, domain_id=domain,
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    over: Future = Future()
    result: dict[str, Any] = {'robot': i, 'steps': 0, 'found': False, 'lost': False,
                              'interrupted': False, 'world_gone': False, 'heard': False,
                              'no_world': False,
                              'domain_id': domain}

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
    failure: str | None = None
    try:
        nodes = _robot_nodes(context, ns, params)
        nodes[0].create_subscription(SearchStatus, '/swarm/status', on_status, STEP)
        executor = executor_of(nodes, context)
        if not opts.quiet:
            print(f'swarm robot: robot_{i} of {s.name}, ROS_DOMAIN_ID={domain}, waiting for '
                  'the world', flush=True)
        _spin_to_the_end(executor, nodes, over, result, opts.world_timeout)
        for _ in range(5):  # the last answers go out
            executor.spin_once(timeout_sec=0.02)
        failure = _failure(nodes)
    finally:
        _tear_down(nodes, context, old)
    if failure is not None:
        from swarm_pso_apf.strategy import StrategyError

        raise StrategyError(failure)
    return result
