"""``swarm run``: the whole node graph of one run, recorded, composed or one process per robot.

Composed (default): the world, the recorder and every robot's fusion and controller nodes (and
with robust-fusion its localiser) in this process, on one executor. ``--processes``: the
``world`` and ``recorder`` executables and one ``robot`` executable (its fusion and controller)
per robot, and with robust-fusion one ``localiser`` per robot, started as installed, the way
``ros2 run`` would start them, with the run's parameters in ``<run>/params.yaml``.

Every run gets a ROS domain of its own (unless ROS_DOMAIN_ID is set) and localhost-only
discovery (unless ROS_AUTOMATIC_DISCOVERY_RANGE is set). Ctrl-C or SIGTERM stops every child,
closes the bag, and leaves no process behind.

This module is the entry of both drivers (:mod:`swarm_sim.ros.composed`,
:mod:`swarm_sim.ros.processes`); the run folder, its options and parameters are
:mod:`swarm_sim.ros.run_folder`'s.
"""

from __future__ import annotations

import contextlib
import os
import random
from collections.abc import Iterator
from typing import Any

from swarm_pso_apf.strategy import StrategyError

from swarm_sim.errors import SimError
from swarm_sim.ros.run_folder import RunOptions, node_parameters, prepare_run
from swarm_sim.scenario.scenario import Scenario

__all__ = ['RunOptions', 'node_parameters', 'prepare_run', 'run']


def _pick_domain() -> None:
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if 'ROS_DOMAIN_ID' not in os.environ:
        os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 100))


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
        from swarm_sim.ros.composed import run_robot

        with batch_scheduling(opts.mode == 'lockstep'):
            return run_robot(s, opts)
    from swarm_sim.ros.run_end import finish_run, signals_held

    with signals_held() as came:  # the run folder is made whole before a Ctrl-C is taken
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
    interrupted = bool(came)
    failure: StrategyError | None = None
    try:
        with batch_scheduling(opts.mode == 'lockstep' and opts.processes):
            if interrupted:
                pass  # Ctrl-C while the folder was being made: no graph is started
            elif opts.processes:
                from swarm_sim.ros.processes import run_processes

                interrupted = run_processes(s, opts, run_dir, params)
            else:
                from swarm_sim.ros.composed import run_composed

                interrupted = run_composed(s, opts, params)
    except KeyboardInterrupt:  # before a driver took the signal over (its imports, rclpy)
        interrupted = True
    except StrategyError as err:  # a plug-in strategy failed: the run as far as it went
        failure = err
    summary = finish_run(s, opts, run_dir, interrupted or failure is not None,
                         'processes' if opts.processes else 'composed',
                         None if failure is None else str(failure))
    if failure is not None:
        raise failure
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
