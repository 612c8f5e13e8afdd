"""Real-time heterogeneous signals fusion (section 3.2, Algorithm 1), pure numpy.

Readings come as arrays (N, 3) in the order GAS, RF, CALL: gas concentration (kg/m^3), RF RSSI
(dBm, -inf for no burst) and sound energy (sensor units). Every function takes a leading robot
axis, so the fusion node calls it for one robot and the batch engine for all of them.

Normalisation (3.2.1): a reading x beyond its threshold x_th becomes Nm = 1 - x_th / x in
linear units (for RF the powers in mW: Nm = 1 - 10^((x_th - x) / 10)), the fraction of the
received level above the threshold. It is 0 at the threshold, tends to 1 as the reading grows,
and is strictly increasing: the nearer the source, the higher Nm.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from swarm_fusion.fitness import (
    BIT,
    CALL,
    GAS,
    RF,
    FusionParams,
    cached_weights,
    code_string,
    entropies,
    event_code,
    fuse,
    fusion,
    normalise,
    poisson_entropy,
    range_bound,
    weights,
)
from swarm_fusion.ieee_arrays import power_by, power_into
from swarm_fusion.ieee_math import hypot

__all__ = [
    'BIT',
    'CALL',
    'GAS',
    'REASONS',
    'RF',
    'Election',
    'FusionMemory',
    'FusionParams',
    'beacon_problem',
    'blind_kernel',
    'code_string',
    'elect_from_pairs',
    'elect_neighbourhood_best',
    'entropies',
    'event_code',
    'fuse',
    'fusion',
    'hear',
    'hear_kernel',
    'hear_pairs',
    'initial_memory',
    'is_blind',
    'must_sense',
    'normalise',
    'poisson_entropy',
    'range_bound',
    'sense',
    'sense_kernel',
    'sense_settings',
    'update_personal_best',
    'warm_up',
    'weights',
]


# Algorithm 1 lines 15-19: a robot that senses something elects its personal best.
def update_personal_best(best_position: NDArray[np.float64], best_fusion: NDArray[np.float64],
                         position: NDArray[np.float64], fusion_now: NDArray[np.float64],
                         code: NDArray[np.uint8]
                         ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """New (personal best positions (N, 2), fusions (N,), improved (N,)).

    The best moves when the code is not 000 and the fusion beats the best strictly (a tie keeps
    the older best).
    """
    improved = (code != 0) & np.isfinite(fusion_now) & (fusion_now > best_fusion)
    return (np.where(improved[:, None], position, best_position),
            np.where(improved, fusion_now, best_fusion), improved)

@dataclass(frozen=True)
class Election:
    """The neighbourhood best after one election (Eq. 6), (N, ...) each."""

    position: NDArray[np.float64]  # (N, 2) (m)
    fusion: NDArray[np.float64]  # (N,)
    robot_id: NDArray[np.int64]  # (N,) -1 while nobody has sensed anything

# Eq. 6 and Algorithm 1 lines 22-24: elect the best over the neighbourhood's personal bests.
def elect_from_pairs(current: Election, receiver: NDArray[np.intp],
                     candidate_position: NDArray[np.float64],
                     candidate_fusion: NDArray[np.float64],
                     candidate_id: NDArray[np.int64]) -> Election:
    """Elect each robot's neighbourhood best from candidates given as a list (sparse form).

    Args:
        current: the neighbourhood bests so far (the historical best, section 2.2), (N, ...).
        receiver: (P,) which robot (row of ``current``) each candidate is for.
        candidate_position: (P, 2) personal bests heard this step, the robot's own included.
        candidate_fusion: (P,) their fusions; -inf (or NaN) marks an empty slot.
        candidate_id: (P,) the robot each candidate came from.

    A candidate replaces the current best only with a strictly higher fusion; among candidates
    of equal fusion the lowest robot id wins, then the earliest in the list. The result is
    deterministic, and costs O(P + N) (one compiled pass over the candidates).
    """
    if len(candidate_fusion) == 0:
        return current
    position, fusion_, robot_id = _elect_kernel(
        current.position, current.fusion, current.robot_id,
        np.ascontiguousarray(receiver, dtype=np.intp),
        np.ascontiguousarray(candidate_position, dtype=np.float64).reshape(-1, 2),
        np.ascontiguousarray(candidate_fusion, dtype=np.float64),
        np.ascontiguousarray(candidate_id, dtype=np.int64))
    return Election(position, fusion_, robot_id)

@njit(cache=True)
def _elect_kernel(position: NDArray[np.float64], fusion_: NDArray[np.float64],
                  robot_id: NDArray[np.int64], receiver: NDArray[np.intp],
                  candidate_position: NDArray[np.float64],
                  candidate_fusion: NDArray[np.float64], candidate_id: NDArray[np.int64]
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """:func:`elect_from_pairs` in one pass: per receiver the candidate of the highest fusion
    (a non-finite one counts as -inf), the lowest robot id among equals, then the earliest;
    it replaces the current best when finite and strictly higher. Comparisons only: exact."""
    n = len(fusion_)
    top = np.full(n, -np.inf)
    win = np.full(n, -1, dtype=np.intp)
    for k in range(len(candidate_fusion)):
        f = candidate_fusion[k] if math.isfinite(candidate_fusion[k]) else -np.inf
        r = receiver[k]
        w = win[r]
        if w < 0 or f > top[r] or (f == top[r] and candidate_id[k] < candidate_id[w]):
            top[r], win[r] = f, k
    position, fusion_, robot_id = position.copy(), fusion_.copy(), robot_id.copy()
    for r in range(n):
        w = win[r]
        if w >= 0 and math.isfinite(top[r]) and top[r] > fusion_[r]:
            position[r, 0] = candidate_position[w, 0]
            position[r, 1] = candidate_position[w, 1]
            fusion_[r] = top[r]
            robot_id[r] = candidate_id[w]
    return position, fusion_, robot_id

def elect_neighbourhood_best(current: Election, candidate_position: NDArray[np.float64],
                             candidate_fusion: NDArray[np.float64],
                             candidate_id: NDArray[np.int64]) -> Election:
    """:func:`elect_from_pairs` with the candidates as a table: (N, M, 2), (N, M), (N, M),
    row i holding robot i's M candidates."""
    n, m = candidate_fusion.shape
    return elect_from_pairs(current, np.repeat(np.arange(n), m),
                            candidate_position.reshape(n * m, 2), candidate_fusion.reshape(-1),
                            candidate_id.reshape(-1))

@dataclass(frozen=True)
class FusionMemory:
    """What each robot's fusion module remembers between steps, (N, ...) each.

    Attributes:
        code: (N,) event code of the latest reading.
        normalised: (N, 3) V of the latest reading.
        fusion: (N,) fusion of the latest reading.
        position: (N, 2) where the latest reading was taken (m).
        personal_best: (N, 2) p_i* (m); personal_best_fusion: (N,) I(p_i*).
        neighbourhood: the elected neighbourhood bests p_(i)* (Eq. 6).
        bound: (N,) the :func:`range_bound` of this step's reading, taken at ``position``
            (m); +inf when there is none (no fresh reading, or nothing it bounds).
        gas: (N,) this step's gas reading (kg/m^3), taken at ``position``; NaN when there is
            no fresh reading.
    """

    code: NDArray[np.uint8]
    normalised: NDArray[np.float64]
    fusion: NDArray[np.float64]
    position: NDArray[np.float64]
    personal_best: NDArray[np.float64]
    personal_best_fusion: NDArray[np.float64]
    neighbourhood: Election
    bound: NDArray[np.float64]
    gas: NDArray[np.float64]

def initial_memory(positions: NDArray[np.float64]) -> FusionMemory:
    """Algorithm 1 lines 4-10: code 000, fusion 0, ibPos = sbPos = the start position."""
    n = len(positions)
    pos = np.asarray(positions, dtype=np.float64)[:, :2].copy()
    return FusionMemory(
        code=np.zeros(n, dtype=np.uint8), normalised=np.zeros((n, 3)), fusion=np.zeros(n),
        position=pos.copy(), personal_best=pos.copy(), personal_best_fusion=np.zeros(n),
        neighbourhood=Election(pos.copy(), np.zeros(n), np.full(n, -1, dtype=np.int64)),
        bound=np.full(n, np.inf), gas=np.full(n, np.nan))

def sense(memory: FusionMemory, readings: NDArray[np.float64], positions: NDArray[np.float64],
          fresh: NDArray[np.bool_], p: FusionParams) -> tuple[FusionMemory, NDArray[np.bool_]]:
    """Algorithm 1 lines 12-20 for the robots with a ``fresh`` reading (N,).

    Returns the new memory and which robots broadcast a beacon (fresh and code != 000).
    """
    if not np.count_nonzero(fresh):  # nothing to fuse: only the bound and gas reading lapse
        n = len(fresh)
        return FusionMemory(memory.code, memory.normalised, memory.fusion, memory.position,
                            memory.personal_best, memory.personal_best_fusion,
                            memory.neighbourhood, np.full(n, np.inf), np.full(n, np.nan)), \
            np.zeros(n, dtype=bool)
    code, v, f, pos, pb, pbf, nbf, bound, gas, broadcast = sense_kernel(
        memory.code, memory.normalised, memory.fusion, memory.position, memory.personal_best,
        memory.personal_best_fusion, memory.neighbourhood.fusion,
        np.ascontiguousarray(readings, dtype=np.float64),
        np.ascontiguousarray(positions, dtype=np.float64),
        np.ascontiguousarray(fresh, dtype=np.bool_), *sense_settings(p))
    nb = memory.neighbourhood
    return FusionMemory(code, v, f, pos, pb, pbf, Election(nb.position, nbf, nb.robot_id),
                        bound, gas), broadcast

@njit(cache=True)
def must_sense(sensed: bool, sensed_before: bool) -> bool:
    """Whether a step needs :func:`sense`: a fresh reading came, or one came at the step before
    (its range bound and gas reading lapse now). Without either, sense() would only lapse a
    bound and a reading that lapsed already, and changes nothing: the engine's two loops and
    the fusion node skip it then."""
    return sensed or sensed_before


@functools.lru_cache(maxsize=64)
def sense_settings(p: FusionParams) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                             NDArray[np.bool_], bool, float, bool, float,
                                             float, float, float, float, float]:
    """The parameters of :func:`sense_kernel` after ``fresh``, from ``p``."""
    return (np.asarray(p.thresholds, dtype=np.float64), cached_weights(p),
            np.asarray(p.signals_used, dtype=np.bool_), all(p.signals_used), p.best_decay,
            p.broadcast_always, p.tag_power_d0, p.tag_loss_rate, p.rf_margin, p.call_energy,
            1.0 / p.call_decay, p.call_margin)

@njit(cache=True, error_model='numpy')
def sense_kernel(code_m: NDArray[np.uint8], v_m: NDArray[np.float64],
                  f_m: NDArray[np.float64], pos_m: NDArray[np.float64],
                  pb_m: NDArray[np.float64], pbf_m: NDArray[np.float64],
                  nbf_m: NDArray[np.float64], r: NDArray[np.float64],
                  positions: NDArray[np.float64], fresh: NDArray[np.bool_],
                  th: NDArray[np.float64], w: NDArray[np.float64], used: NDArray[np.bool_],
                  all_used: bool, best_decay: float, broadcast_always: bool,
                  tag_power_d0: float, tag_loss_rate: float, rf_margin: float,
                  call_energy: float, call_exponent: float, call_margin: float
                  ) -> tuple[NDArray[np.uint8], NDArray[np.float64], NDArray[np.float64],
                             NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                             NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                             NDArray[np.bool_]]:
    """:func:`sense` for every robot in one pass: :func:`normalise`, :func:`event_code`,
    :func:`fusion`, :func:`update_personal_best`, the decay and :func:`bound_of`, each
    expression as the numpy formulation evaluates it (IEEE division, the project's power for
    the two powers of ten: the same numbers)."""
    n = len(fresh)
    # The two powers of ten of every robot, in one loop: the RF ratio and the RF bound.
    rf_ratio, rf_bound = np.empty(n), np.empty(n)
    for i in range(n):
        rf_ratio[i] = (th[RF] - r[i, RF]) / 10.0
        rf_bound[i] = (tag_power_d0 - r[i, RF] + rf_margin) / (10.0 * tag_loss_rate)
    power_into(np.full(n, 10.0), rf_ratio, rf_ratio)
    power_into(np.full(n, 10.0), rf_bound, rf_bound)
    code, v, f = code_m.copy(), v_m.copy(), f_m.copy()
    pos, pb, pbf = pos_m.copy(), pb_m.copy(), np.empty(n)
    nbf, bound, gas = np.empty(n), np.full(n, np.inf), np.full(n, np.nan)
    broadcast = np.zeros(n, dtype=np.bool_)
    det, vi = np.empty(3, dtype=np.bool_), np.empty(3)
    for i in range(n):
        ratio = (th[GAS] / r[i, GAS], rf_ratio[i], th[CALL] / r[i, CALL])
        c = 0
        for j in range(3):
            det[j] = math.isfinite(r[i, j]) and r[i, j] > th[j]
            vi[j] = 1.0 - ratio[j] if det[j] else 0.0
        fi = vi[GAS] * w[GAS] + vi[RF] * w[RF] + vi[CALL] * w[CALL]
        for j in range(3):
            if not all_used:  # a baseline's fitness: unused signals are not sensed
                det[j] = vi[j] > 0
            if det[j] and (all_used or used[j]):
                c += (4, 2, 1)[j]
        decay = best_decay if fresh[i] else 1.0
        pbf[i] = pbf_m[i] * decay
        nbf[i] = nbf_m[i] * decay
        if not fresh[i]:
            continue
        code[i] = c
        v[i, 0], v[i, 1], v[i, 2] = vi[0], vi[1], vi[2]
        f[i] = fi
        pos[i, 0], pos[i, 1] = positions[i, 0], positions[i, 1]
        if c != 0 and math.isfinite(fi) and fi > pbf[i]:
            pb[i, 0], pb[i, 1], pbf[i] = pos[i, 0], pos[i, 1], fi
        broadcast[i] = c != 0 or broadcast_always
        excess = r[i, 2] - call_margin
        call = power_by(call_energy / excess, call_exponent)
        rf = rf_bound[i] if det[1] else math.inf
        call = call if det[2] and excess > 0 else math.inf
        bound[i] = math.nan if math.isnan(rf) or math.isnan(call) else min(rf, call)
        gas[i] = r[i, 0]
    return code, v, f, pos, pb, pbf, nbf, bound, gas, broadcast

def hear(memory: FusionMemory, robot_ids: NDArray[np.int64],
         beacon_best: NDArray[np.float64], beacon_fusion: NDArray[np.float64],
         beacon_id: NDArray[np.int64]) -> FusionMemory:
    """:func:`hear_pairs` with the beacons as a table: (N, M, 2), (N, M) with -inf for empty
    slots, (N, M), row i holding what robot i heard."""
    n, m = beacon_fusion.shape
    return hear_pairs(memory, robot_ids, np.repeat(np.arange(n), m),
                      beacon_best.reshape(n * m, 2), beacon_fusion.reshape(-1),
                      beacon_id.reshape(-1))

def hear_pairs(memory: FusionMemory, robot_ids: NDArray[np.int64], receiver: NDArray[np.intp],
               beacon_best: NDArray[np.float64], beacon_fusion: NDArray[np.float64],
               beacon_id: NDArray[np.int64]) -> FusionMemory:
    """Algorithm 1 lines 21-24: elect the neighbourhood best from beacons and the own best.

    Args:
        robot_ids: (N,) each robot's own id.
        receiver: (P,) the robot (row) that heard each beacon.
        beacon_best: (P, 2) the personal bests in the beacons.
        beacon_fusion: (P,) their fusions.
        beacon_id: (P,) their senders.
    """
    nb = memory.neighbourhood
    position, fusion_, robot_id = hear_kernel(
        memory.personal_best, memory.personal_best_fusion, nb.position, nb.fusion, nb.robot_id,
        np.ascontiguousarray(robot_ids, dtype=np.int64),
        np.ascontiguousarray(receiver, dtype=np.intp),
        np.ascontiguousarray(beacon_best, dtype=np.float64).reshape(-1, 2),
        np.ascontiguousarray(beacon_fusion, dtype=np.float64),
        np.ascontiguousarray(beacon_id, dtype=np.int64))
    m = memory
    return FusionMemory(m.code, m.normalised, m.fusion, m.position, m.personal_best,
                        m.personal_best_fusion, Election(position, fusion_, robot_id), m.bound,
                        m.gas)

@njit(cache=True)
def hear_kernel(personal_best: NDArray[np.float64], personal_best_fusion: NDArray[np.float64],
                 position: NDArray[np.float64], fusion_: NDArray[np.float64],
                 robot_id: NDArray[np.int64], robot_ids: NDArray[np.int64],
                 receiver: NDArray[np.intp], beacon_best: NDArray[np.float64],
                 beacon_fusion: NDArray[np.float64], beacon_id: NDArray[np.int64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """:func:`hear_pairs`: :func:`_elect_kernel` over every robot's own best (its fusion
    when above 0, else none) followed by the beacons, without building the list."""
    n, m = len(robot_ids), len(receiver)
    own = np.empty(n)
    for i in range(n):
        own[i] = personal_best_fusion[i] if personal_best_fusion[i] > 0 else -np.inf
    cand_pos = np.empty((n + m, 2))
    cand_pos[:n] = personal_best
    cand_pos[n:] = beacon_best
    cand_f = np.empty(n + m)
    cand_f[:n] = own
    cand_f[n:] = beacon_fusion
    cand_id = np.empty(n + m, dtype=np.int64)
    cand_id[:n] = robot_ids
    cand_id[n:] = beacon_id
    rows = np.empty(n + m, dtype=np.intp)
    rows[:n] = np.arange(n)
    rows[n:] = receiver
    return _elect_kernel(position, fusion_, robot_id, rows, cand_pos, cand_f, cand_id)

# 3.2.1: robots in the blind area (Area 1) search on their own, by a spiral.
def is_blind(personal_best_fusion: NDArray[np.float64], neighbourhood_best_id: NDArray[np.int64]
             ) -> NDArray[np.bool_]:
    """True for robots that have sensed nothing and heard no beacon yet (N,).

    A robot's personal best fusion is above 0 once it sensed anything (every Nm and weight is
    positive), and its neighbourhood best has a sender once it heard a beacon.
    """
    return blind_kernel(np.ascontiguousarray(personal_best_fusion, dtype=np.float64),
                         np.ascontiguousarray(neighbourhood_best_id, dtype=np.int64))

@njit(cache=True)
def blind_kernel(personal_best_fusion: NDArray[np.float64],
                  neighbourhood_best_id: NDArray[np.int64]) -> NDArray[np.bool_]:
    """:func:`is_blind` of contiguous arrays (compiled kernels call it)."""
    out = np.empty(len(personal_best_fusion), dtype=np.bool_)
    for i in range(len(out)):
        out[i] = personal_best_fusion[i] <= 0 and neighbourhood_best_id[i] < 0
    return out

REASONS = ('non-finite value', 'unknown frame', 'fusion out of range', 'unknown robot id',
           'position outside the map', 'position jump faster than v_max', 'own id')

def warm_up() -> None:
    """Load the fusion's compiled kernels (from numba's cache, or compile them): a node calls
    this before it announces itself, so that its first step does not pay for it (as
    :func:`swarm_pso_apf.motion.warm_up` does for the controller's)."""
    memory = initial_memory(np.zeros((1, 2)))
    memory, _ = sense(memory, np.ones((1, 3)), np.zeros((1, 2)), np.ones(1, dtype=bool),
                      FusionParams())
    memory = hear(memory, np.zeros(1, dtype=np.int64), np.zeros((1, 1, 2)), np.zeros((1, 1)),
                  np.ones((1, 1), dtype=np.int64))
    is_blind(memory.personal_best_fusion, memory.neighbourhood.robot_id)

def beacon_problem(robot_id: int, frame_id: str, x: float, y: float, fusion_value: float,
                   best_x: float, best_y: float, best_fusion: float, p: FusionParams,
                   expected_frame: str, own_id: int | None = None,
                   known_ids: frozenset[int] | None = None,
                   bounds: tuple[float, float, float, float] | None = None,
                   last: tuple[float, float, float] | None = None, time: float = 0.0,
                   max_speed: float | None = None) -> str | None:
    """Why a received beacon is implausible, or None when it may be used.

    Args:
        last: (x, y, time) of the sender's previous accepted beacon, for the speed check.
        max_speed: the largest speed a robot can have (m/s); None skips the check.
    """
    values = (x, y, fusion_value, best_x, best_y, best_fusion, time)
    if not all(math.isfinite(v) for v in values):
        return REASONS[0]
    if frame_id != expected_frame:
        return REASONS[1]
    top = p.max_fusion * (1.0 + 1e-9)
    if not (0.0 <= fusion_value <= top and 0.0 <= best_fusion <= top):
        return REASONS[2]
    if own_id is not None and robot_id == own_id:
        return REASONS[6]
    if robot_id < 0 or (known_ids is not None and robot_id not in known_ids):
        return REASONS[3]
    if bounds is not None:
        x0, y0, x1, y1 = bounds
        if not (x0 <= x <= x1 and y0 <= y <= y1 and x0 <= best_x <= x1 and y0 <= best_y <= y1):
            return REASONS[4]
    if last is not None and max_speed is not None:
        lx, ly, lt = last
        dt = time - lt
        slack = 0.5  # m: odometry drift and rounding between two beacons
        if dt >= 0 and hypot(x - lx, y - ly) > max_speed * dt + slack:
            return REASONS[5]
    return None
