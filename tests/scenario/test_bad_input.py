"""Bad scenarios and maps: one line naming the file and the field, exit code 2, no traceback."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import yaml
from swarm_sim.scenario.config import apply_changes

BASE = {
    'name': 'tiny',
    'map': {'grid': ['00000', '00100', '00000', '00000'], 'resolution': 2.0},
    'target': {'position': [9.0, 7.0], 'capture_radius': 1.0},
    'robots': {'count': 2, 'radius': [0.3], 'start_poses': [[1.0, 1.0, 0.0], [3.0, 1.0, 0.0]]},
    'comm_range': 10.0,
}


def _check(path: Path | str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(['swarm', 'check', str(path)], capture_output=True, text=True)


def _write(tmp_path: Path, change: dict, name: str = 'bad.yaml') -> Path:
    data = apply_changes(BASE, change)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def _fails_naming(out: subprocess.CompletedProcess[str], *words: str) -> None:
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert 'Traceback' not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_the_base_scenario_is_valid(tmp_path: Path) -> None:
    out = _check(_write(tmp_path, {}))
    assert out.returncode == 0, out.stderr
    assert 'ok: tiny' in out.stdout


def test_missing_file(tmp_path: Path) -> None:
    _fails_naming(_check(tmp_path / 'none.yaml'), 'none.yaml', 'No such file')


def test_unreadable_file(tmp_path: Path) -> None:
    folder = tmp_path / 'folder.yaml'
    folder.mkdir()
    _fails_naming(_check(folder), 'folder.yaml', 'cannot read')


def test_invalid_yaml(tmp_path: Path) -> None:
    path = tmp_path / 'broken.yaml'
    path.write_text('robots: {count: [1, 2\n')
    _fails_naming(_check(path), 'broken.yaml', 'invalid YAML')


@pytest.mark.parametrize(('change', 'words'), [
    ({'robts': {'count': 2}}, ('robts', 'unknown key')),
    ({'robots.speed': 2.0}, ('robots.speed', 'unknown key')),
    ({'robots.v_max': 'fast'}, ('robots.v_max', 'must be a number')),
    ({'robots.count': 'two'}, ('robots.count', 'must be an integer')),
    ({'robots.count': 0}, ('robots.count', 'at least 1')),
    ({'robots.sensor_range': 0.0}, ('robots.sensor_range', 'positive')),
    ({'robots.v_max': -1.0}, ('robots.v_max', 'positive')),
    ({'robots.radius': [0.0]}, ('robots.radius', 'positive')),
    ({'comm_range': -5}, ('comm_range', 'positive')),
    ({'target.capture_radius': 0.0}, ('target.capture_radius', 'positive')),
    ({'run': {'dt': 0.0}}, ('run.dt', 'positive')),
    ({'signals': {'rf': {'intensity': 0.0}}}, ('signals.rf.intensity', 'positive')),
    ({'robots.start_poses': [[5.0, 5.0, 0.0], [3.0, 1.0, 0.0]]},
     ('robots.start_poses[0]', 'inside a wall')),
    ({'robots.start_poses': [[50.0, 1.0, 0.0], [3.0, 1.0, 0.0]]},
     ('robots.start_poses[0]', 'outside the map')),
    ({'robots.start_poses': [[1.0, 1.0, 0.0], [1.2, 1.0, 0.0]]},
     ('robots.start_poses[1]', 'overlaps robot 0')),
    ({'target.position': [5.0, 5.0]}, ('target.position', 'inside a wall')),
    ({'map.grid': ['0012', '0000']}, ('map.grid', 'only 0 and 1')),
], ids=lambda v: str(v)[:40])
def test_bad_field_is_named(tmp_path: Path, change: dict, words: tuple[str, ...]) -> None:
    _fails_naming(_check(_write(tmp_path, change)), 'bad.yaml', *words)


def test_an_image_that_is_not_a_map(tmp_path: Path) -> None:
    (tmp_path / 'notes.pgm').write_text('this is not an image')
    (tmp_path / 'm.yaml').write_text('image: notes.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n'
                                     'negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n')
    path = _write(tmp_path, {'map': {'file': str(tmp_path / 'm.yaml')}})
    _fails_naming(_check(path), 'm.yaml', "field 'image'", 'not a readable image')


def test_bad_command_line_values_exit_2(tmp_path: Path) -> None:
    out = subprocess.run(['swarm', 'run', 'fig10_mine', '--robots', '0'], capture_output=True,
                         text=True)
    _fails_naming(out, '--robots')
    out = subprocess.run(['swarm', 'robot', 'fig10_mine', '--id', '9'], capture_output=True,
                         text=True)
    _fails_naming(out, '--id', 'no robot 9')
    out = subprocess.run(['swarm', 'batch', 'fig10_mine', '--strategy', 'nope', '--out',
                          str(tmp_path)], capture_output=True, text=True)
    _fails_naming(out, 'unknown strategy')
    for parts, words in (('flood,nope', ("'nope'", 'engine, rays')), (',', ('no part',))):
        out = subprocess.run(['swarm', 'bench', '--only', parts, '--out', str(tmp_path / 'b')],
                             capture_output=True, text=True)
        _fails_naming(out, '--only', *words)
    assert not (tmp_path / 'b').exists()


@pytest.mark.parametrize('command', ['run', 'batch', 'world'])
@pytest.mark.parametrize(('options', 'words'), [
    (['--beacon-loss', '2.5'], ('beacon_loss', 'in [0, 1]', '2.5')),
    (['--sensor-dropout', '-0.1'], ('sensor_dropout', 'in [0, 1]')),
    (['--robots', '3', '--kill', '7', '--kill-at-step', '0'], ('kill', 'no robot 7', '0..2')),
    (['--kill', '1', '--kill-at-step', '-3'], ('kill_at_step', '>= 0')),
    (['--max-steps', '0'], ('--max-steps', 'at least 1')),
], ids=lambda v: str(v)[:30])
def test_every_command_rejects_the_same_bad_values_alike(tmp_path: Path, command: str,
                                                          options: list[str],
                                                          words: tuple[str, ...]) -> None:
    out_dir = ['--out', str(tmp_path / 'out')] if command == 'batch' else [
        '--record', str(tmp_path / 'run')]
    out = subprocess.run(['swarm', command, 'fig10_mine', *options, *out_dir],
                         capture_output=True, text=True, timeout=60)
    _fails_naming(out, *words)
    assert not (tmp_path / 'out').exists() and not (tmp_path / 'run').exists()
