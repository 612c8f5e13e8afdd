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
from numpy.typing import NDArray

from swarm_pso_apf.errors import MotionError

__all__ = ['PsoParams', 'decay_inertia', 'pso_iteration', 'pso_step']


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


# Eq. 7: v(t+1) = zeta v(t) + c1 r1 (p* - x) + c2 r2 (p(i)* - x);
#        v(t+dt) = v(t) + K (v(t+1) - v(t));  x(t+dt) = x(t) + v(t+dt) dt.
def pso_step(velocity: NDArray[np.float64], position: NDArray[np.float64],
             personal_best: NDArray[np.float64], neighbourhood_best: NDArray[np.float64],
             inertia: NDArray[np.float64], r: NDArray[np.float64], p: PsoParams, dt: float,
             v_max: NDArray[np.float64] | float
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(new velocity (N, 2), expected position (N, 2)) of one iteration.

    Args:
        velocity: (N, 2) v(t), the previous iteration's displacement rate.
        position: (N, 2) x(t) (m).
        personal_best, neighbourhood_best: (N, 2) p_i* and p_(i)* (m).
        inertia: (N,) zeta_k.
        r: (N, 2) r1, r2 ~ U(0, 1).
        dt: the iteration's time unit (1 for a displacement per iteration).
        v_max: the largest |v| (clipped, direction kept; Eq. 9's min(v_max, |v|)).
    """
    pso = (inertia[:, None] * velocity
           + p.c1 * r[:, :1] * (personal_best - position)
           + p.c2 * r[:, 1:2] * (neighbourhood_best - position))
    smoothed = velocity + p.gain * (pso - velocity)
    speed = np.hypot(smoothed[:, 0], smoothed[:, 1])
    limit = np.broadcast_to(np.asarray(v_max, dtype=np.float64), speed.shape)
    scale = np.where(speed > limit, limit / np.maximum(speed, 1e-12), 1.0)
    smoothed = smoothed * scale[:, None]
    return smoothed, position + smoothed * dt


# Algorithm 2 line 27: zeta_k+1 = c3 zeta_k, 0 < c3 < 1, kept above a floor.
def decay_inertia(inertia: NDArray[np.float64], p: PsoParams) -> NDArray[np.float64]:
    """The inertia of the next step (N,)."""
    return np.maximum(inertia * p.inertia_decay, p.inertia_floor)


def pso_iteration(velocity: NDArray[np.float64], position: NDArray[np.float64],
                  personal_best: NDArray[np.float64], neighbourhood_best: NDArray[np.float64],
                  inertia: NDArray[np.float64], r: NDArray[np.float64], p: PsoParams
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One iteration of Eq. 7 as the controllers run it: (displacement, expected position),
    (N, 2) each; ``r`` (N, 3): r1, r2 and the direction of the kick below.

    A swarm gathered at its best has nothing left to move it (Eq. 7 gives v -> 0): an
    iteration shorter than ``min_step`` goes ``min_step`` in a random direction instead.
    """
    v_new, t_new = pso_step(velocity, position, personal_best, neighbourhood_best, inertia,
                            r[:, :2], p, 1.0, p.max_step)
    short = np.hypot(v_new[:, 0], v_new[:, 1]) < p.min_step
    kick = 2.0 * np.pi * r[:, 2]
    kicked = p.min_step * np.stack([np.cos(kick), np.sin(kick)], axis=-1)
    return (np.where(short[:, None], kicked, v_new),
            np.where(short[:, None], position + kicked, t_new))
