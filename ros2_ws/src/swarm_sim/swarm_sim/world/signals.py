"""The miner's three signals (section 3.1): gas plume (Eq. 12), RF tag (Eq. 11), calls (Eq. 10).

Every model gives the noise-free expectation at points (N, 2) and a noisy sample from
standard-normal draws passed in (keyed randomness, see :mod:`swarm_pso_apf.keyed_random`).
RF bursts and calls are Poisson processes of the source (section 5.1): a sampling period
carries a burst only if the source emitted in it. Gas is continuous.

Two models for the gas and the call: the paper's open-space ones (``plume``: Eq. 12;
``open``: Eq. 10 with the straight-line distance), and ``roadway`` ones that follow the mine
(:mod:`swarm_sim.world.roadway`): the gas the ventilation carries along the roadways, and a
call whose level falls with the distance along them. Their fields are solved once per
scenario (:mod:`swarm_sim.world.fields`) and passed in as ``fields``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion import ieee_math
from swarm_fusion.ieee_arrays import power_by
from swarm_fusion.ieee_math import exp, hypot, log10
from swarm_pso_apf.compiled import parallel_for
from swarm_pso_apf.keyed_random import SOURCE, Stream, key_array, key_of, normal_kernel, unit_of

from swarm_sim.errors import SimError
from swarm_sim.world.cell_fields import SignalFields
from swarm_sim.world.grid_kernels import walls_crossed_kernel
from swarm_sim.world.maps import OccupancyMap
from swarm_sim.world.signal_params import (
    CallParams,
    GasParams,
    RfParams,
    SignalParams,
    VentilationParams,
)

__all__ = ['NO_MINE', 'READING_COLUMNS', 'CallParams', 'GasParams', 'RfParams', 'SignalParams',
           'SignalSample', 'VentilationParams', 'emissions', 'gas_expected', 'plume_expected',
           'readings_kernel', 'rf_expected', 'roadway_inputs', 'sample_readings', 'sample_signals',
           'signal_constants', 'sound_expected', 'walls_crossed', 'world_readings']


#: The columns of the world's readings (N, 5): gas (kg/m^3), RSSI (dBm), sound, and the
#: anemometer's air velocity in the robot's base frame (m/s; NaN without an anemometer).
READING_COLUMNS = ('gas', 'rf_rssi', 'sound', 'wind_x', 'wind_y')

#: No mine model's inputs to the readings (:mod:`swarm_sim.world.mine_signals`): no RF offset
#: (the shadowing drawn anew each burst), no call gate, no wind.
NO_MINE = (np.zeros(0), np.zeros(0, dtype=np.bool_), np.zeros((0, 2)))


def gas_expected(points: NDArray[np.float64], p: SignalParams,
                 fields: SignalFields | None = None) -> NDArray[np.float64]:
    """Noise-free gas concentration (kg/m^3) at points (N, 2), by the scenario's gas model
    (the filaments: their time-mean, the steady roadway field, which ``fields`` must hold)."""
    if p.follows_roadways:
        if fields is None or fields.gas is None:
            msg = (f"the {p.gas.model} gas model's expected field needs the steady roadway "
                   'field solved')
            raise SimError(msg)
        return fields.gas_at(points)
    return plume_expected(points, p)

# Eq. 12 on the ground plane (z = 0), in the plume frame: x downwind, y crosswind.
def plume_expected(points: NDArray[np.float64], p: SignalParams) -> NDArray[np.float64]:
    """Noise-free plume concentration (kg/m^3) at points (N, 2); 0 upwind of the source."""
    return _plume_kernel(_points(points), *_plume_params(p))

def _points(points: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))

@functools.lru_cache(maxsize=64)
def _plume_params(p: SignalParams) -> tuple[float, ...]:
    g = p.gas
    return (float(p.target[0]), float(p.target[1]), ieee_math.cos(p.wind_direction),
            ieee_math.sin(p.wind_direction), g.release_rate, g.width0, g.width_rate, g.height0,
            g.height_rate, g.centre_offset)

@njit(cache=True, error_model='numpy')
def _plume_kernel(points: NDArray[np.float64], tx: float, ty: float, c: float, s: float,
                  release_rate: float, width0: float, width_rate: float, height0: float,
                  height_rate: float, centre_offset: float) -> NDArray[np.float64]:
    """Eq. 12 at every point, compiled (the scale 2 pi and sqrt(2 pi) first, squares as
    products)."""
    n = points.shape[0]
    out = np.empty(n)
    root_2pi = math.sqrt(2.0 * math.pi)
    two_pi = 2.0 * math.pi
    for i in range(n):
        rx, ry = points[i, 0] - tx, points[i, 1] - ty
        x = rx * c + ry * s
        y = -rx * s + ry * c
        xd = maximum_one(x, 0.0)
        sigma_y = (width0 + width_rate * xd) / root_2pi
        sigma_z = (height0 + height_rate * xd) / root_2pi
        factor = release_rate / (two_pi * sigma_y * sigma_z)
        off = y - centre_offset
        spread = exp(off * off / (-2.0 * (sigma_y * sigma_y)))
        out[i] = factor * spread if x > 0.0 else 0.0
    return out

@njit(cache=True)
def maximum_one(a: float, b: float) -> float:
    """np.maximum of two numbers: ``a`` when a >= b or a is NaN, else ``b``."""
    return a if a >= b or math.isnan(a) else b

# Eq. 11 without the shadowing term: P(d) = P(d0) - 10 alpha lg(d / d0).
def rf_expected(points: NDArray[np.float64], p: SignalParams,
                walls: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Noise-free RSSI of a tag burst (dBm) at points (N, 2), less wall losses if given."""
    return _rf_kernel(_points(points), float(p.target[0]), float(p.target[1]), p.rf.power_d0,
                      p.rf.loss_rate, p.rf.d0, _walls(walls), p.rf.wall_loss)

def _walls(walls: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """Walls crossed as the kernels take them: (N,) float64, or (0,) for none given."""
    if walls is None:
        return _NO_WALLS
    return np.ascontiguousarray(walls, dtype=np.float64).reshape(-1)

_NO_WALLS = np.zeros(0)

@njit(cache=True, error_model='numpy')
def _rf_kernel(points: NDArray[np.float64], tx: float, ty: float, power_d0: float,
               loss_rate: float, d0: float, walls: NDArray[np.float64], wall_loss: float
               ) -> NDArray[np.float64]:
    """Eq. 11 without shadowing at every point, compiled; ``walls`` (N,) or (0,) for none."""
    n = points.shape[0]
    scale = 10.0 * loss_rate
    out = np.empty(n)
    for i in range(n):
        d = maximum_one(hypot(points[i, 0] - tx, points[i, 1] - ty), 1e-3)
        out[i] = power_d0 - scale * log10(d / d0)
        if len(walls):
            out[i] = out[i] - wall_loss * walls[i]
    return out

# Eq. 10 without the noise term: y = g s / d^alpha.
def sound_expected(points: NDArray[np.float64], p: SignalParams,
                   walls: NDArray[np.float64] | None = None,
                   fields: SignalFields | None = None) -> NDArray[np.float64]:
    """Noise-free energy of a call (sensor units) at points (N, 2), less wall losses if given.

    Roadway model: d is the distance along the roadways where that is no more than
    ``detour_limit`` longer than the straight line (no wall loss then); elsewhere the straight
    line with ``wall_factor`` per wall.
    """
    pts = _points(points)
    return _sound_kernel(pts, float(p.target[0]), float(p.target[1]), p.call.source_energy,
                         p.call.decay, p.call.min_distance, _walls(walls), p.call.wall_factor,
                         _road(pts, p, fields), p.call.detour_limit)

def _road(points: NDArray[np.float64], p: SignalParams, fields: SignalFields | None
          ) -> NDArray[np.float64]:
    """The roadway distances the roadway call model needs (N,), else (0,)."""
    if p.call.model != 'roadway':
        return _NO_WALLS
    if fields is None or fields.distance is None:
        msg = "the roadway call model needs the scenario's solved fields"
        raise SimError(msg)
    return np.ascontiguousarray(fields.distance_at(points), dtype=np.float64)

@njit(cache=True, error_model='numpy')
def _sound_kernel(points: NDArray[np.float64], tx: float, ty: float, source_energy: float,
                  decay: float, min_distance: float, walls: NDArray[np.float64],
                  wall_factor: float, road: NDArray[np.float64], detour_limit: float
                  ) -> NDArray[np.float64]:
    """Eq. 10 without noise at every point, compiled; ``walls`` and ``road`` (N,) or (0,) for
    none."""
    n = points.shape[0]
    out = np.empty(n)
    for i in range(n):
        straight = hypot(points[i, 0] - tx, points[i, 1] - ty)
        d = maximum_one(straight, min_distance)
        energy = source_energy / power_by(d, decay)
        if len(walls):
            energy = energy * power_by(wall_factor, walls[i])
        if len(road) and road[i] <= straight + detour_limit:
            d_road = maximum_one(road[i], min_distance)
            energy = source_energy / power_by(d_road, decay)
        out[i] = energy
    return out

def emissions(seed: int, period: int | NDArray[np.int64], p: SignalParams
              ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Whether the source emitted an RF burst and a call in sampling period(s) ``period``.

    Poisson processes: an event falls in a period of length T with probability 1 - exp(-lambda T).
    The draws are keyed by the period only, so every robot hears the same emissions.
    """
    periods = np.atleast_1d(np.asarray(period, dtype=np.int64))
    rf, call = _emissions_kernel(key_array(seed), periods.reshape(-1).view(np.uint64),
                                 *_emission_odds(p))
    return rf.reshape(periods.shape), call.reshape(periods.shape)

@functools.lru_cache(maxsize=64)
def _emission_odds(p: SignalParams) -> tuple[float, float]:
    """The probability of a burst and of a call in one sampling period (with call bouts: of a
    call within a bout)."""
    t = p.sample_period
    calls = p.call.bout_intensity if p.call.bouts else p.call.intensity
    return -ieee_math.expm1(-p.rf.intensity * t), -ieee_math.expm1(-calls * t)

_SOURCE_KEY = np.uint64(SOURCE)

_RF_EMISSION, _CALL_EMISSION = np.uint64(Stream.RF_EMISSION), np.uint64(Stream.CALL_EMISSION)

_SIGNAL_NOISE = np.array([Stream.GAS_NOISE, Stream.RF_SHADOWING, Stream.SOUND_NOISE],
                         dtype=np.uint64)

@njit(cache=True)
def _emissions_kernel(seed: NDArray[np.uint64], periods: NDArray[np.uint64], rf_odds: float,
                      call_odds: float) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """:func:`emissions` of (K,) periods and seeds (each of length 1 or K): the source's
    first draw of each period's key."""
    count = max(len(seed), len(periods))
    rf = np.empty(count, dtype=np.bool_)
    call = np.empty(count, dtype=np.bool_)
    for k in range(count):
        run, period = seed[k % len(seed)], periods[k % len(periods)]
        rf[k] = unit_of(key_of(run, _SOURCE_KEY, period, _RF_EMISSION), np.uint64(0)) < rf_odds
        call[k] = unit_of(key_of(run, _SOURCE_KEY, period, _CALL_EMISSION),
                          np.uint64(0)) < call_odds
    return rf, call

def walls_crossed(grid: OccupancyMap, points: NDArray[np.float64],
                  target: tuple[float, float] | NDArray[np.float64]) -> NDArray[np.float64]:
    """Number of walls (runs of blocked cells) on the segment from each point (N, 2) to the
    target: one point for all, or (N, 2), one per point.

    Exact: the segment's cells are walked one by one (compiled), each entry into a blocked run
    counts once, and a point inside a wall counts that wall. Outside the map is blocked. A
    point's count does not depend on the other points.
    """
    start = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))
    end = np.ascontiguousarray(np.broadcast_to(np.asarray(target, dtype=np.float64),
                                               start.shape))
    return walls_crossed_kernel(*grid.kernel_args, start, end).astype(np.float64)

@dataclass(frozen=True)
class SignalSample:
    """Raw readings of one sampling period, (N,) each; see swarm_msgs/SignalReadings."""

    gas: NDArray[np.float64]  # (kg/m^3)
    rf_rssi: NDArray[np.float64]  # (dBm), -inf when no burst was decoded
    sound: NDArray[np.float64]  # (sensor units)

def sample_signals(points: NDArray[np.float64], robots: NDArray[np.int64],
                   period: int | NDArray[np.int64], seed: int | NDArray[np.int64],
                   p: SignalParams, walls: NDArray[np.float64] | None = None,
                   fields: SignalFields | None = None) -> SignalSample:
    """Noisy readings of robots ``robots`` (N,) at ``points`` (N, 2) in sampling ``period``.

    ``period`` is one sampling period for all, or one per reading (N,) (for long sweeps);
    ``seed`` one run's seed, or one per reading (runs stepped together); ``fields``: the
    scenario's roadway fields (for the roadway models).
    """
    readings = sample_readings(points, robots, period, seed, p, walls, fields)
    return SignalSample(readings[:, 0].copy(), readings[:, 1].copy(), readings[:, 2].copy())

def sample_readings(points: NDArray[np.float64], robots: NDArray[np.int64],
                    period: int | NDArray[np.int64], seed: int | NDArray[np.int64],
                    p: SignalParams, walls: NDArray[np.float64] | None = None,
                    fields: SignalFields | None = None) -> NDArray[np.float64]:
    """:func:`sample_signals` as one array (N, 3): gas, RSSI, sound (the world's readings but
    the wind)."""
    pts = _points(points)
    n = len(pts)
    periods = np.ascontiguousarray(np.asarray(period, dtype=np.int64).reshape(-1))
    if len(periods) not in (1, n):
        periods = np.ascontiguousarray(np.broadcast_to(periods, (n,)))
    gas_road, road = roadway_inputs(pts, p, fields)
    seeds = key_array(int(seed)) if isinstance(seed, int | np.integer) else \
        np.ascontiguousarray(np.asarray(seed, dtype=np.int64).reshape(-1)).view(np.uint64)
    return readings_kernel(
        pts, seeds, np.ascontiguousarray(robots, dtype=np.int64).reshape(-1).view(np.uint64),
        periods.view(np.uint64), signal_constants(p), gas_road, _walls(walls), road, NO_MINE,
        parallel_for(n))[:, :3].copy()

def roadway_inputs(points: NDArray[np.float64], p: SignalParams, fields: SignalFields | None
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """What the roadway models take from the scenario's solved fields at ``points`` (N, 2):
    the gas concentration (N,) of the roadway gas model and the roadway distances (N,) of the
    roadway call model, each (0,) when its model is another."""
    gas_road = _NO_WALLS
    if p.gas.model == 'roadway':
        if fields is None or fields.gas is None:
            msg = "the roadway gas model needs the scenario's solved fields"
            raise SimError(msg)
        gas_road = np.ascontiguousarray(fields.gas_at(points), dtype=np.float64)
    return gas_road, _road(points, p, fields)

@functools.lru_cache(maxsize=64)
def signal_constants(p: SignalParams) -> tuple[Any, ...]:
    """The scenario's signal parameters as :func:`readings_kernel` takes them: the noise
    streams, the odds of an emission, the plume's parameters and the models' constants."""
    return (_SIGNAL_NOISE, *_emission_odds(p), _plume_params(p), p.gas.noise_ratio,
            p.rf.power_d0, p.rf.loss_rate, p.rf.d0, p.rf.wall_loss, p.rf.shadowing_std,
            p.rf.sensitivity, p.call.source_energy, p.call.decay, p.call.min_distance,
            p.call.wall_factor, p.call.detour_limit, p.call.noise_std)

@njit(cache=True)
def readings_kernel(points: NDArray[np.float64], seed: NDArray[np.uint64],  # type: ignore[no-untyped-def]
                    robots: NDArray[np.uint64], periods: NDArray[np.uint64], constants,
                    gas_road: NDArray[np.float64], walls: NDArray[np.float64],
                    road: NDArray[np.float64], mine, parallel: bool) -> NDArray[np.float64]:
    """The readings (N, 5) of ``robots`` at ``points`` in sampling ``periods``
    (:data:`READING_COLUMNS`; keys as :func:`_sample_kernel`'s), ``constants`` the scenario's
    (:func:`signal_constants`), ``gas_road`` and ``road`` the roadway models' inputs
    (:func:`roadway_inputs`; with the mine's models, the gas as the sensors give it),
    ``walls`` the walls crossed to the source ((0,): none), ``mine`` the mine models' inputs
    (:data:`NO_MINE`, or :meth:`swarm_sim.world.mine_signals.MineSignals.inputs`')."""
    (streams, rf_odds, call_odds, plume, noise_ratio, power_d0, loss_rate, d0, wall_loss,
     shadowing_std, sensitivity, source_energy, decay, min_distance, wall_factor,
     detour_limit, noise_std) = constants
    rf_offset, call_gate, wind = mine
    return _sample_kernel(points, seed, robots, periods, streams, rf_odds, call_odds,
                          gas_road, plume, noise_ratio, power_d0, loss_rate, d0, walls,
                          wall_loss, shadowing_std, sensitivity, source_energy, decay,
                          min_distance, wall_factor, road, detour_limit, noise_std, rf_offset,
                          call_gate, wind, parallel)

@njit(cache=True)
def world_readings(grid, signals, truth, seed, robots, period, step,  # type: ignore[no-untyped-def]
                   gas_road, road, mine):
    """The world's readings of a sampling step (``World.readings``): every robot's at its
    true position (``truth`` (N, 3)), the walls between it and the source counted where the
    models need them, and which readings arrived (sensor dropout: robot i's keyed draw of the
    step, ``step``, below the dropout's probability loses it). ``grid``: the map's
    ``kernel_args``; ``signals``: (constants (:func:`signal_constants`), source (2,), whether
    the walls count, dropout probability, dropout stream, parallel); ``period``: (1,) the
    sampling period; ``mine``: the mine models' inputs (:data:`NO_MINE` when none is on).
    Returns (readings (N, 5), arrived (N,))."""
    constants, source, count_walls, dropout, stream, parallel = signals
    n = truth.shape[0]
    points = np.ascontiguousarray(truth[:, :2])
    walls = np.zeros(0)
    if count_walls:
        end = np.empty((n, 2))
        end[:, 0], end[:, 1] = source[0], source[1]
        occ, ox, oy, res = grid
        walls = walls_crossed_kernel(occ, ox, oy, res, points, end).astype(np.float64)
    readings = readings_kernel(points, seed, robots, period, constants, gas_road, walls, road,
                               mine, parallel)
    ok = np.ones(n, dtype=np.bool_)
    if dropout > 0:
        for i in range(n):
            ok[i] = unit_of(key_of(seed[i % len(seed)], robots[i], step, stream),
                            np.uint64(0)) >= dropout
    return readings, ok

@njit(cache=True, error_model='numpy')
def _sample_kernel(points: NDArray[np.float64], seed: NDArray[np.uint64],
                   robots: NDArray[np.uint64], periods: NDArray[np.uint64],
                   streams: NDArray[np.uint64], rf_odds: float, call_odds: float,
                   gas_road: NDArray[np.float64], plume: tuple[float, ...], noise_ratio: float,
                   power_d0: float, loss_rate: float, d0: float, walls: NDArray[np.float64],
                   wall_loss: float, shadowing_std: float, sensitivity: float,
                   source_energy: float, decay: float, min_distance: float,
                   wall_factor: float, road: NDArray[np.float64], detour_limit: float,
                   noise_std: float, rf_offset: NDArray[np.float64],
                   call_gate: NDArray[np.bool_], wind: NDArray[np.float64], parallel: bool
                   ) -> NDArray[np.float64]:
    """:func:`readings_kernel` in one call: the emissions, the three noise draws of each
    reading, the noise-free models (:func:`_plume_kernel` or the roadway gas given,
    :func:`_rf_kernel`, :func:`_sound_kernel`) and the readings (N, 5). ``rf_offset`` (N,)
    replaces the shadowing drawn for the burst (the correlated shadowing and the fading, dB),
    ``call_gate`` (N,) says whether the miner may call (bouts), ``wind`` (N, 2) the
    anemometer's reading; each (0,) when its model is off."""
    n = points.shape[0]
    rf_on, call_on = _emissions_kernel(seed, periods, rf_odds, call_odds)
    noise = normal_kernel(seed, robots, periods, streams, 1, parallel)
    k = len(noise) // 3
    tx, ty, c, s, release_rate, width0, width_rate, height0, height_rate, offset = plume
    if len(gas_road):
        gas_expected = gas_road
    else:
        gas_expected = _plume_kernel(points, tx, ty, c, s, release_rate, width0, width_rate,
                                     height0, height_rate, offset)
    rf = _rf_kernel(points, tx, ty, power_d0, loss_rate, d0, walls, wall_loss)
    call = _sound_kernel(points, tx, ty, source_energy, decay, min_distance,
                         walls, wall_factor, road, detour_limit)
    out = np.empty((n, 5))
    for i in range(n):
        e = i % len(rf_on)
        out[i, 0] = maximum_one(gas_expected[i] * (1.0 + noise_ratio * noise[i % k, 0]), 0.0)
        if len(rf_offset):
            level = rf[i] + rf_offset[i]
        else:
            level = rf[i] - shadowing_std * noise[k + i % k, 0]  # Eq. 11: - eta
        out[i, 1] = level if rf_on[e] and level >= sensitivity else -np.inf
        calling = call_on[e] and (len(call_gate) == 0 or call_gate[i])
        heard = call[i] if calling else 0.0
        out[i, 2] = maximum_one(heard + noise_std * noise[2 * k + i % k, 0], 0.0)
        if len(wind):
            out[i, 3], out[i, 4] = wind[i, 0], wind[i, 1]
        else:
            out[i, 3], out[i, 4] = np.nan, np.nan
    return out
