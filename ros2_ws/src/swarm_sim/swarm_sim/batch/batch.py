"""``swarm batch``: many headless runs (the batch engine), in parallel, with their statistics.

Run r of a configuration uses seed ``seed + r``; every (strategy, robots, seed) run is
independent and deterministic, so ``--jobs 1`` and ``--jobs J`` write the same runs.csv. The
runs of one configuration step a few at a time in one world that keeps them apart
(:func:`swarm_sim.batch.engine.simulate_runs`), each the run it is alone.
"""

from __future__ import annotations

import argparse
import csv
import math
import multiprocessing
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from swarm_pso_apf.strategy import StrategyError

from swarm_sim.batch.engine import simulate_runs
from swarm_sim.errors import SimError
from swarm_sim.progress import progress
from swarm_sim.scenario.scenario import Scenario, apply_strategy, load_scenario
from swarm_sim.world.outcome import Faults, RunResult

__all__ = ['FAILURE', 'RUN_COLUMNS', 'SUMMARY_COLUMNS', 'Job', 'add_scheduler', 'efficiency_stats',
           'job_scenario', 'plot_fig14', 'read_runs', 'result_row', 'run_batch', 'summarise',
           'table', 'write_csv']

#: runs.csv: one row per run, the fields of :class:`RunResult` (robots_lost as "1 3").
RUN_COLUMNS = [f.name for f in fields(RunResult)]
SUMMARY_COLUMNS = ['strategy', 'robots', 'runs', 'success_rate', 'mean_steps', 'median_steps',
                   'median_efficiency', 'p90_efficiency', 'mean_generations',
                   'mean_total_distance_m']


@dataclass(frozen=True)
class Job:
    """One run of the batch."""

    scenario: str
    strategy: str
    robots: int
    seed: int
    faults: Faults = field(default_factory=Faults)
    max_steps: int | None = None
    world: str = 'nominal'  # or 'mismatch' (swarm_sim.scenario.mismatch)


def add_scheduler(p: argparse.ArgumentParser) -> None:
    """``--scheduler ADDRESS``: run on a Dask distributed cluster instead of local processes."""
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='run on the Dask cluster of this scheduler (tcp://host:8786) instead of '
                        '--jobs local processes; the same results (docs/cluster.md)')


def job_scenario(job: Job) -> Scenario:
    """The scenario a job runs: the file with its robot count, seed, step limit and strategy."""
    s = load_scenario(job.scenario).with_overrides(robots=job.robots, seed=job.seed,
                                                   max_steps=job.max_steps, world=job.world)
    return apply_strategy(s, job.strategy)


def result_row(r: RunResult) -> dict[str, Any]:
    """A run's outcome as a runs.csv row."""
    row = r.as_dict()
    row['robots_lost'] = ' '.join(str(i) for i in r.robots_lost)
    return row


#: The most runs of one configuration stepped together in one world
#: (:func:`swarm_sim.batch.engine.simulate_runs`: the per-step overhead once per group).
GROUP = 8


def _groups(jobs: Sequence[Job], workers: int) -> list[list[int]]:
    """The jobs (their indices) in groups that step together: the runs of one configuration
    (scenario, strategy, robots, faults, step limit), at most :data:`GROUP` a group and small
    enough that every worker gets at least two groups. A run in a world not as believed has
    a truth of its own: it steps alone."""
    by_config: dict[tuple[Any, ...], list[int]] = {}
    for i, job in enumerate(jobs):
        key = (job.scenario, job.strategy, job.robots, job.faults, job.max_steps, job.world,
               i if job.world == 'mismatch' else -1)
        by_config.setdefault(key, []).append(i)
    out = []
    for indices in by_config.values():
        size = max(1, min(GROUP, math.ceil(len(indices) / (2 * max(1, workers)))))
        out += [indices[k:k + size] for k in range(0, len(indices), size)]
    return out


#: The key of a row that is no run's outcome but why its run failed (a plug-in strategy).
FAILURE = 'failure'


def _run_group(group: list[Job]) -> list[dict[str, Any]]:
    """The rows of runs stepped together, each the row of its run alone; when a plug-in
    strategy fails, one row per run saying so (``FAILURE``: scenario, strategy, seeds and the
    strategy's line), the runs of the group having stepped together."""
    scenarios = [job_scenario(job) for job in group]
    seeds = [job.seed for job in group]
    try:
        results = simulate_runs(scenarios, seeds, group[0].faults)
    except StrategyError as err:
        where = (f'{Path(group[0].scenario).stem}, strategy {group[0].strategy}, '
                 f'seed{"s" if len(seeds) > 1 else ""} {" ".join(map(str, seeds))}')
        return [{FAILURE: f'{where}: {err}'} for _ in group]
    return [result_row(r) for r in results]


def _one_thread() -> None:
    """A worker of a parallel batch runs its kernels on one thread: the runs side by side
    are the parallelism (:mod:`swarm_pso_apf.compiled`)."""
    import numba

    numba.set_num_threads(1)


def _indexed(item: tuple[list[int], list[Job]]) -> tuple[list[int], list[dict[str, Any]]]:
    return item[0], _run_group(item[1])


def _indexed_one_thread(item: tuple[list[int], list[Job]]
                        ) -> tuple[list[int], list[dict[str, Any]]]:
    """:func:`_indexed` on a Dask worker: its kernels on one thread (the worker's task threads
    side by side are the parallelism)."""
    _one_thread()
    return _indexed(item)


def run_batch(jobs: Sequence[Job], workers: int = 1, desc: str = 'runs',
              on_result: Callable[[int, dict[str, Any]], None] | None = None,
              scheduler: str | None = None, failures: list[str] | None = None
              ) -> list[dict[str, Any]]:
    """Every job's result, in the order of ``jobs``; ``on_result(index, row)`` is called as
    each run ends (in the order they end), e.g. to keep what is done when interrupted.

    A run whose plug-in strategy failed stops the batch with one line naming its scenario,
    strategy and seed (a :class:`SimError`); with a ``failures`` list, its line is added there
    instead (one a run), the batch goes on, and the run is left out of the results and of
    ``on_result``.

    Runs of one configuration step together, a few at a time (:func:`_groups`): each run's
    row is the one it has alone, whatever the grouping and the number of workers. With
    ``scheduler`` (a Dask distributed scheduler's address, ``tcp://host:8786``) the groups run
    on that cluster's workers instead of ``workers`` local processes: the same rows.
    """
    results: list[dict[str, Any] | None] = [None] * len(jobs)
    with progress(total=len(jobs), desc=desc, unit='run') as bar:
        def done(indices: list[int], rows: list[dict[str, Any]]) -> None:
            for i, row in zip(indices, rows, strict=True):
                if FAILURE in row:
                    if failures is None:
                        raise SimError(row[FAILURE])
                    failures.append(row[FAILURE])  # one line a run (a group's are alike)
                    continue
                results[i] = row
                if on_result is not None:
                    on_result(i, row)
            bar.update(len(rows))

        if scheduler is not None:
            _run_on_cluster(jobs, scheduler, done)
        elif workers <= 1:
            for item in [(g, [jobs[i] for i in g]) for g in _groups(jobs, workers)]:
                done(*_indexed(item))
        else:
            groups = [(g, [jobs[i] for i in g]) for g in _groups(jobs, workers)]
            ctx = multiprocessing.get_context('spawn')
            with ctx.Pool(workers, initializer=_one_thread) as pool:
                for indices, rows in pool.imap_unordered(_indexed, groups):
                    done(indices, rows)
    return [r for r in results if r is not None]


def _run_on_cluster(jobs: Sequence[Job], scheduler: str,
                    done: Callable[[list[int], list[dict[str, Any]]], None]) -> None:
    """The groups of ``jobs`` as tasks of the Dask cluster at ``scheduler``, ``done`` called
    as each ends. Scenario files are read by the workers: shipped names work on any worker
    with the project set up, a path must exist there too (a shared folder)."""
    try:
        import distributed
    except ImportError:  # pragma: no cover - it is in requirements.lock
        msg = '--scheduler needs dask distributed (pip install "dask[distributed]")'
        raise SimError(msg) from None
    dask: Any = distributed  # untyped
    try:
        client = dask.Client(scheduler, timeout='10s', set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        msg = f'--scheduler: cannot reach a Dask scheduler at {scheduler} ({err})'
        raise SimError(msg) from None
    try:
        threads = sum(client.nthreads().values())
        if threads < 1:
            msg = f'--scheduler: the cluster at {scheduler} has no workers'
            raise SimError(msg)
        groups = [(g, [jobs[i] for i in g]) for g in _groups(jobs, threads)]
        futures = [client.submit(_indexed_one_thread, item, pure=False) for item in groups]
        try:
            with client.as_current():
                for future in dask.as_completed(futures):
                    done(*future.result())
        except BaseException:
            client.cancel(futures)
            raise
    finally:
        client.close()


def read_runs(path: Path) -> list[dict[str, Any]]:
    """The rows of a runs.csv with the types of :class:`RunResult` (robots_lost as text)."""
    kinds = {f.name: f.type for f in fields(RunResult)}
    out = []
    with path.open(newline='') as f:
        for raw in csv.DictReader(f):
            row: dict[str, Any] = dict(raw)
            for name, kind in kinds.items():
                text = raw.get(name)
                if text is None or name == 'robots_lost':
                    continue
                if kind in ('bool', bool):
                    row[name] = text == 'True'
                elif kind in ('int', int):
                    row[name] = int(text)
                elif kind in ('float', float):
                    row[name] = float(text)
            out.append(row)
    return out


def efficiency_stats(rows: Sequence[dict[str, Any]]) -> dict[str, float | str]:
    """``median_efficiency`` and ``p90_efficiency`` of runs (steps / T*, a miss counted at
    the step limit; the 90th percentile interpolated between the runs on either side of it),
    over every run whose T* exists ('' when none has)."""
    import numpy as np

    ratios = [float(r['efficiency']) for r in rows if float(r.get('efficiency', -1)) >= 0]
    if not ratios:
        return {'median_efficiency': '', 'p90_efficiency': ''}
    return {'median_efficiency': round(float(np.median(ratios)), 2),
            'p90_efficiency': round(float(np.percentile(ratios, 90)), 2)}


def summarise(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One summary row per (strategy, robots): success rate, steps, distance of found runs."""
    groups: dict[tuple[str, int], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r['strategy'], int(r['robots'])), []).append(r)
    out = []
    for (strategy, robots), rs in groups.items():
        found = [r for r in rs if r['found'] in (True, 'True')]
        steps = [int(r['steps']) for r in found]
        dist = [float(r['total_distance_m']) for r in found]
        gens = [float(r['generations']) for r in found]
        out.append({
            'strategy': strategy, 'robots': robots, 'runs': len(rs),
            'success_rate': round(len(found) / len(rs), 4),
            'mean_steps': round(statistics.mean(steps), 1) if steps else '',
            'median_steps': round(statistics.median(steps), 1) if steps else '',
            **efficiency_stats(rs),
            'mean_generations': round(statistics.mean(gens), 1) if gens else '',
            'mean_total_distance_m': round(statistics.mean(dist), 1) if dist else '',
        })
    return out


def table(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> str:
    """Rows as an aligned text table with a header (numbers right-aligned; a value that does
    not exist, such as the mean steps of a configuration that never found, is '-')."""
    cells = [[str(c) for c in columns]]
    cells += [['-' if r.get(c) is None else str(r.get(c)) for c in columns] for r in rows]
    width = [max(len(row[i]) for row in cells) for i in range(len(columns))]

    def numeric(text: str) -> bool:
        if text == '-':
            return True
        try:
            float(text)
        except ValueError:
            return False
        return True

    lines = []
    for k, row in enumerate(cells):
        parts = [v.rjust(w) if k and numeric(v) else v.ljust(w)
                 for v, w in zip(row, width, strict=True)]
        lines.append('  '.join(parts).rstrip())
    lines.insert(1, '  '.join('-' * w for w in width))
    return '\n'.join(lines)


def write_csv(path: Path, rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> None:
    """Rows as CSV with the given columns (extra keys left out)."""
    with path.open('w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=list(columns), extrasaction='ignore')
        writer.writeheader()
        writer.writerows(rows)


def plot_fig14(summary: Sequence[dict[str, Any]], path: Path, title: str,
               paper: dict[int, tuple[float, float]] | None = None) -> None:
    """Time and total distance against swarm size, one line per strategy (Fig. 14). Time is
    in control steps; beside the paper's numbers (``paper``: its Table 4), whose time is in
    iterative generations, in generations (PSO iterations per robot), the comparable unit."""
    from swarm_sim.analysis.plots import pyplot

    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    time_key = 'mean_generations' if paper else 'mean_steps'
    for strategy in sorted({r['strategy'] for r in summary}):
        rows = sorted((r for r in summary if r['strategy'] == strategy and r['mean_steps'] != ''),
                      key=lambda r: r['robots'])
        n = [r['robots'] for r in rows]
        a1.plot(n, [r[time_key] for r in rows], 'o-', label=strategy)
        a2.plot(n, [r['mean_total_distance_m'] for r in rows], 'o-', label=strategy)
    if paper:
        n = sorted(paper)
        a1.plot(n, [paper[k][0] for k in n], 's--', color='grey', label='paper (Table 4)')
        a2.plot(n, [paper[k][1] for k in n], 's--', color='grey', label='paper (Table 4)')
    a1.set_xlabel('swarm size N')
    a1.set_ylabel('mean generations to find (found runs)' if paper
                  else 'mean steps to find (found runs)')
    a2.set_xlabel('swarm size N')
    a2.set_ylabel('mean total distance (m, found runs)')
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
