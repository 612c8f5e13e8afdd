"""What the commands print: the batch table, the end-of-run summary in every state."""

from __future__ import annotations

from pathlib import Path

import pytest
from swarm_sim.batch.batch import table
from swarm_sim.cli.run import print_summary


def test_the_batch_table_is_aligned_with_a_dash_for_what_does_not_exist() -> None:
    text = table([{'strategy': 'fusion-pso', 'robots': 3, 'success_rate': 0.7, 'mean': 412.5},
                  {'strategy': 'gas-only-pso', 'robots': 10, 'success_rate': 0.0,
                   'mean': None}], ['strategy', 'robots', 'success_rate', 'mean'])
    assert text.splitlines() == [
        'strategy      robots  success_rate  mean',
        '------------  ------  ------------  -----',
        'fusion-pso         3           0.7  412.5',
        'gas-only-pso      10           0.0      -',
    ]
    assert '{' not in text


_DONE = {'found': True, 'finder': 2, 'steps': 442, 'sim_time_s': 44.2,
         'total_distance_m': 81.234, 'contacts': 1, 'wall_contacts': 1, 'robot_contacts': 0,
         'robots_lost': [], 'started': True, 'bag': 'runs/x/bag'}


def test_a_finished_run_prints_its_outcome(capsys: pytest.CaptureFixture[str]) -> None:
    print_summary(_DONE)
    out = capsys.readouterr().out
    assert out.splitlines()[:5] == ['found:          yes, by robot 2', 'steps:          442',
                                    'sim time:       44.2 s', 'total distance: 81.2 m',
                                    'contacts:       1 (wall 1, robot 0)']
    assert 'interrupted' not in out and 'T*' not in out  # a summary without T*: no line
    # With T*: its steps and the run's efficiency (442 / 233.3), a miss marked as one.
    print_summary({**_DONE, 'oracle_steps': 233.3, 'efficiency': 1.895})
    assert capsys.readouterr().out.splitlines()[2] == \
        'T* (shortest):  233.3 steps; efficiency 1.90'
    print_summary({**_DONE, 'found': False, 'oracle_steps': 233.3, 'efficiency': 21.43})
    assert capsys.readouterr().out.splitlines()[2] == \
        'T* (shortest):  233.3 steps; efficiency 21.43 (a miss: the limit)'
    print_summary({**_DONE, 'oracle_steps': -1.0, 'efficiency': -1.0})
    assert capsys.readouterr().out.splitlines()[2] == \
        'T* (shortest):  no robot can reach the miner'
    print_summary({**_DONE, 'signing': 'HMAC-SHA256, key id 0a1b2c3d',
                   'beacons_rejected_by_radio': {'unsigned': 3, 'replayed': 1}})
    assert ('signing:        HMAC-SHA256, key id 0a1b2c3d; rejected by the radio: 3 unsigned, '
            '1 replayed') in capsys.readouterr().out.splitlines()


def test_an_interrupted_run_says_at_which_step(capsys: pytest.CaptureFixture[str]) -> None:
    print_summary({**_DONE, 'found': False, 'interrupted': True, 'steps': 120})
    out = capsys.readouterr().out
    assert out.splitlines()[0] == ('interrupted at step 120: the run folder holds the run up '
                                   'to the signal')
    # cut short, it has T* but no efficiency (steps / T* would count a miss at the limit)
    print_summary({**_DONE, 'found': False, 'interrupted': True, 'steps': 120,
                   'oracle_steps': 233.3, 'efficiency': None})
    assert 'T* (shortest):  233.3 steps; no efficiency (the run stopped before its end)' in \
        capsys.readouterr().out.splitlines()


def test_a_run_interrupted_before_step_0_says_nothing_was_run(
        capsys: pytest.CaptureFixture[str], tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # a run folder whose bag is there (the summary names it)
    bag = tmp_path / 'runs' / 'x' / 'bag'
    bag.mkdir(parents=True)
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    # The world wrote its summary while it still waited for its nodes.
    print_summary({**_DONE, 'found': False, 'steps': 0, 'started': False, 'interrupted': True,
                   'waiting_for': ['robot_3', 'recorder']})
    out = capsys.readouterr().out
    assert out.splitlines() == [
        'interrupted before step 0 (the world was waiting for robot_3, recorder): nothing '
        'was run', 'bag:            runs/x/bag (no step in it)']
    # The world process had not written a summary at all (--processes, stopped at start-up).
    print_summary({'scenario': 'fig10_mine', 'summary_missing': 'no summary',
                   'interrupted': True, 'bag': 'runs/x/bag'})
    out = capsys.readouterr().out
    assert out.splitlines()[0] == ('interrupted before step 0 (the world node was not up '
                                   'yet): nothing was run')
    assert 'None' not in out and 'steps:' not in out


def test_the_summary_names_no_bag_that_is_not_there(capsys: pytest.CaptureFixture[str],
                                                    tmp_path: Path) -> None:
    print_summary({**_DONE, 'bag': str(tmp_path / 'nothing' / 'bag')})
    assert 'bag:' not in capsys.readouterr().out
    bag = tmp_path / 'run' / 'bag'
    bag.mkdir(parents=True)
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    print_summary({**_DONE, 'bag': str(bag), 'bag_repaired': 'no bag was recorded'})
    lines = capsys.readouterr().out.splitlines()
    assert lines[-2:] == [f'bag:            {bag}', '                (no bag was recorded)']


def test_analyze_prints_metrics_without_python_reprs() -> None:
    from swarm_sim.cli.tools import plain

    assert plain({'0': 34.576, '1': 41.1}) == '0: 34.576, 1: 41.1'
    assert plain(False) == 'no' and plain(True) == 'yes'
    assert plain([]) == 'none' and plain([2, 4]) == '2, 4' and plain(None) == 'none'
    assert plain(-0.2752) == '-0.2752'
