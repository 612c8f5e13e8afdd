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

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from swarm_pso_apf.keyed_random import SOURCE, Stream, normal_streams, uniform_streams

from swarm_sim.errors import SimError
from swarm_sim.world.kernels import walls_crossed_kernel
from swarm_sim.world.maps import OccupancyMap

if TYPE_CHECKING:
    from swarm_sim.world.fields import SignalFields

__all__ = [
    'CallParams',
    'GasParams',
    'RfParams',
    'SignalParams',
    'SignalSample',
    'VentilationParams',
    'emissions',
    'gas_expected',
    'plume_expected',
    'rf_expected',
    'sample_signals',
    'sound_expected',
    'walls_crossed',
]


def _positive(where: str, **values: float) -> None:
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0):
            msg = f'{where}.{name} must be positive, got {value}'
            raise SimError(msg)


@dataclass(frozen=True)
class GasParams:
    """The gas: a Gaussian plume on the ground (Eq. 12, ``model: plume``), or carried by the
    ventilation along the roadways (``model: roadway``, needs ``signals.ventilation``).

    Plume: w(x) = width0 + width_rate x and h(x) = height0 + height_rate x (m) at downwind
    distance x; sigma_y = w / sqrt(2 pi), sigma_z = h / sqrt(2 pi); zero upwind (x <= 0).
    The defaults put the 0.0016 kg/m^3 threshold at 200 m downwind on the centre line (3.1.4)
    and make the six measuring points of section 5.2 fall one in each of Areas 1-6.
    Roadway: the steady advection-diffusion of ``release_rate`` in the ventilation's flow, with
    the turbulent ``diffusivity`` (m^2/s). ``model`` defaults to ``roadway`` when the scenario
    declares a ventilation, else ``plume``.
    """

    model: str | None = None  # 'plume' or 'roadway' (None: by the ventilation, see above)
    release_rate: float = 3.3936  # Q (kg/s)
    diffusivity: float = 1.0  # D of the roadway model (m^2/s)
    width0: float = 1.0  # (m)
    width_rate: float = 0.5  # (m/m)
    height0: float = 1.0  # (m)
    height_rate: float = 0.1  # (m/m)
    centre_offset: float = 0.0  # y_0: crosswind offset of the plume centre line (m)
    threshold: float = 0.0016  # detection threshold (kg/m^3), section 3.1.4
    noise_ratio: float = 0.05  # std of the multiplicative sensor noise (-)

    def __post_init__(self) -> None:
        if self.model not in (None, 'plume', 'roadway'):
            msg = f"signals.gas.model must be 'plume' or 'roadway', got {self.model!r}"
            raise SimError(msg)
        _positive('signals.gas', release_rate=self.release_rate, width0=self.width0,
                  height0=self.height0, threshold=self.threshold, diffusivity=self.diffusivity)
        if self.width_rate < 0 or self.height_rate < 0 or self.noise_ratio < 0:
            msg = 'signals.gas: width_rate, height_rate and noise_ratio must be >= 0'
            raise SimError(msg)


@dataclass(frozen=True)
class RfParams:
    """Log-distance path loss with log-normal shadowing (Eq. 11) of the miner's RFID tag.

    The defaults (alpha = 2, P(d0) = -56.94 dBm at 1 m) put the -90 dBm threshold at 45 m.
    """

    power_d0: float = -56.9357  # P(d0) (dBm)
    d0: float = 1.0  # reference distance (m)
    loss_rate: float = 2.0  # alpha, path-loss exponent (-)
    shadowing_std: float = 2.0  # std of eta (dB)
    threshold: float = -90.0  # detection threshold (dBm), section 3.1.4
    sensitivity: float = -100.0  # below this the receiver decodes no packet: reading -inf (dBm)
    intensity: float = 1.0 / 7.5  # lambda_RF: the tag bursts every 7.5 s on average (1/s)
    wall_loss: float = 0.0  # attenuation per wall crossed (dB); 0: walls ignored (default)

    def __post_init__(self) -> None:
        _positive('signals.rf', d0=self.d0, loss_rate=self.loss_rate, intensity=self.intensity)
        if self.shadowing_std < 0 or self.wall_loss < 0:
            msg = 'signals.rf: shadowing_std and wall_loss must be >= 0'
            raise SimError(msg)

    @property
    def detection_range(self) -> float:
        """Distance at which the expected RSSI equals the threshold (m)."""
        exponent = (self.power_d0 - self.threshold) / (10.0 * self.loss_rate)
        return float(self.d0 * 10.0**exponent)


@dataclass(frozen=True)
class CallParams:
    """Acoustic energy of a call for help (Eq. 10): y = g s / d^alpha + eps.

    ``source_energy`` is g s (sensor units times m^alpha). The defaults put the threshold at
    30 m (section 3.2); lambda_C = 0.00548 /s gives the entropy 0.0156 of Table 3 (README).
    ``model: open``: d is the straight-line distance, times ``wall_factor`` per wall crossed.
    ``model: roadway``: d is the distance along the roadways wherever that is at most
    ``detour_limit`` longer than the straight line; elsewhere the open model with its walls.
    ``model`` defaults to ``roadway`` when the scenario declares a ventilation, else ``open``.
    """

    model: str | None = None  # 'open' or 'roadway' (None: by the ventilation, see above)

    source_energy: float = 0.9  # g s (sensor units m^alpha)
    decay: float = 2.0  # alpha, energy decay factor (about 2)
    noise_std: float = 5e-5  # std of the additive noise eps (sensor units)
    threshold: float = 1e-3  # detection threshold (sensor units)
    intensity: float = 0.00548  # lambda_C (1/s), inside the (0.001, 0.01) of section 5.1
    min_distance: float = 0.1  # distances below this count as this (m): no singularity
    wall_factor: float = 1.0  # energy multiplied by this per wall crossed; 1: walls ignored
    detour_limit: float = 60.0  # longest detour along the roadways a call is heard by (m)

    def __post_init__(self) -> None:
        if self.model not in (None, 'open', 'roadway'):
            msg = f"signals.call.model must be 'open' or 'roadway', got {self.model!r}"
            raise SimError(msg)
        if not (math.isfinite(self.detour_limit) and self.detour_limit >= 0):
            msg = f'signals.call.detour_limit must be >= 0, got {self.detour_limit}'
            raise SimError(msg)
        _positive('signals.call', source_energy=self.source_energy, decay=self.decay,
                  threshold=self.threshold, intensity=self.intensity,
                  min_distance=self.min_distance, wall_factor=self.wall_factor)
        if self.noise_std < 0 or self.wall_factor > 1:
            msg = 'signals.call: noise_std must be >= 0 and wall_factor in (0, 1]'
            raise SimError(msg)

    @property
    def detection_range(self) -> float:
        """Distance at which the expected energy equals the threshold (m)."""
        return float(math.pow(self.source_energy / self.threshold, 1.0 / self.decay))


@dataclass(frozen=True)
class VentilationParams:
    """The mine's ventilation: where the air comes in and goes out, and how fast it moves.

    ``intakes`` and ``returns`` are map edges (``west``, ``east``, ``south``, ``north``: the
    free cells on that border) or points [x, y] (the free cell there).
    """

    intakes: tuple[str | tuple[float, float], ...] = ('west',)
    returns: tuple[str | tuple[float, float], ...] = ('east',)
    air_speed: float = 1.0  # mean air speed in the ventilated roadways (m/s), typical 0.5-2
    height: float = 3.0  # roadway height: the depth of the 2-D flow (m)

    def __post_init__(self) -> None:
        _positive('signals.ventilation', air_speed=self.air_speed, height=self.height)
        if not self.intakes or not self.returns:
            msg = 'signals.ventilation: needs at least one intake and one return'
            raise SimError(msg)


@dataclass(frozen=True)
class SignalParams:
    """Where the miner is and how the signals spread.

    ``wind_direction`` is the direction the wind blows towards (rad, map frame): the gas
    plume's x axis (downwind) of Eq. 12. ``ventilation`` drives the roadway gas model.
    """

    target: tuple[float, float] = (0.0, 0.0)
    wind_direction: float = 0.0
    sample_period: float = 0.4  # (s), section 3.2.2
    gas: GasParams = field(default_factory=GasParams)
    rf: RfParams = field(default_factory=RfParams)
    call: CallParams = field(default_factory=CallParams)
    ventilation: VentilationParams | None = None

    def __post_init__(self) -> None:
        _positive('signals', sample_period=self.sample_period)
        vent = self.ventilation is not None
        if self.gas.model is None:
            object.__setattr__(self, 'gas', replace(self.gas,
                                                    model='roadway' if vent else 'plume'))
        if self.call.model is None:
            object.__setattr__(self, 'call', replace(self.call,
                                                     model='roadway' if vent else 'open'))
        if self.gas.model == 'roadway' and not vent:
            msg = 'signals.gas.model: roadway needs a signals.ventilation (intakes, returns)'
            raise SimError(msg)


def gas_expected(points: NDArray[np.float64], p: SignalParams,
                 fields: SignalFields | None = None) -> NDArray[np.float64]:
    """Noise-free gas concentration (kg/m^3) at points (N, 2), by the scenario's gas model."""
    if p.gas.model == 'roadway':
        if fields is None or fields.gas is None:
            msg = "the roadway gas model needs the scenario's solved fields"
            raise SimError(msg)
        return fields.gas_at(points)
    return plume_expected(points, p)


# Eq. 12 on the ground plane (z = 0), in the plume frame: x downwind, y crosswind.
def plume_expected(points: NDArray[np.float64], p: SignalParams) -> NDArray[np.float64]:
    """Noise-free plume concentration (kg/m^3) at points (N, 2); 0 upwind of the source."""
    g = p.gas
    rel = points - np.asarray(p.target)
    c, s = math.cos(p.wind_direction), math.sin(p.wind_direction)
    x = rel[..., 0] * c + rel[..., 1] * s
    y = -rel[..., 0] * s + rel[..., 1] * c
    xd = np.maximum(x, 0.0)
    sigma_y = (g.width0 + g.width_rate * xd) / math.sqrt(2.0 * math.pi)
    sigma_z = (g.height0 + g.height_rate * xd) / math.sqrt(2.0 * math.pi)
    conc = g.release_rate / (2.0 * math.pi * sigma_y * sigma_z) * np.exp(
        (y - g.centre_offset) ** 2 / (-2.0 * sigma_y**2))
    return np.where(x > 0.0, conc, 0.0)


def _distance(points: NDArray[np.float64], p: SignalParams) -> NDArray[np.float64]:
    rel = points - np.asarray(p.target)
    return np.asarray(np.hypot(rel[..., 0], rel[..., 1]))


# Eq. 11 without the shadowing term: P(d) = P(d0) - 10 alpha lg(d / d0).
def rf_expected(points: NDArray[np.float64], p: SignalParams,
                walls: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Noise-free RSSI of a tag burst (dBm) at points (N, 2), less wall losses if given."""
    d = np.maximum(_distance(points, p), 1e-3)
    rssi = p.rf.power_d0 - 10.0 * p.rf.loss_rate * np.log10(d / p.rf.d0)
    if walls is not None:
        rssi = rssi - p.rf.wall_loss * walls
    return np.asarray(rssi)


# Eq. 10 without the noise term: y = g s / d^alpha.
def sound_expected(points: NDArray[np.float64], p: SignalParams,
                   walls: NDArray[np.float64] | None = None,
                   fields: SignalFields | None = None) -> NDArray[np.float64]:
    """Noise-free energy of a call (sensor units) at points (N, 2), less wall losses if given.

    Roadway model: d is the distance along the roadways where that is no more than
    ``detour_limit`` longer than the straight line (no wall loss then); elsewhere the straight
    line with ``wall_factor`` per wall.
    """
    straight = _distance(points, p)
    d = np.maximum(straight, p.call.min_distance)
    energy = p.call.source_energy / d**p.call.decay
    if walls is not None:
        energy = energy * p.call.wall_factor**walls
    if p.call.model == 'roadway':
        if fields is None or fields.distance is None:
            msg = "the roadway call model needs the scenario's solved fields"
            raise SimError(msg)
        road = fields.distance_at(points)
        along = road <= straight + p.call.detour_limit
        d_road = np.maximum(np.where(along, road, 1.0), p.call.min_distance)
        energy = np.where(along, p.call.source_energy / d_road**p.call.decay, energy)
    return np.asarray(energy)


def emissions(seed: int, period: int | NDArray[np.int64], p: SignalParams
              ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Whether the source emitted an RF burst and a call in sampling period(s) ``period``.

    Poisson processes: an event falls in a period of length T with probability 1 - exp(-lambda T).
    The draws are keyed by the period only, so every robot hears the same emissions.
    """
    t = p.sample_period
    u_rf, u_call = uniform_streams(seed, SOURCE, period,
                                   (Stream.RF_EMISSION, Stream.CALL_EMISSION))[..., 0]
    return (u_rf < -math.expm1(-p.rf.intensity * t),
            u_call < -math.expm1(-p.call.intensity * t))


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
                   period: int | NDArray[np.int64], seed: int, p: SignalParams,
                   walls: NDArray[np.float64] | None = None,
                   fields: SignalFields | None = None) -> SignalSample:
    """Noisy readings of robots ``robots`` (N,) at ``points`` (N, 2) in sampling ``period``.

    ``period`` is one sampling period for all, or one per reading (N,) (for long sweeps);
    ``fields``: the scenario's roadway fields (for the roadway models).
    """
    # One period for all (a step of a run): its emissions drawn once, its keys kept scalar.
    periods: int | NDArray[np.int64] = int(period) if np.ndim(period) == 0 else \
        np.broadcast_to(np.asarray(period, dtype=np.int64), robots.shape)
    rf_on, call_on = emissions(seed, periods, p)
    gas_noise, shadow, eps = normal_streams(
        seed, robots, periods, (Stream.GAS_NOISE, Stream.RF_SHADOWING, Stream.SOUND_NOISE))[..., 0]
    gas = np.maximum(gas_expected(points, p, fields) * (1.0 + p.gas.noise_ratio * gas_noise),
                     0.0)
    rssi = rf_expected(points, p, walls) - p.rf.shadowing_std * shadow  # Eq. 11: - eta
    rssi = np.where(rf_on & (rssi >= p.rf.sensitivity), rssi, -np.inf)
    eps = p.call.noise_std * eps
    sound = np.maximum(np.where(call_on, sound_expected(points, p, walls, fields), 0.0) + eps,
                       0.0)
    return SignalSample(gas, np.asarray(rssi), np.asarray(sound))
