"""`swarm report`: two hand-written suite folders compared, the numbers of report.html checked
against the suite.csv they came from, the Wilson interval against a hand-computed one, and bad
input as one line and exit 2."""

from __future__ import annotations

import base64
import csv
import math
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest
from swarm_sim.analysis.report import wilson
from swarm_sim.cli import main

# Folder "alice": a v1 scenario and three generated layouts, two strategies, with runs.csv.
# Who found, per (scenario, strategy), one letter per seed (T found, F missed):
ALICE_RUNS = {
    ('fig10_mine', 'robust-fusion-v2'): 'TTTF',
    ('fig10_mine', 'random-walk'): 'TFFF',
    ('room_and_pillar_1001_roadway', 'robust-fusion-v2'): 'TT',
    ('room_and_pillar_1001_roadway', 'random-walk'): 'FF',
    ('room_and_pillar_1002_roadway', 'robust-fusion-v2'): 'TT',
    ('room_and_pillar_1002_roadway', 'random-walk'): 'TF',
    ('room_and_pillar_1001_open', 'robust-fusion-v2'): 'TF',
    ('room_and_pillar_1001_open', 'random-walk'): 'FF',
}
# Its suite.csv, as `swarm suite` would group those runs (robust-fusion-v2 in `all`: 8 of 10).
ALICE_SUITE = """\
scenario,strategy,robots,runs,success_rate,median_steps,median_efficiency,p90_efficiency,\
mean_generations,mean_total_distance_m,contacts
fig10_mine,robust-fusion-v2,5,4,0.75,640,2.81,3.5,20.1,300.2,0
fig10_mine,random-walk,5,4,0.25,2900,12.4,13.1,50.0,900.0,1
room-and-pillar,robust-fusion-v2,5,6,0.8333,2100.5,2.4,3.67,30.0,800.0,0
room-and-pillar,random-walk,5,6,0.1667,4000,4.6,7.5,70.0,1500.0,2
room-and-pillar (roadway),robust-fusion-v2,5,4,1.0,2000,2.2,2.9,29.0,790.0,0
room-and-pillar (roadway),random-walk,5,4,0.25,4000,4.6,7.5,70.0,1500.0,2
room-and-pillar (open),robust-fusion-v2,5,2,0.5,2500,3.1,3.9,31.0,810.0,0
room-and-pillar (open),random-walk,5,2,0.0,,,,,,0
all,robust-fusion-v2,5,10,0.8,1800,2.55,3.61,26.0,600.0,0
all,random-walk,5,10,0.2,3450,6.26,12.9,60.0,1200.0,3
"""
# Folder "bob": two v1 scenarios, robust-fusion-v2 (as alice) and gas-only-pso; no runs.csv,
# so the runs that found are round(success_rate * runs).
BOB_SUITE = """\
scenario,strategy,robots,runs,success_rate,median_steps,median_efficiency,p90_efficiency,\
mean_generations,mean_total_distance_m,contacts
fig10_mine,robust-fusion-v2,5,3,0.6667,700,3.0,3.4,20.0,310.0,0
fig10_mine,gas-only-pso,5,3,1.0,923,3.94,4.33,25.0,400.0,0
mine_panel,robust-fusion-v2,5,3,0.3333,1548,6.1,6.29,33.0,700.0,0
mine_panel,gas-only-pso,5,3,0.0,,6.29,6.31,,,0
all,robust-fusion-v2,5,6,0.5,1000,4.5,6.2,25.0,500.0,0
all,gas-only-pso,5,6,0.5,923,5.1,6.3,25.0,400.0,0
"""
RUN_HEADER = ['scenario', 'strategy', 'seed', 'robots', 'found', 'finder', 'steps',
              'oracle_steps', 'efficiency']

# 8 of 10 at 95 % (z = 1.959964, z² = 3.841459), by hand:
#   p = 0.8, z²/n = 0.3841459, 1 + z²/n = 1.3841459
#   centre     = (0.8 + 0.19207295) / 1.3841459                       = 0.716740
#   half-width = 1.959964 * sqrt(0.016 + 0.0096036) / 1.3841459
#              = 1.959964 * 0.1600113 / 1.3841459                     = 0.226577
#   interval   = (0.716740 - 0.226577, 0.716740 + 0.226577)           = (0.4902, 0.9433)
EIGHT_OF_TEN = (0.4902, 0.9433)


def _write_runs(path: Path, runs: dict[tuple[str, str], str]) -> None:
    with path.open('w', newline='') as f:
        w = csv.writer(f)
        w.writerow(RUN_HEADER)
        for (scenario, strategy), found in runs.items():
            for seed, letter in enumerate(found, start=1):
                hit = letter == 'T'
                w.writerow([scenario, strategy, seed, 5, hit, 0 if hit else -1,
                            1000 if hit else 6000, 500.0, 2.0 if hit else 12.0])


def _folders(tmp_path: Path) -> tuple[Path, Path]:
    alice, bob = tmp_path / 'alice', tmp_path / 'bob'
    alice.mkdir()
    bob.mkdir()
    (alice / 'suite.csv').write_text(ALICE_SUITE)
    _write_runs(alice / 'runs.csv', ALICE_RUNS)
    (alice / 'suite.json').write_text('{"version": "v2", "split": "dev", "robots": 5, '
                                      '"max_steps": null}\n')
    (bob / 'suite.csv').write_text(BOB_SUITE)
    return alice, bob


class _Tables(HTMLParser):
    """Every ``<table id=...>`` of a page: its ``<th>`` headings and its rows of cell texts."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[str, dict[str, list]] = {}
        self.images: list[str] = []
        self._table: str | None = None
        self._row: list[str] | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == 'table':
            self._table = a['id']
            self.tables[self._table] = {'head': [], 'rows': []}
        elif tag == 'tr' and self._table:
            self._row = []
        elif tag in ('td', 'th') and self._row is not None:
            self._cell = []
        elif tag == 'img':
            self.images.append(a['src'] or '')

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)

    def handle_endtag(self, tag: str) -> None:
        if tag in ('td', 'th') and self._cell is not None and self._row is not None:
            self._row.append(''.join(self._cell).strip())
            if tag == 'th':
                self.tables[self._table]['head'].append(self._row.pop())
            self._cell = None
        elif tag == 'tr' and self._row is not None:
            if self._row:
                self.tables[self._table]['rows'].append(self._row)
            self._row = None
        elif tag == 'table':
            self._table = None


def _parse(page: Path) -> _Tables:
    p = _Tables()
    p.feed(page.read_text())
    return p


def _as_dicts(table: dict[str, list]) -> list[dict[str, str]]:
    return [dict(zip(table['head'], row, strict=True)) for row in table['rows']]


def _wilson_by_hand(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The test's own Wilson interval, written out from the formula."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _same(cell: str, expected: str) -> bool:
    """A report cell against a suite.csv cell: '-' for empty, else the same number."""
    if expected == '':
        return cell == '-'
    return cell != '-' and math.isclose(float(cell), float(expected), abs_tol=0.005)


def test_the_wilson_interval_is_the_hand_computed_one() -> None:
    low, high = wilson(8, 10)
    assert (round(low, 4), round(high, 4)) == EIGHT_OF_TEN
    # At 0 of n the interval starts at 0 and ends at z² / (n + z²); at n of n, mirrored.
    z2 = 1.959964 * 1.959964
    assert wilson(0, 10)[0] == 0.0
    assert math.isclose(wilson(0, 10)[1], z2 / (10 + z2), abs_tol=1e-12)
    assert wilson(10, 10)[1] == 1.0
    assert math.isclose(wilson(10, 10)[0], 10 / (10 + z2), abs_tol=1e-12)
    for k, n in ((1, 3), (14, 20), (365, 384)):
        assert wilson(k, n) == pytest.approx(_wilson_by_hand(k, n), abs=1e-12)


def test_the_report_shows_each_folder_row_with_its_numbers(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    alice, bob = _folders(tmp_path)
    out = tmp_path / 'out'
    assert main(['report', str(alice), str(bob), '--out', str(out)]) == 0
    printed = capsys.readouterr().out.split()
    for name in ('report.html', 'report.md', 'success.png', 'efficiency.png'):
        assert str(out / name) in printed
        assert (out / name).stat().st_size > 0
    page = _parse(out / 'report.html')
    assert set(page.tables) >= {'folders', 'success', 'groups'}

    # Every row of both suite.csv files is one row of the groups table, with its numbers.
    groups = _as_dicts(page.tables['groups'])
    by_key = {(r['group'], r['strategy']): r for r in groups}
    assert len(groups) == len(by_key) == 10 + 6
    labels = {('alice', 'robust-fusion-v2'): 'robust-fusion-v2 [alice]',
              ('bob', 'robust-fusion-v2'): 'robust-fusion-v2 [bob]',
              ('alice', 'random-walk'): 'random-walk',
              ('bob', 'gas-only-pso'): 'gas-only-pso'}
    for folder, text in (('alice', ALICE_SUITE), ('bob', BOB_SUITE)):
        for s in csv.DictReader(text.splitlines()):
            row = by_key[s['scenario'], labels[folder, s['strategy']]]
            n = int(s['runs'])
            # The runs that found (alice's also counted from her runs.csv: the same number,
            # else the report would have failed; see test_bad_input_is_one_line_and_exit_2).
            k = round(float(s['success_rate']) * n)
            low, high = _wilson_by_hand(k, n)
            assert row['folder'] == folder and row['robots'] == s['robots']
            assert (int(row['runs']), int(row['found'])) == (n, k)
            assert float(row['success rate']) == pytest.approx(float(s['success_rate']),
                                                               abs=1e-4)
            assert float(row['95 % CI low']) == pytest.approx(low, abs=5e-5)
            assert float(row['95 % CI high']) == pytest.approx(high, abs=5e-5)
            for col, key in (('median efficiency', 'median_efficiency'),
                             ('p90 efficiency', 'p90_efficiency'),
                             ('median steps', 'median_steps')):
                assert _same(row[col], s[key]), (s['scenario'], s['strategy'], col, row[col])
            assert row['found counted from'] == ('runs.csv' if folder == 'alice'
                                                 else 'suite.csv')
    # The groups in the order they first appear, `all` last (after bob's mine_panel).
    order = list(dict.fromkeys(r['group'] for r in groups))
    assert order == ['fig10_mine', 'room-and-pillar', 'room-and-pillar (roadway)',
                     'room-and-pillar (open)', 'mine_panel', 'all']

    # The success table: group all, 8 of 10 with the hand-computed interval.
    success = {r['strategy']: r for r in _as_dicts(page.tables['success'])}
    assert set(success) == set(labels.values())
    eight = success['robust-fusion-v2 [alice]']
    assert (eight['runs'], eight['found'], eight['success rate']) == ('10', '8', '0.8000')
    assert (float(eight['95 % CI low']), float(eight['95 % CI high'])) == EIGHT_OF_TEN
    assert success['gas-only-pso']['found'] == '3'

    # The folders table, and the pictures embedded as PNG.
    folders = _as_dicts(page.tables['folders'])
    assert [f['folder'] for f in folders] == ['alice', 'bob']
    assert folders[0]['split'] == 'dev' and folders[0]['runs.csv'] == '20 runs'
    assert folders[1]['runs.csv'] == 'none'
    pngs = [base64.b64decode(src.split(',', 1)[1]) for src in page.images
            if src.startswith('data:image/png;base64,')]
    assert len(pngs) == 2
    assert all(p.startswith(b'\x89PNG\r\n\x1a\n') and len(p) > 10_000 for p in pngs)
    assert 'src="http' not in (out / 'report.html').read_text()

    md = (out / 'report.md').read_text()
    assert re.search(r'^\| all \| robust-fusion-v2 \[alice\] \| alice \| 5 \| 10 \| 8 \| 0\.8000 '
                     r'\| 0\.4902 \| 0\.9433 \| 2\.55 \| 3\.61 \| 1800 \| runs\.csv \|$', md, re.M)


def test_one_folder_keeps_the_bare_strategy_names(tmp_path: Path) -> None:
    alice, _ = _folders(tmp_path)
    assert main(['report', str(alice), '--out', str(tmp_path / 'out')]) == 0
    page = _parse(tmp_path / 'out' / 'report.html')
    names = {r['strategy'] for r in _as_dicts(page.tables['groups'])}
    assert names == {'robust-fusion-v2', 'random-walk'}


def test_a_runs_csv_with_other_runs_too_falls_back_to_the_success_rate(tmp_path: Path) -> None:
    alice, _ = _folders(tmp_path)
    # A resumed suite keeps runs of other seeds: fig10_mine has 5 runs here, suite.csv says 4.
    _write_runs(alice / 'runs.csv', {**ALICE_RUNS, ('fig10_mine', 'robust-fusion-v2'): 'FFFFF'})
    assert main(['report', str(alice), '--out', str(tmp_path / 'out')]) == 0
    rows = _as_dicts(_parse(tmp_path / 'out' / 'report.html').tables['groups'])
    fig10 = next(r for r in rows if (r['group'], r['strategy']) == ('fig10_mine',
                                                                    'robust-fusion-v2'))
    assert (fig10['runs'], fig10['found'], fig10['found counted from']) == ('4', '3', 'suite.csv')


def _bad_number(folder: Path) -> None:
    folder.mkdir()
    (folder / 'suite.csv').write_text(ALICE_SUITE.replace(',0.75,', ',most,'))


def _no_columns(folder: Path) -> None:
    folder.mkdir()
    (folder / 'suite.csv').write_text('group,what\nall,x\n')


def _short_row(folder: Path) -> None:
    folder.mkdir()
    (folder / 'suite.csv').write_text(ALICE_SUITE + 'all,gas-only-pso,5\n')


def _disagreeing_runs(folder: Path) -> None:
    folder.mkdir()
    (folder / 'suite.csv').write_text(ALICE_SUITE)
    _write_runs(folder / 'runs.csv', {**ALICE_RUNS, ('fig10_mine', 'random-walk'): 'TTFF'})


@pytest.mark.parametrize(('make', 'says'), [
    (None, 'no such folder'),
    (lambda p: p.mkdir(), 'holds no suite.csv'),
    (_bad_number, "success_rate 'most' is not a number"),
    (_no_columns, 'no column scenario'),
    (_short_row, 'line 12: expected 11 cells'),
    (_disagreeing_runs, 'but suite.csv a success rate of 0.25'),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                          make, says: str) -> None:
    folder = tmp_path / 'suite'
    if make is not None:
        make(folder)
    assert main(['report', str(folder), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('swarm: error: ') and says in err, err
    assert not (tmp_path / 'out').exists()
