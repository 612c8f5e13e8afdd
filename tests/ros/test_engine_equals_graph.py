"""One world step, two drivers: `swarm run` (the ROS graph, recorded) and `swarm run --engine`
(the batch engine) write byte-identical ground_truth.csv for the same run, in the cases a user
configures: unequal robots, a robot killed at step 0, beacon loss with sensor dropout, another
scenario, the roadway signals (ventilated gas, calls along the roadways, RF wall loss), the
robust-fusion strategy (range bounds, gas slopes, localisation against the map) on the paper's
map, on mine_panel and on a generated district of real size (800 m x 500 m), one process
per robot (with robust-fusion's localisers too), robust-fusion-v2 (the tag's silence; with
the roadway gas its plume rule, which changes both of those runs) on a generated layout of each
mine family, the plug-in strategies of examples/frontier_strategy (installed by
scripts/setup) in one process and one process per robot, the signals as a mine gives them
(gas filaments, the gas sensor's response, correlated shadowing and fading, call bouts,
anemometers; in one process and one per robot), a world not as believed (--world
mismatch), a plug-in steered by every raw reading and beacon it is given, and the surge-cast
baseline (examples/gsl_baselines) in the plume and on a generated layout of each family with
the mine's signals."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml
from graph_helpers import in_the_plume, swarm
from rosbags.rosbag2 import Reader
from swarm_fusion.typestore import swarm_typestore
from swarm_sim.scenario.scenario import find_scenario

STEPS = '300'


def _unequal_robots(tmp_path: Path) -> str:
    data = yaml.safe_load(find_scenario('fig10_mine').read_text())
    data['robots'].update(count=3, radius=[0.2, 0.45, 0.3])
    path = tmp_path / 'unequal.yaml'
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _district(tmp_path: Path) -> str:
    """A generated room-and-pillar district of 800 m x 500 m (1,600 x 1,000 cells of 0.5 m)."""
    made = swarm('mine', 'room-and-pillar', '--seed', '1', '--width', '800', '--height', '500',
                 '--pillar', '8-16', '--out', str(tmp_path / 'district'))
    assert made.returncode == 0, made.stderr
    return str(tmp_path / 'district' / 'room_and_pillar_1_scenario.yaml')


def _mine(family: str, signals: str) -> Callable[[Path], str]:
    """A generated layout of ``family`` (its default size), with ``signals``."""
    def make(tmp_path: Path) -> str:
        made = swarm('mine', family, '--seed', '2', '--signals', signals, '--out',
                     str(tmp_path / 'mine'))
        assert made.returncode == 0, made.stderr
        return str(tmp_path / 'mine' / f'{family.replace("-", "_")}_2_scenario.yaml')
    return make


def _in_the_plume(tmp_path: Path) -> str:
    return str(in_the_plume(tmp_path))


def _mine_signals(family: str) -> Callable[[Path], str]:
    """A generated layout of ``family`` with suite v3's ``mine`` signals (filaments, the
    sensor's response, correlated shadowing with fading, call bouts, anemometers)."""
    def make(tmp_path: Path) -> str:
        from swarm_sim.batch.suite_cells import with_signals

        path = Path(_mine(family, 'roadway')(tmp_path))
        data = with_signals(yaml.safe_load(path.read_text()), 'mine')
        data['map']['file'] = str((path.parent / data['map']['file']).resolve())
        out = tmp_path / 'mine_signals.yaml'
        out.write_text(yaml.safe_dump(data))
        return str(out)
    return make


MAKERS = {'unequal': _unequal_robots, 'district': _district, 'plume': _in_the_plume,
          'room-and-pillar, mine signals': _mine_signals('room-and-pillar'),
          'longwall, mine signals': _mine_signals('longwall'),
          'drift, mine signals': _mine_signals('drift'),
          'room-and-pillar': _mine('room-and-pillar', 'roadway'),
          'longwall': _mine('longwall', 'roadway'), 'drift, open signals': _mine('drift', 'open')}
#: robust-fusion-v2 long enough for the silence to cover cells (133 silent periods of 0.4 s).
V2 = ['--robots', '5', '--seed', '1', '--strategy', 'robust-fusion-v2', '--max-steps', '800']

CASES = {
    'unequal radii': ('unequal', ['--robots', '3', '--seed', '4']),
    'killed at step 0': ('fig10_mine', ['--robots', '5', '--seed', '1', '--kill', '1',
                                        '--kill-at-step', '0']),
    'loss and dropout': ('fig10_mine', ['--robots', '5', '--seed', '2', '--beacon-loss', '0.3',
                                        '--sensor-dropout', '0.1']),
    'open field': ('open_field', ['--robots', '3', '--seed', '7']),
    'roadway signals': ('mine_roadway', ['--robots', '3', '--seed', '2']),
    'robust-fusion': ('fig10_mine', ['--robots', '5', '--seed', '3', '--strategy',
                                     'robust-fusion']),
    'robust-fusion, mine_panel': ('mine_panel', ['--robots', '4', '--seed', '5', '--strategy',
                                                 'robust-fusion']),
    'unequal radii, processes': ('unequal', ['--robots', '3', '--seed', '4', '--processes']),
    'robust-fusion, 800 m x 500 m district': ('district', ['--robots', '5', '--seed', '2',
                                                           '--strategy', 'robust-fusion']),
    'robust-fusion, processes': ('fig10_mine', ['--robots', '3', '--seed', '6', '--strategy',
                                                'robust-fusion', '--processes']),
    'robust-fusion-v2, room-and-pillar': ('room-and-pillar', V2),
    'robust-fusion-v2, longwall': ('longwall', V2),
    'robust-fusion-v2, drift, open signals': ('drift, open signals', V2),
    'TwistStamped cmd_vel, processes': ('fig10_mine', ['--robots', '3', '--seed', '5',
                                                        '--cmd-vel-stamped', '--processes']),
    'frontier (plug-in), room-and-pillar': ('room-and-pillar', [
        '--robots', '5', '--seed', '3', '--strategy', 'frontier', '--max-steps', '600']),
    'frontier-gas (plug-in), processes': ('fig10_mine', [
        '--robots', '3', '--seed', '2', '--strategy', 'frontier-gas', '--processes']),
    'mine signals, robust-fusion-v2, a world not as believed': (
        'plume', ['--robots', '4', '--seed', '2', '--strategy', 'robust-fusion-v2', '--world',
                  'mismatch', '--max-steps', '200']),
    'mine signals, processes': ('plume', ['--robots', '3', '--seed', '4', '--processes']),
    # the field's baseline (examples/gsl_baselines): surges and casts in the plume
    'surge-cast (plug-in), in the plume, processes': ('plume', [
        '--robots', '3', '--seed', '6', '--strategy', 'surge-cast', '--processes',
        '--max-steps', '400']),
    'surge-cast (plug-in), room-and-pillar, mine signals': ('room-and-pillar, mine signals', [
        '--robots', '5', '--seed', '2', '--strategy', 'surge-cast', '--max-steps', '300']),
    'surge-cast (plug-in), longwall, mine signals': ('longwall, mine signals', [
        '--robots', '5', '--seed', '3', '--strategy', 'surge-cast', '--max-steps', '300']),
    'surge-cast (plug-in), drift, mine signals, a world not as believed': (
        'drift, mine signals', ['--robots', '5', '--seed', '4', '--strategy', 'surge-cast',
                                '--world', 'mismatch', '--max-steps', '300']),
    # a plug-in steered by every raw reading and beacon (tests/plugins/raw_strategies.py)
    'raw readings (plug-in), mine signals, a world not as believed': (
        'plume', ['--robots', '4', '--seed', '3', '--strategy', 'raw-follow', '--world',
                  'mismatch', '--max-steps', '200']),
    'raw readings (plug-in), mine signals, processes': (
        'plume', ['--robots', '3', '--seed', '5', '--strategy', 'raw-follow', '--processes',
                  '--max-steps', '200']),
}
PLUGINS = Path(__file__).resolve().parents[1] / 'plugins'


@pytest.mark.parametrize('case', CASES)
def test_graph_and_engine_write_the_same_ground_truth(tmp_path: Path, case: str,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    scenario, options = CASES[case]
    if 'raw-follow' in options:  # tests/plugins registers it
        monkeypatch.setenv('PYTHONPATH', f'{PLUGINS}:{os.environ.get("PYTHONPATH", "")}')
    scenario = MAKERS[scenario](tmp_path) if scenario in MAKERS else scenario
    steps = [] if '--max-steps' in options else ['--max-steps', STEPS]
    common = [scenario, *[o for o in options if o != '--processes'], *steps, '--no-plot']
    graph = swarm('run', *common, *(['--processes'] if '--processes' in options else []),
                  '--record', str(tmp_path / 'graph'))
    assert graph.returncode == 0, graph.stderr
    engine = swarm('run', *common, '--engine', '--record', str(tmp_path / 'engine'))
    assert engine.returncode == 0, engine.stderr
    a = (tmp_path / 'graph' / 'ground_truth.csv').read_bytes()
    b = (tmp_path / 'engine' / 'ground_truth.csv').read_bytes()
    assert a.startswith(b'step,robot,x,y,theta\n')
    assert a == b, case
    summary = json.loads((tmp_path / 'graph' / 'summary.json').read_text())
    rows = a.decode().splitlines()[1:]
    assert len(rows) >= (summary['steps'] + 1) * (summary['robots'] - 1)
    if case == 'killed at step 0':
        assert summary['robots_lost'] == [1]
        assert not [r for r in rows if r.split(',')[1] == '1']  # it never took part
        assert {r.split(',')[1] for r in rows} == {'0', '2', '3', '4'}
    if case.startswith(('robust-fusion', 'frontier', 'surge-cast')):
        # Each robot's fusion and controller take their pose from its localiser.
        params = yaml.safe_load((tmp_path / 'graph' / 'params.yaml').read_text())
        for i in range(summary['robots']):
            assert f'/robot_{i}/localiser' in params
            for node in ('fusion', 'controller'):
                assert params[f'/robot_{i}/{node}']['ros__parameters']['odom_topic'] == \
                    'localised'
    if case.startswith('TwistStamped'):  # the world took what the controllers sent
        with Reader(tmp_path / 'graph' / 'bag') as bag:
            sent = {(c.topic, c.msgtype): c.msgcount for c in bag.connections
                    if c.topic.endswith('/cmd_vel')}
            diagnosed = {s.name for c in bag.connections if c.topic == '/diagnostics'
                         for _, _, raw in bag.messages(connections=[c])
                         for s in swarm_typestore().deserialize_cdr(raw, c.msgtype).status}
        assert sent == {(f'/robot_{i}/cmd_vel', 'geometry_msgs/msg/TwistStamped'):
                        summary['steps'] + 1 for i in range(3)}
        # Every robot node's /diagnostics is in the bag.
        assert diagnosed == {f'robot_{i}/{node}' for i in range(3)
                             for node in ('fusion', 'controller')}
    if case.startswith('mine signals'):  # the robots sensed: the readings took part
        assert summary['first_detection_step'] >= 0
        with Reader(tmp_path / 'graph' / 'bag') as bag:
            conns = [c for c in bag.connections if c.topic == '/robot_0/signals']
            winds = [swarm_typestore().deserialize_cdr(raw, c.msgtype).wind
                     for c in conns for _, _, raw in bag.messages(connections=[c])]
        assert winds and all(w.x == w.x for w in winds)  # the anemometer's, never NaN
    if 'a world not as believed' in case:
        assert summary['world'] == 'mismatch' and summary['tag_power_dbm'] != -56.9357
    if case.startswith('unequal'):
        params = yaml.safe_load((tmp_path / 'graph' / 'params.yaml').read_text())
        radii = [params[f'/robot_{i}/controller']['ros__parameters']['radius'] for i in range(3)]
        assert radii == [0.2, 0.45, 0.3]
