"""A filament plume's concentration on the map's grid (:func:`deposit_kernel`), for its
statistics over time (:mod:`swarm_sim.sim.plume`: ``swarm field``, the validation against the
steady field): never a run's readings, which take
:func:`swarm_sim.world.filaments.concentration_kernel` (the cell averages use math.erf)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.ieee_math import exp

from swarm_sim.world.filaments import CUTOFF, images

__all__ = ['deposit_kernel']


@njit(cache=True, error_model='numpy')
def deposit_kernel(f: NDArray[np.float64], count: int, constants: tuple[float, ...],
                   kind: NDArray[np.uint8], ox: float, oy: float, res: float,
                   average: bool = False) -> NDArray[np.float64]:
    """(H, W) the concentration of the first ``count`` filaments ``f`` (C, 5) of one run
    (kg/m^3), each filament (with its images in the walls of the air's codes ``kind``, whose
    shape is the map's) added to the cells within its reach: at every
    cell centre (:func:`concentration_kernel`'s terms, within a square of 4 R rather than its
    circle), or with ``average`` each cell's mean (the Gaussians integrated over the cell, as
    a finite-volume field holds it). For plume statistics, not for a run's readings."""
    _mean, _a, _b, _sigma, _t, _tl, r0sq, gamma, scale, _sx, _sy = constants
    out = np.zeros(kind.shape)
    for j in range(count):
        s2 = r0sq + gamma * f[j, 4]
        span = CUTOFF * math.sqrt(s2)
        mx, my = images(kind, f[j, 0], f[j, 1], s2, ox, oy, res)
        xs = (f[j, 0], mx)
        ys = (f[j, 1], my)
        for a in range(2):
            if math.isnan(xs[a]):
                continue
            for b in range(2):
                if math.isnan(ys[b]):
                    continue
                _add(out, xs[a], ys[b], s2, span, scale, ox, oy, res, average)
    return out


@njit(cache=True, error_model='numpy')
def _add(out: NDArray[np.float64], fx: float, fy: float, s2: float, span: float, scale: float,
         ox: float, oy: float, res: float, average: bool) -> None:
    """One Gaussian (centre (fx, fy), variance s2) added to the cells of ``out`` in reach (a
    square of ``span``; separable: one factor per column and per row)."""
    h, w = out.shape
    c0 = max(0, math.floor((fx - span - ox) / res))
    c1 = min(w - 1, math.floor((fx + span - ox) / res))
    r0 = max(0, math.floor((fy - span - oy) / res))
    r1 = min(h - 1, math.floor((fy + span - oy) / res))
    if c1 < c0 or r1 < r0:
        return
    px, py = np.empty(c1 - c0 + 1), np.empty(r1 - r0 + 1)
    if average:  # the Gaussian's share of each column and row, over the cell's area
        k = 1.0 / math.sqrt(2.0 * s2)
        for c in range(c0, c1 + 1):
            x0 = ox + c * res
            px[c - c0] = 0.5 * (math.erf((x0 + res - fx) * k) - math.erf((x0 - fx) * k))
        for r in range(r0, r1 + 1):
            y0 = oy + r * res
            py[r - r0] = 0.5 * (math.erf((y0 + res - fy) * k) - math.erf((y0 - fy) * k))
        top = 2.0 * math.pi * scale / (res * res)
    else:  # at the cells' centres
        for c in range(c0, c1 + 1):
            dx = ox + (c + 0.5) * res - fx
            px[c - c0] = exp(dx * dx / (-2.0 * s2))
        for r in range(r0, r1 + 1):
            dy = oy + (r + 0.5) * res - fy
            py[r - r0] = exp(dy * dy / (-2.0 * s2))
        top = scale / s2
    for r in range(r0, r1 + 1):
        row = top * py[r - r0]
        for c in range(c0, c1 + 1):
            out[r, c] += row * px[c - c0]
