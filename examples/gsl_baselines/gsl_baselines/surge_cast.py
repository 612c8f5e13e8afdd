"""Surge-cast, the classic of odour-source search (after the moth's flight: Kennedy and Marsh
1974; on robots Ishida et al. 1994, Li, Farrell and Carde 2001), as a swarm-search plug-in.

Each robot, on its own readings:

* **surge**: while it detects (its gas sensor's reading above the belief's threshold) and for
  :data:`SURGE_TIME` after the last detection, it heads upwind, a point :data:`SURGE_STEP`
  ahead against the air its anemometer measures (turned into the map frame). Without an
  anemometer (the steady signals have none) upwind is, in the open-space plume, against the
  wind the belief says blows (``wind_direction``); along ventilated roadways there is then no
  upwind to surge along (the readings' own differences over a robot's length are the
  sensor's noise), and the robot goes on exploring as ``frontier-gas``, which is then what
  surge-cast is. A surge that makes no way (:data:`STUCK` in :data:`STUCK_TIME`: a wall
  ahead) turns into a cast;
* **cast**: when the plume is lost it sweeps crosswind of the last upwind direction, legs of
  growing half-width (:data:`CAST_WIDTH` x :data:`CAST_GROWTH` per leg, alternating sides,
  each leg ended on reaching its end, a wall or :data:`LEG_TIME`); a detection surges again;
  after :data:`CAST_LEGS` legs it gives up;
* **explore**: before its first detection, and after giving up, it explores the known map as
  ``frontier-gas`` does (examples/frontier_strategy): frontier cells coordinated with the
  robots it hears, drawn to the strongest gas reading known (its own or a beacon's).

The swarm's robots are kept apart by the controller's potential field (Eq. 19); they share only
what the beacons carry (positions, gas readings). Every robot's goal depends on its own rows:
the batch engine's run is the graph's, byte for byte.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from frontier_strategy.frontier import FrontierGas, FrontierGrid, FrontierState
from numpy.typing import NDArray
from swarm_pso_apf.strategy import StrategyInputs, StrategySetup

__all__ = ['CAST', 'CAST_GROWTH', 'CAST_LEGS', 'CAST_WIDTH', 'EXPLORE', 'LEG_TIME', 'SURGE',
           'SURGE_STEP', 'SURGE_TIME', 'SurgeCast', 'SurgeCastState']

#: The modes of a robot.
EXPLORE, SURGE, CAST = 0, 1, 2
#: Surge: the expected position this far upwind of the robot (m) ...
SURGE_STEP = 2.0
#: ... for this long after the last detection (s).
SURGE_TIME = 3.0
#: Cast: the first leg's half-width crosswind (m), each next leg's this many times wider ...
CAST_WIDTH = 1.0
CAST_GROWTH = 1.5
#: ... at most this many legs, each at most this long (s).
CAST_LEGS = 8
LEG_TIME = 15.0
#: A leg's end within this of the robot is reached (m).
REACHED = 0.5
#: A cast leg's end is kept this far inside the free cells (m, marched in quarter metres).
CLEARANCE_STEP = 0.25
#: A surge that moved less than this (m) in this long (s) is blocked: it casts.
STUCK = 1.0
STUCK_TIME = 5.0


@dataclass
class SurgeCastState:
    """Each robot's mode and memory (rows), and the frontier exploration's own state."""

    explore: FrontierState
    dt: float
    threshold: float  # the belief's gas detection threshold (kg/m^3)
    stall: float  # the anemometer's stall speed (m/s): slower air gives no direction
    mode: NDArray[np.int64]  # (N,)
    upwind: NDArray[np.float64]  # (N, 2) unit vector, the last known upwind direction
    last_hit: NDArray[np.float64]  # (N,) time of the last detection (s; -inf none)
    origin: NDArray[np.float64]  # (N, 2) where the cast began
    leg: NDArray[np.int64]  # (N,) the cast's current leg (0, 1, ...)
    leg_start: NDArray[np.float64]  # (N,) when it began (s)
    target: NDArray[np.float64]  # (N, 2) the leg's end
    prior: NDArray[np.float64] | None  # the believed open-space upwind (2,), None: roadways
    check_at: NDArray[np.float64]  # (N, 2) where a surge last made way ...
    check_time: NDArray[np.float64]  # (N,) ... and when (s)


class SurgeCast(FrontierGas):
    """Surge upwind on a detection, cast crosswind when the plume is lost, explore before."""

    description: ClassVar[str] = ('surge-cast: upwind surges on a detection, crosswind casts '
                                  'when lost, frontier-gas exploration before (a baseline)')

    def start(self, setup: StrategySetup) -> SurgeCastState:
        explore = super().start(setup)
        n = len(setup.ids)
        gas = setup.belief.get('gas', {})
        anemometer = setup.belief.get('anemometer', {})
        return SurgeCastState(
            explore=explore, dt=setup.dt, threshold=float(gas.get('threshold', 0.0)),
            stall=float(anemometer.get('stall_speed', 0.0)),
            mode=np.full(n, EXPLORE, np.int64), upwind=np.tile([1.0, 0.0], (n, 1)),
            last_hit=np.full(n, -math.inf), origin=np.zeros((n, 2)), leg=np.zeros(n, np.int64),
            leg_start=np.zeros(n), target=np.zeros((n, 2)), prior=_believed_upwind(setup.belief),
            check_at=setup.pose[:, :2].copy(), check_time=np.zeros(n))

    def step(self, state: SurgeCastState, inputs: StrategyInputs) -> NDArray[np.float64]:
        out = np.empty((len(inputs.pose), 2))
        for i in range(len(inputs.pose)):
            self.observe(state.explore, inputs, i)
            out[i] = self._goal(state, inputs, i)
        return out

    def _goal(self, st: SurgeCastState, inp: StrategyInputs, i: int) -> NDArray[np.float64]:
        """Robot i's expected position this step, its mode moved on by its readings."""
        now = inp.step * st.dt
        here = inp.pose[i, :2]
        if self._sense(st, inp, i):  # a detection: surge (again)
            if st.mode[i] != SURGE:
                st.check_at[i], st.check_time[i] = here, now
            st.last_hit[i], st.mode[i] = now, SURGE
        if st.mode[i] == SURGE and now - st.check_time[i] >= STUCK_TIME:
            d = here - st.check_at[i]
            blocked = math.hypot(d[0], d[1]) < STUCK
            st.check_at[i], st.check_time[i] = here, now
        else:
            blocked = False
        if st.mode[i] == SURGE and (now - st.last_hit[i] > SURGE_TIME or blocked):
            st.mode[i], st.origin[i], st.leg[i] = CAST, here, 0
            self._new_leg(st, i, now)
        if st.mode[i] == CAST:
            t = st.target[i]
            if math.hypot(t[0] - here[0], t[1] - here[1]) < REACHED or \
                    now - st.leg_start[i] > LEG_TIME:
                st.leg[i] += 1
                if st.leg[i] >= CAST_LEGS:  # given up: explore from here
                    st.mode[i], st.explore.goal[i] = EXPLORE, -1
                else:
                    self._new_leg(st, i, now)
        if st.mode[i] == SURGE:
            return here + SURGE_STEP * st.upwind[i]
        if st.mode[i] == CAST:
            return st.target[i].copy()
        return self.explore(st.explore, inp, i)

    def _sense(self, st: SurgeCastState, inp: StrategyInputs, i: int) -> bool:
        """Whether robot i detects this step with an upwind to surge along: the upwind
        direction is updated from its anemometer (air slower than its stall speed gives
        none), or without one from the belief's open-space wind."""
        gas = float(inp.gas[i])
        if not math.isfinite(gas):
            return False  # no reading this step
        wind = inp.wind[i]
        if np.isfinite(wind).all() and math.hypot(wind[0], wind[1]) > max(st.stall, 1e-9):
            st.upwind[i] = -wind / math.hypot(wind[0], wind[1])
        elif st.prior is not None:
            st.upwind[i] = st.prior
        elif not np.isfinite(wind).all():
            return False  # no anemometer along the roadways: no upwind known
        return gas > st.threshold

    def _new_leg(self, st: SurgeCastState, i: int, now: float) -> None:
        """The next cast leg's end: crosswind of the last upwind direction, alternately left
        and right of where the cast began, each leg wider; kept inside the free cells."""
        k = int(st.leg[i])
        side = 1.0 if k % 2 == 0 else -1.0
        u = st.upwind[i]
        cross = side * np.array([-u[1], u[0]])
        width = CAST_WIDTH * CAST_GROWTH ** k
        st.target[i] = _free_towards(st.explore.grid, st.origin[i], cross, width)
        st.leg_start[i] = now


def _believed_upwind(belief: dict[str, object]) -> NDArray[np.float64] | None:
    """Against the wind the belief says blows in the open (the Gaussian plume's
    ``wind_direction``), or None when the gas follows the roadways' ventilation."""
    gas = belief.get('gas', {})
    model = gas.get('model') if isinstance(gas, dict) else None
    ventilation = belief.get('ventilation', {})
    intakes = ventilation.get('intakes') if isinstance(ventilation, dict) else None
    if model == 'plume' or (model is None and not intakes):
        heading = float(belief.get('wind_direction', 0.0))  # type: ignore[arg-type]
        return -np.array([math.cos(heading), math.sin(heading)])
    return None


def _free_towards(grid: FrontierGrid, start: NDArray[np.float64],
                  direction: NDArray[np.float64], length: float) -> NDArray[np.float64]:
    """The farthest point up to ``length`` from ``start`` along ``direction`` (a unit vector)
    whose way there stays on free cells of ``grid`` (``start`` itself when the first step is
    not free)."""
    best = np.array(start, dtype=np.float64)
    for j in range(1, int(length / CLEARANCE_STEP) + 1):
        p = start + j * CLEARANCE_STEP * direction
        k = grid.cell_of(float(p[0]), float(p[1]))
        if k < 0 or not grid.free[k]:
            break
        best = p
    return best

