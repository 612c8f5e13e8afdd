"""``swarm batch`` and ``swarm faults``: many headless runs (the batch engine, no ROS)."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm_sim.batch.batch import add_scheduler
from swarm_sim.batch.suite_cells import SUITE_SIGNALS
from swarm_sim.cli.options import (
    Command,
    add_fault_options,
    add_scenario,
    add_swarm_options,
    add_world_option,
    at_least,
    faults_of,
    scenario_of,
)
from swarm_sim.scenario.strategies import strategy_names

__all__ = ['COMMANDS']


def _jobs_and_out(p: argparse.ArgumentParser) -> None:
    p.add_argument('--repeats', type=at_least(1), default=10, help='runs per size (default 10)')
    p.add_argument('--jobs', type=at_least(1), default=1, help='parallel processes (default 1)')
    p.add_argument('--out', type=Path, required=True, metavar='DIR', help='output folder')
    add_scheduler(p)


def _batch_arguments(p: argparse.ArgumentParser) -> None:
    add_scenario(p)
    add_swarm_options(p, robots_list=True)
    p.set_defaults(seed=1)
    _jobs_and_out(p)
    add_fault_options(p)


def _batch(args: argparse.Namespace) -> int:
    from swarm_sim.batch.batch import (
        RUN_COLUMNS,
        SUMMARY_COLUMNS,
        Job,
        plot_fig14,
        run_batch,
        summarise,
        table,
        write_csv,
    )

    faults = faults_of(args)
    first = scenario_of(args, strategy='fusion-pso')
    sizes = args.robots or (first.robots.count,)
    for st in args.strategy:  # every value is checked before any run
        for n in sizes:
            faults.check(scenario_of(args, robots=n, strategy=st).robots.count)
    jobs = [Job(str(first.path), st, n, args.seed + r, faults, args.max_steps, args.world)
            for st in args.strategy for n in sizes for r in range(args.repeats)]
    args.out.mkdir(parents=True, exist_ok=True)
    rows = run_batch(jobs, args.jobs, scheduler=args.scheduler)
    summary = summarise(rows)
    write_csv(args.out / 'runs.csv', rows, RUN_COLUMNS)
    write_csv(args.out / 'summary.csv', summary, SUMMARY_COLUMNS)
    plot_fig14(summary, args.out / 'fig14.png',
               f'{first.name}: {args.repeats} runs per swarm size (found runs)')
    print(table(summary, SUMMARY_COLUMNS))
    print(f'wrote {args.out}/runs.csv, summary.csv, fig14.png')
    return 0


def _faults_arguments(p: argparse.ArgumentParser) -> None:
    add_scenario(p, default='fig10_mine')
    p.add_argument('--robots', type=at_least(4), default=8,
                   help='swarm size (default 8; 3 of them are killed in one condition)')
    p.add_argument('--seed', type=at_least(0), default=1, help='first seed (default 1)')
    p.add_argument('--kill-at-step', type=at_least(0), default=1000,
                   help='when the killed robots die (default 1000)')
    p.set_defaults(repeats=20)
    _jobs_and_out(p)
    p.set_defaults(repeats=20, strategy='fusion-pso', max_steps=None)


def _faults(args: argparse.Namespace) -> int:
    from swarm_sim.batch.faults import report

    s = scenario_of(args)
    report(str(s.path), args.robots, args.repeats, args.seed, args.kill_at_step, args.jobs,
           args.out, scheduler=args.scheduler)
    print((args.out / 'faults.md').read_text(), end='')
    print(f'wrote {args.out}/runs.csv, faults.md, faults.png')
    return 0


#: The strategies of ``swarm suite`` by default (besides the frontier plug-in).
SUITE_DEFAULT = ('robust-fusion-v2', 'robust-fusion', 'fusion-pso', 'gas-only-pso', 'rf-only-pso',
                 'random-walk', 'no-apf')


def _suite_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('--strategy', type=lambda v: v.split(','), metavar='NAME[,NAME...]',
                   help=f'strategies (default: {", ".join(SUITE_DEFAULT)}, and frontier when '
                        'its package, examples/frontier_strategy, is installed); any of '
                        f'{strategy_names()}')
    p.add_argument('--robots', type=at_least(1), default=5, help='swarm size (default 5)')
    p.add_argument('--seed', type=at_least(0), default=1, help='first seed (default 1)')
    p.add_argument('--max-steps', type=at_least(1),
                   help="step limit (default: each scenario's)")
    p.add_argument('--split', choices=('v1', 'dev', 'eval'), default='v1',
                   help='v1: the eight hand-made scenarios only (default); dev: those and '
                        'the generated layouts for choosing parameters (seeds 1001-1020 of '
                        'each family); eval: those and the held-out layouts (seeds 1-20), '
                        'for reporting only')
    p.add_argument('--scenarios', type=lambda v: v.split(','), metavar='NAME[,NAME...]',
                   help='only these suite scenarios (default: all of the split)')
    p.add_argument('--resume', action='store_true',
                   help='keep the runs already in DIR/runs.csv (an interrupted suite, or other '
                        'strategies of the same settings) and run only the others')
    p.add_argument('--signals', choices=SUITE_SIGNALS, default='steady',
                   help="steady (default): each scenario's signals as written (suite v2's); "
                        'mine: as a mine gives them (gas filaments where the gas follows the '
                        "roadways' ventilation, the gas sensor's response, correlated "
                        'shadowing with fading, call bouts, anemometers; docs/signals.md)')
    add_world_option(p)
    _jobs_and_out(p)


def _suite(args: argparse.Namespace) -> int:
    from swarm_sim.batch.batch import table
    from swarm_sim.batch.suite import SUITE_COLUMNS, run_suite
    from swarm_sim.scenario.strategies import known_strategies

    known = [name for name, _package, _line in known_strategies()]
    if args.strategy is None:  # the baseline of other packages too, when it is there
        args.strategy = [*SUITE_DEFAULT, *(['frontier'] if 'frontier' in known else [])]
    bad = [s for s in args.strategy if s not in known]
    if bad:
        from swarm_sim.errors import SimError
        msg = (f'unknown strategy {bad[0]!r} (known: {", ".join(known)}; a plug-in strategy '
               'needs its package installed)')
        raise SimError(msg)
    rows = run_suite(args.strategy, args.repeats, args.robots, args.seed, args.jobs, args.out,
                     args.max_steps, resume=args.resume, scenarios=args.scenarios,
                     scheduler=args.scheduler, split=args.split, world=args.world,
                     signals=args.signals)
    print(table(rows, SUITE_COLUMNS))
    print(f'wrote {args.out}/runs.csv, suite.csv, suite.md, suite.png, scenarios/')
    return 0


COMMANDS = (
    Command('batch', 'many headless runs (no ROS), in parallel, with statistics',
            'Run the batch engine over swarm sizes, seeds and strategies (run r of a size '
            'uses seed --seed + r); write DIR/runs.csv (one row per run), DIR/summary.csv and '
            'DIR/fig14.png.', _batch_arguments, _batch),
    Command('faults', 'success of the search under beacon loss and dead robots',
            'Run the same seeds with no fault, 30 %% and 60 %% beacon loss, and 1 and 3 robots '
            'killed mid-run (batch engine); write DIR/runs.csv, faults.md, faults.png.',
            _faults_arguments, _faults),
    Command('suite', 'every strategy on the versioned scenario suite (v2)',
            "Run the strategies on the versioned suite of scenarios (v1's eight: the paper's "
            'map and three harder variants, the open field from afar, two mine layouts with '
            'roadway signals and one with open-space signals; with --split dev or eval, also '
            '20 generated layouts of each mine family, each with roadway and with open-space '
            'signals), run r with seed --seed + r; write DIR/runs.csv, DIR/suite.csv, '
            'DIR/suite.md, DIR/suite.png and the scenarios in DIR/scenarios/.',
            _suite_arguments, _suite),
)
