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


def _add_scenario(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('scenario', metavar='SCENARIO', help='shipped scenario name or YAML file')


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
    _add_run_options(run, 'all')
    run.add_argument('--processes', action='store_true',
                     help='one process per robot, as installed executables')
    run.set_defaults(handler=_run, part='all', processes=False)

    world = sub.add_parser(
        'world', help='the world and the recorder only; robots join with swarm robot',
        description='Run the world node (simulator and radio) and the recorder of one search '
        'in this process; the robots run elsewhere (`swarm robot SCENARIO --id N`, on this or '
        'other machines in the same ROS domain). In lockstep the world waits --start-timeout '
        'seconds for every robot of the scenario and names the missing ones.')
    _add_run_options(world, 'world')
    world.set_defaults(handler=_run, part='world', processes=False)

    robot = sub.add_parser(
        'robot', help="one robot's fusion and controller, joining a world",
        description="Run robot N's fusion and controller nodes until the world says the run "
        'is over (found or its step limit), the robot is marked lost, the world leaves the '
        'graph, or Ctrl-C. Give the scenario and the options the world was given (--robots, '
        '--seed, --mode, --strategy), so that the robot is configured alike.')
    _add_run_options(robot, 'robot')
    robot.add_argument('--id', type=int, required=True, dest='robot_id', metavar='N',
                       help='which robot (0 .. robots - 1)')
    robot.set_defaults(handler=_run, part='robot', processes=False, plot=False)

    check = sub.add_parser(
        'check', help='validate a scenario (and its map) without running it',
        description='Load and validate a scenario: exit 0 and a short description when it is '
        'valid, one line naming the file and the field and exit 2 when not.')
    _add_scenario(check)
    check.add_argument('--robots', type=int, help='check with this robot count')
    check.set_defaults(handler=_check)

    batch = sub.add_parser(
        'batch', help='many headless runs (no ROS), in parallel, with statistics',
        description='Run the batch engine over swarm sizes, seeds and strategies; write '
        'DIR/runs.csv, DIR/summary.csv and DIR/fig14.png.')
    _add_scenario(batch)
    batch.add_argument('--robots', type=_int_list, help='swarm sizes, e.g. 3,5,8,10 '
                       "(default: the scenario's)")
    batch.add_argument('--repeats', type=int, default=10, help='runs per size (default 10)')
    batch.add_argument('--seed', type=int, default=1, help='seed of the first run (default 1)')
    batch.add_argument('--strategy', type=lambda v: v.split(','), default=['fusion-pso'],
                       help='strategies, e.g. fusion-pso,gas-only-pso (default fusion-pso)')
    batch.add_argument('--jobs', type=int, default=1, help='parallel processes (default 1)')
    batch.add_argument('--out', type=Path, required=True, metavar='DIR', help='output folder')
    batch.add_argument('--max-steps', type=int, help="step limit (default: the scenario's)")
    batch.add_argument('--beacon-loss', type=float, default=0.0, help='beacon loss probability')
    batch.add_argument('--occlusion', action='store_true', help='walls block beacons')
    batch.add_argument('--sensor-dropout', type=float, default=0.0,
                       help='probability that a signal reading is missing')
    batch.add_argument('--kill', type=_int_list, default=(), metavar='IDS',
                       help='robots that die, e.g. 1,3')
    batch.add_argument('--kill-at-step', type=int, default=100, help='when (default 100)')
    batch.set_defaults(handler=_batch)

    analyze = sub.add_parser(
        'analyze', help='metrics and plots of a run from its bag alone',
        description='Read a recorded run (rosbag2 directory) and report what happened.')
    analyze.add_argument('bag', type=Path, metavar='BAG', help='the rosbag2 directory')
    analyze.add_argument('--json', action='store_true', help='print the metrics as JSON')
    analyze.add_argument('--plot', type=Path, metavar='DIR',
                         help='write trajectories.png and fusion.png into DIR')
    analyze.add_argument('--animate', type=Path, metavar='FILE.gif', help='render the run')
    analyze.set_defaults(handler=_analyze)

    faults = sub.add_parser(
        'faults', help='success of the search under beacon loss and dead robots',
        description='Run the same seeds with no fault, 30 %% and 60 %% beacon loss, and 1 and 3 '
        'robots killed mid-run (batch engine); write DIR/runs.csv, faults.md, faults.png.')
    faults.add_argument('scenario', nargs='?', default='fig10_mine', metavar='SCENARIO',
                        help='shipped scenario name or YAML file (default fig10_mine)')
    faults.add_argument('--robots', type=int, default=8, help='swarm size (default 8)')
    faults.add_argument('--repeats', type=int, default=20, help='seeds per condition (default 20)')
    faults.add_argument('--seed', type=int, default=1, help='first seed (default 1)')
    faults.add_argument('--kill-at-step', type=int, default=1000,
                        help='when the killed robots die (default 1000)')
    faults.add_argument('--jobs', type=int, default=1, help='parallel processes (default 1)')
    faults.add_argument('--out', type=Path, required=True, metavar='DIR', help='output folder')
    faults.set_defaults(handler=_faults)

    bench = sub.add_parser(
        'bench', help='benchmark the batch engine and the ROS graph',
        description='Measure the batch engine (N = 10 ... 10,000), the ray kernel, the lockstep '
        'graph (composed and --processes), realtime deadlines and the recorder; write '
        'OUT/results.json and print a markdown table. No figure is asserted.')
    bench.add_argument('--quick', action='store_true', help='a small subset (under a minute)')
    bench.add_argument('--out', type=Path, metavar='DIR',
                       help='output folder (default bench, or bench/quick with --quick)')
    bench.set_defaults(handler=_bench)

    paper = sub.add_parser(
        'paper', help="reproduce the paper's tables and figures",
        description="Reproduce the paper's tables and figures into a folder.")
    figures = paper.add_subparsers(dest='figure', metavar='FIGURE', required=True)
    from swarm_sim.paper import register as register_paper
    register_paper(figures)
    return parser


def _add_run_options(p: argparse.ArgumentParser, part: str) -> None:
    _add_scenario(p)
    p.add_argument('--robots', type=int, help="robot count (default: the scenario's)")
    p.add_argument('--seed', type=int, help="seed (default: the scenario's)")
    p.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep',
                   help='lockstep (default, reproducible) or realtime (wall clock)')
    p.add_argument('--max-steps', type=int, help="step limit (default: the scenario's)")
    p.add_argument('--strategy', default='fusion-pso',
                   help='fusion-pso (default), gas-only-pso, rf-only-pso, no-apf, random-walk')
    if part == 'robot':
        p.set_defaults(record=None, beacon_loss=0.0, occlusion=False, sensor_dropout=0.0,
                       kill=(), kill_at_step=0, lost_timeout=5.0, start_timeout=60.0)
        return
    p.add_argument('--record', type=Path, metavar='DIR',
                   help='run folder (default: runs/<scenario>-<time>)')
    p.add_argument('--beacon-loss', type=float, default=0.0,
                   help='probability that a beacon misses a receiver (default 0)')
    p.add_argument('--occlusion', action='store_true', help='walls block beacons')
    p.add_argument('--sensor-dropout', type=float, default=0.0,
                   help='probability that a signal reading is missing (default 0)')
    p.add_argument('--kill', type=_int_list, default=(),
                   metavar='IDS', help='robots that die (stop answering), e.g. 1,3')
    p.add_argument('--kill-at-step', type=int, default=100, help='when they die (default 100)')
    p.add_argument('--lost-timeout', type=float, default=5.0,
                   help='a robot silent this long (s) is marked lost (default 5)')
    p.add_argument('--start-timeout', type=float, default=60.0,
                   help='how long to wait for every robot to appear (s, default 60)')
    p.add_argument('--plot', action=argparse.BooleanOptionalAction, default=True,
                   help='draw DIR/trajectories.png from the bag (default: yes)')


def _int_list(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(','))
    except ValueError:
        msg = f'expected integers separated by commas, got {text!r}'
        raise argparse.ArgumentTypeError(msg) from None


def _check(args: argparse.Namespace) -> int:
    from swarm_sim.scenario.scenario import load_scenario

    if args.robots is not None and args.robots < 1:
        raise SimError(f'--robots must be at least 1, got {args.robots}')
    s = load_scenario(args.scenario).with_overrides(robots=args.robots)
    x0, y0, x1, y1 = s.grid.bounds
    print(f'{s.path}: ok: {s.name}, map {x1 - x0:g} m x {y1 - y0:g} m '
          f'({s.grid.shape[1]} x {s.grid.shape[0]} cells of {s.grid.resolution:g} m), '
          f'{s.robots.count} robots, target {list(s.target.position)}, '
          f'RF range {s.signals.rf.detection_range:.1f} m, call range '
          f'{s.signals.call.detection_range:.1f} m, {s.run.max_steps} steps of {s.run.dt:g} s')
    return 0


def _batch(args: argparse.Namespace) -> int:
    from swarm_sim.batch.batch import (
        RUN_COLUMNS,
        SUMMARY_COLUMNS,
        Job,
        plot_fig14,
        run_batch,
        summarise,
        write_csv,
    )
    from swarm_sim.scenario.scenario import load_scenario
    from swarm_sim.scenario.strategies import apply_strategy
    from swarm_sim.world.world import Faults

    s = load_scenario(args.scenario)
    sizes = args.robots or (s.robots.count,)
    if args.repeats < 1 or args.jobs < 1 or any(n < 1 for n in sizes):
        raise SimError('--repeats, --jobs and --robots must be at least 1')
    for st in args.strategy:
        apply_strategy(s, st)  # unknown names fail here, before any run
    for n in sizes:
        s.with_overrides(robots=n, max_steps=args.max_steps)  # and impossible sizes
    faults = Faults(args.beacon_loss, args.occlusion, args.sensor_dropout)
    jobs = [Job(str(s.path), st, n, args.seed + r, faults, tuple(args.kill), args.kill_at_step,
                args.max_steps)
            for st in args.strategy for n in sizes for r in range(args.repeats)]
    args.out.mkdir(parents=True, exist_ok=True)
    rows = run_batch(jobs, args.jobs)
    summary = summarise(rows)
    write_csv(args.out / 'runs.csv', rows, RUN_COLUMNS)
    write_csv(args.out / 'summary.csv', summary, SUMMARY_COLUMNS)
    plot_fig14(summary, args.out / 'fig14.png',
               f'{s.name}: {args.repeats} runs per swarm size (found runs)')
    for row in summary:
        print(row)
    print(f'wrote {args.out}/runs.csv, summary.csv, fig14.png')
    return 0


def _faults(args: argparse.Namespace) -> int:
    from swarm_sim.batch.faults import report
    from swarm_sim.scenario.scenario import load_scenario

    if args.robots < 4 or args.repeats < 1 or args.jobs < 1 or args.kill_at_step < 0:
        raise SimError('--robots must be at least 4 (3 are killed), --repeats and --jobs at '
                       'least 1, --kill-at-step at least 0')
    s = load_scenario(args.scenario).with_overrides(robots=args.robots)
    report(str(s.path), args.robots, args.repeats, args.seed, args.kill_at_step, args.jobs,
           args.out)
    print((args.out / 'faults.md').read_text(), end='')
    print(f'wrote {args.out}/runs.csv, faults.md, faults.png')
    return 0


def _bench(args: argparse.Namespace) -> int:
    from swarm_sim.batch.bench import format_table, run_benchmarks

    if args.out is None:
        args.out = Path('bench/quick') if args.quick else Path('bench')
    results = run_benchmarks(args.quick, args.out,
                             say=lambda text: print(text, file=sys.stderr, flush=True))
    print(format_table(results))
    print(f'wrote {args.out}/results.json')
    failed = [g for key in ('graph_composed', 'graph_processes', 'realtime')
              for g in results[key] if 'error' in g]
    return 1 if failed else 0


def _analyze(args: argparse.Namespace) -> int:
    import json

    from swarm_sim.analysis.bag import animate, metrics, plot_fusion, plot_trajectories, read_bag

    run = read_bag(args.bag, fusion=True)
    m = metrics(run)
    if args.json:
        print(json.dumps(m, indent=2))
    else:
        for key, value in m.items():
            if key != 'topics':
                print(f'{key + ":":34} {value}')
        if m['contacts']:
            print(f'CONTACTS: {m["wall_contacts"]} with walls, {m["robot_contacts"]} between '
                  'robots')
    if args.plot:
        args.plot.mkdir(parents=True, exist_ok=True)
        plot_trajectories(args.bag, args.plot / 'trajectories.png')
        plot_fusion(run, args.plot / 'fusion.png')
    if args.animate:
        animate(run, args.animate)
    return 0


def _run(args: argparse.Namespace) -> int:
    from swarm_sim.ros.launcher import RunOptions, run
    from swarm_sim.scenario.scenario import load_scenario

    for name in ('robots', 'max_steps'):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise SimError(f'--{name.replace("_", "-")} must be at least 1, got {value}')
    for name in ('beacon_loss', 'sensor_dropout'):
        value = getattr(args, name)
        if not 0.0 <= value <= 1.0:
            raise SimError(f'--{name.replace("_", "-")} must be in [0, 1], got {value}')
    from swarm_sim.scenario.strategies import apply_strategy

    s = load_scenario(args.scenario).with_overrides(robots=args.robots, seed=args.seed,
                                                    max_steps=args.max_steps)
    s = apply_strategy(s, args.strategy)
    bad = [k for k in args.kill if not 0 <= k < s.robots.count]
    if bad:
        raise SimError(f'--kill: no robot {bad[0]} (robots are 0..{s.robots.count - 1})')
    for name in ('lost_timeout', 'start_timeout'):
        if not getattr(args, name) > 0:
            raise SimError(f'--{name.replace("_", "-")} must be positive')
    opts = RunOptions(mode=args.mode, processes=args.processes, record=args.record,
                      beacon_loss=args.beacon_loss, occlusion=args.occlusion,
                      sensor_dropout=args.sensor_dropout, kill=args.kill,
                      kill_at_step=args.kill_at_step, lost_timeout=args.lost_timeout,
                      start_timeout=args.start_timeout, part=args.part,
                      robot_id=getattr(args, 'robot_id', 0))
    summary = run(s, opts)
    if args.part == 'robot':
        state = ('interrupted' if summary['interrupted'] else 'marked lost' if summary['lost']
                 else 'found' if summary['found'] else 'the world is gone'
                 if summary['world_gone'] else 'step limit reached')
        print(f"swarm robot: robot_{summary['robot']} done at step {summary['steps']} ({state})")
        return 130 if summary['interrupted'] else 0
    if args.plot and Path(summary['bag']).exists():
        from swarm_sim.analysis.bag import plot_trajectories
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
