"""The compiled signal models give the numbers of the numpy formulation they replaced (with
the project's own elementary functions, swarm_fusion.ieee_arrays), bit for bit, for every model
a scenario can configure (plume or roadway gas, open or roadway call, walls on or off, one
sampling period or one per reading)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from swarm_fusion import ieee_arrays as ia
from swarm_fusion import ieee_math
from swarm_pso_apf.keyed_random import SOURCE, Stream, normal_streams, uniform_streams
from swarm_sim.scenario.scenario import load_scenario
from swarm_sim.world.signals import SignalParams, sample_signals, walls_crossed

# --- the numpy formulation (as it was before the kernels) ------------------------------------

def _plume(points, p):
    g = p.gas
    rel = points - np.asarray(p.target)
    c, s = ieee_math.cos(p.wind_direction), ieee_math.sin(p.wind_direction)
    x = rel[..., 0] * c + rel[..., 1] * s
    y = -rel[..., 0] * s + rel[..., 1] * c
    xd = np.maximum(x, 0.0)
    sigma_y = (g.width0 + g.width_rate * xd) / math.sqrt(2.0 * math.pi)
    sigma_z = (g.height0 + g.height_rate * xd) / math.sqrt(2.0 * math.pi)
    conc = g.release_rate / (2.0 * math.pi * sigma_y * sigma_z) * ia.exp(
        (y - g.centre_offset) ** 2 / (-2.0 * sigma_y**2))
    return np.where(x > 0.0, conc, 0.0)


def _distance(points, p):
    rel = points - np.asarray(p.target)
    return ia.hypot(rel[..., 0], rel[..., 1])


def _rf(points, p, walls):
    d = np.maximum(_distance(points, p), 1e-3)
    rssi = p.rf.power_d0 - 10.0 * p.rf.loss_rate * ia.log10(d / p.rf.d0)
    return rssi if walls is None else rssi - p.rf.wall_loss * walls


def _sound(points, p, walls, fields):
    straight = _distance(points, p)
    d = np.maximum(straight, p.call.min_distance)
    energy = p.call.source_energy / ia.power(d, p.call.decay)
    if walls is not None:
        energy = energy * ia.power(p.call.wall_factor, walls)
    if p.call.model == 'roadway':
        road = fields.distance_at(points)
        along = road <= straight + p.call.detour_limit
        d_road = np.maximum(np.where(along, road, 1.0), p.call.min_distance)
        energy = np.where(along, p.call.source_energy / ia.power(d_road, p.call.decay), energy)
    return energy


def _sample(points, robots, period, seed, p, walls, fields):
    periods = int(period) if np.ndim(period) == 0 else \
        np.broadcast_to(np.asarray(period, dtype=np.int64), robots.shape)
    t = p.sample_period
    u_rf, u_call = uniform_streams(seed, SOURCE, periods,
                                   (Stream.RF_EMISSION, Stream.CALL_EMISSION))[..., 0]
    rf_on = u_rf < -ieee_math.expm1(-p.rf.intensity * t)
    call_on = u_call < -ieee_math.expm1(-p.call.intensity * t)
    gas_noise, shadow, eps = normal_streams(
        seed, robots, periods, (Stream.GAS_NOISE, Stream.RF_SHADOWING, Stream.SOUND_NOISE))[..., 0]
    expected = fields.gas_at(points) if p.gas.model == 'roadway' else _plume(points, p)
    gas = np.maximum(expected * (1.0 + p.gas.noise_ratio * gas_noise), 0.0)
    rssi = _rf(points, p, walls) - p.rf.shadowing_std * shadow
    rssi = np.where(rf_on & (rssi >= p.rf.sensitivity), rssi, -np.inf)
    sound = np.maximum(np.where(call_on, _sound(points, p, walls, fields), 0.0)
                       + p.call.noise_std * eps, 0.0)
    return gas, rssi, sound


# ----------------------------------------------------------------------------------------------

def _bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


@pytest.mark.parametrize('name', ['fig10_mine', 'open_field', 'mine_roadway', 'mine_panel'])
@pytest.mark.parametrize('walls_on', [False, True])
def test_sampled_readings_equal_the_numpy_formulation(name: str, walls_on: bool) -> None:
    s = load_scenario(name)
    p = s.signals
    if name == 'open_field':  # a crosswind offset and a turned wind, a decay without shortcut
        p = dataclasses.replace(p, wind_direction=0.7,
                                gas=dataclasses.replace(p.gas, centre_offset=1.5),
                                call=dataclasses.replace(p.call, decay=1.7, wall_factor=0.3),
                                rf=dataclasses.replace(p.rf, wall_loss=12.0))
    rng = np.random.default_rng(3)
    x0, y0, x1, y1 = s.grid.bounds
    points = np.column_stack([rng.uniform(x0, x1, 600), rng.uniform(y0, y1, 600)])
    points[:5] = np.asarray(p.target)  # at the source: the minimum distances
    robots = np.arange(600, dtype=np.int64) % 37
    walls = walls_crossed(s.grid, points, p.target) if walls_on else None
    for period in (0, 17, rng.integers(0, 10**6, 600)):
        want = _sample(points, robots, period, 5, p, walls, s.fields)
        got = sample_signals(points, robots, period, 5, p, walls, s.fields)
        for label, g, w in zip(('gas', 'rssi', 'sound'), (got.gas, got.rf_rssi, got.sound),
                               want, strict=True):
            assert np.array_equal(_bits(g), _bits(w)), (name, walls_on, label)


def test_the_readings_of_a_reading_period_are_heard_by_all_robots_alike() -> None:
    # Emissions are the source's: a period carries a burst for every robot or for none.
    p = SignalParams()
    pts = np.tile([[10.0, 0.0]], (50, 1))
    s = sample_signals(pts, np.arange(50, dtype=np.int64), 123, 4, p)
    assert np.isfinite(s.rf_rssi).all() or np.isneginf(s.rf_rssi).all()
