"""``swarm report``: one or more ``swarm suite`` folders compared in one page (no ROS)."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm_sim.cli.options import Command

__all__ = ['COMMANDS']


def _report_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('folders', type=Path, nargs='+', metavar='DIR',
                   help='a folder written by swarm suite (its suite.csv, and runs.csv if there)')
    p.add_argument('--out', type=Path, default=Path('report'), metavar='OUT',
                   help='output folder (default: report/ in the current folder)')


def _report(args: argparse.Namespace) -> int:
    from swarm_sim.analysis.report_files import write_report

    for path in write_report(args.folders, args.out):
        print(f'wrote {path}')
    return 0


COMMANDS = (
    Command('report', 'compare swarm suite folders: success with 95 %% intervals, efficiency',
            'Read the suite.csv (and runs.csv) of each swarm suite folder DIR and compare them, '
            'group by group: runs, runs that found, the success rate with its 95 % Wilson '
            'score interval, the median and 90th-percentile efficiency (steps / T*) and the '
            'median steps. A strategy found in more than one folder is labelled with the '
            "folder's name (robust-fusion-v2 [relay]). Write OUT/report.html (one "
            'self-contained page: tables and pictures), OUT/report.md, OUT/success.png and '
            'OUT/efficiency.png.', _report_arguments, _report),
)
