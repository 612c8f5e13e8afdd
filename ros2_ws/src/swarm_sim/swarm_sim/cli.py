"""The ``swarm`` command line: one entry point, one subcommand per job."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from swarm_sim.errors import SimError

__all__ = ['main']

Handler = Callable[[argparse.Namespace], int]


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='swarm',
        description='PSO-type swarm robotic search on ROS 2 Jazzy: reproduce the paper, '
        'run and analyse searches.',
    )
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)

    run = sub.add_parser(
        'run', help='run the ROS 2 node graph of one search, recorded to MCAP',
        description="Run the world, the recorder and every robot's fusion and controller "
        'nodes; record the run to DIR/bag (rosbag2, MCAP) with DIR/summary.json.')
    run.add_argument('scenario', metavar='SCENARIO', help='shipped scenario name or YAML file')
    run.add_argument('--robots', type=int, help="robot count (default: the scenario's)")
    run.add_argument('--seed', type=int, help="seed (default: the scenario's)")
    run.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep',
                     help='lockstep (default, reproducible) or realtime (wall clock)')
    run.add_argument('--processes', action='store_true',
                     help='one process per robot, as installed executables')
    run.add_argument('--record', type=Path, metavar='DIR',
                     help='run folder (default: runs/<scenario>-<time>)')
    run.add_argument('--max-steps', type=int, help="step limit (default: the scenario's)")
    run.add_argument('--beacon-loss', type=float, default=0.0,
                     help='probability that a beacon misses a receiver (default 0)')
    run.add_argument('--occlusion', action='store_true', help='walls block beacons')
    run.add_argument('--sensor-dropout', type=float, default=0.0,
                     help='probability that a signal reading is missing (default 0)')
    run.add_argument('--kill', type=lambda v: tuple(int(x) for x in v.split(',')), default=(),
                     metavar='IDS', help='robots that die (stop answering), e.g. 1,3')
    run.add_argument('--kill-at-step', type=int, default=100, help='when they die (default 100)')
    run.add_argument('--plot', action=argparse.BooleanOptionalAction, default=True,
                     help='draw DIR/trajectories.png from the bag (default: yes)')
    run.set_defaults(handler=_run)

    paper = sub.add_parser(
        'paper', help="reproduce the paper's tables and figures",
        description="Reproduce the paper's tables and figures into a folder.")
    figures = paper.add_subparsers(dest='figure', metavar='FIGURE', required=True)
    from swarm_sim.paper import register as register_paper
    register_paper(figures)
    return parser


def _run(args: argparse.Namespace) -> int:
    from swarm_sim.launcher import RunOptions, run
    from swarm_sim.scenario import load_scenario

    for name in ('robots', 'max_steps'):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise SimError(f'--{name.replace("_", "-")} must be at least 1, got {value}')
    for name in ('beacon_loss', 'sensor_dropout'):
        value = getattr(args, name)
        if not 0.0 <= value <= 1.0:
            raise SimError(f'--{name.replace("_", "-")} must be in [0, 1], got {value}')
    s = load_scenario(args.scenario).with_overrides(robots=args.robots, seed=args.seed,
                                                    max_steps=args.max_steps)
    bad = [k for k in args.kill if not 0 <= k < s.robots.count]
    if bad:
        raise SimError(f'--kill: no robot {bad[0]} (robots are 0..{s.robots.count - 1})')
    opts = RunOptions(mode=args.mode, processes=args.processes, record=args.record,
                      beacon_loss=args.beacon_loss, occlusion=args.occlusion,
                      sensor_dropout=args.sensor_dropout, kill=args.kill,
                      kill_at_step=args.kill_at_step)
    summary = run(s, opts)
    if args.plot and Path(summary['bag']).exists():
        from swarm_sim.analysis import plot_trajectories
        plot_trajectories(Path(summary['bag']), Path(summary['bag']).parent / 'trajectories.png')
    print_summary(summary)
    return 130 if summary.get('interrupted') else 0


def print_summary(summary: dict[str, Any]) -> None:
    """The end-of-run summary on the terminal."""
    found = summary.get('found')
    lines = [
        f"found:          {'yes, by robot ' + str(summary.get('finder')) if found else 'no'}",
        f"steps:          {summary.get('steps')}",
        f"sim time:       {summary.get('sim_time_s')} s",
        f"total distance: {summary.get('total_distance_m', 0.0):.1f} m",
        f"contacts:       {summary.get('contacts')} (wall {summary.get('wall_contacts')}, "
        f"robot {summary.get('robot_contacts')})",
        f"robots lost:    {summary.get('robots_lost') or 'none'}",
        f"bag:            {summary.get('bag')}",
    ]
    if summary.get('interrupted'):
        lines.insert(0, 'interrupted: the bag holds the run up to the signal')
    print('\n'.join(lines))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``swarm`` command; returns the exit code (2 for bad input)."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    handler: Handler = args.handler
    try:
        return handler(args)
    except SimError as err:
        print(f'swarm: error: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('swarm: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
