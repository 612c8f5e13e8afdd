"""The parameters of the signals as a mine gives them (docs/signals.md, "As a mine gives
them"): gas filaments in the ventilation (:class:`FilamentParams`), a gas sensor with a
response time (:class:`GasSensorParams`), an anemometer (:class:`AnemometerParams`) and a
ventilation that changes during the run (:class:`AirChange`). Each checks its own ranges; each
is a switch of its own, off by default (the paper's models).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from swarm_sim.errors import SimError

__all__ = ['AirChange', 'AnemometerParams', 'FilamentParams', 'GasSensorParams',
           'check_positive']


def check_positive(where: str, **values: float) -> None:
    """Raise SimError naming ``where.name`` for each value that is not finite and > 0."""
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0):
            msg = f'{where}.{name} must be positive, got {value}'
            raise SimError(msg)


def _in_range(where: str, name: str, value: float, low: float, high: float) -> None:
    if not (math.isfinite(value) and low <= value <= high):
        msg = f'{where}.{name} must be in [{low:g}, {high:g}], got {value}'
        raise SimError(msg)


@dataclass(frozen=True)
class FilamentParams:
    """Gas released as filaments and carried by the ventilation (``signals.gas.model:
    filaments``), after Farrell et al. (2002), "Filament-based atmospheric dispersion model to
    achieve short time-scale structure of odor plumes", Environmental Fluid Mechanics 2.

    Filaments leave the miner as a Poisson process of ``rate`` a second, each carrying
    ``release_rate / rate`` kg; each moves with the ventilation's flow plus a turbulent
    velocity of its own (an Ornstein-Uhlenbeck process of time scale ``lagrangian_time``, its
    intensity set so that the walk's diffusivity is the gas's ``diffusivity``), grows as
    R^2 = ``initial_radius``^2 + ``growth`` x age, is reflected by walls and leaves at the
    returns and intakes. The concentration at a point is the sum of the filaments' Gaussians,
    depth-averaged over the roadway height. At most ``max_filaments`` live per run (the oldest
    go first); the plume a run starts with is drawn from the steady field (its time-mean) and
    grown for ``spin_up`` seconds before the run starts.

    Defaults: ``rate``, ``initial_radius`` and ``growth`` are GADEN's (Monroy et al. 2017,
    Sensors 17(7): 1479: 10 filaments/s, 10 cm, 15 cm^2/s).
    """

    rate: float = 0.5  # filaments released a second (1/s)
    initial_radius: float = 0.1  # R0, a filament's std at release (m)
    growth: float = 0.0015  # gamma: R^2 grows by this a second (m^2/s)
    lagrangian_time: float = 0.05  # T_L, the turbulent velocity's time scale (s)
    max_filaments: int = 20000  # the cap per run: 49 bytes each (about 0.9 MiB)
    spin_up: float = 60.0  # drawn from its mean, the plume grows this long before step 0 (s)

    def __post_init__(self) -> None:
        where = 'signals.gas.filaments'
        check_positive(where, rate=self.rate, initial_radius=self.initial_radius,
                       lagrangian_time=self.lagrangian_time)
        _in_range(where, 'rate', self.rate, 1e-3, 1000.0)
        _in_range(where, 'initial_radius', self.initial_radius, 1e-3, 10.0)
        _in_range(where, 'growth', self.growth, 0.0, 10.0)
        _in_range(where, 'lagrangian_time', self.lagrangian_time, 0.01, 100.0)
        _in_range(where, 'spin_up', self.spin_up, 0.0, 86400.0)
        if not 1 <= self.max_filaments <= 10_000_000:
            msg = f'{where}.max_filaments must be in [1, 10000000], got {self.max_filaments}'
            raise SimError(msg)


@dataclass(frozen=True)
class GasSensorParams:
    """The gas sensor's response: first order, rising with ``rise_time`` and recovering with
    ``decay_time`` (s), before the noise and the threshold (``dynamics: true``; off: the
    reading is the concentration of the instant). Defaults: the time constants GADEN's
    simulated metal-oxide sensor takes for a Figaro TGS 2620 (2.96 s, 15.71 s)."""

    dynamics: bool = False
    rise_time: float = 2.96  # (s)
    decay_time: float = 15.71  # (s)

    def __post_init__(self) -> None:
        where = 'signals.gas.sensor'
        _in_range(where, 'rise_time', self.rise_time, 1e-3, 3600.0)
        _in_range(where, 'decay_time', self.decay_time, 1e-3, 3600.0)


@dataclass(frozen=True)
class AnemometerParams:
    """Each robot's anemometer (``enabled: true``): the air's velocity at the robot in its base
    frame, each component with Gaussian noise of ``noise_std`` (m/s), and nothing (0) below the
    ``stall_speed`` (m/s). The air: the ventilation's flow where the scenario declares one, else
    the open-space wind (``signals.wind_speed`` towards ``signals.wind_direction``)."""

    enabled: bool = False
    noise_std: float = 0.05  # (m/s)
    stall_speed: float = 0.1  # (m/s)

    def __post_init__(self) -> None:
        where = 'signals.anemometer'
        _in_range(where, 'noise_std', self.noise_std, 0.0, 10.0)
        _in_range(where, 'stall_speed', self.stall_speed, 0.0, 10.0)


@dataclass(frozen=True)
class AirChange:
    """A change of the ventilation during the run (``signals.ventilation.schedule``): from
    time ``at`` (s) the air moves at ``air_speed`` (m/s; 0: the ventilation's own) with the
    regions ``closed`` ([xmin, ymin, xmax, ymax] each, m) shut to the air, as a door or a fall
    shuts a roadway. The robots' map does not change. Each state's flow is solved once."""

    at: float = 0.0  # (s), after the change before it
    air_speed: float = 0.0
    closed: tuple[tuple[float, float, float, float], ...] = ()

    def check(self, where: str, after: float) -> None:
        """Raise SimError naming ``where`` unless this change comes after ``after`` (s) and
        its values are in range."""
        if not (math.isfinite(self.at) and self.at > after):
            msg = (f'{where}.at must be a time after {after:g} s (the times must increase), '
                   f'got {self.at}')
            raise SimError(msg)
        if not (math.isfinite(self.air_speed) and self.air_speed >= 0):
            msg = f'{where}.air_speed must be >= 0, got {self.air_speed}'
            raise SimError(msg)
        for k, box in enumerate(self.closed):
            if not (box[2] > box[0] and box[3] > box[1]):
                msg = f'{where}.closed[{k}] must be [xmin, ymin, xmax, ymax], got {list(box)}'
                raise SimError(msg)
