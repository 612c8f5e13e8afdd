"""The gas filaments (swarm_sim.world.filaments) against the steady roadway field and against
what plumes show: the time-mean in a straight duct is the steady solution, the share of time
above the threshold falls downstream on mine_roadway, the peak-to-mean ratio at the edge of
the plume is that of an intermittent plume; no filament ever sits in rock; a closed region of
the ventilation's schedule shuts the air."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from swarm_sim.scenario.scenario import find_scenario, load_scenario, scenario_from_mapping
from swarm_sim.sim.plume import plume_run, probes_downstream, steady_gas
from swarm_sim.world import filaments
from swarm_sim.world.air import BLOCKED
from swarm_sim.world.filaments import turbulence_std
from swarm_sim.world.mine_signals import MineSignals


def _duct(rate: float, extra: dict[str, Any] | None = None) -> Any:
    """A straight duct 40 m x 3 m at 0.5 m a cell, ventilated west to east at 1 m/s, the
    miner 10 m in; its filaments released ``rate`` a second."""
    rows = ['1' * 80] + ['0' * 80] * 6 + ['1' * 80]
    signals: dict[str, Any] = {
        'ventilation': {'intakes': ['west'], 'returns': ['east'], 'air_speed': 1.0,
                        'height': 3.0},
        'gas': {'model': 'filaments', 'release_rate': 0.05, 'diffusivity': 1.0,
                'filaments': {'rate': rate, 'spin_up': 120.0}}, **(extra or {})}
    data = {'name': 'duct', 'seed': 3, 'map': {'grid': rows, 'resolution': 0.5},
            'target': {'position': [10.0, 2.0], 'capture_radius': 1.0}, 'signals': signals,
            'robots': {'count': 1, 'start_poses': [[2.0, 2.0, 0.0]]}, 'run': {'max_steps': 10}}
    return scenario_from_mapping(data, Path('duct.yaml'))


def test_the_walk_diffuses_at_the_gas_diffusivity() -> None:
    # T sigma^2 (1 + a) / (2 (1 - a)) = D, a = exp(-T / T_L): by hand for T = 0.4, T_L = 0.05.
    a = np.exp(-8.0)
    sigma = turbulence_std(1.0, 0.05, 0.4)
    assert 0.4 * sigma ** 2 * (1 + a) / (2 * (1 - a)) == pytest.approx(1.0, rel=1e-12)
    assert sigma == pytest.approx(np.sqrt(2.0 / 0.4 * (1 - a) / (1 + a)), rel=1e-12)


def test_the_time_mean_in_a_duct_is_the_steady_field(monkeypatch: pytest.MonkeyPatch) -> None:
    # 200 filaments a second (the default is 0.5): the mean does not depend on the rate, and a
    # 1,000 s mean of this many is precise enough to hold 15 % where the steady field is a
    # hundredth of the threshold (a few metres upstream of the miner). On one core: the
    # tests run two at a time.
    monkeypatch.setattr(filaments, 'PARALLEL_FILAMENTS', 10**9)
    s = _duct(200.0)
    steady = steady_gas(s)
    run = plume_run(s, 1000.0, cell_average=True)
    where = steady > s.signals.gas.threshold / 100
    assert where.sum() > 350  # the whole duct downstream and 4 m upstream of the miner
    ratio = run.mean[where] / steady[where]
    assert ratio.min() > 0.85 and ratio.max() < 1.15, (ratio.min(), ratio.max())
    # The far field: the release mixed over the section, Q / (u A), by hand.
    assert run.mean[1:7, 60:75].mean() == pytest.approx(0.05 / (1.0 * 3.0 * 3.0), rel=0.05)


def test_no_filament_is_ever_in_rock_or_in_a_closed_region() -> None:
    s = load_scenario('mine_roadway_filaments')
    seeds = np.array([4], dtype=np.int64).view(np.uint64)
    none = np.zeros(0, dtype=np.int64)
    m = MineSignals(s.signals, s.fields, s.grid, seeds, none, none.view(np.uint64), seeds, 1, 1)
    assert m.filaments is not None
    kind = s.fields.air.kind[0]
    for period in range(300):
        m.advance_period(period)
        f = m.filaments.f[0, :m.filaments.count[0]]
        rows, cols = np.floor(f[:, 1] / 0.5).astype(int), np.floor(f[:, 0] / 0.5).astype(int)
        assert np.all((rows >= 0) & (rows < kind.shape[0]) & (cols >= 0)
                      & (cols < kind.shape[1]))
        assert not np.any(kind[rows, cols] == BLOCKED)
    assert m.filaments.count[0] > 100


def test_downstream_the_plume_is_intermittent_on_mine_roadway() -> None:
    s = load_scenario('mine_roadway_filaments')
    th = s.signals.gas.threshold
    steady = steady_gas(s)
    probes = probes_downstream(s, (10.0, 25.0, 50.0), steady)
    run = plume_run(s, 1000.0, probes)
    share = (run.at_probes > th).mean(axis=0)
    assert share[0] >= share[1] >= share[2], share
    assert share[2] < 0.5, share
    mean = run.at_probes.mean(axis=0)
    at = [steady[int(y / 0.5), int(x / 0.5)] for x, y in probes]
    assert mean[2] > th and at[2] > th  # on average the gas is there: it comes and goes
    # The peak-to-mean ratio where the steady field is at the threshold (half to twice): an
    # intermittent plume's, 5 to 40 for 0.4 s samples over 1,000 s (the power law of odour
    # dispersion, (1000 / 0.4)^0.35 = 15.5; docs/signals.md).
    edge = (steady > 0.5 * th) & (steady < 2.0 * th) & (run.mean > 0)
    ratio = np.median(run.peak[edge] / run.mean[edge])
    assert 5.0 <= ratio <= 40.0, ratio


def test_a_closed_region_shuts_the_air_from_its_time_on() -> None:
    # A duct split by a pillar (x 20-30 m) into a north and a south branch; from 40 s on a door
    # shuts the north branch: its air stops, the south branch takes it all, no filament enters
    # the door's cells.
    rows = ['1' * 80] + ['0' * 80] * 2 + ['0' * 40 + '1' * 20 + '0' * 20] * 4 + \
        ['0' * 80] * 2 + ['1' * 80]
    data = {'name': 'loop', 'seed': 3, 'map': {'grid': rows, 'resolution': 0.5},
            'target': {'position': [10.0, 2.5], 'capture_radius': 1.0},
            'signals': {'ventilation': {
                'intakes': ['west'], 'returns': ['east'], 'air_speed': 1.0, 'height': 3.0,
                'schedule': [{'at': 20.0, 'air_speed': 2.0},
                             {'at': 40.0, 'closed': [[24.0, 3.5, 26.0, 4.5]]}]},
                'gas': {'model': 'filaments', 'filaments': {'rate': 5.0, 'spin_up': 0.0}}},
            'robots': {'count': 1, 'start_poses': [[2.0, 2.0, 0.0]]}, 'run': {'max_steps': 10}}
    s = scenario_from_mapping(data, Path('loop.yaml'))
    air = s.fields.air
    assert air.times.tolist() == [0.0, 20.0, 40.0]
    north, south = (slice(7, 9), 50), (slice(1, 3), 50)  # the branches' cells at x = 25 m
    assert air.east[0][north] == pytest.approx(air.east[0][south], rel=1e-6)  # a symmetric loop
    assert air.east[1][north] == pytest.approx(2.0 * air.east[0][north], rel=1e-6)
    assert np.all(air.kind[2][7:9, 48:52] == BLOCKED)
    assert np.all(air.east[2][7:9, 48:53] == 0.0)  # no air through the door
    # Either side of it the branch is two dead ends: their air dies away into them.
    assert np.abs(air.east[2][7:9, 42:58]).max() < 0.01 * air.east[2][1:3, 50].min()
    through = air.east[2][1:3, 50].sum() * 0.5 * 3.0  # all of it goes south now (m^3/s)
    assert through == pytest.approx(air.east[2][1:9, 10].sum() * 0.5 * 3.0, rel=1e-6)
    seeds = np.array([1], dtype=np.int64).view(np.uint64)
    none = np.zeros(0, dtype=np.int64)
    m = MineSignals(s.signals, s.fields, s.grid, seeds, none, none.view(np.uint64), seeds, 1, 1)
    assert m.filaments is not None
    for period in range(300):
        m.advance_period(period)
        if period * 0.4 >= 40.0:
            f = m.filaments.f[0, :m.filaments.count[0]]
            door = (f[:, 0] > 24.0) & (f[:, 0] < 26.0) & (f[:, 1] > 3.5) & (f[:, 1] < 4.5)
            assert not door.any()
    assert m.filaments.count[0] > 50


def test_the_shipped_filament_scenario_turns_every_mine_model_on() -> None:
    s = load_scenario('mine_roadway_filaments')
    p = s.signals
    assert p.gas.model == 'filaments' and p.gas.sensor.dynamics and p.anemometer.enabled
    assert p.rf.correlation_distance > 0 and p.rf.fading == 'rician' and p.call.bouts
    plain = yaml.safe_load(find_scenario('mine_roadway').read_text())
    mine = yaml.safe_load(find_scenario('mine_roadway_filaments').read_text())
    assert {k: v for k, v in plain.items() if k not in ('name', 'description', 'signals')} == \
        {k: v for k, v in mine.items() if k not in ('name', 'description', 'signals')}
