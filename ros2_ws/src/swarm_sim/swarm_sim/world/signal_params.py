"""The parameters of the three signals and of the ventilation, as a scenario gives them: gas
(:class:`GasParams`), the RF tag (:class:`RfParams`), the call for help (:class:`CallParams`),
the air (:class:`VentilationParams`), and all of them with the miner's place and the sampling
period (:class:`SignalParams`). Each checks its own ranges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from swarm_fusion import ieee_math

from swarm_sim.errors import SimError
from swarm_sim.world.mine_params import (
    AirChange,
    AnemometerParams,
    FilamentParams,
    GasSensorParams,
)

__all__ = ['CallParams', 'GasParams', 'RfParams', 'SignalParams', 'VentilationParams']

#: The gas models: the paper's plume (Eq. 12), the steady roadway field, the filaments.
GAS_MODELS = ('plume', 'roadway', 'filaments')
#: The RF tag's fast fading per burst: none (the paper's), or Rician.
FADINGS = ('none', 'rician')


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
    the turbulent ``diffusivity`` (m^2/s). Filaments: the same release carried by the same flow
    as filaments (``filaments``, :class:`FilamentParams`), whose time-mean is the roadway
    field. ``model`` defaults to ``roadway`` when the scenario declares a ventilation, else
    ``plume``. ``sensor``: the sensor's response time (:class:`GasSensorParams`).
    """

    model: str | None = None  # 'plume', 'roadway' or 'filaments' (None: see above)
    release_rate: float = 3.3936  # Q (kg/s)
    diffusivity: float = 1.0  # D of the roadway model (m^2/s)
    width0: float = 1.0  # (m)
    width_rate: float = 0.5  # (m/m)
    height0: float = 1.0  # (m)
    height_rate: float = 0.1  # (m/m)
    centre_offset: float = 0.0  # y_0: crosswind offset of the plume centre line (m)
    threshold: float = 0.0016  # detection threshold (kg/m^3), section 3.1.4
    noise_ratio: float = 0.05  # std of the multiplicative sensor noise (-)
    filaments: FilamentParams = field(default_factory=FilamentParams)
    sensor: GasSensorParams = field(default_factory=GasSensorParams)

    def __post_init__(self) -> None:
        if self.model not in (None, *GAS_MODELS):
            msg = f"signals.gas.model must be one of {', '.join(GAS_MODELS)}, got {self.model!r}"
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
    correlation_distance: float = 0.0  # the shadowing's decorrelation distance (m); 0: a new
    #                                    draw every burst (the paper's)
    fading: str = 'none'  # fast fading per burst on top: 'none' or 'rician'
    rician_k: float = 4.0  # the Rician K factor (linear: the line of sight's power / the rest)

    def __post_init__(self) -> None:
        _positive('signals.rf', d0=self.d0, loss_rate=self.loss_rate, intensity=self.intensity)
        if self.shadowing_std < 0 or self.wall_loss < 0:
            msg = 'signals.rf: shadowing_std and wall_loss must be >= 0'
            raise SimError(msg)
        if not (math.isfinite(self.correlation_distance) and
                0 <= self.correlation_distance <= 1e4):
            msg = ('signals.rf.correlation_distance must be in [0, 10000] (m), got '
                   f'{self.correlation_distance}')
            raise SimError(msg)
        if self.fading not in FADINGS:
            msg = f"signals.rf.fading must be one of {', '.join(FADINGS)}, got {self.fading!r}"
            raise SimError(msg)
        if not (math.isfinite(self.rician_k) and 0 <= self.rician_k <= 1e4):
            msg = f'signals.rf.rician_k must be in [0, 10000], got {self.rician_k}'
            raise SimError(msg)

    @property
    def detection_range(self) -> float:
        """Distance at which the expected RSSI equals the threshold (m)."""
        return self.range_at(0.0)

    def range_at(self, margin: float) -> float:
        """Distance at which the expected RSSI is ``margin`` dB above the threshold (m)."""
        exponent = (self.power_d0 - self.threshold - margin) / (10.0 * self.loss_rate)
        return float(self.d0 * ieee_math.pow(10.0, exponent))

@dataclass(frozen=True)
class CallParams:
    """Acoustic energy of a call for help (Eq. 10): y = g s / d^alpha + eps.

    ``source_energy`` is g s (sensor units times m^alpha). The defaults put the threshold at
    30 m (section 3.2); lambda_C = 0.00548 /s gives the entropy 0.0156 of Table 3
    (docs/paper-notes.md).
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
    bouts: bool = False  # the miner calls in bouts, then rests (off: Poisson at ``intensity``)
    bout_length: float = 60.0  # mean length of a bout (s)
    rest_length: float = 300.0  # mean rest between bouts (s)
    bout_intensity: float = 1.0 / 30.0  # calls a second within a bout (1/s)
    silent_after: float = 0.0  # the miner falls silent after this time (s); 0: never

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
        _positive('signals.call', bout_length=self.bout_length, rest_length=self.rest_length,
                  bout_intensity=self.bout_intensity)
        if not (math.isfinite(self.silent_after) and self.silent_after >= 0):
            msg = f'signals.call.silent_after must be >= 0 (s; 0: never), got {self.silent_after}'
            raise SimError(msg)

    @property
    def detection_range(self) -> float:
        """Distance at which the expected energy equals the threshold (m)."""
        return float(ieee_math.pow(self.source_energy / self.threshold, 1.0 / self.decay))

    @property
    def mean_intensity(self) -> float:
        """The calls a second over a long time (1/s): ``intensity``, or with bouts the bouts'
        rate times the share of the time in a bout."""
        if not self.bouts:
            return self.intensity
        return self.bout_intensity * self.bout_length / (self.bout_length + self.rest_length)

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
    schedule: tuple[AirChange, ...] = ()  # changes during the run, in time order

    def __post_init__(self) -> None:
        _positive('signals.ventilation', air_speed=self.air_speed, height=self.height)
        if not self.intakes or not self.returns:
            msg = 'signals.ventilation: needs at least one intake and one return'
            raise SimError(msg)
        after = 0.0
        for k, change in enumerate(self.schedule):
            change.check(f'signals.ventilation.schedule[{k}]', after)
            after = change.at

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
    anemometer: AnemometerParams = field(default_factory=AnemometerParams)
    wind_speed: float = 1.0  # the open-space wind's speed (m/s): only the anemometer reads it

    def __post_init__(self) -> None:
        _positive('signals', sample_period=self.sample_period)
        if not (math.isfinite(self.wind_speed) and self.wind_speed >= 0):
            msg = f'signals.wind_speed must be >= 0 (m/s), got {self.wind_speed}'
            raise SimError(msg)
        vent = self.ventilation is not None
        if self.gas.model is None:
            object.__setattr__(self, 'gas', replace(self.gas,
                                                    model='roadway' if vent else 'plume'))
        if self.call.model is None:
            object.__setattr__(self, 'call', replace(self.call,
                                                     model='roadway' if vent else 'open'))
        if self.gas.model in ('roadway', 'filaments') and not vent:
            msg = (f'signals.gas.model: {self.gas.model} needs a signals.ventilation (intakes, '
                   'returns)')
            raise SimError(msg)

    @property
    def counts_walls(self) -> bool:
        """Whether a reading depends on the walls between the robot and the source (the RF's
        wall loss or the call's wall factor)."""
        return self.rf.wall_loss > 0 or self.call.wall_factor < 1

    @property
    def follows_roadways(self) -> bool:
        """Whether the gas follows the roadways (the steady roadway field or its filaments):
        carried by the ventilation, never through rock."""
        return self.gas.model in ('roadway', 'filaments')

    @property
    def as_a_mine(self) -> bool:
        """Whether any of the mine's models is on (filaments, the sensor's response,
        correlated shadowing, fast fading, call bouts, the anemometer): the world then keeps
        their state (:mod:`swarm_sim.world.mine_signals`)."""
        return (self.gas.model == 'filaments' or self.gas.sensor.dynamics
                or self.rf.correlation_distance > 0 or self.rf.fading != 'none'
                or self.call.bouts or self.call.silent_after > 0 or self.anemometer.enabled)
