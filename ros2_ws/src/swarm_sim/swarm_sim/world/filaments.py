"""Gas as filaments in the ventilation (``signals.gas.model: filaments``), after Farrell et al.
(2002): the miner releases filaments, the air carries them, each grows and the sensors read
the sum of their Gaussians (:class:`~swarm_sim.world.mine_params.FilamentParams`).

Per sampling period T, for every run:

1. each live filament's turbulent velocity (an Ornstein-Uhlenbeck process, time scale T_L):
   u' = a u + b xi, a = exp(-T / T_L), b = sigma sqrt(1 - a^2); over the period it moves
   u' T besides the air's flow (:func:`~swarm_sim.world.air.air_at_kernel`), integrated in
   sub-steps of at most a cell. sigma^2 is set so that the walk's long-time diffusivity,
   T sigma^2 (1 + a) / (2 (1 - a)), is the gas's diffusivity D exactly (T_L sigma^2 = D as
   T / T_L -> 0). With T_L well below T (the default) each period's step is nearly
   independent of the last, of variance 2 D T (1 - a) / (1 + a): the steady field's diffusion
   at the scales a robot senses, up to the miner and upstream of it, which is what makes the
   time-mean the steady field (docs/signals.md). Walls reflect (:func:`_move`), intakes take
   the gas away, returns let it out with the air;
2. the miner releases Poisson(rate T) new filaments, each of release_rate / rate kg, from
   the miner's cell (uniformly over it, as the steady field's finite volumes release into it),
   their turbulent velocities drawn from the process's stationary law;
3. the oldest go beyond the cap (``max_filaments``).

The plume a run starts with is drawn from its own time-mean (:func:`fill_kernel`): as many
filaments as the steady roadway field holds mass, each placed by that mass, of the steady
gas's mean age where it is, then grown for the spin-up: in equilibrium from the first step,
however long the gas stays in the mine's dead ends (an hour and more in a large one).

The concentration at a point (kg/m^3) is sum_j m / (2 pi R_j^2 H) exp(-d_j^2 / (2 R_j^2)),
R_j^2 = R0^2 + gamma age_j: each filament's Gaussian depth-averaged over the roadway height H,
over the filaments within 4 R_j of the point, with its images in the nearest wall on each axis
(and in both: the corner), so that the mass a Gaussian would put into rock stays in the
roadway. The turbulent draws are normal (Marsaglia's polar method on keyed uniforms, the
project's own log: the same bits on every machine), every draw keyed by (seed, filament,
period). Normal, not a cheaper sum of uniforms: the plume's reach upstream of the miner is
set by the tails of a period's step.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numba import njit, prange
from numpy.typing import NDArray
from swarm_fusion.ieee_math import exp, log
from swarm_pso_apf.compiled import twins
from swarm_pso_apf.keyed_random import SOURCE, Stream, key_of, unit_of

from swarm_sim.world.air import BLOCKED, INTAKE, RETURN, air_at_kernel

__all__ = ['CUTOFF', 'FILAMENT_BASE', 'FilamentState', 'advance', 'concentration_kernel',
           'filament_constants', 'fill_kernel', 'gaussian', 'images', 'release_kernel',
           'turbulence_std']

#: Filament j's draws are keyed as robot FILAMENT_BASE + j (above every robot id and SOURCE).
FILAMENT_BASE = 2**33
#: A filament adds to the concentration within this many radii of its centre.
CUTOFF = 4.0
#: The codes of a cell off the map (:func:`_code`): a wall, or the open air beyond a return on
#: the map's border.
OFF_MAP, OPEN = 255, 254
#: A filament this many cells beyond a return on the map's border is gone: the air has taken
#: it away (e^-20 of it diffuses back against 1 m/s at the default diffusivity).
OUTFLOW_CELLS = 20
#: The longest sub-step of a filament's move on each axis near a wall, in cells (walls are at
#: least one cell thick: no sub-step jumps one).
SUB_CELLS = 1.0
#: The most sub-steps of one filament in one period.
MAX_SUBSTEPS = 64
#: x, y, u, v, age: the columns of a filament.
N_COLUMNS = 5
#: The farthest a wall is looked for to mirror a filament in (cells).
MIRROR_CELLS = 8

_RELEASE = np.uint64(Stream.FILAMENT_RELEASE)
_TURBULENCE = np.uint64(Stream.FILAMENT_TURBULENCE)
_SOURCE = np.uint64(SOURCE)
_BASE = np.uint64(FILAMENT_BASE)


class FilamentState:
    """The filaments of R runs, C at most per run: ``f`` (R, C, 5) x, y (m), turbulent u, v
    (m/s), age (s); ``ids`` (R, C) each filament's number in its run; ``count`` (R,) live ones
    (the first ``count[r]`` rows of run r, oldest first); ``released`` (R,) numbered so far.
    49 bytes a filament, with the moves' scratch."""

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
    """The constants :func:`advance` and :func:`concentration_kernel` take: (rate T, OU a,
    OU b, stationary std, T, T_L, R0^2, gamma, m / (2 pi H), source x, source y)."""
    sigma = turbulence_std(diffusivity, lagrangian_time, period)
    a = exp(-period / lagrangian_time)
    mass = release_rate / rate
    return (rate * period, a, sigma * math.sqrt(1.0 - a * a), sigma, period, lagrangian_time,
            initial_radius * initial_radius, growth, mass / (2.0 * math.pi * height),
            float(source[0]), float(source[1]))


@njit(cache=True, inline='always')
def _normals(key: np.uint64, first: int) -> tuple[float, float]:
    """Two standard normal draws from the uniforms ``first`` .. ``first + 31`` of ``key``
    (Marsaglia's polar method: the first pair in the unit disc, the project's own log; a pair
    falls outside with probability 1 - pi / 4, all sixteen with 2e-11: then 0, 0)."""
    for t in range(16):
        a = 2.0 * unit_of(key, np.uint64(first + 2 * t)) - 1.0
        b = 2.0 * unit_of(key, np.uint64(first + 2 * t + 1)) - 1.0
        s = a * a + b * b
        if 0.0 < s < 1.0:
            m = math.sqrt(-2.0 * log(s) / s)
            return a * m, b * m
    return 0.0, 0.0


@njit(cache=True, inline='always')
def _code(kind: NDArray[np.uint8], r: int, c: int) -> int:
    """The air's code of cell (r, c). Off the map: :data:`OPEN` beyond a return on the map's
    border (its air leaves the map there, into the roadway beyond: the cells off the map in
    line with it), else :data:`OFF_MAP` (a wall)."""
    h, w = kind.shape
    if 0 <= r < h and 0 <= c < w:
        return int(kind[r, c])
    return OPEN if kind[min(max(r, 0), h - 1), min(max(c, 0), w - 1)] == RETURN else OFF_MAP


@njit(cache=True, inline='always')
def _air(east: NDArray[np.float64], north: NDArray[np.float64], ox: float, oy: float,
         res: float, x: float, y: float) -> tuple[float, float]:
    """The air's velocity at (x, y): :func:`~swarm_sim.world.air.air_at_kernel` on the map;
    beyond its border, that of the border's face in line with the point (the air leaving)."""
    h, w = east.shape[0], north.shape[1]
    c, r = math.floor((x - ox) / res), math.floor((y - oy) / res)
    if 0 <= r < h and 0 <= c < w:
        return air_at_kernel(east, north, ox, oy, res, x, y)
    rc, cc = min(max(r, 0), h - 1), min(max(c, 0), w - 1)
    if c >= w:
        return east[rc, w], 0.0
    if c < 0:
        return east[rc, 0], 0.0
    if r >= h:
        return 0.0, north[h, cc]
    return 0.0, north[0, cc]


@njit(cache=True, inline='always')
def _beyond(kind: NDArray[np.uint8], r: int, c: int) -> int:
    """How many cells off the map (r, c) is (0 on it)."""
    h, w = kind.shape
    return int(max(0, -r, r - h + 1, -c, c - w + 1))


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
def _step_x(kind: NDArray[np.uint8], x: float, dx: float, row: int, col: int, ox: float,
            inv: float, res: float) -> tuple[float, int, bool, bool]:
    """A move of at most a cell along x from (row, col): (the new x, its column, whether it
    was reflected by a wall's face, whether the filament is gone into an intake)."""
    c = math.floor((x + dx - ox) * inv)
    if c == col:
        return x + dx, c, False, False
    code = _code(kind, row, c)
    if code == INTAKE:
        return x, col, False, True
    if code in (BLOCKED, OFF_MAP):
        face = ox + (col + (1 if c > col else 0)) * res
        new = 2.0 * face - (x + dx)
        c = math.floor((new - ox) * inv)
        if c != col and _code(kind, row, c) in (BLOCKED, INTAKE, OFF_MAP):
            new, c = x, col
        return new, c, True, False
    return x + dx, c, False, False


@njit(cache=True, inline='always')
def _move(f: NDArray[np.float64], r: int, i: int, key: np.uint64, east: NDArray[np.float64],
          north: NDArray[np.float64], kind: NDArray[np.uint8], leave: NDArray[np.float64],
          clear: NDArray[np.uint8], ox: float, oy: float, res: float, a: float, b: float,
          period: float, r0sq: float, gamma: float) -> bool:
    """Filament ``i`` of run ``r`` through one period; False when it is gone. It moves with
    the air and its turbulent velocity in sub-steps: where the nearest wall (or anything but
    free air) is d cells away, d - 1 cells at once with nothing to look at; within a cell of
    one, a cell at a time on each axis, x first, then y, looking at the cell it enters. A move
    into a wall (or off the map) is reflected by the wall's face (specular: the filaments stay
    as dense up to the wall as anywhere), the turbulent velocity across it reversed; into an
    intake, the filament is gone. Out of the map beyond a return on its border it goes on with
    the air that leaves there, as in the roadway beyond (and may come back), until the air has
    taken it :data:`OUTFLOW_CELLS` away; in a return inside the map (a shaft) it leaves with
    the air at the cell's rate, sub-step by sub-step. A filament in a cell the ventilation's
    schedule has closed is gone."""
    x, y, u, v = f[r, i, 0], f[r, i, 1], f[r, i, 2], f[r, i, 3]
    inv = 1.0 / res
    col, row = math.floor((x - ox) * inv), math.floor((y - oy) * inv)
    if _code(kind, row, col) == BLOCKED:
        return False  # a region closed around it (a door shut on it): its gas is gone
    gx, gy = _normals(key, 0)
    u1 = a * u + b * gx
    v1 = a * v + b * gy
    h_, w_ = kind.shape
    rest = period
    for k in range(MAX_SUBSTEPS):
        if rest <= 0.0:
            break
        ax, ay = _air(east, north, ox, oy, res, x, y)
        vx, vy = ax + u1, ay + v1
        inside = 0 <= row < h_ and 0 <= col < w_
        room = max(1, int(clear[row, col]) - 1) if inside else 1
        speed = max(abs(vx), abs(vy))
        h = rest if speed * rest <= room * SUB_CELLS * res else \
            room * SUB_CELLS * res / speed
        rest -= h
        if room > 1:  # nothing within reach: no look at the cells
            x, y = x + vx * h, y + vy * h
            col, row = math.floor((x - ox) * inv), math.floor((y - oy) * inv)
            continue
        x, col, turned, gone = _step_x(kind, x, vx * h, row, col, ox, inv, res)
        if gone:
            return False  # into fresh air
        if turned:
            u1 = -u1
        y, row, turned, gone = _step_x(kind.T, y, vy * h, col, row, oy, inv, res)
        if gone:
            return False
        if turned:
            v1 = -v1
        if _beyond(kind, row, col):
            if _beyond(kind, row, col) > OUTFLOW_CELLS:
                return False  # taken away by the air that left the map
        elif kind[row, col] == RETURN and leave[row, col] > 0 and \
                unit_of(key, np.uint64(64 + k)) < 1.0 - exp(-leave[row, col] * h):
            return False  # gone with the air that leaves the map here
    f[r, i, 0], f[r, i, 1], f[r, i, 2], f[r, i, 3] = x, y, u1, v1
    f[r, i, 4] += period
    return True


@njit(cache=True, inline='always')
def _wall_face(kind: NDArray[np.uint8], row: int, col: int, dr: int, dc: int, most: int
               ) -> int:
    """How many cells from (row, col) along (dr, dc) the first blocked cell is (at most
    ``most``; 0: none that near). Off the map counts as blocked but beyond a return."""
    for k in range(1, most + 1):
        code = _code(kind, row + k * dr, col + k * dc)
        if code in (BLOCKED, OFF_MAP):
            return k
    return 0


@njit(cache=True, inline='always')
def images(kind: NDArray[np.uint8], x: float, y: float, s2: float, ox: float, oy: float,
           res: float) -> tuple[float, float]:
    """The images of a filament at (x, y) of variance ``s2`` in the nearest wall on each axis
    within its reach (x of the image across a wall east or west, y across one north or
    south; NaN for none): the mass its Gaussian would put into the wall, reflected back into
    the roadway (the method of images: no gas crosses a wall)."""
    most = min(MIRROR_CELLS, math.ceil(CUTOFF * math.sqrt(s2) / res))
    col, row = math.floor((x - ox) / res), math.floor((y - oy) / res)
    mx = my = np.nan
    best = math.inf
    for dc in (-1, 1):
        k = _wall_face(kind, row, col, 0, dc, most)
        if k:
            face = ox + (col + (k if dc > 0 else 1 - k)) * res
            if abs(x - face) < best:
                best = abs(x - face)
                mx = 2.0 * face - x
    best = math.inf
    for dr in (-1, 1):
        k = _wall_face(kind, row, col, dr, 0, most)
        if k:
            face = oy + (row + (k if dr > 0 else 1 - k)) * res
            if abs(y - face) < best:
                best = abs(y - face)
                my = 2.0 * face - y
    return mx, my


def _moves(f: NDArray[np.float64], ids: NDArray[np.int64], count: NDArray[np.int64],
           seeds: NDArray[np.uint64], period: np.uint64, east: NDArray[np.float64],
           north: NDArray[np.float64], kind: NDArray[np.uint8], leave: NDArray[np.float64],
           clear: NDArray[np.uint8], ox: float, oy: float, res: float,
           constants: tuple[float, ...], keep: NDArray[np.bool_]) -> None:
    """Every live filament of every run through one period (:func:`_move`); ``keep`` (R, C)
    says which are still there. Each filament is its own: on one core or on all, the same."""
    a, b, t, r0sq, gamma = constants[1], constants[2], constants[4], constants[6], constants[7]
    for r in range(f.shape[0]):
        for i in prange(count[r]):
            key = key_of(seeds[r], _BASE + np.uint64(ids[r, i]), period, _TURBULENCE)
            keep[r, i] = _move(f, r, i, key, east, north, kind, leave, clear, ox, oy, res, a,
                               b, t, r0sq, gamma)


#: :func:`_moves` on one core and on all (:mod:`swarm_pso_apf.compiled`).
moves_serial, moves_parallel = twins(_moves)

#: The fewest live filaments whose moves take the parallel twin.
PARALLEL_FILAMENTS = 200


@njit(cache=True)
def release_kernel(f: NDArray[np.float64], ids: NDArray[np.int64], count: NDArray[np.int64],
                   released: NDArray[np.int64], seeds: NDArray[np.uint64], period: np.uint64,
                   east: NDArray[np.float64], north: NDArray[np.float64],
                   kind: NDArray[np.uint8], leave: NDArray[np.float64],
                   clear: NDArray[np.uint8], ox: float, oy: float, res: float,
                   constants: tuple[float, ...], keep: NDArray[np.bool_]) -> None:
    """After :func:`_moves`: every run's filaments that are gone taken out (the oldest ones
    too, beyond the cap), in order, and the period's new ones released after them, each at a
    uniform time within the period and moved for the rest of it."""
    mean, _a, _b, sigma, t, lagrangian, r0sq, gamma, _scale, sx, sy = constants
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
        cx, cy = ox + math.floor((sx - ox) / res) * res, oy + math.floor((sy - oy) / res) * res
        for j in range(min(new, cap)):
            x = cx + res * unit_of(born, np.uint64(1 + 2 * j))
            y = cy + res * unit_of(born, np.uint64(2 + 2 * j))
            own = key_of(seeds[r], _BASE + np.uint64(released[r]), period, _TURBULENCE)
            f[r, n, 0], f[r, n, 1] = x, y
            gx, gy = _normals(own, 32)
            f[r, n, 2], f[r, n, 3] = sigma * gx, sigma * gy
            f[r, n, 4] = 0.0
            ids[r, n] = released[r]
            released[r] += 1
            # Released at a uniform time within the period: it moves for the rest of it.
            rest = t * unit_of(born, np.uint64(2 * cap + 1 + j))
            a = exp(-rest / lagrangian)
            if rest > 0 and not _move(f, r, n, own, east, north, kind, leave, clear, ox, oy,
                                      res, a,
                                      sigma * math.sqrt(1.0 - a * a), rest, r0sq, gamma):
                continue
            n += 1
        count[r] = n


@njit(cache=True)
def fill_kernel(f: NDArray[np.float64], ids: NDArray[np.int64], count: NDArray[np.int64],
                released: NDArray[np.int64], seeds: NDArray[np.uint64], period: np.uint64,
                cumulative: NDArray[np.float64], rows: NDArray[np.int64],
                cols: NDArray[np.int64], ages: NDArray[np.float64], n: int,
                kind: NDArray[np.uint8], ox: float, oy: float, res: float,
                constants: tuple[float, ...]) -> None:
    """Every run's plume at the start drawn from its time-mean: ``n`` filaments (at most the
    cap), each in a cell drawn by the steady field's mass (``cumulative``: its running sum over
    the cells ``rows``, ``cols``), uniformly within it, of the cell's mean age ``ages``, its
    turbulent velocity from the process's stationary law; keyed by (seed, filament,
    ``period``)."""
    _mean, _a, _b, sigma, _t, _tl, _r0sq, _gamma, _scale, _sx, _sy = constants
    total = cumulative[-1]
    for r in range(f.shape[0]):
        m = min(n, f.shape[1])
        for j in range(m):
            key = key_of(seeds[r], _BASE + np.uint64(j), period, _RELEASE)
            k = min(len(cumulative) - 1, np.searchsorted(cumulative, total * unit_of(
                key, np.uint64(0))))
            f[r, j, 0] = ox + (cols[k] + unit_of(key, np.uint64(1))) * res
            f[r, j, 1] = oy + (rows[k] + unit_of(key, np.uint64(2))) * res
            gx, gy = _normals(key, 3)
            f[r, j, 2], f[r, j, 3] = sigma * gx, sigma * gy
            f[r, j, 4] = ages[k]
            ids[r, j] = j
        count[r] = m
        released[r] = m


def advance(state: FilamentState, seeds: NDArray[np.uint64], period: np.uint64,
            east: NDArray[np.float64], north: NDArray[np.float64], kind: NDArray[np.uint8],
            leave: NDArray[np.float64], clear: NDArray[np.uint8],
            grid: tuple[float, float, float], constants: tuple[float, ...]) -> None:
    """Every run's filaments through sampling period ``period`` (its key), in one state of the
    air (``east``, ``north``, ``kind``, ``leave``, ``clear`` of
    :class:`~swarm_sim.world.air.AirStates`): moved
    (on all cores for many), released, capped (module docstring). ``seeds`` (R,) the runs'
    seeds; ``state`` is updated in place."""
    f, ids, count, released = state.arrays
    many = int(count.max(initial=0)) >= PARALLEL_FILAMENTS and numba.get_num_threads() > 1
    (moves_parallel if many else moves_serial)(f, ids, count, seeds, period, east, north,
                                               kind, leave, clear, *grid, constants,
                                               state.keep)
    release_kernel(f, ids, count, released, seeds, period, east, north, kind, leave, clear,
                   *grid,
                   constants, state.keep)


@njit(cache=True, error_model='numpy', inline='always')
def gaussian(px: float, py: float, fx: float, fy: float, s2: float, reach: float,
              scale: float) -> float:
    """One filament's (or image's) term at (px, py): scale / s2 exp(-d^2 / (2 s2)) within
    ``reach`` (d^2), else 0."""
    dx = px - fx
    if dx * dx > reach:
        return 0.0
    dy = py - fy
    d2 = dx * dx + dy * dy
    if d2 > reach:
        return 0.0
    return scale / s2 * exp(d2 / (-2.0 * s2))


@njit(cache=True, error_model='numpy', inline='always')
def _filament_at(fil: NDArray[np.float64], px: float, py: float, r0sq: float, gamma: float,
                 scale: float, kind: NDArray[np.uint8], ox: float, oy: float, res: float
                 ) -> float:
    """A filament's concentration at (px, py) with its images in the walls (:func:`images`;
    looked for only when the point is in the filament's reach: an image is never nearer a
    point of the filament's side of the wall than the filament is)."""
    s2 = r0sq + gamma * fil[4]
    reach = CUTOFF * CUTOFF * s2
    x, y = fil[0], fil[1]
    total = gaussian(px, py, x, y, s2, reach, scale)
    if total == 0.0:
        return 0.0
    mx, my = images(kind, x, y, s2, ox, oy, res)
    if not math.isnan(mx):
        total += gaussian(px, py, mx, y, s2, reach, scale)
    if not math.isnan(my):
        total += gaussian(px, py, x, my, s2, reach, scale)
        if not math.isnan(mx):
            total += gaussian(px, py, mx, my, s2, reach, scale)
    return total


@njit(cache=True, error_model='numpy')
def concentration_kernel(points: NDArray[np.float64], run_of: NDArray[np.int64],
                         f: NDArray[np.float64], count: NDArray[np.int64],
                         constants: tuple[float, ...], kind: NDArray[np.uint8], ox: float,
                         oy: float, res: float) -> NDArray[np.float64]:
    """(N,) the filaments' concentration (kg/m^3) at ``points`` (N, 2), point i reading the
    filaments of run ``run_of[i]`` (module docstring), their images in the walls of the air's
    codes ``kind`` with them."""
    _mean, _a, _b, _sigma, _t, _tl, r0sq, gamma, scale, _sx, _sy = constants
    out = np.zeros(len(points))
    for i in range(len(points)):
        r = run_of[i]
        px, py = points[i, 0], points[i, 1]
        total = 0.0
        for j in range(count[r]):
            total += _filament_at(f[r, j], px, py, r0sq, gamma, scale, kind, ox, oy, res)
        out[i] = total
    return out
