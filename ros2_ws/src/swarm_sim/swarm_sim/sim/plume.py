"""A filament plume on its own, without robots: its statistics over time at every cell and at
probe points (``swarm field`` of a filament scenario, and the filaments' validation against
the steady roadway field, docs/signals.md).

:func:`plume_run` steps the world's filaments (:class:`~swarm_sim.world.mine_signals.
MineSignals`, the very model the runs sample) period by period after their spin-up, and keeps
per cell the time-mean, the share of periods above the gas threshold and the peak, and at each
probe the concentration of every period and what the gas sensor (its response time) makes of
it. :func:`probes_downstream` picks probe points at distances along the roadways from the
miner, where the steady field is strongest.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from swarm_fusion.ieee_math import exp

from swarm_sim.errors import SimError
from swarm_sim.scenario.scenario import Scenario
from swarm_sim.world.air import state_at
from swarm_sim.world.filament_grid import deposit_kernel
from swarm_sim.world.mine_signals import MineSignals, sensor_kernel
from swarm_sim.world.roadway import roadway_distance

__all__ = ['PlumeRun', 'plume_run', 'probes_downstream', 'steady_gas']


@dataclass(frozen=True)
class PlumeRun:
    """A plume's statistics over ``periods`` sampling periods of ``period`` s.

    Attributes:
        mean, above, peak: (H, W) per cell centre: the time-mean concentration (kg/m^3), the
            share of periods above the threshold, the highest concentration.
        probes: (P, 2) the probe points (m).
        at_probes: (T, P) the concentration at each probe in each period (kg/m^3).
        sensed: (T, P) what the gas sensor (its response time) reads there.
        frames: (F, H, W) the concentration of every ``frame_every``-th period (for films).
        counts: (T,) live filaments in each period.
    """

    period: float
    periods: int
    threshold: float
    mean: NDArray[np.float64]
    above: NDArray[np.float64]
    peak: NDArray[np.float64]
    probes: NDArray[np.float64]
    at_probes: NDArray[np.float64]
    sensed: NDArray[np.float64]
    frames: NDArray[np.float64]
    counts: NDArray[np.int64]


def plume_run(s: Scenario, seconds: float, probes: NDArray[np.float64] | None = None,
              frames: int = 0, frame_every: int = 1, seed: int | None = None,
              cell_average: bool = False, every: int = 1) -> PlumeRun:
    """The filaments of ``s`` (gas model ``filaments``) for ``seconds`` after their spin-up,
    from the run of ``seed`` (default: the scenario's): the statistics of :class:`PlumeRun`,
    with the first ``frames`` frames, one every ``frame_every`` periods. ``cell_average``:
    per cell its mean (as a finite-volume field holds it), not the value at its centre.
    ``every``: the cells' statistics from every ``every``-th period only (the probes' from
    each)."""
    p = s.signals
    if p.gas.model != 'filaments' or s.fields is None or s.fields.air is None:
        msg = f'{s.path}: signals.gas.model is {p.gas.model}: no filaments to run'
        raise SimError(msg)
    seeds = np.array([s.seed if seed is None else seed], dtype=np.int64).view(np.uint64)
    none = np.zeros(0, dtype=np.int64)
    m = MineSignals(p, s.fields, s.grid, seeds, none, none.view(np.uint64), seeds, 1, 1)
    assert m.filaments is not None
    g, t = s.grid, p.sample_period
    ox, oy, res = float(g.origin[0]), float(g.origin[1]), float(g.resolution)
    n = max(1, round(seconds / t))
    pts = np.zeros((0, 2)) if probes is None else np.ascontiguousarray(probes, dtype=float)
    total, above, peak = np.zeros(g.shape), np.zeros(g.shape), np.zeros(g.shape)
    at = np.zeros((n, len(pts)))
    sensed = np.zeros((n, len(pts)))
    sensor = np.zeros(len(pts))
    shares = (1.0 - exp(-t / p.gas.sensor.rise_time), 1.0 - exp(-t / p.gas.sensor.decay_time))
    kept: list[NDArray[np.float64]] = []
    counts = np.zeros(n, dtype=np.int64)
    run_of = np.zeros(len(pts), dtype=np.int64)
    samples = 0
    for k in range(n):
        m.advance_period(k)
        f, count = m.filaments.f[0], int(m.filaments.count[0])
        counts[k] = count
        framed = len(kept) < frames and k % frame_every == 0
        if k % every == 0 or framed:
            kind = s.fields.air.kind[state_at(s.fields.air.times, k * t)]
            conc = deposit_kernel(f, count, m.constants, kind, ox, oy, res, cell_average)
            if framed:
                kept.append(conc)
        if k % every == 0:
            samples += 1
            total += conc
            above += conc > p.gas.threshold
            np.maximum(peak, conc, out=peak)
        if len(pts):
            at[k] = m.concentration_of(pts, run_of)
            sensor_kernel(sensor, at[k], *shares)
            sensed[k] = sensor
    free = ~g.occupied
    return PlumeRun(t, n, p.gas.threshold, np.where(free, total / samples, 0.0),
                    np.where(free, above / samples, 0.0), np.where(free, peak, 0.0), pts, at,
                    sensed, np.array(kept).reshape(-1, *g.shape), counts)


def steady_gas(s: Scenario) -> NDArray[np.float64]:
    """(H, W) the steady roadway field of the scenario's release in its ventilation (the
    filaments' time-mean, by the advection-diffusion of docs/signals.md)."""
    from swarm_sim.world.fields import signal_fields

    p = s.signals
    roadway = replace(p, gas=replace(p.gas, model='roadway'), anemometer=replace(
        p.anemometer, enabled=False))
    fields = signal_fields(s.grid, roadway)
    assert fields is not None and fields.gas is not None
    return fields.gas


def probes_downstream(s: Scenario, distances: tuple[float, ...],
                      steady: NDArray[np.float64]) -> NDArray[np.float64]:
    """(P, 2) a probe at each distance (m) along the roadways from the miner: of the free
    cells within a cell of that distance, the one where the steady field is strongest."""
    g = s.grid
    d = roadway_distance(g, s.target.position)
    centres = g.cell_centres()
    out = []
    for want in distances:
        near = np.isfinite(d) & (np.abs(d - want) <= g.resolution)
        if not near.any():
            msg = f'{s.path}: no roadway {want:g} m from the miner for a probe'
            raise SimError(msg)
        best = np.unravel_index(np.argmax(np.where(near, steady, -1.0)), g.shape)
        out.append(centres[best])
    return np.array(out)
