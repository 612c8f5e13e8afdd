"""Gas as filaments in the ventilation (``signals.gas.model: filaments``), after Farrell et al.
(2002): the miner releases filaments, the air carries them, each grows and the sensors read
the sum of their Gaussians (:class:`~swarm_sim.world.mine_params.FilamentParams`).

Per sampling period T, for every run:

1. each live filament's turbulent velocity (an Ornstein-Uhlenbeck process, time scale T_L):
   u' = a u + b xi, a = exp(-T / T_L), b = sigma sqrt(1 - a^2); over the period it moves
   (u + u') T / 2 besides the air's flow (:func:`~swarm_sim.world.air.air_at_kernel`),
   integrated in sub-steps of at most half a cell. sigma^2 is set so that the walk's long-time
   diffusivity, T sigma^2 (1 + a) / (2 (1 - a)), is the gas's diffusivity D exactly (T_L
   sigma^2 = D as T / T_L -> 0). A move into a wall or a closed region is mirrored (and the
   turbulent velocity with it); a filament in a return or an intake, or off the map, is gone;
2. the miner releases Poisson(rate T) new filaments, each of release_rate / rate kg, at the
   source (spread by R0), their turbulent velocities drawn from the process's stationary law;
3. the oldest go beyond the cap (``max_filaments``).

The concentration at a point (kg/m^3) is sum_j m / (2 pi R_j^2 H) exp(-d_j^2 / (2 R_j^2)),
R_j^2 = R0^2 + gamma age_j: each filament's Gaussian depth-averaged over the roadway height H,
over the filaments within 4 R_j of the point. The turbulent draws are sums of four keyed
uniforms (unit variance; Irwin-Hall): no transcendental function per filament, the same bits
on every machine, every draw keyed by (seed, filament, period).
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numba import njit, prange
from numpy.typing import NDArray
from swarm_fusion.ieee_math import exp
from swarm_pso_apf.compiled import twins
from swarm_pso_apf.keyed_random import SOURCE, Stream, key_of, unit_of

from swarm_sim.world.air import AIR, BLOCKED, EXIT, air_at_kernel

__all__ = ['FILAMENT_BASE', 'FilamentState', 'advance', 'concentration_kernel',
           'filament_constants', 'release_kernel', 'turbulence_std']

#: Filament j's draws are keyed as robot FILAMENT_BASE + j (above every robot id and SOURCE).
FILAMENT_BASE = 2**33
#: A filament adds to the concentration within this many radii of its centre.
CUTOFF = 4.0
#: The longest sub-step of a filament's move on each axis, in cells (walls are at least one
#: cell thick: no sub-step jumps one).
SUB_CELLS = 1.0
#: The most sub-steps of one filament in one period.
MAX_SUBSTEPS = 64
#: x, y, u, v, age: the columns of a filament.
N_COLUMNS = 5

_RELEASE = np.uint64(Stream.FILAMENT_RELEASE)
_TURBULENCE = np.uint64(Stream.FILAMENT_TURBULENCE)
_SOURCE = np.uint64(SOURCE)
_BASE = np.uint64(FILAMENT_BASE)
_ROOT3 = math.sqrt(3.0)


class FilamentState:
    """The filaments of R runs, C at most per run: ``f`` (R, C, 5) x, y (m), turbulent u, v
    (m/s), age (s); ``ids`` (R, C) each filament's number in its run; ``count`` (R,) live ones
    (the first ``count[r]`` rows of run r, oldest first); ``released`` (R,) numbered so far."""

    def __init__(self, runs: int, cap: int) -> None:
        self.f = np.zeros((runs, cap, N_COLUMNS))
        self.ids = np.zeros((runs, cap), dtype=np.int64)
        self.count = np.zeros(runs, dtype=np.int64)
        self.released = np.zeros(runs, dtype=np.int64)
        self.keep = np.zeros((runs, cap), dtype=np.bool_)  # the moves' scratch

    @property
    def arrays(self) -> tuple[NDArray[Any], ...]:
        """(f, ids, count, released) as the kernels take them (updated in place)."""
        return self.f, self.ids, self.count, self.released

    @property
    def nbytes(self) -> int:
        """The memory the state holds (bytes)."""
        return int(sum(a.nbytes for a in self.arrays)) + self.keep.nbytes


def turbulence_std(diffusivity: float, lagrangian_time: float, period: float) -> float:
    """The turbulent velocity's std (m/s) whose walk over periods of ``period`` s diffuses at
    ``diffusivity`` (m^2/s) exactly (module docstring)."""
    a = exp(-period / lagrangian_time)
    return math.sqrt(diffusivity / (period * (1.0 + a) / (2.0 * (1.0 - a))))


def filament_constants(release_rate: float, diffusivity: float, height: float, rate: float,
                       initial_radius: float, growth: float, lagrangian_time: float,
                       period: float, source: tuple[float, float]) -> tuple[float, ...]:
    """The constants :func:`advance_kernel` and :func:`concentration_kernel` take: (rate T,
    OU a, OU b, stationary std, T, R0, R0^2, gamma, m / (2 pi H), source x, source y)."""
    sigma = turbulence_std(diffusivity, lagrangian_time, period)
    a = exp(-period / lagrangian_time)
    mass = release_rate / rate
    return (rate * period, a, sigma * math.sqrt(1.0 - a * a), sigma, period, initial_radius,
            initial_radius * initial_radius, growth, mass / (2.0 * math.pi * height),
            float(source[0]), float(source[1]))


@njit(cache=True, inline='always')
def _normal(key: np.uint64, first: int) -> float:
    """A unit-variance draw from the uniforms ``first`` .. ``first + 3`` of ``key``."""
    total = 0.0
    for j in range(4):
        total += unit_of(key, np.uint64(first + j))
    return (total - 2.0) * _ROOT3


@njit(cache=True, inline='always')
def _kind(kind: NDArray[np.uint8], ox: float, oy: float, res: float, x: float, y: float
          ) -> int:
    """The air's code of the cell at (x, y); off the map: :data:`EXIT`."""
    c = math.floor((x - ox) / res)
    r = math.floor((y - oy) / res)
    if not (0 <= r < kind.shape[0] and 0 <= c < kind.shape[1]):
        return EXIT
    return int(kind[r, c])


@njit(cache=True, inline='always')
def _code(kind: NDArray[np.uint8], r: int, c: int) -> int:
    """The air's code of cell (r, c); off the map: :data:`EXIT`."""
    if not (0 <= r < kind.shape[0] and 0 <= c < kind.shape[1]):
        return EXIT
    return int(kind[r, c])


@njit(cache=True)
def _poisson(mean: float, u: float) -> int:
    """The Poisson(``mean``) count whose CDF first reaches ``u`` (inversion)."""
    k, p = 0, exp(-mean)
    cdf = p
    while u > cdf and k < 10000:
        k += 1
        p *= mean / k
        cdf += p
    return k


@njit(cache=True, inline='always')
def _move(f: NDArray[np.float64], r: int, i: int, key: np.uint64, east: NDArray[np.float64],
          north: NDArray[np.float64], kind: NDArray[np.uint8], ox: float, oy: float,
          res: float, a: float, b: float, period: float) -> bool:
    """Filament ``i`` of run ``r`` through one period; False when it is gone. Each sub-step
    moves at most :data:`SUB_CELLS` of a cell on each axis, x first, then y, so that no move
    jumps a wall; only a move into another cell looks at that cell's code."""
    x, y, u, v = f[r, i, 0], f[r, i, 1], f[r, i, 2], f[r, i, 3]
    u1 = a * u + b * _normal(key, 0)
    v1 = a * v + b * _normal(key, 4)
    tx, ty = 0.5 * (u + u1) * period, 0.5 * (v + v1) * period
    ax, ay = air_at_kernel(east, north, ox, oy, res, x, y)
    reach = max(abs(ax) * period + abs(tx), abs(ay) * period + abs(ty))
    inv = 1.0 / res
    n = min(MAX_SUBSTEPS, max(1, math.ceil(reach * inv / SUB_CELLS)))
    h, share = period / n, 1.0 / n
    col, row = math.floor((x - ox) * inv), math.floor((y - oy) * inv)
    for k in range(n):
        if k:
            ax, ay = air_at_kernel(east, north, ox, oy, res, x, y)
        dx, dy = ax * h + tx * share, ay * h + ty * share
        c = math.floor((x + dx - ox) * inv)
        if c != col:
            if _code(kind, row, c) == BLOCKED:  # mirrored by the wall
                tx, u1, dx = -tx, -u1, -dx
                c = math.floor((x + dx - ox) * inv)
                if c != col and _code(kind, row, c) == BLOCKED:
                    dx, c = 0.0, col
            if _code(kind, row, c) == EXIT:
                return False
        x, col = x + dx, c
        rr = math.floor((y + dy - oy) * inv)
        if rr != row:
            if _code(kind, rr, col) == BLOCKED:
                ty, v1, dy = -ty, -v1, -dy
                rr = math.floor((y + dy - oy) * inv)
                if rr != row and _code(kind, rr, col) == BLOCKED:
                    dy, rr = 0.0, row
            if _code(kind, rr, col) == EXIT:
                return False
        y, row = y + dy, rr
    f[r, i, 0], f[r, i, 1], f[r, i, 2], f[r, i, 3] = x, y, u1, v1
    f[r, i, 4] += period
    return True


def _moves(f: NDArray[np.float64], ids: NDArray[np.int64], count: NDArray[np.int64],
           seeds: NDArray[np.uint64], period: np.uint64, east: NDArray[np.float64],
           north: NDArray[np.float64], kind: NDArray[np.uint8], ox: float, oy: float,
           res: float, constants: tuple[float, ...], keep: NDArray[np.bool_]) -> None:
    """Every live filament of every run through one period (:func:`_move`); ``keep`` (R, C)
    says which are still there. Each filament is its own: on one core or on all, the same."""
    _mean, a, b, _sigma, t = constants[0], constants[1], constants[2], constants[3], \
        constants[4]
    for r in range(f.shape[0]):
        for i in prange(count[r]):
            key = key_of(seeds[r], _BASE + np.uint64(ids[r, i]), period, _TURBULENCE)
            keep[r, i] = _move(f, r, i, key, east, north, kind, ox, oy, res, a, b, t)


#: :func:`_moves` on one core and on all (:mod:`swarm_pso_apf.compiled`).
moves_serial, moves_parallel = twins(_moves)

#: The fewest live filaments whose moves take the parallel twin.
PARALLEL_FILAMENTS = 2000


@njit(cache=True)
def release_kernel(f: NDArray[np.float64], ids: NDArray[np.int64], count: NDArray[np.int64],
                   released: NDArray[np.int64], seeds: NDArray[np.uint64], period: np.uint64,
                   kind: NDArray[np.uint8], ox: float, oy: float, res: float,
                   constants: tuple[float, ...], keep: NDArray[np.bool_]) -> None:
    """After :func:`_moves`: every run's filaments that are gone taken out (the oldest ones
    too, beyond the cap), in order, and the period's new ones released after them."""
    mean, _a, _b, sigma, _t, r0, _r0sq, _gamma, _scale, sx, sy = constants
    cap = f.shape[1]
    for r in range(f.shape[0]):
        born = key_of(seeds[r], _SOURCE, period, _RELEASE)
        new = _poisson(mean, unit_of(born, np.uint64(0)))
        kept = 0
        for i in range(count[r]):
            kept += keep[r, i]
        drop = max(0, kept + new - cap)  # the oldest kept ones beyond the cap
        n = 0
        for i in range(count[r]):
            if keep[r, i]:
                if drop > 0:
                    drop -= 1
                    continue
                if n != i:
                    for j in range(N_COLUMNS):
                        f[r, n, j] = f[r, i, j]
                    ids[r, n] = ids[r, i]
                n += 1
        for j in range(min(new, cap)):
            x = sx + r0 * _normal(born, 1 + 8 * j)
            y = sy + r0 * _normal(born, 5 + 8 * j)
            if _kind(kind, ox, oy, res, x, y) != AIR:  # spread into a wall: at the source
                x, y = sx, sy
            own = key_of(seeds[r], _BASE + np.uint64(released[r]), period, _TURBULENCE)
            f[r, n, 0], f[r, n, 1] = x, y
            f[r, n, 2], f[r, n, 3] = sigma * _normal(own, 8), sigma * _normal(own, 12)
            f[r, n, 4] = 0.0
            ids[r, n] = released[r]
            released[r] += 1
            n += 1
        count[r] = n


def advance(state: FilamentState, seeds: NDArray[np.uint64], period: np.uint64,
            east: NDArray[np.float64], north: NDArray[np.float64], kind: NDArray[np.uint8],
            grid: tuple[float, float, float], constants: tuple[float, ...]) -> None:
    """Every run's filaments through sampling period ``period`` (its key), in one state of the
    air (``east``, ``north``, ``kind`` of :class:`~swarm_sim.world.air.AirStates`): moved
    (on all cores for many), released, capped (module docstring). ``seeds`` (R,) the runs'
    seeds; ``state`` is updated in place."""
    f, ids, count, released = state.arrays
    many = int(count.max(initial=0)) >= PARALLEL_FILAMENTS and numba.get_num_threads() > 1
    (moves_parallel if many else moves_serial)(f, ids, count, seeds, period, east, north,
                                               kind, *grid, constants, state.keep)
    release_kernel(f, ids, count, released, seeds, period, kind, *grid, constants, state.keep)


@njit(cache=True, error_model='numpy')
def concentration_kernel(points: NDArray[np.float64], run_of: NDArray[np.int64],
                         f: NDArray[np.float64], count: NDArray[np.int64],
                         constants: tuple[float, ...]) -> NDArray[np.float64]:
    """(N,) the filaments' concentration (kg/m^3) at ``points`` (N, 2), point i reading the
    filaments of run ``run_of[i]`` (module docstring)."""
    _mean, _a, _b, _sigma, _t, _r0, r0sq, gamma, scale, _sx, _sy = constants
    out = np.zeros(len(points))
    for i in range(len(points)):
        r = run_of[i]
        px, py = points[i, 0], points[i, 1]
        total = 0.0
        for j in range(count[r]):
            s2 = r0sq + gamma * f[r, j, 4]
            reach = CUTOFF * CUTOFF * s2
            dx = px - f[r, j, 0]
            if dx * dx > reach:
                continue
            dy = py - f[r, j, 1]
            d2 = dx * dx + dy * dy
            if d2 > reach:
                continue
            total += scale / s2 * exp(d2 / (-2.0 * s2))
        out[i] = total
    return out
