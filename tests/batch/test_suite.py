"""`swarm suite`: the versioned scenarios, and the files of a (tiny) run of them."""

from __future__ import annotations

import csv
import math
import subprocess
from pathlib import Path

import numpy as np
from swarm_sim.scenario.scenario import load_scenario


def test_the_suite_writes_its_scenarios_table_and_picture(tmp_path: Path) -> None:
    out = subprocess.run(['swarm', 'suite', '--repeats', '1', '--strategy', 'random-walk',
                          '--max-steps', '20', '--out', str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader((tmp_path / 'suite.csv').open()))
    assert list(rows[0]) == ['scenario', 'strategy', 'robots', 'runs', 'success_rate',
                             'median_steps', 'median_efficiency', 'p90_efficiency',
                             'mean_generations', 'mean_total_distance_m', 'contacts']
    names = [r['scenario'] for r in rows]
    assert names[-1] == 'all' and int(rows[-1]['runs']) == 8
    names = names[:-1]
    assert len(names) == len(set(names)) == 8
    assert all(int(r['runs']) == 1 and r['robots'] == '5' for r in rows[:-1])
    assert (tmp_path / 'suite.png').stat().st_size > 20_000
    assert '| mine_panel |' in (tmp_path / 'suite.md').read_text()
    # The variants are what they say, and every one loads on its own.
    s = {n: load_scenario(tmp_path / 'scenarios' / f'{n}.yaml') for n in names}
    base = load_scenario('fig10_mine')
    assert math.isclose(s['fig10_mine_wind_away'].signals.wind_direction,
                        base.signals.wind_direction + math.pi, abs_tol=1e-3)
    assert s['fig10_mine_shadowing_4db'].signals.rf.shadowing_std == 4.0
    far = s['open_field_far']
    d = math.dist(far.start_poses[0, :2], far.target.position)
    assert 55.0 < d < 60.0
    assert s['mine_panel'].grid.origin == (-30.0, -20.0)
    assert s['mine_panel'].signals.gas.model == 'roadway'
    assert s['mine_roadway'].signals.gas.model == 'roadway'
    open_ = s['mine_roadway_open_signals'].signals
    assert (open_.gas.model, open_.call.model, open_.rf.wall_loss) == ('plume', 'open', 0.0)
    runs = list(csv.DictReader((tmp_path / 'runs.csv').open()))
    beacon_loss = [r for r in runs if r['scenario'] == 'fig10_mine_beacon_loss_30']
    assert len(runs) == 8 and len(beacon_loss) == 1


def test_a_resumed_suite_keeps_the_runs_it_has_and_runs_only_the_others(tmp_path: Path) -> None:
    def suite(*extra: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(['swarm', 'suite', '--repeats', '1', '--max-steps', '10',
                               '--out', str(tmp_path), *extra],
                              capture_output=True, text=True, timeout=300)

    assert suite('--strategy', 'random-walk').returncode == 0
    runs = tmp_path / 'runs.csv'
    # A kept run is not run again: mark one so that a re-run would show.
    rows = list(csv.DictReader(runs.open()))
    rows[0]['total_distance_m'] = '12345.0'
    with runs.open('w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    out = suite('--strategy', 'random-walk,gas-only-pso', '--resume')
    assert out.returncode == 0, out.stderr
    after = list(csv.DictReader(runs.open()))
    assert len(after) == 16
    assert sum(r['strategy'] == 'gas-only-pso' for r in after) == 8
    assert [r['total_distance_m'] for r in after if r['scenario'] == rows[0]['scenario']
            and r['strategy'] == 'random-walk'] == ['12345.0']
    # Runs of another step limit are not mixed in.
    bad = suite('--strategy', 'random-walk', '--resume', '--max-steps', '11')
    assert bad.returncode == 2
    assert bad.stderr.count('\n') == 1 and 'cannot resume' in bad.stderr


def test_the_eval_split_holds_twenty_held_out_layouts_of_each_family(tmp_path: Path) -> None:
    from swarm_sim.batch.suite import FAMILIES, SPLITS, entries, write_scenarios

    dev, held_out = entries('dev'), entries('eval')
    assert len(held_out) == len(dev) == 8 + 3 * 20 * 2
    assert not set(SPLITS['dev']) & set(SPLITS['eval'])  # no layout in both
    layouts = {(e.family, e.layout) for e in held_out if e.family}
    assert len(layouts) == 60 and {f for f, _ in layouts} == set(FAMILIES)
    # A family's layout of one seed, with each kind of signals, as swarm mine writes it.
    chosen = [e for e in held_out if e.family == 'drift' and e.layout == 3]
    paths = write_scenarios(tmp_path, chosen)
    roadway, open_ = (load_scenario(paths[f'drift_3_{k}']) for k in ('roadway', 'open'))
    assert roadway.signals.gas.model == 'roadway' and open_.signals.gas.model == 'plume'
    assert np.array_equal(roadway.grid.occupied, open_.grid.occupied)
    assert roadway.target.position == open_.target.position


def test_a_split_that_does_not_exist_is_one_line_and_exit_2(tmp_path: Path) -> None:
    out = subprocess.run(['swarm', 'suite', '--split', 'test', '--out', str(tmp_path)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.count('\n') <= 2 and 'invalid choice' in out.stderr


def test_a_suite_in_worlds_not_as_believed_draws_a_truth_per_run(tmp_path: Path) -> None:
    out = subprocess.run(['swarm', 'suite', '--repeats', '2', '--strategy', 'random-walk',
                          '--max-steps', '10', '--world', 'mismatch', '--scenarios',
                          'mine_roadway,fig10_mine', '--out', str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    runs = list(csv.DictReader((tmp_path / 'runs.csv').open()))
    assert len(runs) == 4 and {r['world'] for r in runs} == {'mismatch'}
    drawn = {(r['scenario'], r['seed']): float(r['tag_power_dbm']) for r in runs}
    assert len(set(drawn.values())) == 2  # a truth of each seed's own
    for r in runs:  # around the nominal tag's -56.94 dBm, +-8 dB; 1.8-2.8; 5-20 s
        assert abs(float(r['tag_power_dbm']) + 56.9357) <= 8.0
        assert 1.8 <= float(r['path_loss_exponent']) <= 2.8
        assert 5.0 <= float(r['burst_interval_s']) <= 20.0
    # The same seed on another scenario draws the same truth (keyed by the seed alone).
    assert drawn[('mine_roadway', '1')] == drawn[('fig10_mine', '1')]


def test_a_failing_plugin_is_named_with_its_runs_and_the_others_are_kept(
        tmp_path: Path) -> None:
    import os

    env = dict(os.environ)  # tests/plugins registers the bad-* strategies
    env['PYTHONPATH'] = f'{Path(__file__).resolve().parents[1] / "plugins"}:' \
                        f'{env.get("PYTHONPATH", "")}'
    out = subprocess.run(['swarm', 'suite', '--repeats', '2', '--max-steps', '12',
                          '--strategy', 'bad-raises,random-walk', '--scenarios',
                          'fig10_mine,open_field_far', '--out', str(tmp_path)],
                         capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert lines[-1].startswith(f'swarm: error: 4 runs of 8 failed and are not in '
                                f'{tmp_path / "runs.csv"}'), lines
    # the first failure names its scenario, strategy and seed(s), then the strategy's line
    assert lines[-1].endswith("the first: fig10_mine, strategy bad-raises, seeds 1 2: strategy "
                              "'bad-raises' failed at step 5: RuntimeError: the plug-in broke") \
        or lines[-1].endswith("the first: fig10_mine, strategy bad-raises, seed 1: strategy "
                              "'bad-raises' failed at step 5: RuntimeError: the plug-in broke")
    assert 'Traceback' not in out.stderr
    with (tmp_path / 'runs.csv').open() as f:
        rows = list(csv.DictReader(f))
    assert sorted((r['scenario'], r['strategy'], r['seed']) for r in rows) == [
        ('fig10_mine', 'random-walk', '1'), ('fig10_mine', 'random-walk', '2'),
        ('open_field_far', 'random-walk', '1'), ('open_field_far', 'random-walk', '2')]
    assert 'random-walk' in (tmp_path / 'suite.md').read_text()


def test_the_mine_cell_turns_every_mine_model_on_and_filaments_where_the_air_carries_gas(
        ) -> None:
    import yaml
    from swarm_sim.batch.suite_cells import with_signals
    from swarm_sim.scenario.scenario import find_scenario

    roadway = yaml.safe_load(find_scenario('mine_roadway').read_text())
    assert with_signals(roadway, 'steady') is roadway  # v2's signals, untouched
    mine = with_signals(roadway, 'mine')['signals']
    assert mine['gas']['model'] == 'filaments' and mine['gas']['sensor']['dynamics'] is True
    assert mine['rf']['correlation_distance'] == 5.0 and mine['rf']['fading'] == 'rician'
    assert mine['call']['bouts'] is True and mine['anemometer']['enabled'] is True
    assert mine['ventilation'] == roadway['signals']['ventilation']  # the rest as it was
    assert 'gas' not in roadway['signals'] or 'sensor' not in roadway['signals']['gas']
    open_field = yaml.safe_load(find_scenario('fig10_mine').read_text())
    gas = with_signals(open_field, 'mine')['signals']['gas']
    assert gas.get('model') != 'filaments' and gas['sensor']['dynamics'] is True  # no air


def test_a_suite_cell_is_in_its_settings_its_runs_and_its_scenarios(tmp_path: Path) -> None:
    out = subprocess.run(['swarm', 'suite', '--repeats', '1', '--strategy', 'random-walk',
                          '--max-steps', '20', '--scenarios', 'mine_panel', '--signals',
                          'mine', '--out', str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    import json

    assert json.loads((tmp_path / 'suite.json').read_text())['signals'] == 'mine'
    with (tmp_path / 'runs.csv').open() as f:
        (row,) = list(csv.DictReader(f))
    assert row['signals'] == 'mine' and row['world'] == 'nominal'
    scenario = load_scenario(tmp_path / 'scenarios' / 'mine_panel.yaml')
    assert scenario.signals.gas.model == 'filaments' and scenario.signals.anemometer.enabled
    assert 'mine signals, nominal world' in (tmp_path / 'suite.md').read_text()
    again = subprocess.run(['swarm', 'suite', '--repeats', '1', '--strategy', 'random-walk',
                            '--max-steps', '20', '--scenarios', 'mine_panel', '--resume',
                            '--out', str(tmp_path)], capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 2 and "'signals': 'steady'" in again.stderr  # another cell
