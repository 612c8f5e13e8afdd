"""Table 4 and Fig. 14: ten searches at each swarm size N = 3, 5, 8, 10 (section 5.5), through
the batch engine on ``fig10_mine``, beside the paper's numbers."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from swarm_sim.batch.batch import (
    RUN_COLUMNS,
    SUMMARY_COLUMNS,
    Job,
    add_scheduler,
    plot_fig14,
    run_batch,
    summarise,
    write_csv,
)
from swarm_sim.scenario.scenario import load_scenario
from swarm_sim.world.outcome import Faults

NAME = 'table4'
HELP = 'ten runs at N = 3, 5, 8, 10 on fig10_mine (Table 4, Fig. 14)'

#: Table 4: swarm size -> (average time, average total distance), units not given.
PAPER = {3: (278.0, 1930.0), 5: (232.0, 2410.0), 8: (197.0, 3136.0), 10: (184.0, 4380.0)}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``swarm paper table4``."""
    parser.add_argument('--repeats', type=int, default=10, help='runs per swarm size (10)')
    parser.add_argument('--seed', type=int, default=1, help='first seed (default 1)')
    parser.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                        help='parallel processes (default: all cores)')
    parser.add_argument('--scenario', default='fig10_mine', help='scenario (fig10_mine)')
    add_scheduler(parser)


def run(args: argparse.Namespace) -> int:
    """Write DIR/table4.md, DIR/summary.csv, DIR/runs.csv and DIR/fig14.png."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    s = load_scenario(args.scenario)
    jobs = [Job(args.scenario, 'fusion-pso', n, args.seed + r, Faults())
            for n in PAPER for r in range(args.repeats)]
    rows = run_batch(jobs, args.jobs, desc='table4', scheduler=args.scheduler)
    summary = summarise(rows)
    write_csv(out / 'runs.csv', rows, RUN_COLUMNS)
    write_csv(out / 'summary.csv', summary, SUMMARY_COLUMNS)
    plot_fig14(summary, out / 'fig14.png', f'Fig. 14 on {s.name}: {args.repeats} runs per '
               'swarm size (found runs)', PAPER)
    by_n = {r['robots']: r for r in summary}
    contacts = {n: sum(int(r['contacts']) for r in rows if r['robots'] == n) for n in PAPER}
    lines = [
        f'# Table 4 on `{s.name}`: {args.repeats} runs per swarm size, seeds {args.seed}..'
        f'{args.seed + args.repeats - 1}',
        '',
        '| N | success | mean steps (ours) | mean generations (ours) | paper time | '
        'mean total distance m (ours) | paper distance | contacts |',
        '|---|---|---|---|---|---|---|---|',
    ]
    for n, (t, d) in PAPER.items():
        r = by_n[n]
        lines.append(f'| {n} | {r["success_rate"]:.0%} | {r["mean_steps"] or "-"} | '
                     f'{r["mean_generations"] or "-"} | {t:.0f} | '
                     f'{r["mean_total_distance_m"] or "-"} | {d:.0f} | {contacts[n]} |')
    lines += [
        '',
        'Means are over the runs that found the target; time is in control steps of '
        f"{s.run.dt} s and in generations: the PSO iterations (Eq. 7) per robot, the paper's "
        '"iterative generations" (Algorithm 2 counts iterations k; one iteration here is one '
        'expected position, driven to over several control steps, docs/modelling.md); total '
        'distance is summed over the robots.',
        '',
        'What the paper leaves unspecified and this scenario assumes: the scale of Fig. 10 (here '
        f'{s.grid.resolution} m a cell, a {s.grid.size[0]:.0f} m x {s.grid.size[1]:.0f} m mine '
        f'section), robot size and speed ({s.robots.radius[0]} m radius, v_max '
        f'{s.robots.v_max[0]} m/s, omega_max {s.robots.omega_max[0]} rad/s), start positions '
        f'(random in {list(s.robots.start_region or [])}), the target '
        f'({list(s.target.position)}) and the capture radius ({s.target.capture_radius} m), '
        'the plume, path-loss and sound constants (docs/modelling.md), noise levels, the PSO and '
        f'APF constants and the comm range ({s.comm_range} m), and the step limit '
        f'({s.run.max_steps}; a run that reaches it counts as not found).',
        '',
    ]
    (out / 'table4.md').write_text('\n'.join(lines))
    print('\n'.join(lines[2:9]))
    print(f'wrote {out}/table4.md, summary.csv, runs.csv, fig14.png')
    return 0
