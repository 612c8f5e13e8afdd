"""The state the signals of a mine keep from one sampling period to the next, for every robot
of a world (docs/signals.md, "As a mine gives them"): the gas filaments
(:mod:`swarm_sim.world.filaments`), each robot's gas sensor (first order, rising and
recovering at their own time constants), its RF shadowing correlated along its path
(Gudmundson's exponential model: rho = exp(-d / d_c) for d metres moved) with Rician fast
fading per burst, the miner's call bouts, and each robot's anemometer.

:class:`MineSignals` is the world's (:class:`swarm_sim.sim.world.World` holds one when any of
these models is on): both drivers call :meth:`MineSignals.inputs` once per sampling step, with
the robots' true poses, and the readings kernel takes what it returns
(:func:`swarm_sim.world.signals.world_readings`). Every draw is keyed (seed, robot or filament,
period, stream), so a world node and the engine compute the same numbers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.ieee_math import exp, hypot, log10
from swarm_fusion.ieee_trig import cos, sin
from swarm_pso_apf.keyed_random import SOURCE, Stream, key_of, normal_kernel, unit_of

from swarm_sim.world.air import AirStates, air_at_kernel, state_at
from swarm_sim.world.filaments import (
    FilamentState,
    advance,
    concentration_kernel,
    filament_constants,
    fill_kernel,
)
from swarm_sim.world.signal_params import SignalParams
from swarm_sim.world.signals import NO_MINE, plume_expected

__all__ = ['MineSignals', 'bout_schedule', 'fading_kernel', 'rf_offset_kernel', 'sensor_kernel',
           'shadow_kernel', 'wind_kernel']

_SHADOWING = np.array([Stream.RF_SHADOWING], dtype=np.uint64)
_FADING = np.array([Stream.RF_FADING], dtype=np.uint64)
_WIND = np.array([Stream.WIND_NOISE], dtype=np.uint64)


def _period_key(p: int) -> NDArray[np.uint64]:
    """A sampling period (negative: the plume's spin-up) as the keys take it: (1,)."""
    return np.array([p], dtype=np.int64).view(np.uint64)


@njit(cache=True)
def sensor_kernel(state: NDArray[np.float64], conc: NDArray[np.float64], rise: float,
                  decay: float) -> None:
    """Each robot's gas sensor (N,) one period on, towards the concentration ``conc`` (N,):
    the share ``rise`` of the way when it is higher, ``decay`` when lower (in place)."""
    for i in range(len(state)):
        share = rise if conc[i] > state[i] else decay
        state[i] += (conc[i] - state[i]) * share


@njit(cache=True)
def shadow_kernel(shadow: NDArray[np.float64], last: NDArray[np.float64],
                  points: NDArray[np.float64], draws: NDArray[np.float64], std: float,
                  distance: float, started: bool) -> None:
    """Each robot's shadowing (dB, N) one period on (in place): Gudmundson's AR(1) along its
    path, rho = exp(-d / ``distance``) for the d metres it moved since the last period
    (``last`` (N, 2), updated), its innovation ``std`` sqrt(1 - rho^2) times ``draws`` (N,);
    not ``started``: the stationary draw std x ``draws``."""
    for i in range(len(shadow)):
        if not started:
            shadow[i] = std * draws[i]
        else:
            d = hypot(points[i, 0] - last[i, 0], points[i, 1] - last[i, 1])
            rho = exp(-d / distance)
            shadow[i] = rho * shadow[i] + std * math.sqrt(1.0 - rho * rho) * draws[i]
        last[i, 0], last[i, 1] = points[i, 0], points[i, 1]


@njit(cache=True)
def rf_offset_kernel(seed: NDArray[np.uint64], robots: NDArray[np.uint64],
                     key: NDArray[np.uint64], shadow: NDArray[np.float64],
                     last: NDArray[np.float64], points: NDArray[np.float64], std: float,
                     distance: float, started: bool, k_factor: float, fading: bool
                     ) -> NDArray[np.float64]:
    """(N,) what the RF model adds to each robot's expected RSSI this period (dB), in place of
    the shadowing drawn anew each burst: minus its shadowing (correlated along its path,
    :func:`shadow_kernel`, when ``distance`` > 0; else the burst's own draw) plus the Rician
    fading of the burst (when ``fading``). The shadowing's draw is the one the readings
    kernel would have drawn for the burst (the same key)."""
    draws = normal_kernel(seed, robots, key, _SHADOWING, 1, False)[:, 0].copy()
    if distance > 0:
        shadow_kernel(shadow, last, points, draws, std, distance, started)
        out = -shadow
    else:
        out = -std * draws
    if fading:
        out = out + fading_kernel(k_factor, normal_kernel(seed, robots, key, _FADING, 2, False))
    return out


@njit(cache=True)
def fading_kernel(k_factor: float, draws: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N,) a Rician channel's power gain (dB; mean power 1, K factor ``k_factor``) from each
    robot's two normal draws ``draws`` (N, 2): |sqrt(K / (K + 1)) + sqrt(1 / (2 (K + 1)))
    (g1 + i g2)|^2."""
    los = math.sqrt(k_factor / (k_factor + 1.0))
    spread = math.sqrt(1.0 / (2.0 * (k_factor + 1.0)))
    out = np.empty(len(draws))
    for i in range(len(draws)):
        re, im = los + spread * draws[i, 0], spread * draws[i, 1]
        out[i] = 10.0 * log10(re * re + im * im)
    return out


@njit(cache=True)
def wind_kernel(truth: NDArray[np.float64], east: NDArray[np.float64],
                north: NDArray[np.float64], grid: tuple[float, float, float],
                uniform: tuple[float, float], seed: NDArray[np.uint64],
                robots: NDArray[np.uint64], key: NDArray[np.uint64], noise_std: float,
                stall: float) -> NDArray[np.float64]:
    """(N, 2) each robot's anemometer in its base frame (truth (N, 3)): the air of one state
    (``east``, ``north``; none given, (0, 0)-shaped: the ``uniform`` wind (vx, vy)), 0 below
    the ``stall`` speed, else with ``noise_std`` times a keyed normal draw on each axis."""
    ox, oy, res = grid
    draws = normal_kernel(seed, robots, key, _WIND, 2, False)
    out = np.zeros((len(truth), 2))
    for i in range(len(truth)):
        if east.size:
            vx, vy = air_at_kernel(east, north, ox, oy, res, truth[i, 0], truth[i, 1])
        else:
            vx, vy = uniform
        if hypot(vx, vy) < stall:
            continue
        vx += noise_std * draws[i, 0]
        vy += noise_std * draws[i, 1]
        c, s = cos(truth[i, 2]), sin(truth[i, 2])
        out[i, 0] = c * vx + s * vy
        out[i, 1] = -s * vx + c * vy
    return out


@njit(cache=True)
def _bouts_kernel(seeds: NDArray[np.uint64], periods: int, start: float, end: float,
                  stay: float) -> NDArray[np.bool_]:
    """(R, P) whether each run's miner is in a calling bout in each period: a two-state chain,
    keyed by the period; a rest ends with probability ``start``, a bout with ``end``; period
    0 in a bout with probability ``stay`` (the chain's stationary share)."""
    out = np.zeros((len(seeds), periods), dtype=np.bool_)
    stream = np.uint64(Stream.CALL_BOUT)
    for r in range(len(seeds)):
        on = False
        for p in range(periods):
            u = unit_of(key_of(seeds[r], np.uint64(SOURCE), np.uint64(p), stream), np.uint64(0))
            on = u < stay if p == 0 else (u >= end if on else u < start)
            out[r, p] = on
    return out


def bout_schedule(seeds: NDArray[np.uint64], periods: int, p: SignalParams
                  ) -> NDArray[np.bool_]:
    """(R, P) the call bouts of :class:`~swarm_sim.world.signal_params.CallParams` for the
    runs of ``seeds`` (R,) over ``periods`` sampling periods."""
    c, t = p.call, p.sample_period
    return _bouts_kernel(seeds, periods, 1.0 - exp(-t / c.rest_length),
                         1.0 - exp(-t / c.bout_length),
                         c.bout_length / (c.bout_length + c.rest_length))


class MineSignals:
    """The mine models' state for a world's robots (N) of runs with seeds ``seeds`` (R,):
    robot i of run ``run_of[i]``, keyed as ``robot_keys[i]`` with ``seed_keys`` (the run's
    seed (1,), or each robot's run's (N,))."""

    def __init__(self, p: SignalParams, fields: Any, grid: Any, seeds: NDArray[np.uint64],
                 run_of: NDArray[np.int64], robot_keys: NDArray[np.uint64],
                 seed_keys: NDArray[np.uint64], samples_every: int, max_steps: int) -> None:
        air = None if fields is None else fields.air
        self.p, self.grid = p, grid
        self.air: AirStates | None = air
        self.seeds, self.run_of = seeds, np.ascontiguousarray(run_of, dtype=np.int64)
        self.robot_keys, self.seed_keys = robot_keys, seed_keys
        self.samples_every = samples_every
        n, t = len(run_of), p.sample_period
        self.gas_sensor = np.zeros(n)
        g = p.gas.sensor
        self._shares = (1.0 - exp(-t / g.rise_time), 1.0 - exp(-t / g.decay_time))
        self.shadow, self.last = np.zeros(n), np.zeros((n, 2))
        self._started = False
        self.bouts = bout_schedule(seeds, max_steps // samples_every + 2, p) \
            if p.call.bouts else None
        self.filaments: FilamentState | None = None
        self._cached: tuple[int, tuple[Any, ...]] | None = None
        self._state = 0  # the ventilation's state of the filaments' last period
        self._uniform = (p.wind_speed * cos(p.wind_direction),
                         p.wind_speed * sin(p.wind_direction))
        self._grid_args = (float(grid.origin[0]), float(grid.origin[1]), float(grid.resolution))
        if p.gas.model == 'filaments':
            f, v = p.gas.filaments, p.ventilation
            assert v is not None and air is not None  # SignalParams and the fields insist
            self.filaments = FilamentState(len(seeds), f.max_filaments)
            self._constants = filament_constants(
                p.gas.release_rate, p.gas.diffusivity, v.height, f.rate, f.initial_radius,
                f.growth, f.lagrangian_time, t, p.target)
            spin = round(f.spin_up / t)
            self._fill(fields, -spin - 1)
            for period in range(-spin, 0):
                self._advance(period)

    def _fill(self, fields: Any, period: int) -> None:
        """The plume at the start, drawn from the steady field (:func:`fill_kernel`)."""
        assert self.filaments is not None
        g, p = self.grid, self.p
        assert p.ventilation is not None
        volume = g.resolution * g.resolution * p.ventilation.height
        rows, cols = np.nonzero(fields.gas > 0)
        mass = fields.gas[rows, cols] * volume
        if not len(mass):
            return
        cumulative = np.cumsum(mass)
        n = round(float(cumulative[-1]) / (p.gas.release_rate / p.gas.filaments.rate))
        air = self.air
        assert air is not None
        f = self.filaments
        ox, oy, res = self._grid_args
        fill_kernel(f.f, f.ids, f.count, f.released, self.seeds, _period_key(period)[0],
                    cumulative, rows.astype(np.int64), cols.astype(np.int64),
                    np.ascontiguousarray(fields.age[rows, cols]), n, air.kind[0], ox, oy, res,
                    self._constants)

    @property
    def constants(self) -> tuple[float, ...]:
        """The filaments' constants (:func:`~swarm_sim.world.filaments.filament_constants`)."""
        return self._constants

    def advance_period(self, period: int) -> None:
        """The filaments through sampling ``period`` (a plume on its own, without robots:
        :mod:`swarm_sim.sim.plume`; a run's periods go through :meth:`inputs`)."""
        self._advance(period)

    def concentration_of(self, points: NDArray[np.float64], run_of: NDArray[np.int64]
                         ) -> NDArray[np.float64]:
        """(P,) the filaments' concentration at ``points`` (P, 2), point i in run
        ``run_of[i]``."""
        assert self.filaments is not None and self.air is not None
        ox, oy, res = self._grid_args
        return concentration_kernel(np.ascontiguousarray(points), run_of, self.filaments.f,
                                    self.filaments.count, self._constants,
                                    self.air.kind[self._state], ox, oy, res)

    def _advance(self, period: int) -> None:
        """The filaments through sampling ``period``, in the ventilation's state of then."""
        assert self.filaments is not None
        air = self.air
        assert air is not None
        s = self._state = state_at(air.times, period * self.p.sample_period)
        advance(self.filaments, self.seeds, _period_key(period)[0], air.east[s], air.north[s],
                air.kind[s], air.leave[s], air.clear[s], self._grid_args, self._constants)

    def concentration(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N,) the filaments' concentration at the robots' ``points`` (N, 2) now."""
        return self.concentration_of(points, self.run_of)

    def inputs(self, step: int, truth: NDArray[np.float64], gas_road: NDArray[np.float64]
               ) -> tuple[NDArray[np.float64], tuple[Any, ...]]:
        """Sampling step ``step``'s gas as the sensors give it ((N,), or ``gas_road`` as it
        came when neither filaments nor the sensor's response are on) and the readings
        kernel's mine inputs (RF offset (N,) dB, call gate (N,), wind (N, 2); (0,) each when
        off), the models one period on. Once per step: a second call returns the first's."""
        if self._cached is not None and self._cached[0] == step:
            return self._cached[1]
        out = self._inputs(step // self.samples_every, truth, gas_road)
        self._cached = (step, out)
        return out

    def _inputs(self, period: int, truth: NDArray[np.float64], gas_road: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], tuple[Any, ...]]:
        p, key = self.p, _period_key(period)
        points = np.ascontiguousarray(truth[:, :2])
        gas = gas_road
        if self.filaments is not None:
            self._advance(period)
            gas = self.concentration(points)
        if p.gas.sensor.dynamics:
            if not len(gas):
                gas = plume_expected(points, p)
            sensor_kernel(self.gas_sensor, gas, *self._shares)
            gas = self.gas_sensor.copy()
        return gas, (self._rf_offset(key, points), self._gate(period),
                     self._wind(key, truth))

    def _rf_offset(self, key: NDArray[np.uint64], points: NDArray[np.float64]
                   ) -> NDArray[np.float64]:
        rf = self.p.rf
        if rf.correlation_distance <= 0 and rf.fading == 'none':
            return NO_MINE[0]
        out: NDArray[np.float64] = rf_offset_kernel(
            self.seed_keys, self.robot_keys, key, self.shadow, self.last, points,
            rf.shadowing_std, rf.correlation_distance, self._started, rf.rician_k,
            rf.fading == 'rician')
        self._started = True
        return out

    def _gate(self, period: int) -> NDArray[np.bool_]:
        c = self.p.call
        if not c.bouts and c.silent_after <= 0:
            return NO_MINE[1]
        if c.silent_after > 0 and period * self.p.sample_period >= c.silent_after:
            return np.zeros(len(self.run_of), dtype=np.bool_)
        if self.bouts is None:
            return np.ones(len(self.run_of), dtype=np.bool_)
        column = min(period, self.bouts.shape[1] - 1)
        return np.ascontiguousarray(self.bouts[self.run_of, column])

    def _wind(self, key: NDArray[np.uint64], truth: NDArray[np.float64]
              ) -> NDArray[np.float64]:
        p = self.p
        a = p.anemometer
        if not a.enabled:
            return NO_MINE[2]
        if self.air is not None:
            s = state_at(self.air.times, int(key.view(np.int64)[0]) * p.sample_period)
            east, north = self.air.east[s], self.air.north[s]
        else:
            east = north = np.zeros((0, 0))
        return wind_kernel(np.ascontiguousarray(truth), east, north, self._grid_args,
                           self._uniform, self.seed_keys, self.robot_keys, key, a.noise_std,
                           a.stall_speed)
