"""The ``swarm`` command line: one entry point, one :class:`Command` per subcommand."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Sequence

from swarm_fusion.errors import SwarmError

from swarm_sim.cli.parser import OneLineParser

__all__ = ['main']


def _build_parser() -> OneLineParser:
    from swarm_sim.cli import replay, report, run, sweeps, tools
    from swarm_sim.paper import register as register_paper

    parser = OneLineParser(
        prog='swarm',
        description='PSO-type swarm robotic search on ROS 2 Jazzy: reproduce the paper, '
        'run and analyse searches.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for command in (*run.COMMANDS, tools.COMMANDS[0], *sweeps.COMMANDS, *tools.COMMANDS[1:],
                    *replay.COMMANDS, *report.COMMANDS):
        p = sub.add_parser(command.name, help=command.help, description=command.description)
        command.add_arguments(p)
        p.set_defaults(handler=command.run)
    paper = sub.add_parser('paper', help="reproduce the paper's tables and figures",
                           description="Reproduce the paper's tables and figures into a folder.")
    register_paper(paper.add_subparsers(dest='figure', metavar='FIGURE', required=True))
    return parser


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    """The command's arguments, Ctrl-C held off while the commands load (a second or so):
    ``interrupted_early`` says whether it came, so that a run still makes its run folder."""
    held: list[int] = []
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum)) \
        if main_thread else None
    try:
        args = _build_parser().parse_args(argv)
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, previous)
    args.interrupted_early = bool(held)
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``swarm`` command; returns the exit code (2 for bad input, 130 interrupted)."""
    try:
        args = _parse(argv)
        if args.interrupted_early and not getattr(args, 'makes_run_folder', False):
            raise KeyboardInterrupt
        return int(args.handler(args))
    except SwarmError as err:
        print(f'swarm: error: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('swarm: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
