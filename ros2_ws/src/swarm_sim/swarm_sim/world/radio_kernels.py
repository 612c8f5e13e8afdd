"""The compiled radio: which beacon reaches which robot (range, loss, occlusion by walls).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_pso_apf.geometry import hypot_against
from swarm_pso_apf.keyed_random import key_of, unit_of

from swarm_sim.world.grid_kernels import walls_on
from swarm_sim.world.spatial import grouped_pairs

__all__ = ['beacon_origins', 'deliver_kernel']


@njit(cache=True)
def deliver_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                   truth: NDArray[np.float64], alive: NDArray[np.bool_],
                   senders: NDArray[np.int64], origin: NDArray[np.float64], comm: float,
                   runs: NDArray[np.intp], seed: NDArray[np.uint64],
                   robots: NDArray[np.uint64], step: np.uint64, stream: np.uint64,
                   loss: float, occlusion: bool) -> NDArray[np.intp]:
    """(P, 2) (receiver, beacon) pairs of the beacons sent from ``origin`` (M, 2) by
    ``senders`` (M,) (:meth:`swarm_sim.sim.world.World.observe`): live receivers of the
    sender's run (``runs[g]:runs[g + 1]``, senders ascending) within ``comm`` of where the
    beacon was sent, not its sender; with ``loss`` > 0 each beacon misses each receiver with
    that probability (the receiver's keyed draw of ``stream`` at the sender's id), and with
    ``occlusion`` a wall between them blocks it. A NaN origin (a dead sender's) reaches
    nobody. Sorted by receiver, then beacon."""
    points = np.ascontiguousarray(truth[:, :2])
    pairs = grouped_pairs(points, origin, comm * (1 + 1e-9), False, runs,
                          np.searchsorted(senders, runs).astype(np.intp))
    keep = np.zeros(len(pairs), dtype=np.bool_)
    count = 0
    for p in range(len(pairs)):
        r, b = pairs[p, 0], pairs[p, 1]
        if not (hypot_against(truth[r, 0] - origin[b, 0], truth[r, 1] - origin[b, 1],
                              comm) <= comm
                and r != senders[b] and alive[r]):
            continue
        if loss > 0:
            key = key_of(seed[r % len(seed)], robots[r], step, stream)
            if unit_of(key, robots[senders[b]]) < loss:
                continue
        if occlusion and walls_on(occ, ox, oy, res, truth[r, 0], truth[r, 1], origin[b, 0],
                                   origin[b, 1]) != 0:
            continue
        keep[p] = True
        count += 1
    out = np.empty((count, 2), dtype=np.intp)
    k = 0
    for p in range(len(pairs)):
        if keep[p]:
            out[k, 0], out[k, 1] = pairs[p, 0], pairs[p, 1]
            k += 1
    return out


@njit(cache=True)
def beacon_origins(truth: NDArray[np.float64], alive: NDArray[np.bool_],
                   senders: NDArray[np.int64]) -> NDArray[np.float64]:
    """Where the beacons of ``senders`` (M,) are sent from: their senders' true positions
    (M, 2), NaN for a sender that is not alive (its beacon keeps its place in the payload's
    numbering and reaches nobody)."""
    origin = truth[senders, :2].copy()
    for b in range(len(senders)):
        if not alive[senders[b]]:
            origin[b] = np.nan
    return origin
