"""Signals that follow the roadways, against cases solvable by hand: the ventilation's flow, the
gas it carries, and the call's roadway distance."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from swarm_sim.errors import SimError
from swarm_sim.world.maps import OccupancyMap
from swarm_sim.world.roadway import gas_transport, roadway_distance, ventilation
from swarm_sim.world.signals import CallParams, SignalParams, sound_expected

RES = 0.5


def _corridors(rows: int, cols: int, free: list[tuple[int, slice | int, slice | int]]
               ) -> OccupancyMap:
    """A rock grid with the given free cells: (row, cols) or (rows, col) one cell wide."""
    v = np.full((rows, cols), 100, dtype=np.int8)
    for r, c, _ in free:
        v[r, c] = 0
    return OccupancyMap(v, RES)


def _duct(length: int) -> OccupancyMap:
    return _corridors(3, length, [(1, slice(None), 0)])


def test_a_straight_duct_has_the_analytic_advection_diffusion_profile() -> None:
    # U c' - D c'' = Q/A delta(x - xs), c(0) = 0 at the intake, all gas leaving at the return:
    # c = Q/(U A) e^(-U xs/D) (e^(U x/D) - 1) upstream, Q/(U A) (1 - e^(-U xs/D)) downstream.
    n, u, d, q, height = 100, 0.5, 1.0, 0.01, 3.0
    flow = ventilation(_duct(n), ('west',), ('east',), u, height)
    assert flow.flow_rate == pytest.approx(u * RES * height, rel=1e-9)
    xs = 40
    c = gas_transport(_duct(n), flow, ((xs + 0.5) * RES, 1.5 * RES), q, d)[1]
    x = np.arange(n) * RES  # from the intake cell's centre
    a = RES * height
    plateau = q / (u * a)
    exact = np.where(x <= xs * RES,
                     plateau * math.exp(-u * xs * RES / d) * np.expm1(u * x / d),
                     plateau * -math.expm1(-u * xs * RES / d))
    seen = exact > 0.01 * plateau
    assert np.all(np.abs(c[seen] - exact[seen]) <= 0.02 * exact[seen])
    assert c[-1] == pytest.approx(exact[-1], rel=0.02)  # all the gas leaves at the return


def test_a_dead_end_holds_still_air_and_pure_diffusion() -> None:
    # A duct (row 1) from the west intake to the east return, and a closed stub north of
    # cell 10, 20 cells long (rows 2..21 of column 10): no air moves into it.
    grid = _corridors(23, 30, [(1, slice(None), 0), (slice(2, 22), 10, 0)])
    flow = ventilation(grid, ('west',), ('east',), 1.0, 3.0)
    stub = (slice(2, 22), 10)
    assert np.abs(flow.u_north[1:21, 10]).max() < 1e-12
    assert np.allclose(flow.phi[stub], flow.phi[1, 10])
    # Gas released in the duct upstream of the stub fills it evenly (no flux, no sink).
    d = 0.8
    c = gas_transport(grid, flow, (5.25 * RES, 1.5 * RES), 0.02, d)
    assert np.allclose(c[stub], c[1, 10], rtol=1e-9)
    # Released at the stub's closed end, it leaves by diffusion alone: the same flux Q through
    # every face, so the concentration drops by Q / (D A / dx) from cell to cell.
    q = 0.02
    c = gas_transport(grid, flow, (10.5 * RES, 21.5 * RES), q, d)
    steps = -np.diff(c[2:22, 10])  # from the mouth towards the end: rising
    assert np.allclose(-steps, q / (d * RES * 3.0 / RES), rtol=1e-9)


@pytest.mark.parametrize(('left', 'right'), [(20, 20), (20, 60)])
def test_the_flow_splits_at_a_t_junction_as_the_boundary_conditions_say(left: int,
                                                                        right: int) -> None:
    # An intake at the foot of a stem, returns at the ends of two arms of `left` and `right`
    # faces from the junction: a resistor network, so the arms carry phi_J / length each.
    stem, cols = 15, left + right + 1
    j = left
    grid = _corridors(stem + 2, cols, [(stem, slice(None), 0), (slice(0, stem), j, 0)])
    flow = ventilation(grid, ((j * RES + 0.25, 0.25),),
                       ((0.25, stem * RES + 0.25), (cols * RES - 0.25, stem * RES + 0.25)),
                       1.0, 3.0)
    out = flow.net_outflow()
    into_left, into_right = -out[stem, 0], -out[stem, cols - 1]
    assert into_left + into_right == pytest.approx(flow.flow_rate, rel=1e-9)
    assert into_left / into_right == pytest.approx(right / left, rel=1e-9)
    inner = flow.ventilated & ~flow.intake & ~flow.outlet
    assert np.abs(out[inner]).max() < 1e-12 * flow.flow_rate  # divergence-free


def test_the_mine_roadway_flow_is_divergence_free_and_confined_to_free_cells() -> None:
    from swarm_sim.scenario.scenario import load_scenario

    s = load_scenario('mine_roadway')
    v = s.signals.ventilation
    assert v is not None
    flow = ventilation(s.grid, v.intakes, v.returns, v.air_speed, v.height)
    out = flow.net_outflow()
    inner = flow.ventilated & ~flow.intake & ~flow.outlet
    assert np.abs(out[inner]).max() < 1e-9 * flow.flow_rate
    assert -out[flow.outlet].sum() == pytest.approx(flow.flow_rate, rel=1e-9)
    vx, vy = flow.cell_velocity()
    assert np.all(vx[s.grid.occupied] == 0) and np.all(vy[s.grid.occupied] == 0)
    assert s.fields is not None and s.fields.gas is not None
    gas = s.fields.gas
    assert np.all(np.isfinite(gas)) and np.all(gas >= 0) and np.all(gas[s.grid.occupied] == 0)


def test_a_call_behind_a_pillar_follows_the_roadway_not_the_straight_line() -> None:
    # An L of roadway around a pillar: miner at the foot of the L, the listener at the end of
    # its other leg. The roadway distance is the two legs (through the inner corner region),
    # the straight line cuts through 4 m of rock.
    v = np.full((24, 24), 100, dtype=np.int8)
    v[0:4, 0:24] = 0  # the bottom leg, y 0..2 m
    v[0:24, 20:24] = 0  # the right leg, x 10..12 m
    grid = OccupancyMap(v, RES)
    miner, listener = (1.0, 1.0), (11.0, 11.0)
    dist = roadway_distance(grid, miner)
    col, row = int(listener[0] / RES), int(listener[1] / RES)
    # Shortest path: along the bottom leg to the corner of the pillar (10, 2), then up: the
    # straight segments (1, 1) -> (10, 2) -> the listener's cell centre.
    centre = ((col + 0.5) * RES, (row + 0.5) * RES)
    by_hand = math.dist(miner, (10.0, 2.0)) + math.dist((10.0, 2.0), centre)
    # A path through cell centres in 16 directions is up to 5 % longer than the true one.
    assert by_hand <= dist[row, col] <= 1.05 * by_hand
    straight = math.dist(miner, listener)
    assert by_hand > straight + 2.0
    from swarm_sim.world.cell_fields import SignalFields

    fields = SignalFields(grid, None, dist, None, None, 0.0, int((v == 0).sum()), 0.0, 'solved')
    call = CallParams(model='roadway', wall_factor=0.001, detour_limit=60.0)
    p = SignalParams(target=miner, call=call)
    e = sound_expected(np.array([listener]), p, np.array([1.0]), fields)[0]
    road = fields.distance_at(np.array([listener]))[0]
    assert road == pytest.approx(math.dist(miner, (10.0, 2.0)) + math.dist((10.0, 2.0),
                                                                         listener), rel=0.05)
    assert e == pytest.approx(call.source_energy / road**call.decay, rel=1e-12)
    assert e < call.source_energy / straight**call.decay / 1.4  # not the straight line's
    # With a detour limit shorter than the detour, only the path through the rock is left.
    short = SignalParams(target=miner, call=CallParams(model='roadway', wall_factor=0.001,
                                                       detour_limit=1.0))
    e = sound_expected(np.array([listener]), short, np.array([1.0]), fields)[0]
    assert e == pytest.approx(call.source_energy / straight**call.decay * 0.001, rel=1e-12)


def test_a_ventilation_whose_air_reaches_no_free_cell_is_rejected() -> None:
    # Two separate ducts: the intake in one, the return in the other.
    grid = _corridors(5, 20, [(1, slice(None), 0), (3, slice(None), 0)])
    with pytest.raises(SimError, match='no intake is connected to a return'):
        ventilation(grid, ((0.25, 0.75),), ((9.75, 1.75),), 1.0, 3.0)


def test_a_miner_in_a_sealed_chamber_no_air_reaches_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / 'sealed.yaml'
    path.write_text(yaml.safe_dump({
        'map': {'grid': ['0000000000', '1111111111', '0000011111', '0000011111'],
                'resolution': 2.0},
        'target': {'position': [3.0, 1.0]},  # in the sealed room at the bottom
        'signals': {'ventilation': {'intakes': ['west'], 'returns': ['east']}},
        'robots': {'count': 1, 'start_poses': [[1.0, 7.0, 0.0]]},
    }))
    out = subprocess.run(['swarm', 'check', str(path)], capture_output=True, text=True)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert 'sealed.yaml: target.position' in out.stderr and 'no air reaches' in out.stderr


def _scenario_with(tmp_path: Path, **changes: object) -> Path:
    from swarm_sim.scenario.scenario import find_scenario

    data = yaml.safe_load(find_scenario('mine_roadway').read_text())
    data['map']['file'] = str(find_scenario('mine_roadway').parent.parent / 'maps' /
                              'mine_roadway.yaml')
    for key, value in changes.items():
        section, name = key.split('.')
        data.setdefault(section, {})[name] = value
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(('changes', 'words'), [
    ({'signals.ventilation': {'intakes': [[20.0, 20.0]], 'returns': [[5.0, 30.0]]}},
     ('signals.ventilation', 'intakes[0]', 'not in a free cell')),
    ({'signals.ventilation': {'intakes': ['north'], 'returns': ['east']}},
     ('signals.ventilation.intakes[0]', 'north edge', 'no free cell')),
    ({'signals.gas': {'model': 'roadway'}, 'signals.ventilation': None},
     ('signals.gas.model', 'needs a signals.ventilation')),
], ids=lambda v: str(v)[:30])
def test_swarm_check_rejects_a_ventilation_or_source_no_air_reaches(
        tmp_path: Path, changes: dict, words: tuple[str, ...]) -> None:
    data_changes = {k: v for k, v in changes.items() if v is not None}
    path = _scenario_with(tmp_path, **data_changes)
    if any(v is None for v in changes.values()):
        data = yaml.safe_load(path.read_text())
        data['signals'].pop('ventilation')
        path.write_text(yaml.safe_dump(data))
    out = subprocess.run(['swarm', 'check', str(path)], capture_output=True, text=True)
    assert out.returncode == 2, out.stdout + out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in out.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_swarm_field_writes_the_fields_and_their_picture(tmp_path: Path) -> None:
    out = subprocess.run(['swarm', 'field', 'mine_roadway', '--out', str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    z = np.load(tmp_path / 'fields.npz')
    assert set(z.files) == {'gas', 'call', 'rf', 'flow_x', 'flow_y'}
    from swarm_sim.scenario.scenario import load_scenario

    s = load_scenario('mine_roadway')
    for name in z.files:
        assert z[name].shape == s.grid.shape
    gas = z['gas']
    assert np.all(np.isfinite(gas)) and np.all(gas >= 0) and np.all(gas[s.grid.occupied] == 0)
    # The miner's cell holds the most gas; the portal's intake air none above the threshold.
    row, col = int(50.0 / 0.5), int(88.0 / 0.5)
    assert gas[row, col] == gas.max()
    assert gas[58:64, 0:20].max() < s.signals.gas.threshold
    assert (tmp_path / 'fields.png').stat().st_size > 50_000
    check = subprocess.run(['swarm', 'check', 'mine_roadway'], capture_output=True, text=True)
    assert 'gas roadway, call roadway' in check.stdout and 'm^3/s' in check.stdout


def test_the_disk_cache_gives_back_what_was_solved(tmp_path: Path, monkeypatch) -> None:
    from swarm_sim.scenario.scenario import load_scenario
    from swarm_sim.world import fields as fields_module

    monkeypatch.setenv('SWARM_CACHE', str(tmp_path))
    monkeypatch.setattr(fields_module, '_MEMORY', {})
    s = load_scenario('mine_roadway')
    assert s.fields is not None and s.fields.cached == 'solved'
    monkeypatch.setattr(fields_module, '_MEMORY', {})
    again = load_scenario('mine_roadway')
    assert again.fields is not None and again.fields.cached == 'disk'
    for name in ('gas', 'distance', 'flow_x', 'flow_y'):
        assert np.array_equal(getattr(s.fields, name), getattr(again.fields, name))
    assert json.dumps(again.fields.flow_rate) == json.dumps(s.fields.flow_rate)
