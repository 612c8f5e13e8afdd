"""Belief and truth: every strategy is set up from what the scenario's ``belief:`` tells it,
never from the signals the world samples; ``--world mismatch`` draws each run's truth around
the belief, keyed by the seed, and says what it drew."""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from swarm_sim.batch.engine import simulate
from swarm_sim.batch.plugin import PluginRobots
from swarm_sim.scenario.mismatch import RANGES, truth_values
from swarm_sim.scenario.scenario import (
    apply_strategy,
    find_scenario,
    robot_node_parameters,
    scenario_from_mapping,
)
from swarm_sim.scenario.strategies import ABLATIONS, STRATEGIES, known_strategies
from swarm_sim.sim.world import World

#: What a rescuer is told (the tag's datasheet, a guessed path loss and release...).
BELIEF = {'rf': {'power_d0': -58.0, 'loss_rate': 2.2, 'shadowing_std': 4.0,
                 'intensity': 0.1, 'wall_loss': 30.0, 'threshold': -88.0},
          'gas': {'release_rate': 0.04, 'diffusivity': 1.5, 'threshold': 0.002},
          'call': {'source_energy': 0.5, 'decay': 2.1, 'threshold': 0.002, 'intensity': 0.004}}


def _scenario(truth: dict[str, Any], belief: dict[str, Any] | None) -> Any:
    path = find_scenario('mine_roadway')
    data = yaml.safe_load(path.read_text())
    for part, values in truth.items():
        data['signals'].setdefault(part, {}).update(values)
    if belief is not None:
        data['belief'] = belief
    return scenario_from_mapping(data, path)


def _strategies() -> list[str]:
    return [*STRATEGIES, *ABLATIONS, *[n for n, package, _ in known_strategies()
                                       if package != 'swarm_sim']]


def _setup_of(s: Any) -> dict[str, Any]:
    """Everything a strategy is set up with, in the nodes and in the engine."""
    out: dict[str, Any] = {part: dataclasses.asdict(getattr(s, part))
                           for part in ('fusion', 'pso', 'motion')}
    out['nodes'] = [robot_node_parameters(s, i) for i in range(s.robots.count)]
    if s.motion.search == 'external':  # what a plug-in's start is given
        world = World(s, s.seed)
        setup = PluginRobots(world, world.odometry.copy())._setup(world.odometry.copy())
        out['start'] = {k: v.tolist() if isinstance(v, np.ndarray) else repr(v)
                        for k, v in vars(setup).items()}
    return out


def test_without_a_belief_section_the_strategies_are_told_the_nominal_models() -> None:
    s = _scenario({}, None)
    assert s.belief == s.signals
    assert s.fusion.thresholds == (s.signals.gas.threshold, s.signals.rf.threshold,
                                   s.signals.call.threshold)
    assert (s.fusion.tag_power_d0, s.fusion.tag_loss_rate) == (-56.9357, 2.0)


def test_the_belief_sets_the_fusion_and_not_the_truth() -> None:
    s = _scenario({}, BELIEF)
    assert s.signals.rf.power_d0 == -56.9357  # the world's tag: the scenario's signals
    assert s.told.rf.power_d0 == -58.0
    assert s.fusion.tag_power_d0 == -58.0 and s.fusion.tag_loss_rate == 2.2
    assert s.fusion.call_energy == 0.5 and s.fusion.call_decay == 2.1
    assert s.fusion.thresholds == (0.002, -88.0, 0.002)
    assert s.fusion.rf_intensity == 0.1 and s.fusion.call_intensity == 0.004
    v2 = apply_strategy(s, 'robust-fusion-v2')
    assert v2.motion.sight_walls  # the belief's wall loss (30 dB) makes walls stop sight
    # sight range: 2 shadowing stds (8 dB) above the believed threshold on the believed law
    assert v2.motion.sight_range == pytest.approx(10 ** ((-58.0 + 88.0 - 8.0) / 22.0))


@pytest.mark.parametrize('strategy', _strategies())
def test_the_same_belief_and_another_truth_set_every_strategy_up_alike(strategy: str) -> None:
    truth_a = {'rf': {'power_d0': -50.0, 'loss_rate': 2.7, 'shadowing_std': 7.0,
                      'intensity': 0.05, 'correlation_distance': 5.0},
               'gas': {'release_rate': 0.2, 'diffusivity': 0.6},
               'call': {'source_energy': 0.1, 'bouts': True}}
    truth_b = {'rf': {'power_d0': -62.0, 'loss_rate': 1.9, 'fading': 'rician'},
               'gas': {'release_rate': 0.02, 'model': 'filaments'},
               'anemometer': {'enabled': True}}
    told = {'rf': BELIEF['rf'] | {'correlation_distance': 0.0, 'fading': 'none'},
            'gas': BELIEF['gas'] | {'model': 'roadway'}, 'call': BELIEF['call'] | {'bouts': False},
            'anemometer': {'enabled': True}}  # the whole belief, whatever the truth
    a = apply_strategy(_scenario(truth_a, told), strategy)
    b = apply_strategy(_scenario(truth_b, told), strategy)
    assert a.told == b.told and a.signals != b.signals
    assert json.dumps(_setup_of(a), sort_keys=True, default=str) == \
        json.dumps(_setup_of(b), sort_keys=True, default=str)


def test_a_mismatched_world_draws_its_truth_in_the_ranges_around_the_belief() -> None:
    s = _scenario({}, BELIEF)
    belief = truth_values(s.told)
    drawn = [truth_values(s.with_overrides(seed=seed, world='mismatch').signals)
             for seed in range(1, 41)]
    for name, how, low, high in RANGES:
        values = np.array([d[name] for d in drawn])
        if how == 'offset':
            assert np.all((values >= belief[name] + low) & (values <= belief[name] + high))
        elif how == 'absolute':
            assert np.all((values >= low) & (values <= high))
        else:
            assert np.all((values >= belief[name] * low) & (values <= belief[name] * high))
        assert len(set(values.tolist())) == 40, name  # each seed a truth of its own
        assert values.max() - values.min() > 0.5 * (high - low) * (
            belief[name] if how == 'ratio' else 1.0), name  # spread over the range
    again = s.with_overrides(seed=7, world='mismatch')
    assert truth_values(again.signals) == drawn[6]  # keyed by the seed
    assert again.told == s.told and again.fusion == s.fusion


def test_a_mismatched_run_says_what_it_drew(tmp_path: Path) -> None:
    s = _scenario({}, None).with_overrides(seed=3, world='mismatch', max_steps=20)
    r = simulate(apply_strategy(s, 'fusion-pso'))
    assert r.world == 'mismatch'
    assert r.tag_power_dbm == s.signals.rf.power_d0 != -56.9357
    assert r.burst_interval_s == pytest.approx(1.0 / s.signals.rf.intensity)
    out = subprocess.run(['swarm', 'run', 'mine_roadway', '--engine', '--world', 'mismatch',
                          '--seed', '3', '--max-steps', '20', '--no-plot', '--record',
                          str(tmp_path / 'run')], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    assert summary['world'] == 'mismatch'
    assert summary['release_kg_s'] == pytest.approx(s.signals.gas.release_rate)
    assert summary['tag_power_dbm'] == pytest.approx(r.tag_power_dbm)
