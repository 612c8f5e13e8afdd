"""``swarm report``'s files: the pictures (``success.png``, ``efficiency.png``) of the rows
:func:`swarm_sim.analysis.report.compare` makes, and :func:`write_report`, which reads the
suite folders and writes the pictures, ``report.html`` and ``report.md``. matplotlib: no ROS.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from swarm_sim.analysis.report import (
    Row,
    compare,
    headline,
    markdown,
    names_of,
    read_folder,
    render_html,
)
from swarm_sim.errors import SimError

__all__ = ['plot_efficiency', 'plot_success', 'write_report']


def _colours(rows: Sequence[Row]) -> dict[str, Any]:
    """A colour per strategy label, in the order the labels first appear."""
    from swarm_sim.analysis.plots import pyplot

    cmap = pyplot().get_cmap('tab10' if len({r.label for r in rows}) <= 10 else 'tab20')
    labels = list(dict.fromkeys(r.label for r in rows))
    return {label: cmap(i % cmap.N) for i, label in enumerate(labels)}


def plot_success(rows: Sequence[Row], group: str, path: Path) -> None:
    """Horizontal bars: each strategy's success rate in ``group`` (%), its 95 % Wilson
    interval as an error bar, and ``found / runs`` beside it."""
    from swarm_sim.analysis.plots import pyplot

    plt = pyplot()
    mine = [r for r in rows if r.group == group]
    colours = _colours(rows)
    fig, ax = plt.subplots(figsize=(9, 1.2 + 0.45 * len(mine)))
    ys = list(range(len(mine)))[::-1]
    rate = [100 * r.rate for r in mine]
    err = [[100 * (r.rate - r.low) for r in mine], [100 * (r.high - r.rate) for r in mine]]
    ax.barh(ys, rate, color=[colours[r.label] for r in mine], height=0.6)
    ax.errorbar(rate, ys, xerr=err, fmt='none', ecolor='black', elinewidth=1.2, capsize=4)
    for y, r in zip(ys, mine, strict=True):
        ax.text(101, y, f'{r.successes} / {r.runs}', va='center', fontsize=8)
    ax.set_yticks(ys, [r.label for r in mine], fontsize=9)
    ax.set_xlim(0, 112)
    ax.set_xticks(range(0, 101, 20))
    ax.set_xlabel('runs that found (%), with the 95 % Wilson interval')
    ax.grid(axis='x', alpha=0.3)
    ax.set_title(f'success rate, group {group}', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_efficiency(rows: Sequence[Row], path: Path) -> None:
    """Horizontal bars, a block per group (top to bottom in the order of the rows): the median
    efficiency of each strategy that has one there, a whisker to its 90th percentile, a line at
    1 (T*, the best possible)."""
    from swarm_sim.analysis.plots import pyplot

    plt = pyplot()
    colours = _colours(rows)
    groups = list(dict.fromkeys(r.group for r in rows))
    placed: list[tuple[float, Row]] = []  # (y, row), y growing downwards
    ticks: list[float] = []
    y = 0.0
    for g in groups:
        mine = [r for r in rows if r.group == g and r.median_efficiency is not None]
        if not mine:
            continue
        placed += [(y + i, r) for i, r in enumerate(mine)]
        ticks.append(y + (len(mine) - 1) / 2)
        y += len(mine) + 0.8
    shown = [g for g in groups if any(r.group == g for _, r in placed)]
    fig, ax = plt.subplots(figsize=(12, 1.4 + max(1.5, 0.2 * len(placed) + 0.16 * len(shown))))
    seen: set[str] = set()
    for at, r in placed:
        first = r.label not in seen
        seen.add(r.label)
        med = r.median_efficiency or 0.0
        ax.barh(at, med, height=0.85, color=colours[r.label], label=r.label if first else None)
        if r.p90_efficiency is not None:
            ax.errorbar(med, at, xerr=[[0.0], [max(0.0, r.p90_efficiency - med)]], fmt='none',
                        ecolor='black', elinewidth=0.8, capsize=2.5)
    ax.errorbar([], [], xerr=[], fmt='none', ecolor='black', elinewidth=0.8, capsize=2.5,
                label='to the 90th percentile')
    ax.axvline(1.0, color='grey', linestyle='--', linewidth=1)
    ax.set_yticks(ticks, shown, fontsize=8)
    ax.set_ylim(y - 0.8 + 0.3 if placed else 1.0, -0.7)
    if len(placed) > 30:  # a tall picture: the scale at its top as well
        ax.tick_params(axis='x', labeltop=True, top=True)
    ax.set_xlim(left=0)
    ax.set_xlabel('median efficiency (steps / T*, a miss at the step limit; lower is better)')
    ax.grid(axis='x', alpha=0.3)
    ax.legend(fontsize=8, loc='upper left', bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_title('median efficiency per group', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(paths: Sequence[Path], out: Path) -> list[Path]:
    """Read the suite folders ``paths``, write report.html, report.md, success.png and
    efficiency.png into ``out`` (made if need be); return the files written."""
    resolved = [p.resolve() for p in paths]
    twice = [p for i, p in enumerate(paths) if resolved[i] in resolved[:i]]
    if twice:
        msg = f'the folder {twice[0]} is given twice'
        raise SimError(msg)
    folders = [read_folder(p, n) for p, n in zip(paths, names_of(paths), strict=True)]
    rows = compare(folders)
    success, efficiency = out / 'success.png', out / 'efficiency.png'
    page, md = out / 'report.html', out / 'report.md'
    try:
        out.mkdir(parents=True, exist_ok=True)
        plot_success(rows, headline(rows), success)
        plot_efficiency(rows, efficiency)
        pictures = {p.name: p.read_bytes() for p in (success, efficiency)}
        page.write_text(render_html(folders, rows, pictures))
        md.write_text(markdown(folders, rows))
    except OSError as err:
        msg = f'cannot write the report into {out}: {err.strerror or err}'
        raise SimError(msg) from None
    return [page, md, success, efficiency]
