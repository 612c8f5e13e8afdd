"""Extended PSO for robots (Eq. 7; Algorithm 2 lines 23-27), with a leading robot axis.

One PSO iteration gives a robot its next expected position; the robot then drives there,
around obstacles, over several control steps ("several time steps lambda dt", section 2.2) and
the next iteration starts when it arrives, when its neighbourhood's shared information changes
(Algorithm 2 lines 31-33), or after ``iteration_steps`` control steps. The velocity of Eq. 7 is
therefore a displacement per iteration (m), and x' = x + v (Eq. 7 with dt one iteration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.ieee_math import cos, hypot, sin

from swarm_pso_apf.errors import MotionError

__all__ = ['PsoParams', 'decay_inertia', 'decay_one', 'pso_iteration_one', 'pso_step',
           'pso_step_one']


@dataclass(frozen=True)
class PsoParams:
    """Constants of Eq. 7 and Algorithm 2 (the paper gives no values; these are ours).

    Attributes:
        inertia: zeta at iteration 0 (-).
        inertia_decay: c3 of Algorithm 2 line 27, 0 < c3 < 1: zeta_k+1 = c3 zeta_k (-).
        inertia_floor: zeta never decays below this (-).
        c1: cognitive acceleration constant (-).
        c2: social acceleration constant (-).
        gain: K, the local controller gain smoothing v towards the PSO velocity (-), (0, 1].
        max_step: longest displacement of one iteration (m).
        iteration_steps: most control steps one iteration may take (-).
        reach: an expected position closer than this counts as reached (m).
        min_step: an iteration shorter than this goes this far in a random direction instead,
            so that a swarm gathered at its best keeps sampling around it (m); 0: never.
    """

    inertia: float = 0.8
    inertia_decay: float = 0.99
    inertia_floor: float = 0.5
    c1: float = 1.5
    c2: float = 1.5
    gain: float = 0.8
    max_step: float = 6.0
    iteration_steps: int = 40
    reach: float = 0.5
    min_step: float = 1.0

    def __post_init__(self) -> None:
        checks = {
            'inertia': 0 <= self.inertia <= 1.5,
            'inertia_decay': 0 < self.inertia_decay < 1,
            'inertia_floor': 0 <= self.inertia_floor <= self.inertia,
            'c1': self.c1 >= 0,
            'c2': self.c2 >= 0,
            'gain': 0 < self.gain <= 1,
            'max_step': self.max_step > 0,
            'iteration_steps': self.iteration_steps >= 1,
            'reach': self.reach > 0,
            'min_step': 0 <= self.min_step <= self.max_step,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not ok or not math.isfinite(value):
                msg = f'pso.{name} out of range: {value}'
                raise MotionError(msg)


# Each equation is written once, for one robot, as a compiled function (numba, no fastmath:
# IEEE arithmetic, so the same numbers as the numpy expressions they replaced); the controller
# (:mod:`swarm_pso_apf.motion`) calls them from its compiled step, and the functions below
# apply them to every robot of an array.


# Eq. 7: v(t+1) = zeta v(t) + c1 r1 (p* - x) + c2 r2 (p(i)* - x);
#        v(t+dt) = v(t) + K (v(t+1) - v(t));  x(t+dt) = x(t) + v(t+dt) dt.
@njit(cache=True)
def pso_step_one(vx: float, vy: float, x: float, y: float, pbx: float, pby: float,
                 nbx: float, nby: float, inertia: float, r1: float, r2: float, c1: float,
                 c2: float, gain: float, dt: float, v_max: float
                 ) -> tuple[float, float, float, float]:
    """Eq. 7 for one robot: (vx', vy', x', y'), the new velocity and expected position."""
    px = inertia * vx + c1 * r1 * (pbx - x) + c2 * r2 * (nbx - x)
    py = inertia * vy + c1 * r1 * (pby - y) + c2 * r2 * (nby - y)
    sx = vx + gain * (px - vx)
    sy = vy + gain * (py - vy)
    speed = hypot(sx, sy)
    scale = v_max / max(speed, 1e-12) if speed > v_max else 1.0
    sx, sy = sx * scale, sy * scale
    return sx, sy, x + sx * dt, y + sy * dt


@njit(cache=True)
def decay_one(inertia: float, decay: float, floor: float) -> float:
    """Algorithm 2 line 27: zeta_k+1 = c3 zeta_k, kept above a floor."""
    return max(inertia * decay, floor)


@njit(cache=True)
def pso_iteration_one(vx: float, vy: float, x: float, y: float, pbx: float, pby: float,
                      nbx: float, nby: float, inertia: float, r1: float, r2: float, r3: float,
                      c1: float, c2: float, gain: float, max_step: float, min_step: float
                      ) -> tuple[float, float, float, float]:
    """One iteration of Eq. 7 as the controllers run it, for one robot: (displacement, expected
    position).

    A swarm gathered at its best has nothing left to move it (Eq. 7 gives v -> 0): an
    iteration shorter than ``min_step`` goes ``min_step`` in the direction 2 pi r3 instead.
    """
    sx, sy, tx, ty = pso_step_one(vx, vy, x, y, pbx, pby, nbx, nby, inertia, r1, r2, c1, c2,
                                  gain, 1.0, max_step)
    if hypot(sx, sy) < min_step:
        kick = 2.0 * math.pi * r3
        sx, sy = min_step * cos(kick), min_step * sin(kick)
        tx, ty = x + sx, y + sy
    return sx, sy, tx, ty


@njit(cache=True)
def _pso_step_all(velocity: NDArray[np.float64], position: NDArray[np.float64],
                  personal_best: NDArray[np.float64], neighbourhood_best: NDArray[np.float64],
                  inertia: NDArray[np.float64], r: NDArray[np.float64], c1: float, c2: float,
                  gain: float, dt: float, v_max: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    n = len(position)
    v_out, x_out = np.empty((n, 2)), np.empty((n, 2))
    for i in range(n):
        v_out[i, 0], v_out[i, 1], x_out[i, 0], x_out[i, 1] = pso_step_one(
            velocity[i, 0], velocity[i, 1], position[i, 0], position[i, 1],
            personal_best[i, 0], personal_best[i, 1], neighbourhood_best[i, 0],
            neighbourhood_best[i, 1], inertia[i], r[i, 0], r[i, 1], c1, c2, gain, dt, v_max[i])
    return v_out, x_out


def _f64(a: NDArray[np.float64] | float, n: int | None = None) -> NDArray[np.float64]:
    out = np.ascontiguousarray(a, dtype=np.float64)
    return np.ascontiguousarray(np.broadcast_to(out, (n,))) if n is not None else out


def pso_step(velocity: NDArray[np.float64], position: NDArray[np.float64],
             personal_best: NDArray[np.float64], neighbourhood_best: NDArray[np.float64],
             inertia: NDArray[np.float64], r: NDArray[np.float64], p: PsoParams, dt: float,
             v_max: NDArray[np.float64] | float
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(new velocity (N, 2), expected position (N, 2)) of one iteration (Eq. 7).

    Args:
        velocity: (N, 2) v(t), the previous iteration's displacement rate.
        position: (N, 2) x(t) (m).
        personal_best, neighbourhood_best: (N, 2) p_i* and p_(i)* (m).
        inertia: (N,) zeta_k.
        r: (N, 2) r1, r2 ~ U(0, 1).
        dt: the iteration's time unit (1 for a displacement per iteration).
        v_max: the largest |v| (clipped, direction kept; Eq. 9's min(v_max, |v|)).
    """
    n = len(position)
    return _pso_step_all(_f64(velocity), _f64(position), _f64(personal_best),
                         _f64(neighbourhood_best), _f64(inertia), _f64(r), p.c1, p.c2, p.gain,
                         dt, _f64(v_max, n))


def decay_inertia(inertia: NDArray[np.float64], p: PsoParams) -> NDArray[np.float64]:
    """The inertia of the next step (N,) (Algorithm 2 line 27)."""
    return np.array([decay_one(float(z), p.inertia_decay, p.inertia_floor)
                     for z in np.asarray(inertia, dtype=np.float64).reshape(-1)])
