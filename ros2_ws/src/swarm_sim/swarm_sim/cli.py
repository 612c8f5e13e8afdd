"""The ``swarm`` command line: one entry point, one subcommand per job."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

__all__ = ['main']

Handler = Callable[[argparse.Namespace], int]


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='swarm',
        description='PSO-type swarm robotic search on ROS 2 Jazzy: reproduce the paper, '
        'run and analyse searches.',
    )
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)

    paper = sub.add_parser(
        'paper', help="reproduce the paper's tables and figures",
        description="Reproduce the paper's tables and figures into a folder.")
    figures = paper.add_subparsers(dest='figure', metavar='FIGURE', required=True)
    from swarm_sim.paper import register as register_paper
    register_paper(figures)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``swarm`` command; returns the exit code (2 for bad input)."""
    from swarm_sim.errors import SimError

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
