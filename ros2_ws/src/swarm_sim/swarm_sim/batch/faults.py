"""``swarm faults``: how the search holds up under beacon loss and dead robots.

The same scenario, swarm size and seeds under five conditions: no fault, 30 % and 60 % beacon
loss (each beacon misses each receiver with that probability), and 1 and 3 robots that die at
a step (they stop, and hear and send no more). Every run goes through the batch engine, the
same models as the ROS graph. Writes ``DIR/runs.csv``, ``DIR/faults.md`` and ``DIR/faults.png``.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm_sim.batch.batch import RUN_COLUMNS, Job, run_batch, write_csv
from swarm_sim.world.outcome import Faults

__all__ = ['Condition', 'conditions', 'report']


@dataclass(frozen=True)
class Condition:
    """One fault condition of the report."""

    label: str
    beacon_loss: float = 0.0
    kill: tuple[int, ...] = ()


def conditions(robots: int) -> list[Condition]:
    """The five conditions (the killed robots are the first 1 and 3 ids)."""
    return [Condition('no fault'), Condition('30 % beacon loss', beacon_loss=0.3),
            Condition('60 % beacon loss', beacon_loss=0.6),
            Condition(f'1 of {robots} robots killed', kill=(0,)),
            Condition(f'3 of {robots} robots killed', kill=(0, 1, 2))]


def report(scenario: str, robots: int, repeats: int, seed: int, kill_at_step: int, jobs: int,
           out: Path, scheduler: str | None = None) -> list[dict[str, Any]]:
    """Run every condition; returns one summary row per condition."""
    conds = conditions(robots)
    batch = [Job(scenario, 'fusion-pso', robots, seed + r,
                 Faults(beacon_loss=c.beacon_loss, kill=c.kill, kill_at_step=kill_at_step))
             for c in conds for r in range(repeats)]
    rows = run_batch(batch, jobs, desc='fault runs', scheduler=scheduler)
    for i, row in enumerate(rows):
        row['condition'] = conds[i // repeats].label
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / 'runs.csv', rows, ['condition', *RUN_COLUMNS])
    summary: list[dict[str, Any]] = []
    for c in conds:
        mine = [r for r in rows if r['condition'] == c.label]
        found = [r for r in mine if r['found']]
        summary.append({
            'condition': c.label, 'runs': len(mine), 'found': len(found),
            'success_rate': len(found) / len(mine),
            'mean_steps': round(statistics.mean(r['steps'] for r in found)) if found else None,
            'mean_distance_m': round(statistics.mean(r['total_distance_m'] for r in found))
            if found else None,
            'contacts': sum(int(r['contacts']) for r in mine)})
    name = Path(scenario).stem
    lines = [f'{name}, {robots} robots, seeds {seed}..{seed + repeats - 1}, robots killed at step '
             f'{kill_at_step}; steps and distance over the runs that found the miner', '',
             '| condition | found | success | mean steps | mean total distance (m) | contacts |',
             '|---|---:|---:|---:|---:|---:|']
    for s in summary:
        rate = float(s['success_rate'])
        lines.append(f"| {s['condition']} | {s['found']} / {s['runs']} | {100 * rate:.0f} % | "
                     f"{s['mean_steps'] or '-'} | {s['mean_distance_m'] or '-'} | "
                     f"{s['contacts']} |")
    (out / 'faults.md').write_text('\n'.join(lines) + '\n')
    _plot(summary, out / 'faults.png', lines[0])
    return summary


def _plot(summary: list[dict[str, Any]], path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    names = [s['condition'] for s in summary]
    bars = a.bar(names, [100 * s['success_rate'] for s in summary], color='tab:blue')
    a.bar_label(bars, labels=[f"{s['found']}/{s['runs']}" for s in summary], fontsize=8)
    a.set_ylabel('runs that found the miner (%)')
    a.set_ylim(0, 100)
    b.bar(names, [s['mean_steps'] or 0 for s in summary], color='tab:orange')
    b.set_ylabel('mean steps to find (found runs)')
    for ax in (a, b):
        ax.tick_params(axis='x', rotation=25)
        for label in ax.get_xticklabels():
            label.set_ha('right')
    fig.suptitle(title.replace('; ', '\n'), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
