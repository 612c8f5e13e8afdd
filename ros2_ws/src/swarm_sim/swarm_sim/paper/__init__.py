"""``swarm paper ...``: the paper's tables and figures, reproduced by this project's models."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ['register']


def register(figures: Any) -> None:
    """Add one ``swarm paper`` subcommand per reproduced table or figure."""
    from swarm_sim.paper import fig11, fig12, fig13, table2, table4

    for module in (table2, fig11, fig12, fig13, table4):
        parser: argparse.ArgumentParser = figures.add_parser(
            module.NAME, help=module.HELP, description=module.__doc__)
        parser.add_argument('--out', required=True, metavar='DIR',
                            help='folder to write the files into (created if missing)')
        module.add_arguments(parser)
        parser.set_defaults(handler=module.run)
