"""One robot's fitness from its three readings (section 2.1, Eq. 13-16): the parameters
(:class:`FusionParams`), the entropy weights of the signals, the normalised readings, the event
code of what was detected, the fused value, and the range bound a detection puts on the miner.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from swarm_fusion import ieee_arrays, ieee_math
from swarm_fusion.errors import FusionError

__all__ = ['FusionParams', 'code_string', 'entropies', 'event_code', 'fuse', 'fusion',
           'normalise', 'poisson_entropy', 'range_bound', 'weights']


GAS, RF, CALL = 0, 1, 2

#: Bit of each signal in the 3-bit joint event code (A_GAS, A_RF, A_CALL): GAS is the MSB.
BIT: tuple[int, int, int] = (4, 2, 1)

@dataclass(frozen=True)
class FusionParams:
    """Parameters of the fusion; defaults from Table 3 and section 5.3 (docs/modelling.md, Fusion).

    Attributes:
        thresholds: detection thresholds (GAS kg/m^3, RF dBm, CALL sensor units).
        rf_intensity: lambda_RF (1/s); 1/7.5 s, the tag period of 3.2.
        call_intensity: lambda_C (1/s); 0.00548 gives Table 3's 0.0156.
        sample_period: the sampling period Delta t of Eq. 13-15 (s).
        a, b, c: the coefficients of Eq. 16 (section 5.3).
        kappa: localisation type per signal, 0 indirect, 1 direct (3.2.4).
        tau: localisation accuracy per signal (m), Table 3.
        best_decay: each sampling period the remembered best fusions (personal and
            neighbourhood) are multiplied by this, so that old readings give way to new ones
            (1: the paper's plain maximum; docs/modelling.md).
        signals_used: which signals count in the fitness (GAS, RF, CALL); the single-signal
            baselines keep one. A signal not used has weight 0.
        broadcast_always: send a beacon every sampling period, also with nothing sensed
            (code 000, fusion 0), so that the swarm knows where everyone is (the robust-fusion
            strategy's coordination); False: only when the code is not 000 (the paper's).
        tag_power_d0, tag_loss_rate, rf_margin, call_energy, call_decay, call_margin: what a
            robot knows of the miner's emitters, for :func:`range_bound`: the tag's RSSI at
            1 m (dBm) and its path-loss exponent (free space: 2), the shadowing it allows for
            (dB, 4 standard deviations at the 2 dB of Table 3), the call's source energy g s
            (sensor units m^alpha) and decay exponent, and the sound sensor's noise allowance
            (sensor units, 3 standard deviations). The paper's fitness does not use them.
    """

    thresholds: tuple[float, float, float] = (0.0016, -90.0, 1e-3)
    rf_intensity: float = 1.0 / 7.5
    call_intensity: float = 0.00548
    sample_period: float = 0.4
    a: float = 1.0
    b: float = 0.001
    c: float = 1.0
    kappa: tuple[int, int, int] = (0, 1, 1)
    tau: tuple[float, float, float] = (200.0, 2.0, 15.0)
    best_decay: float = 1.0
    signals_used: tuple[bool, bool, bool] = (True, True, True)
    broadcast_always: bool = False
    tag_power_d0: float = -56.9357
    tag_loss_rate: float = 2.0
    rf_margin: float = 8.0
    call_energy: float = 0.9
    call_decay: float = 2.0
    call_margin: float = 1.5e-4

    def __post_init__(self) -> None:
        for name in ('rf_intensity', 'call_intensity', 'sample_period', 'tag_loss_rate',
                     'call_energy', 'call_decay'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                msg = f'fusion.{name} must be positive, got {value}'
                raise FusionError(msg)
        for name in ('a', 'b', 'c'):  # Eq. 16: a, b, c in (0, 1]
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 < value <= 1):
                msg = f'fusion.{name} must be in (0, 1], got {value}'
                raise FusionError(msg)
        if len(self.tau) != 3 or not all(math.isfinite(t) and t > 0 for t in self.tau):
            msg = f'fusion.tau must be three positive accuracies (m), got {self.tau}'
            raise FusionError(msg)
        if not all(math.isfinite(v) and v >= 0 for v in (self.rf_margin, self.call_margin)) \
                or not math.isfinite(self.tag_power_d0):
            msg = 'fusion.rf_margin and fusion.call_margin must be >= 0, tag_power_d0 finite'
            raise FusionError(msg)
        if not (math.isfinite(self.best_decay) and 0 < self.best_decay <= 1):
            msg = f'fusion.best_decay must be in (0, 1], got {self.best_decay}'
            raise FusionError(msg)
        if len(self.signals_used) != 3 or not any(self.signals_used):
            msg = f'fusion.signals_used must name three flags, one true, got {self.signals_used}'
            raise FusionError(msg)
        if len(self.kappa) != 3 or any(k not in (0, 1) for k in self.kappa):
            msg = f'fusion.kappa must be three values of 0 or 1, got {self.kappa}'
            raise FusionError(msg)
        if len(self.thresholds) != 3 or not all(math.isfinite(t) for t in self.thresholds) \
                or self.thresholds[GAS] <= 0 or self.thresholds[CALL] <= 0:
            msg = f'fusion.thresholds must be (gas > 0, rf, call > 0), got {self.thresholds}'
            raise FusionError(msg)

    @property
    def max_fusion(self) -> float:
        """The largest fusion possible, sum(W) (every Nm below 1)."""
        return float(np.sum(cached_weights(self)))

# Eq. 13-15: entropy of a Poisson-process signal sampled every Delta t (natural log).
def poisson_entropy(intensity: float, sample_period: float) -> float:
    """H = lambda dt + (e^(-lambda dt) - 1) ln(lambda dt)  (Eq. 14, 15)."""
    x = intensity * sample_period
    return x + ieee_math.expm1(-x) * ieee_math.log(x)

def entropies(p: FusionParams) -> NDArray[np.float64]:
    """(H_GAS, H_RF, H_CALL): gas is continuous and decisive, H = 0 (3.2.3)."""
    return np.array([0.0, poisson_entropy(p.rf_intensity, p.sample_period),
                     poisson_entropy(p.call_intensity, p.sample_period)])

# Eq. 16: w_i = a H_i / sum H + b kappa_i + c / (tau_i sum 1/tau).
def weights(p: FusionParams) -> NDArray[np.float64]:
    """The weight vector W (3,) of Eq. 16."""
    return cached_weights(p).copy()

@functools.lru_cache(maxsize=64)
def cached_weights(p: FusionParams) -> NDArray[np.float64]:
    """:func:`weights`, kept per parameter set (read-only: every step of a run fuses with it)."""
    h = entropies(p)
    inv_tau = 1.0 / np.asarray(p.tau, dtype=np.float64)
    w = (p.a * h / h.sum() + p.b * np.asarray(p.kappa, dtype=np.float64)
         + p.c * inv_tau / inv_tau.sum())
    out = np.asarray(np.where(np.asarray(p.signals_used), w, 0.0))
    out.setflags(write=False)
    return out

# 3.2.1: sensing events A_i and the normalised readings Nm_i.
def normalise(readings: NDArray[np.float64], p: FusionParams
              ) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """(A, V) for readings (N, 3): A_i = reading beyond threshold; V = Nm_i where A_i, else 0.

    Non-finite readings (NaN, -inf for "no RF burst") are no detection.
    """
    r = np.asarray(readings, dtype=np.float64)
    th = np.asarray(p.thresholds, dtype=np.float64)
    with np.errstate(invalid='ignore', divide='ignore', over='ignore'):
        detected = np.isfinite(r) & (r > th)
        linear_ratio = np.empty_like(r)  # threshold / reading, in linear units
        linear_ratio[..., GAS] = th[GAS] / r[..., GAS]
        linear_ratio[..., RF] = ieee_arrays.power(10.0, (th[RF] - r[..., RF]) / 10.0)
        linear_ratio[..., CALL] = th[CALL] / r[..., CALL]
        v = np.where(detected, 1.0 - linear_ratio, 0.0)
    return detected, v

def range_bound(readings: NDArray[np.float64], p: FusionParams) -> NDArray[np.float64]:
    """(N,) how far the miner can be at most from where readings (N, 3) were taken (m); +inf
    where neither an RF burst nor a call was detected.

    Walls, pillars and a detour along the roadways only ever weaken a signal, so a detected
    level puts an upper bound on the straight-line distance to its source: the tag's
    log-distance law (Eq. 11) inverted with the shadowing allowance added,
    d <= 10^((P(1 m) - P + rf_margin) / (10 alpha)), and the call's (Eq. 10) with the noise
    allowance taken off, d <= (g s / (y - call_margin))^(1 / alpha). The tighter of the two.
    """
    r = np.asarray(readings, dtype=np.float64)
    return bound_of(r, normalise(r, p)[0], p)

def bound_of(r: NDArray[np.float64], detected: NDArray[np.bool_], p: FusionParams
           ) -> NDArray[np.float64]:
    """:func:`range_bound` of readings ``r`` (N, 3) whose detections are known."""
    with np.errstate(invalid='ignore', divide='ignore', over='ignore'):
        rf = ieee_arrays.power(
            10.0, (p.tag_power_d0 - r[:, RF] + p.rf_margin) / (10.0 * p.tag_loss_rate))
        excess = r[:, CALL] - p.call_margin
        call = ieee_arrays.power(p.call_energy / excess, 1.0 / p.call_decay)
    rf = np.where(detected[:, RF], rf, np.inf)
    call = np.where(detected[:, CALL] & (excess > 0), call, np.inf)
    return np.asarray(np.minimum(rf, call))

def event_code(detected: NDArray[np.bool_]) -> NDArray[np.uint8]:
    """Joint event (A_GAS, A_RF, A_CALL) of (N, 3) detections as 3-bit codes (N,)."""
    bits = np.asarray(BIT, dtype=np.uint8)
    return np.asarray((detected.astype(np.uint8) * bits).sum(axis=-1), dtype=np.uint8)

def code_string(code: int) -> str:
    """A 3-bit code as the paper prints it, GAS first: 6 -> '110'."""
    return format(int(code), '03b')

# 3.2.5: f = V . W.
def fusion(v: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Fusion (N,) of normalised readings V (N, 3) with weights W (3,).

    Written out term by term rather than as ``v @ w``: BLAS rounds a one-row product and an
    N-row product differently, and a node (one robot) must fuse bit for bit as the batch
    engine (all robots) does.
    """
    return np.asarray(v[..., 0] * w[0] + v[..., 1] * w[1] + v[..., 2] * w[2])

def fuse(readings: NDArray[np.float64], p: FusionParams
         ) -> tuple[NDArray[np.uint8], NDArray[np.float64], NDArray[np.float64]]:
    """(event codes (N,), V (N, 3), fusion (N,)) of readings (N, 3)."""
    detected, v = normalise(readings, p)
    return event_code(detected), v, fusion(v, cached_weights(p))
