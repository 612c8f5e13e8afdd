"""What the batch engine gives a plug-in strategy (the graph's controller gives the same:
tests/ros/test_engine_equals_graph.py): the step's raw readings every sampling period and NaN
between, beacons that carry their sender's readings of the step they were sent in, and the
belief, never the truth."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from graph_helpers import in_the_plume
from swarm_sim.batch.engine import simulate
from swarm_sim.scenario.scenario import apply_strategy, load_scenario

PLUGINS = Path(__file__).resolve().parents[1] / 'plugins'


@pytest.fixture
def seen(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """Every call of the raw-follow plug-in (tests/plugins), with a copy of its inputs."""
    monkeypatch.syspath_prepend(str(PLUGINS))
    import raw_strategies

    calls: list[Any] = []
    step, start = raw_strategies.RawFollow.step, raw_strategies.RawFollow.start

    def record(self: Any, state: Any, inputs: Any) -> Any:
        calls.append(inputs)
        return step(self, state, inputs)

    def started(self: Any, setup: Any) -> Any:
        calls.append(setup)
        return start(self, setup)

    monkeypatch.setattr(raw_strategies.RawFollow, 'step', record)
    monkeypatch.setattr(raw_strategies.RawFollow, 'start', started)
    return calls


def _in_the_plume(tmp_path: Path, world: str = 'nominal') -> Any:
    s = load_scenario(in_the_plume(tmp_path)).with_overrides(robots=3, max_steps=13,
                                                              world=world)
    return apply_strategy(s, 'raw-follow')


def test_the_readings_come_every_sampling_period_and_the_beacons_carry_them(
        tmp_path: Path, seen: list[Any]) -> None:
    s = _in_the_plume(tmp_path)
    simulate(s)
    setup, *steps = seen
    assert [i.step for i in steps] == list(range(13))
    every = round(s.signals.sample_period / s.run.dt)
    assert every == 4
    for i in steps:
        if i.step % every == 0:  # a sampling step: every robot has a reading
            assert np.isfinite(i.wind).all() and not np.isnan(i.rssi).any()
            assert np.isfinite(i.sound).all() and np.isfinite(i.gas).all()
            assert (np.hypot(i.wind[:, 0], i.wind[:, 1]) > 0.05).all()  # the roadway's air
        else:
            assert np.isnan(i.wind).all() and np.isnan(i.rssi).all() and np.isnan(i.sound).all()
    # what a robot heard at step k + 1 is what its sender read at step k (a beacon every
    # sampling period: broadcast_always)
    for k in range(0, 12, every):
        sent, heard = steps[k], steps[k + 1]
        assert len(heard.heard_by) > 0
        for b in range(len(heard.heard_by)):
            j = int(np.flatnonzero(setup.ids == heard.heard_id[b])[0])
            assert heard.heard_wind[b].tolist() == sent.wind[j].tolist()
            assert heard.heard_rssi[b] == sent.rssi[j] and heard.heard_sound[b] == sent.sound[j]
            assert heard.heard_gas[b] == sent.gas[j]


def test_the_belief_is_what_the_strategy_is_told_never_the_truth(
        tmp_path: Path, seen: list[Any]) -> None:
    s = _in_the_plume(tmp_path, world='mismatch')
    simulate(s)
    belief = seen[0].belief
    assert 'target' not in belief  # where the miner is, no rescuer knows
    assert belief['rf']['power_d0'] == s.told.rf.power_d0 == -56.9357
    assert s.signals.rf.power_d0 != s.told.rf.power_d0  # this world's truth differs
    assert belief['gas']['model'] == 'filaments' and belief['anemometer']['enabled'] is True
    assert math.isclose(belief['sample_period'], 0.4)


def test_inputs_made_by_hand_get_nan_readings_of_the_right_shape() -> None:
    from swarm_pso_apf.strategy import StrategyInputs

    z = np.zeros
    i = StrategyInputs(step=0, pose=z((2, 3)), ranges=z((2, 16)), personal_best=z((2, 2)),
                       neighbourhood_best=z((2, 2)), evidence=z(2, bool), position=z((2, 2)),
                       bound=z(2), gas=z(2), heard_by=z(3, np.int64), heard_id=z(3, np.int64),
                       heard_position=z((3, 2)), heard_bound=z(3), heard_gas=z(3))
    assert i.wind.shape == (2, 2) and i.heard_wind.shape == (3, 2) and i.rssi.shape == (2,)
    assert np.isnan(i.sound).all() and np.isnan(i.heard_rssi).all()
