"""``swarm suite``: every strategy on a fixed, versioned set of scenarios (the batch engine).

Suite ``v1`` has eight entries: the paper's map as shipped and three harder variants of it,
the open field with the swarm far away, and two mine layouts with signals that follow the
roadways (and one of them with the open-space signals that pass through pillars). Each entry
is a shipped scenario with changes to its YAML (and faults); the variants are written into
``DIR/scenarios/`` so that every run can be repeated from the files alone. Run r of an entry
uses seed ``seed + r``; the same seeds for every strategy.

Writes ``DIR/runs.csv`` (one row per run), ``DIR/suite.csv`` (columns scenario, strategy,
robots, runs, success_rate, median_steps, mean_generations, mean_total_distance_m, contacts),
``DIR/suite.md`` and ``DIR/suite.png``.
"""

from __future__ import annotations

import csv
import json
import statistics
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from swarm_sim.batch.batch import RUN_COLUMNS, Job, read_runs, run_batch, write_csv
from swarm_sim.errors import SimError
from swarm_sim.scenario.config import apply_changes
from swarm_sim.scenario.scenario import find_scenario
from swarm_sim.world.world import Faults

__all__ = ['SUITE', 'SUITE_COLUMNS', 'VERSION', 'Entry', 'run_suite', 'write_scenarios']

VERSION = 'v1'
SUITE_COLUMNS = ['scenario', 'strategy', 'robots', 'runs', 'success_rate', 'median_steps',
                 'mean_generations', 'mean_total_distance_m', 'contacts']


@dataclass(frozen=True)
class Entry:
    """One scenario of the suite: a shipped scenario, changes to its YAML, and faults."""

    name: str
    base: str
    changes: dict[str, Any] = field(default_factory=dict)  # dotted key -> value
    faults: Faults = field(default_factory=Faults)
    what: str = ''


SUITE: tuple[Entry, ...] = (
    Entry('fig10_mine', 'fig10_mine', what="the paper's map as shipped"),
    Entry('fig10_mine_wind_away', 'fig10_mine', {'signals.wind_direction': 0.905},
          what='the wind blowing away from the start: no gas reaches the entry'),
    Entry('fig10_mine_shadowing_4db', 'fig10_mine', {'signals.rf.shadowing_std': 4.0},
          what='4 dB RF shadowing'),
    Entry('fig10_mine_beacon_loss_30', 'fig10_mine', faults=Faults(beacon_loss=0.3),
          what='30 % beacon loss'),
    Entry('open_field_far', 'open_field', {'robots.start_region': [56.0, -2.0, 59.5, 2.0],
                                           'run.max_steps': 6000},
          what="the swarm starting 56-60 m downwind of the miner, at the field's edge"),
    Entry('mine_roadway', 'mine_roadway', what='room and pillar, roadway signals'),
    Entry('mine_panel', 'mine_panel', what='a second layout (longwall panel), roadway signals'),
    Entry('mine_roadway_open_signals', 'mine_roadway',
          {'signals.ventilation': None, 'signals.gas': None, 'signals.call': None,
           'signals.rf': None, 'signals.wind_direction': 3.0},
          what='room and pillar with the open-space signals (plume through pillars)'),
)


def write_scenarios(folder: Path, entries: Sequence[Entry] = SUITE) -> dict[str, Path]:
    """Each entry's scenario as a YAML file in ``folder`` (map files made absolute)."""
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for e in entries:
        base = find_scenario(e.base)
        data = apply_changes(yaml.safe_load(base.read_text()), e.changes)
        data['name'] = e.name
        m = data.get('map') or {}
        if 'file' in m and not Path(m['file']).is_absolute():
            m['file'] = str((base.parent / m['file']).resolve())
        path = folder / f'{e.name}.yaml'
        path.write_text(f'# swarm suite {VERSION}: {e.what}\n'
                        + yaml.safe_dump(data, sort_keys=False))
        out[e.name] = path
    return out


def run_suite(strategies: Sequence[str], repeats: int, robots: int, seed: int, jobs: int,
              out: Path, max_steps: int | None = None, resume: bool = False,
              scenarios: Sequence[str] | None = None, scheduler: str | None = None
              ) -> list[dict[str, Any]]:
    """Run every strategy on every entry; write the files; return suite.csv's rows.

    Each run's row is added to ``DIR/runs.csv`` as soon as it ends, so an interrupted suite
    keeps what it ran; with ``resume`` the runs already in ``DIR/runs.csv`` (same suite version,
    robots and step limit, recorded in ``DIR/suite.json``) are kept and only the others run.
    ``scenarios``: only these entries (default: all).
    """
    from swarm_sim.scenario.scenario import load_scenario

    names = [e.name for e in SUITE]
    unknown = [n for n in scenarios or () if n not in names]
    if unknown:
        msg = f'no suite scenario {unknown[0]!r} (suite {VERSION}: {", ".join(names)})'
        raise SimError(msg)
    entries = [e for e in SUITE if scenarios is None or e.name in scenarios]
    out.mkdir(parents=True, exist_ok=True)
    settings = {'version': VERSION, 'robots': robots, 'max_steps': max_steps}
    kept: dict[tuple[str, str, int], dict[str, Any]] = {}
    runs_csv, settings_file = out / 'runs.csv', out / 'suite.json'
    if resume and runs_csv.exists():
        before = json.loads(settings_file.read_text()) if settings_file.exists() else None
        if before != settings:
            msg = (f'{out} holds runs of other settings ({before}, now {settings}): '
                   'cannot resume them; use another --out')
            raise SimError(msg)
        kept = {(r['scenario'], r['strategy'], r['seed']): r for r in read_runs(runs_csv)}
    paths = write_scenarios(out / 'scenarios')
    for path in paths.values():
        load_scenario(path).with_overrides(robots=robots)  # every entry is valid: fail early
    keys = [(e.name, st, seed + r) for e in entries for st in strategies for r in range(repeats)]
    entry = {e.name: e for e in SUITE}
    todo = [k for k in keys if k not in kept]
    batch = [Job(str(paths[name]), st, robots, sd, entry[name].faults, max_steps)
             for name, st, sd in todo]
    settings_file.write_text(json.dumps(settings) + '\n')
    with runs_csv.open('w', newline='') as f:  # what is kept, then every run as it ends
        writer = csv.DictWriter(f, fieldnames=RUN_COLUMNS, extrasaction='ignore')
        writer.writeheader()
        writer.writerows(kept.values())
        f.flush()

        def add(i: int, row: dict[str, Any]) -> None:
            row['scenario'] = todo[i][0]
            writer.writerow(row)
            f.flush()

        fresh = run_batch(batch, jobs, desc='suite runs', on_result=add,
                          scheduler=scheduler)
    for key, row in zip(todo, fresh, strict=True):
        kept[key] = row
    rows = [kept[k] for k in keys]
    wanted = set(keys)  # runs of strategies not asked for this time stay in runs.csv
    write_csv(runs_csv, rows + [r for k, r in kept.items() if k not in wanted], RUN_COLUMNS)
    table: list[dict[str, Any]] = []
    for e in entries:
        for st in strategies:
            mine = [r for r in rows if r['scenario'] == e.name and r['strategy'] == st]
            found = [r for r in mine if r['found']]
            table.append({
                'scenario': e.name, 'strategy': st, 'robots': robots, 'runs': len(mine),
                'success_rate': round(len(found) / len(mine), 4),
                'median_steps': statistics.median(r['steps'] for r in found) if found else '',
                'mean_generations': round(statistics.mean(r['generations'] for r in found), 1)
                if found else '',
                'mean_total_distance_m': round(statistics.mean(
                    r['total_distance_m'] for r in found), 1) if found else '',
                'contacts': sum(int(r['contacts']) for r in mine)})
    write_csv(out / 'suite.csv', table, SUITE_COLUMNS)
    _markdown(table, out / 'suite.md', repeats, robots, seed)
    _plot(table, [e.name for e in entries], strategies, out / 'suite.png',
          f'swarm suite {VERSION}: {robots} robots, {repeats} runs per scenario and strategy '
          f'(seeds {seed}..{seed + repeats - 1})')
    return table


def _markdown(table: list[dict[str, Any]], path: Path, repeats: int, robots: int,
              seed: int) -> None:
    lines = [f'# swarm suite {VERSION}: {robots} robots, {repeats} runs each, seeds {seed}..'
             f'{seed + repeats - 1}', '',
             '| scenario | what | strategy | success | median steps | mean generations | '
             'mean total distance (m) | contacts |', '|---|---|---|---:|---:|---:|---:|---:|']
    what = {e.name: e.what for e in SUITE}
    for r in table:
        lines.append(f"| {r['scenario']} | {what[r['scenario']]} | {r['strategy']} | "
                     f"{100 * r['success_rate']:.0f} % | {r['median_steps'] or '-'} | "
                     f"{r['mean_generations'] or '-'} | {r['mean_total_distance_m'] or '-'} | "
                     f"{r['contacts']} |")
    path.write_text('\n'.join(lines) + '\n')


def _plot(table: list[dict[str, Any]], names: Sequence[str], strategies: Sequence[str],
          path: Path, title: str) -> None:
    import numpy as np

    from swarm_sim.analysis.plots import pyplot

    plt = pyplot()
    success = np.array([[next(r['success_rate'] for r in table
                              if r['scenario'] == n and r['strategy'] == st) for n in names]
                        for st in strategies])
    steps = np.array([[next((float(r['median_steps']) if r['median_steps'] != '' else np.nan)
                            for r in table if r['scenario'] == n and r['strategy'] == st)
                       for n in names] for st in strategies])
    fig, axes = plt.subplots(1, 2, figsize=(14, 1.2 + 0.55 * len(strategies) + 3))
    for ax, data, label, fmt, cmap in ((axes[0], 100 * success, 'runs that found (%)', '{:.0f}',
                                        'RdYlGn'),
                                       (axes[1], steps, 'median steps (found runs)', '{:.0f}',
                                        'viridis_r')):
        im = ax.imshow(data, aspect='auto', cmap=cmap)
        finite = data[np.isfinite(data)]
        middle = float(np.mean([finite.min(), finite.max()])) if finite.size else 0.0
        ax.set_xticks(range(len(names)), names, rotation=35, ha='right', fontsize=8)
        ax.set_yticks(range(len(strategies)), list(strategies), fontsize=8)
        for (i, j), v in np.ndenumerate(data):
            # White on the dark end of the median-steps scale, black elsewhere.
            dark = cmap == 'viridis_r' and np.isfinite(v) and v > middle
            ax.text(j, i, '-' if np.isnan(v) else fmt.format(v), ha='center', va='center',
                    fontsize=7, color='white' if dark else 'black')
        fig.colorbar(im, ax=ax, label=label, shrink=0.8)
        ax.set_title(label, fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
