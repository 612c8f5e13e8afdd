"""Bad input to the mine's signal models and to the belief: one line naming the file and the
field (the scenario's error, which every command prints as it is, exit code 2, no traceback:
``swarm check`` shows it for two of them)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import yaml
from swarm_sim.errors import SimError
from swarm_sim.scenario.config import apply_changes
from swarm_sim.scenario.scenario import load_scenario

#: A 40 m x 6 m duct at 1 m a cell, ventilated west to east; the miner in the middle.
DUCT = {
    'name': 'duct',
    'map': {'grid': ['1' * 40] + ['0' * 40] * 4 + ['1' * 40], 'resolution': 1.0},
    'target': {'position': [20.5, 2.5], 'capture_radius': 1.0},
    'signals': {'ventilation': {'intakes': ['west'], 'returns': ['east']},
                'gas': {'model': 'filaments'}},
    'robots': {'count': 1, 'start_poses': [[2.5, 2.5, 0.0]]},
    'run': {'max_steps': 10},
}


def _write(tmp_path: Path, change: dict) -> Path:
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(apply_changes(DUCT, change)))
    return path


def _check(tmp_path: Path, change: dict) -> subprocess.CompletedProcess[str]:
    return subprocess.run(['swarm', 'check', str(_write(tmp_path, change))],
                          capture_output=True, text=True)


def test_the_duct_with_filaments_is_valid(tmp_path: Path) -> None:
    out = _check(tmp_path, {})
    assert out.returncode == 0, out.stderr
    assert 'gas filaments' in out.stdout


@pytest.mark.parametrize('change', [{'signals.gas.filaments.rate': 0.0},
                                    {'belief.rf.loss_rate': 0.0}])
def test_swarm_check_says_it_in_one_line_exit_2(tmp_path: Path, change: dict) -> None:
    out = _check(tmp_path, change)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert 'Traceback' not in out.stderr
    (line,) = out.stderr.strip().splitlines()
    assert 'bad.yaml' in line and next(iter(change)).split('.')[-1] in line


@pytest.mark.parametrize(('change', 'words'), [
    ({'signals.gas.filaments.rate': 0.0}, ('signals.gas.filaments.rate', 'positive')),
    ({'signals.gas.filaments.lagrangian_time': 1000.0},
     ('signals.gas.filaments.lagrangian_time', 'in [0.01, 100]')),
    ({'signals.gas.filaments.max_filaments': 0}, ('signals.gas.filaments.max_filaments',)),
    ({'signals.gas.filaments.growth': -1.0}, ('signals.gas.filaments.growth', 'in [0, 10]')),
    ({'signals.gas.filaments.spin': 5.0}, ('signals.gas.filaments.spin', 'unknown key')),
    ({'signals.gas.sensor.rise_time': 0.0}, ('signals.gas.sensor.rise_time', 'in [0.001')),
    ({'signals.gas.model': 'puffs'}, ('signals.gas.model', 'filaments', "'puffs'")),
    ({'signals.rf.correlation_distance': -2.0}, ('signals.rf.correlation_distance',)),
    ({'signals.rf.fading': 'rayleigh'}, ('signals.rf.fading', 'rician')),
    ({'signals.call.bout_length': 0.0}, ('signals.call', 'bout_length', 'positive')),
    ({'signals.anemometer.noise_std': -1.0}, ('signals.anemometer.noise_std',)),
    ({'signals.ventilation.schedule': [{'at': 60.0}, {'at': 30.0}]},
     ('signals.ventilation.schedule[1].at', 'after 60 s', 'increase')),
    ({'signals.ventilation.schedule': [{'at': 0.0}]},
     ('signals.ventilation.schedule[0].at', 'after 0 s')),
    ({'signals.ventilation.schedule': [{'at': 10.0, 'closed': [[30.0, -5.0, 31.0, -1.0]]}]},
     ('signals.ventilation.schedule[0].closed[0]', 'no free cell')),
    ({'signals.ventilation.schedule': [{'at': 10.0, 'closed': [[31.0, 1.0, 30.0, 5.0]]}]},
     ('signals.ventilation.schedule[0].closed[0]', 'xmin, ymin')),
    ({'signals.ventilation.schedule': [{'at': 10.0, 'closed': [[29.0, 0.0, 31.0, 6.0]]}]},
     ('signals.ventilation.schedule[0]', 'no intake is connected', 'closed')),
    ({'signals.ventilation': None},
     ('signals.gas.model', 'filaments needs a signals.ventilation')),
    ({'belief.rf.loss_rate': 0.0}, ('belief.rf', 'loss_rate', 'positive')),
    ({'belief.gas.threshold': -1.0}, ('belief.gas', 'threshold', 'positive')),
    ({'belief.rf.power': -60.0}, ('belief.rf.power', 'unknown key')),
    ({'belief.target': [1.0, 1.0]}, ('belief.target', 'not known')),
    ({'belief': 3}, ('belief', 'must be a mapping')),
], ids=lambda v: str(v)[:48])
def test_a_bad_mine_field_is_named(tmp_path: Path, change: dict, words: tuple[str, ...]) -> None:
    with pytest.raises(SimError) as err:
        load_scenario(_write(tmp_path, change))
    (line,) = str(err.value).splitlines()
    assert 'bad.yaml' in line, line
    for w in words:
        assert w in line, (w, line)


def test_a_bad_world_is_one_line(tmp_path: Path) -> None:
    out = subprocess.run(['swarm', 'run', 'mine_roadway', '--engine', '--world', 'dreamt',
                          '--record', str(tmp_path / 'r')], capture_output=True, text=True)
    assert out.returncode == 2
    assert 'Traceback' not in out.stderr
    assert '--world' in out.stderr and "'dreamt'" in out.stderr
