"""Strategies from other packages in `swarm run`: the example frontier plug-in runs in the graph;
a plug-in that fails (raises, returns another shape, or NaN) stops the run with one line naming
the strategy and the step, exit 2, no traceback, and the run folder kept whole; an unknown name
is one line and exit 2; `swarm strategies` lists the plug-ins with their packages."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest
from graph_helpers import our_processes
from swarm_sim.analysis.ground_truth import FILE as GROUND_TRUTH

BAD = Path(__file__).resolve().parents[1] / 'plugins'


def _swarm(*args: str, plugins: bool = True) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    if plugins:  # tests/plugins registers the bad-* strategies
        env['PYTHONPATH'] = f'{BAD}:{env.get("PYTHONPATH", "")}'
    return subprocess.run(['swarm', *args], capture_output=True, text=True, timeout=240,
                          env=env)


def test_swarm_strategies_lists_the_plugins_with_their_packages() -> None:
    out = _swarm('strategies', '--json')
    assert out.returncode == 0, out.stderr
    rows = {r['name']: r for r in map(json.loads, out.stdout.splitlines())}
    assert rows['fusion-pso']['package'] == 'swarm_sim'
    assert rows['frontier']['package'] == 'swarm-frontier-strategy'
    assert rows['frontier-gas']['description'].startswith('frontier exploration drawn')
    assert rows['bad-import']['description'].startswith("BROKEN: strategy 'bad-import'")
    for command in ('run', 'batch', 'suite'):  # --help names the installed plug-ins too
        text = ''.join(_swarm(command, '--help').stdout.split())  # argparse wraps at hyphens
        assert 'robust-fusion-v2;installedplug-ins:bad-class,bad-field,bad-import' in text, \
            command
        listed = text.split('installedplug-ins:')[1].split('(swarmstrategies')[0].split(',')
        assert {'bad-shape', 'frontier', 'frontier-gas', 'surge-cast'} <= set(listed), command
        assert listed == sorted(listed), command


def test_an_uninstalled_strategy_is_one_line_and_exit_2() -> None:
    for how in (['--engine'], []):
        out = _swarm('run', 'fig10_mine', '--strategy', 'frontier-nowhere', '--no-plot', *how,
                     plugins=False)
        assert out.returncode == 2
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and "unknown strategy 'frontier-nowhere'" in lines[0], lines
        assert 'a plug-in strategy needs its package installed' in lines[0]


@pytest.mark.parametrize(('name', 'how', 'what'), [
    ('bad-raises', 'engine', 'RuntimeError: the plug-in broke'),
    ('bad-shape', 'composed', 'returned shape (1, 1), not (1, 2)'),  # a node: one robot
    ('bad-nan', 'processes', 'returned a non-finite position'),
    ('bad-raises', 'processes', 'RuntimeError: the plug-in broke'),
    ('bad-field', 'engine',
     "AttributeError: 'StrategyInputs' object has no attribute 'no_such_field'"),
    ('bad-field', 'composed',
     "AttributeError: 'StrategyInputs' object has no attribute 'no_such_field'"),
])
def test_a_failing_plugin_stops_the_run_in_one_line_and_keeps_the_run_folder(
        tmp_path: Path, name: str, how: str, what: str) -> None:
    run = tmp_path / 'run'
    flags = {'engine': ['--engine'], 'composed': [], 'processes': ['--processes']}[how]
    out = _swarm('run', 'fig10_mine', '--robots', '3', '--strategy', name, '--max-steps', '50',
                 '--record', str(run), *flags)
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    # the run's one line (a processes run's robot logs its own in logs/robot_<i>.log)
    assert lines[-1] == f"swarm: error: strategy '{name}' failed at step 5: {what}", lines
    assert 'Traceback' not in out.stderr + out.stdout
    summary = json.loads((run / 'summary.json').read_text())
    assert summary['failure'] == lines[-1].removeprefix('swarm: error: ')
    assert summary['interrupted'] is True
    # one rule for every driver: the run ends at the step its strategy failed at, its steps
    # 0 .. 5 kept for every robot and none after; no efficiency (a miss at the limit it is not)
    rows = (run / GROUND_TRUTH).read_text().splitlines()[1:]
    steps = {int(r.split(',')[0]) for r in rows}
    assert steps == set(range(6)) and {r.split(',')[1] for r in rows} == {'0', '1', '2'}
    assert summary['steps'] == 5 and summary['efficiency'] is None
    assert (run / 'trajectories.png').stat().st_size > 0  # drawn as far as it went
    if how != 'engine':
        from rosbags.rosbag2 import Reader

        with Reader(run / 'bag') as bag:  # the bag was closed properly and holds the steps
            clock = [c for c in bag.connections if c.topic == '/clock']
            assert clock and clock[0].msgcount >= 6
    assert not our_processes(str(tmp_path))
