"""``swarm report``: the results of one or more ``swarm suite`` folders side by side.

Each folder is read from its ``suite.csv`` (one row per group and strategy; a group is a v1
scenario, a family of generated layouts, a family with one kind of signals, or ``all``) and,
when it is there, its ``runs.csv`` (one row per run). For every group and every (folder,
strategy) the report gives the runs, the runs that found the miner, the success rate with its
95 % Wilson score interval (:func:`wilson`), the median and 90th-percentile efficiency (steps /
T*, a miss counted at the step limit, as ``swarm suite`` computed them) and the median steps of
the runs that found.

The runs that found are counted from ``runs.csv`` when it holds exactly the group's runs (the
same number as suite.csv says); otherwise (no runs.csv, or one that also keeps runs of other
settings) they are ``round(success_rate * runs)``. A runs.csv whose count disagrees with its
suite.csv's success rate is an error: the folder is not one suite's output.

When a strategy appears in more than one folder, its rows are labelled with the folder's name
(``robust-fusion-v2 [relay]``), so that two people's results of the same strategy sit side by
side. Writes ``report.html`` (self-contained: inline CSS, the tables, the pictures as base64
PNG), ``report.md`` (the same tables in markdown) and the pictures, ``success.png`` (success
rate with its interval per strategy, in group ``all``) and ``efficiency.png`` (median
efficiency per group): :mod:`swarm_sim.analysis.report_files`. Pure Python: no ROS.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from swarm_sim.errors import SimError

__all__ = ['Z95', 'Folder', 'Row', 'compare', 'headline', 'markdown', 'names_of',
           'read_folder', 'render_html', 'wilson']

#: The two-sided 95 % quantile of the standard normal distribution.
Z95 = 1.959964

#: The columns of suite.csv that the report reads.
NEEDED = ('scenario', 'strategy', 'robots', 'runs', 'success_rate', 'median_steps',
          'median_efficiency', 'p90_efficiency')
#: The columns of runs.csv that the report reads.
RUN_NEEDED = ('scenario', 'strategy', 'found')


def wilson(successes: int, runs: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a success rate: ``successes`` of ``runs`` at quantile ``z``.

    With p = successes / runs and n = runs, the centre is (p + z²/2n) / (1 + z²/n) and the
    half-width z·sqrt(p(1 - p)/n + z²/4n²) / (1 + z²/n); the bounds are clipped to [0, 1] (and
    are 0 and 1 exactly at 0 and n of n).
    Unlike p ± z·sqrt(p(1 - p)/n) it stays inside [0, 1] and is not empty at 0 or n of n.
    """
    if runs <= 0 or not 0 <= successes <= runs:
        msg = f'a success rate needs 0 <= successes <= runs > 0, got {successes} of {runs}'
        raise SimError(msg)
    n = float(runs)
    p = successes / n
    zz = z * z
    scale = 1.0 + zz / n
    centre = (p + zz / (2.0 * n)) / scale
    half = z * math.sqrt(p * (1.0 - p) / n + zz / (4.0 * n * n)) / scale
    # At 0 (n) of n the lower (upper) bound is exactly 0 (1): not a rounding error away from it.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == runs else min(1.0, centre + half)
    return low, high


@dataclass(frozen=True)
class Folder:
    """One suite folder as read: its label, the rows of its suite.csv, its runs.csv (if any)
    and its suite.json settings (if any)."""

    path: Path
    name: str
    rows: tuple[dict[str, str], ...]
    runs: tuple[dict[str, str], ...] | None
    settings: dict[str, Any]


@dataclass(frozen=True)
class Row:
    """One line of the comparison: a group, one folder's strategy, and its numbers."""

    group: str
    folder: str
    strategy: str
    label: str
    robots: str
    runs: int
    successes: int
    low: float
    high: float
    median_efficiency: float | None
    p90_efficiency: float | None
    median_steps: float | None
    counted: bool  # the successes counted from runs.csv (else from suite.csv's rate)

    @property
    def rate(self) -> float:
        """The share of the runs that found."""
        return self.successes / self.runs


def _read_csv(path: Path, needed: Sequence[str]) -> list[dict[str, str]]:
    """The rows of a CSV file with (at least) the columns ``needed``; a SimError if it is not
    one."""
    try:
        with path.open(newline='') as f:
            reader = csv.DictReader(f)
            header = reader.fieldnames or []
            rows = [dict(r) for r in reader]
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        msg = f'cannot read {path}: {err}'
        raise SimError(msg) from None
    missing = [c for c in needed if c not in header]
    if missing:
        msg = f'{path} is not a swarm suite table: no column {", ".join(missing)}'
        raise SimError(msg)
    for i, r in enumerate(rows, start=2):
        if None in r or any(r.get(c) is None for c in needed):
            msg = f'{path}, line {i}: expected {len(header)} cells'
            raise SimError(msg)
    return rows


def read_folder(path: Path, name: str | None = None) -> Folder:
    """A suite folder: its suite.csv (required), runs.csv and suite.json (if there)."""
    if not path.exists():
        msg = f'no such folder: {path}'
        raise SimError(msg)
    if not path.is_dir():
        msg = f'{path} is not a folder (expected a swarm suite output folder)'
        raise SimError(msg)
    suite = path / 'suite.csv'
    if not suite.is_file():
        msg = f'{path} holds no suite.csv (is it a swarm suite output folder?)'
        raise SimError(msg)
    rows = _read_csv(suite, NEEDED)
    if not rows:
        msg = f'{suite} has no rows'
        raise SimError(msg)
    runs_csv = path / 'runs.csv'
    runs = tuple(_read_csv(runs_csv, RUN_NEEDED)) if runs_csv.is_file() else None
    settings: dict[str, Any] = {}
    try:
        loaded = json.loads((path / 'suite.json').read_text())
        settings = loaded if isinstance(loaded, dict) else {}
    except (OSError, ValueError):
        pass  # optional: the settings are only shown
    return Folder(path, name or path.resolve().name, tuple(rows), runs, settings)


def _number(cell: str, what: str, where: str) -> float | None:
    """A cell as a finite number, None when empty; a SimError for anything else."""
    if cell.strip() == '':
        return None
    try:
        value = float(cell)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        msg = f'{where}: {what} {cell!r} is not a number'
        raise SimError(msg)
    return value


def _members(group: str, groups: Sequence[str], scenarios: set[str]) -> set[str]:
    """The runs.csv scenarios that count in ``group`` (as ``swarm suite`` groups them): the
    scenario of that name; for a family (``room-and-pillar``, ``room-and-pillar (roadway)``)
    its generated layouts (``room_and_pillar_<seed>_<signals>``); for ``all`` every scenario
    of the other groups."""
    if group == 'all' and 'all' not in scenarios:
        return set().union(*(_members(g, groups, scenarios) for g in groups if g != 'all'))
    if group in scenarios:
        return {group}
    m = re.fullmatch(r'(.+?)(?: \((\w+)\))?', group)
    if m is None:
        return set()
    family, signals = m[1].replace('-', '_'), m[2]
    pattern = re.compile(rf'{re.escape(family)}_\d+_(\w+)')
    out: set[str] = set()
    for s in scenarios:
        made = pattern.fullmatch(s)
        if made and (signals is None or made[1] == signals):
            out.add(s)
    return out


def _counts(folder: Folder) -> dict[tuple[str, str], tuple[int, int]]:
    """(group, strategy) -> (runs, runs that found), counted from the folder's runs.csv."""
    if folder.runs is None:
        return {}
    found: dict[tuple[str, str], list[bool]] = {}
    for i, r in enumerate(folder.runs, start=2):
        if r['found'] not in ('True', 'False'):
            msg = (f'{folder.path / "runs.csv"}, line {i}: found {r["found"]!r} is neither '
                   'True nor False')
            raise SimError(msg)
        found.setdefault((r['scenario'], r['strategy']), []).append(r['found'] == 'True')
    scenarios = {s for s, _ in found}
    groups = list(dict.fromkeys(r['scenario'] for r in folder.rows))
    out: dict[tuple[str, str], tuple[int, int]] = {}
    for g in groups:
        members = _members(g, groups, scenarios)
        for st in {st for _, st in found}:
            mine = [f for s in members for f in found.get((s, st), [])]
            out[g, st] = (len(mine), sum(mine))
    return out


def _rows_of(folder: Folder) -> list[Row]:
    """The comparison rows of one folder (labels still the bare strategies)."""
    counts = _counts(folder)
    out: list[Row] = []
    seen: set[tuple[str, str]] = set()
    for i, r in enumerate(folder.rows, start=2):
        where = f'{folder.path / "suite.csv"}, line {i}'
        group, strategy = r['scenario'], r['strategy']
        if (group, strategy) in seen:
            msg = f'{where}: a second row for group {group!r} and strategy {strategy!r}'
            raise SimError(msg)
        seen.add((group, strategy))
        runs_f = _number(r['runs'], 'runs', where)
        if runs_f is None or runs_f < 1 or runs_f != int(runs_f):
            msg = f'{where}: runs {r["runs"]!r} is not a positive whole number'
            raise SimError(msg)
        runs = int(runs_f)
        rate = _number(r['success_rate'], 'success_rate', where)
        if rate is None or not 0.0 <= rate <= 1.0:
            msg = f'{where}: success_rate {r["success_rate"]!r} is not a number in [0, 1]'
            raise SimError(msg)
        successes, counted = round(rate * runs), False
        n, k = counts.get((group, strategy), (0, 0))
        if n == runs:
            if abs(k / n - rate) > 1e-4:
                msg = (f'{folder.path}: runs.csv has {k} of {n} runs found in group {group!r} '
                       f'for {strategy}, but suite.csv a success rate of {r["success_rate"]}')
                raise SimError(msg)
            successes, counted = k, True
        low, high = wilson(successes, runs)
        out.append(Row(group, folder.name, strategy, strategy, r['robots'], runs, successes,
                       low, high, _number(r['median_efficiency'], 'median_efficiency', where),
                       _number(r['p90_efficiency'], 'p90_efficiency', where),
                       _number(r['median_steps'], 'median_steps', where), counted))
    return out


def names_of(paths: Sequence[Path]) -> list[str]:
    """A label per folder: its name, or (when two share it) the path as given."""
    names = [p.resolve().name or str(p) for p in paths]
    return [str(p) if names.count(n) > 1 else n for p, n in zip(paths, names, strict=True)]


def compare(folders: Sequence[Folder]) -> list[Row]:
    """Every folder's rows, by group (in the order the groups first appear, ``all`` last)
    then folder; a strategy that more than one folder holds is labelled ``strategy [folder]``."""
    per_folder = [_rows_of(f) for f in folders]
    holders: dict[str, set[str]] = {}
    for f, rows in zip(folders, per_folder, strict=True):
        for r in rows:
            holders.setdefault(r.strategy, set()).add(f.name)
    groups = list(dict.fromkeys(r.group for rows in per_folder for r in rows))
    groups.sort(key=lambda g: g == 'all')  # stable: the others keep their order
    out = []
    for g in groups:
        for rows in per_folder:
            for r in rows:
                if r.group == g:
                    label = f'{r.strategy} [{r.folder}]' if len(holders[r.strategy]) > 1 \
                        else r.strategy
                    out.append(replace(r, label=label))
    return out


# The tables: (heading, cell) per column, the same in HTML and markdown.

def _fmt(value: float | None, digits: int) -> str:
    return '-' if value is None else f'{value:.{digits}f}'


def _steps(value: float | None) -> str:
    if value is None:
        return '-'
    return str(int(value)) if value == int(value) else f'{value:.1f}'


COLUMNS: tuple[tuple[str, Any], ...] = (
    ('group', lambda r: r.group),
    ('strategy', lambda r: r.label),
    ('folder', lambda r: r.folder),
    ('robots', lambda r: r.robots),
    ('runs', lambda r: str(r.runs)),
    ('found', lambda r: str(r.successes)),
    ('success rate', lambda r: f'{r.rate:.4f}'),
    ('95 % CI low', lambda r: f'{r.low:.4f}'),
    ('95 % CI high', lambda r: f'{r.high:.4f}'),
    ('median efficiency', lambda r: _fmt(r.median_efficiency, 2)),
    ('p90 efficiency', lambda r: _fmt(r.p90_efficiency, 2)),
    ('median steps', lambda r: _steps(r.median_steps)),
    ('found counted from', lambda r: 'runs.csv' if r.counted else 'suite.csv'),
)


def headline(rows: Sequence[Row]) -> str:
    """The group of the success picture and table: ``all``, else the first group."""
    groups = [r.group for r in rows]
    return 'all' if 'all' in groups else groups[0]


def _folder_table(folders: Sequence[Folder]) -> tuple[list[str], list[list[str]]]:
    head = ['folder', 'path', 'split', 'signals', 'world', 'robots', 'step limit', 'groups',
            'strategies', 'runs.csv']
    body = []
    for f in folders:
        s = f.settings
        body.append([f.name, str(f.path), str(s.get('split', '-')),
                     str(s.get('signals', 'steady')), str(s.get('world', 'nominal')),
                     str(s.get('robots', '-')),
                     str(s.get('max_steps') or "each scenario's"),
                     str(len({r['scenario'] for r in f.rows})),
                     ', '.join(dict.fromkeys(r['strategy'] for r in f.rows)),
                     f'{len(f.runs)} runs' if f.runs is not None else 'none'])
    return head, body


_METHOD = ('Success rate: runs that found the miner / runs, with its 95 % Wilson score '
           'interval (z = 1.959964: centre (p + z²/2n) / (1 + z²/n), half-width '
           'z·sqrt(p(1 − p)/n + z²/4n²) / (1 + z²/n)). Efficiency: steps / T* (the shortest '
           'path of the nearest robot at full speed), a miss counted at the step limit; '
           '1 is the best possible, lower is better. Median steps: of the runs that found.')


def markdown(folders: Sequence[Folder], rows: Sequence[Row]) -> str:
    """report.md: the folders, the success table of the headline group, every row."""
    def table(head: Sequence[str], body: Sequence[Sequence[str]], right: range) -> list[str]:
        def cell(text: str) -> str:
            return text.replace('|', '\\|')
        return [f'| {" | ".join(head)} |',
                '|' + '|'.join('---:' if i in right else '---' for i in range(len(head))) + '|',
                *(f'| {" | ".join(cell(c) for c in line)} |' for line in body)]

    head = headline(rows)
    success = [r for r in rows if r.group == head]
    lines = ['# swarm report', '', _METHOD, '', '## Folders', '',
             *table(*_folder_table(folders), right=range(3, 6)), '',
             f'## Success in group {head}', '', '![success rate](success.png)', '',
             *table([c for c, _ in COLUMNS[1:9]],
                    [[f(r) for _, f in COLUMNS[1:9]] for r in success], right=range(2, 8)), '',
             '## Every group', '', '![median efficiency](efficiency.png)', '',
             *table([c for c, _ in COLUMNS], [[f(r) for _, f in COLUMNS] for r in rows],
                    right=range(3, 12))]
    return '\n'.join(lines) + '\n'


_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em; color: #222; max-width: 80em; }
h1, h2 { font-weight: 600; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; }
th { background: #f0f0f0; text-align: left; }
td.n { text-align: right; font-variant-numeric: tabular-nums; }
tr.first td { border-top: 2px solid #888; }
img { max-width: 100%; border: 1px solid #ddd; }
p.method { max-width: 60em; }
"""


def _html_table(ident: str, head: Sequence[str], body: Sequence[Sequence[str]], numeric: range,
                firsts: Sequence[bool] | None = None) -> str:
    """A ``<table id=ident>``: one ``<th>`` per heading, one ``<tr>`` per row; the cells of
    the columns ``numeric`` right-aligned; a rule above each row whose ``firsts`` is true."""
    esc = html.escape
    out = [f'<table id="{esc(ident)}">',
           '<thead><tr>' + ''.join(f'<th>{esc(h)}</th>' for h in head) + '</tr></thead>',
           '<tbody>']
    for i, line in enumerate(body):
        cls = ' class="first"' if firsts and firsts[i] and i else ''
        cells = ''.join(f'<td class="n">{esc(c)}</td>' if j in numeric else f'<td>{esc(c)}</td>'
                        for j, c in enumerate(line))
        out.append(f'<tr{cls}>{cells}</tr>')
    out.append('</tbody></table>')
    return '\n'.join(out)


def render_html(folders: Sequence[Folder], rows: Sequence[Row],
                pictures: dict[str, bytes]) -> str:
    """report.html: the tables of :func:`markdown` and the pictures (PNG bytes by name),
    embedded, with inline CSS: one file that needs nothing else."""
    esc = html.escape
    head = headline(rows)
    success = [r for r in rows if r.group == head]

    def image(name: str, alt: str) -> str:
        if name not in pictures:
            return ''
        data = base64.b64encode(pictures[name]).decode('ascii')
        return f'<p><img alt="{esc(alt)}" src="data:image/png;base64,{data}"></p>'

    firsts = [i == 0 or rows[i - 1].group != r.group for i, r in enumerate(rows)]
    parts = [
        '<!DOCTYPE html>', '<html lang="en">', '<head>', '<meta charset="utf-8">',
        '<title>swarm report</title>', f'<style>{_CSS}</style>', '</head>', '<body>',
        '<h1>swarm report</h1>', f'<p class="method">{esc(_METHOD)}</p>',
        '<h2>Folders</h2>', _html_table('folders', *_folder_table(folders), numeric=range(3, 6)),
        f'<h2>Success in group {esc(head)}</h2>',
        image('success.png', f'success rate with its 95 % interval, group {head}'),
        _html_table('success', [c for c, _ in COLUMNS[1:9]],
                    [[f(r) for _, f in COLUMNS[1:9]] for r in success], numeric=range(2, 8)),
        '<h2>Every group</h2>', image('efficiency.png', 'median efficiency per group'),
        _html_table('groups', [c for c, _ in COLUMNS], [[f(r) for _, f in COLUMNS] for r in rows],
                    numeric=range(3, 12), firsts=firsts),
        '</body>', '</html>']
    return '\n'.join(p for p in parts if p) + '\n'
