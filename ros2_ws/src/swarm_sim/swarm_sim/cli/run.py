"""``swarm run``, ``swarm world`` and ``swarm robot``: one search through the ROS graph (or the
batch engine, ``swarm run --engine``), whole, or split over processes and machines."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from swarm_sim.cli.options import (
    Command,
    add_fault_options,
    add_scenario,
    add_swarm_options,
    faults_of,
    scenario_of,
)

__all__ = ['COMMANDS', 'print_summary']


def _common(p: argparse.ArgumentParser) -> None:
    add_scenario(p)
    add_swarm_options(p)
    p.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep',
                   help='lockstep (default, reproducible) or realtime (wall clock)')
    p.add_argument('--key', type=Path, metavar='FILE',
                   help="the fleet's key file (swarm keygen): beacons signed and checked; "
                        'without it they are unsigned')
    p.add_argument('--cmd-vel-stamped', action='store_true',
                   help='the controllers publish cmd_vel as geometry_msgs/TwistStamped (as '
                   "nav2 and ros2_control's diff-drive controller take it) instead of Twist")


def _recorded(p: argparse.ArgumentParser) -> None:
    _common(p)
    p.set_defaults(makes_run_folder=True)  # a Ctrl-C while it loads still leaves one
    p.add_argument('--record', type=Path, metavar='DIR',
                   help='run folder (default: runs/<scenario>-<time>)')
    add_fault_options(p)
    p.add_argument('--lost-timeout', type=float, default=5.0, metavar='S',
                   help='a robot silent this long (s) is marked lost (default 5; step 0, which '
                   'loads maps and kernels, has the start timeout)')
    p.add_argument('--start-timeout', type=float, default=60.0, metavar='S',
                   help='how long to wait for every robot to appear and answer step 0 (s, '
                   'default 60)')
    p.add_argument('--plot', action=argparse.BooleanOptionalAction, default=True,
                   help='draw DIR/trajectories.png (default: yes)')
    from swarm_sim.cli.options import port_number
    from swarm_sim.ros.foxglove_view import DEFAULT_PORT

    p.add_argument('--foxglove', type=port_number, nargs='?', const=DEFAULT_PORT,
                   metavar='PORT', help='serve the run live to Foxglove over its WebSocket '
                   f'protocol on PORT (default {DEFAULT_PORT}); layout: '
                   'docs/foxglove/swarm-search.json')
    p.add_argument('--foxglove-host', default='127.0.0.1', metavar='HOST',
                   help='address the live view listens on (default 127.0.0.1: this machine '
                   'only)')


def _run_arguments(p: argparse.ArgumentParser) -> None:
    _recorded(p)
    how = p.add_mutually_exclusive_group()
    how.add_argument('--processes', action='store_true',
                     help='one process per robot, as installed executables')
    how.add_argument('--engine', action='store_true',
                     help='the same run headless, through the batch engine (no ROS): the '
                     'same run folder, without a bag')


def _robot_arguments(p: argparse.ArgumentParser) -> None:
    _common(p)
    p.add_argument('--id', type=int, required=True, dest='robot_id', metavar='N',
                   help='which robot (0 .. robots - 1)')
    p.add_argument('--world-timeout', type=float, metavar='S',
                   help='give up (exit code 1) when no world has appeared in the domain within '
                   'S seconds (default: wait for it as long as it takes)')


def _options(args: argparse.Namespace, part: str) -> Any:
    from swarm_sim.ros.launcher import RunOptions

    if part == 'robot':
        return RunOptions(mode=args.mode, part='robot', robot_id=args.robot_id, key=args.key,
                          cmd_vel_stamped=args.cmd_vel_stamped, world_timeout=args.world_timeout)
    return RunOptions(mode=args.mode, processes=getattr(args, 'processes', False),
                      engine=getattr(args, 'engine', False), record=args.record,
                      faults=faults_of(args), lost_timeout=args.lost_timeout,
                      start_timeout=args.start_timeout, part=part, plot=args.plot,
                      foxglove=args.foxglove, foxglove_host=args.foxglove_host, key=args.key,
                      cmd_vel_stamped=args.cmd_vel_stamped)


def _launch(args: argparse.Namespace, part: str) -> int:
    s = None
    try:
        if getattr(args, 'interrupted_early', False):
            raise KeyboardInterrupt
        from swarm_sim.batch.engine_run import run_engine
        from swarm_sim.ros.launcher import run

        opts = _options(args, part)  # every value is checked before anything starts
        s = scenario_of(args)
        # A Ctrl-C that comes out of the launcher came before it held the signals to make the
        # run folder (the launcher takes every later one itself): no folder was made yet.
        summary = run_engine(s, opts) if opts.engine else run(s, opts)
    except KeyboardInterrupt:  # still setting up: the run folder says so
        if part == 'robot' or getattr(args, 'engine', False):
            raise
        from swarm_sim.ros.run_end import interrupted_run
        from swarm_sim.ros.run_folder import default_run_dir

        if s is not None:
            name, robots = s.name, s.robots.count
        else:
            name = Path(args.scenario).stem
            robots = args.robots if isinstance(getattr(args, 'robots', None), int) else 0
        print_summary(interrupted_run(args.record or default_run_dir(name), name, robots))
        return 130
    if part == 'robot':
        if summary['no_world']:
            print(f"swarm robot: robot_{summary['robot']}: no world appeared in "
                  f"ROS_DOMAIN_ID={summary['domain_id']} within {opts.world_timeout:g} s "
                  '(is it running, in this domain, and reachable?)', file=sys.stderr)
            return 1
        state = ('interrupted' if summary['interrupted'] else 'marked lost' if summary['lost']
                 else 'found' if summary['found'] else 'the world is gone'
                 if summary['world_gone'] else 'step limit reached')
        print(f"swarm robot: robot_{summary['robot']} done at step {summary['steps']} ({state})")
        return 130 if summary['interrupted'] else 0
    print_summary(summary)
    return 130 if summary.get('interrupted') else 0


def _oracle(summary: dict[str, Any]) -> str:
    """T* and the run's efficiency, as the summary line shows them."""
    oracle, efficiency = summary.get('oracle_steps'), summary.get('efficiency')
    if oracle is None:
        return 'unknown'
    if oracle < 0:
        return 'no robot can reach the miner'
    ratio = '; no efficiency (the run stopped before its end)' if summary.get(
        'interrupted') else '' if efficiency is None else (
        f"; efficiency {efficiency:.2f}{'' if summary.get('found') else ' (a miss: the limit)'}")
    return f'{oracle:g} steps{ratio}'


def print_summary(summary: dict[str, Any]) -> None:
    """The end-of-run summary on the terminal: what the run has, and only that."""
    interrupted = bool(summary.get('interrupted'))
    if 'steps' not in summary or not summary.get('started', True):
        if interrupted:
            waiting = summary.get('waiting_for')
            why = (f" (the world was waiting for {', '.join(waiting)})" if waiting
                   else '' if 'steps' in summary else ' (the world node was not up yet)')
            print(f'interrupted before step 0{why}: nothing was run')
        else:
            print(f"no outcome: {summary.get('summary_missing', 'the run did not start')}")
        _print_bag(summary, ' (no step in it)')
        return

    def shown(key: str, fmt: str = '{}') -> str:
        value = summary.get(key)
        return 'unknown' if value is None else fmt.format(value)

    found = summary.get('found')
    lines = [
        f"found:          {'yes, by robot ' + shown('finder') if found else 'no'}",
        f"steps:          {shown('steps')}",
        *([f'T* (shortest):  {_oracle(summary)}'] if 'oracle_steps' in summary else []),
        f"sim time:       {shown('sim_time_s', '{} s')}",
        f"total distance: {shown('total_distance_m', '{:.1f} m')}",
        f"contacts:       {shown('contacts')} (wall {shown('wall_contacts')}, "
        f"robot {shown('robot_contacts')})",
        f"robots lost:    {summary.get('robots_lost') or 'none'}",
    ]
    if 'signing' in summary:
        rejected = summary.get('beacons_rejected_by_radio') or {}
        lines.append(f"signing:        {summary['signing']}" + (
            '; rejected by the radio: ' + ', '.join(f'{n} {r}' for r, n in rejected.items())
            if rejected else ''))
    if interrupted:
        lines.insert(0, f"interrupted at step {shown('steps')}: the run folder holds the run "
                        'up to the signal')
    print('\n'.join(lines))
    _print_bag(summary)


def _print_bag(summary: dict[str, Any], note: str = '') -> None:
    """The bag line of the summary: the bag when it is there, and what was repaired."""
    bag = summary.get('bag')
    if bag is None or not (Path(bag) / 'metadata.yaml').exists():
        return
    print(f'bag:            {bag}{note}')
    if summary.get('bag_repaired'):
        print(f"                ({summary['bag_repaired']})")


COMMANDS = (
    Command('run', 'run the ROS 2 node graph of one search, recorded to MCAP',
            "Run the world, the recorder and every robot's fusion and controller nodes; "
            'record the run to DIR/bag (rosbag2, MCAP), with DIR/summary.json, '
            'DIR/ground_truth.csv, DIR/params.yaml and DIR/trajectories.png. With --engine the '
            'same run goes through the batch engine instead (no ROS, no bag): the same '
            'ground_truth.csv when the two agree.',
            _run_arguments, lambda args: _launch(args, 'all')),
    Command('world', 'the world and the recorder only; robots join with swarm robot',
            'Run the world node (simulator and radio) and the recorder of one search in this '
            'process; the robots run elsewhere (`swarm robot SCENARIO --id N`, on this or other '
            'machines in the same ROS domain). In lockstep the world waits --start-timeout '
            'seconds for every robot of the scenario and names the missing ones.',
            _recorded, lambda args: _launch(args, 'world')),
    Command('robot', "one robot's fusion and controller (and localiser), joining a world",
            "Run robot N's fusion and controller nodes until the world says the run is over "
            '(found or its step limit), the robot is marked lost, the world leaves the graph, '
            'or Ctrl-C. Give the scenario and the options the world was given (--robots, '
            '--seed, --mode, --strategy), so that the robot is configured alike.',
            _robot_arguments, lambda args: _launch(args, 'robot')),
)
