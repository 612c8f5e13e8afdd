"""Frontier-based coordinated exploration of a known map (after Yamauchi's frontiers, with a
Burgard-style coordination), as a swarm-search plug-in strategy.

The map is known; what is not known is where the miner is. Each robot keeps its own record of
the cells of a 1 m grid that the swarm has *seen*: those within :data:`VIEW_RADIUS` of where a
robot was (itself every step; the others where their beacons put them). A *frontier* cell is an
unseen free cell next to a seen one. When a robot needs a goal (it has none, its goal got seen,
or it gave it up after :data:`GOAL_STEPS` steps) it runs one Dijkstra over the free cells from
where it stands and takes the frontier cell of least

    path length + COORDINATION x (how far each other robot it knows of is inside SPREAD of
    the cell, summed)

among those at least :data:`MIN_GOAL` away (all frontier cells when none is), so that robots
that hear each other spread over different frontiers. It then follows the shortest path,
giving the controller a point :data:`LOOKAHEAD` cells ahead of where it is along it.

``frontier-gas`` is the same with a gas-following mode: once a robot has a gas reading (its own
or one a beacon carried), the cost of a frontier cell also counts :data:`GAS_WEIGHT` x its
distance from the place of the highest reading it knows of, so the swarm explores outward from
the strongest smell first. No other signal is used: the run ends when a robot finds the miner.
A robot that has seen every cell it can reach without the miner found forgets what it saw and
sweeps again.

The robots drive on their odometry corrected against the map (the project's localiser: a plan
on the map is no use on a pose that drifted off it). Every robot's choice depends on its own
inputs and state only (its rows): the batch engine's
call for all robots and a controller node's for one give the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from swarm_pso_apf.strategy import Strategy, StrategyInputs, StrategyMap, StrategySetup

__all__ = ['CELL', 'Frontier', 'FrontierGas', 'FrontierGrid', 'grid_of']

#: Side of a frontier cell (m).
CELL = 1.0
#: A cell whose centre lies within this of a robot's position is seen (m): half the widest
#: roadway of the generated mines, so that a robot on a roadway's middle sees across it. (The
#: miner is found within its capture radius, 2 m in the shipped scenarios: a miner in a cell
#: seen from farther can be missed, and the swarm sweeps again once all is seen.)
VIEW_RADIUS = 2.5
#: A goal at least this far along the roadways when there is one (m).
MIN_GOAL = 1.0
#: Distance within which another robot makes a frontier cell less attractive (m) ...
SPREAD = 6.0
#: ... by this many metres of path per metre inside it.
COORDINATION = 2.0
#: The most control steps one goal may take before it is given up (and counted as seen).
GOAL_STEPS = 600
#: The expected position: this many cells ahead along the path.
LOOKAHEAD = 2
#: A robot farther than this from its path replans (m).
OFF_PATH = 3.0
#: frontier-gas: metres of path per metre of a frontier cell's distance from the strongest
#: reading known.
GAS_WEIGHT = 1.0


@dataclass(frozen=True)
class FrontierGrid:
    """The known map as a grid of :data:`CELL` cells: ``free`` (K,) for the flat cells
    (row-major, ``shape``), each one's ``centres`` (K, 2), its 4 neighbours (K, 4; -1 none),
    and the graph of the free cells (edges of length CELL) for Dijkstra."""

    origin: tuple[float, float]
    shape: tuple[int, int]
    free: NDArray[np.bool_]
    centres: NDArray[np.float64]
    neighbours: NDArray[np.int64]
    graph: Any = field(repr=False)

    def cell_of(self, x: float, y: float) -> int:
        """The flat index of the cell holding (x, y), or -1 outside the grid."""
        c = math.floor((x - self.origin[0]) / CELL)
        r = math.floor((y - self.origin[1]) / CELL)
        if 0 <= r < self.shape[0] and 0 <= c < self.shape[1]:
            return r * self.shape[1] + c
        return -1

    def nearest_free(self, x: float, y: float) -> int:
        """The free cell whose centre is nearest (x, y) (the lowest index on a tie)."""
        k = self.cell_of(x, y)
        if k >= 0 and self.free[k]:
            return k
        d = np.hypot(self.centres[:, 0] - x, self.centres[:, 1] - y)
        d[~self.free] = np.inf
        return int(np.argmin(d))

    def within(self, x: float, y: float, radius: float) -> NDArray[np.int64]:
        """The flat indices of the cells whose centres lie within ``radius`` of (x, y)."""
        rows, cols = self.shape
        c0 = math.floor((x - radius - self.origin[0]) / CELL)
        c1 = math.floor((x + radius - self.origin[0]) / CELL)
        r0 = math.floor((y - radius - self.origin[1]) / CELL)
        r1 = math.floor((y + radius - self.origin[1]) / CELL)
        c0, c1, r0, r1 = max(c0, 0), min(c1, cols - 1), max(r0, 0), min(r1, rows - 1)
        if c0 > c1 or r0 > r1:
            return np.zeros(0, dtype=np.int64)
        rr, cc = np.mgrid[r0:r1 + 1, c0:c1 + 1]
        k = (rr * cols + cc).ravel()
        near = np.hypot(self.centres[k, 0] - x, self.centres[k, 1] - y) <= radius
        return k[near]


_GRIDS: dict[tuple[Any, ...], FrontierGrid] = {}


def grid_of(m: StrategyMap) -> FrontierGrid:
    """The :class:`FrontierGrid` of a known map (made once per map in a process): a cell is
    free when every map cell it overlaps is free."""
    key = (m.free.shape, m.origin, m.resolution, m.free.tobytes())
    if key in _GRIDS:
        return _GRIDS[key]
    rows_f, cols_f = m.free.shape
    res = m.resolution
    rows, cols = math.ceil(rows_f * res / CELL - 1e-9), math.ceil(cols_f * res / CELL - 1e-9)
    # Occupied map cells counted in a summed-area table: a block's count in four look-ups.
    sat = np.zeros((rows_f + 1, cols_f + 1), dtype=np.int64)
    sat[1:, 1:] = np.cumsum(np.cumsum(~m.free, axis=0), axis=1)

    def span(n_cells: int, n_fine: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        j = np.arange(n_cells)
        lo = np.floor(j * CELL / res + 1e-9).astype(np.int64)
        hi = np.ceil((j + 1) * CELL / res - 1e-9).astype(np.int64)
        return np.clip(lo, 0, n_fine), np.clip(hi, 0, n_fine)

    r_lo, r_hi = span(rows, rows_f)
    c_lo, c_hi = span(cols, cols_f)
    occupied = (sat[r_hi][:, c_hi] - sat[r_lo][:, c_hi] - sat[r_hi][:, c_lo]
                + sat[r_lo][:, c_lo])
    inside = (r_hi > r_lo)[:, None] & (c_hi > c_lo)[None, :]
    free = ((occupied == 0) & inside).ravel()
    rr, cc = np.mgrid[0:rows, 0:cols]
    centres = np.column_stack([m.origin[0] + (cc.ravel() + 0.5) * CELL,
                               m.origin[1] + (rr.ravel() + 0.5) * CELL])
    k = np.arange(rows * cols)
    r, c = k // cols, k % cols
    neighbours = np.full((rows * cols, 4), -1, dtype=np.int64)
    neighbours[:, 0] = np.where(c + 1 < cols, k + 1, -1)
    neighbours[:, 1] = np.where(c > 0, k - 1, -1)
    neighbours[:, 2] = np.where(r + 1 < rows, k + cols, -1)
    neighbours[:, 3] = np.where(r > 0, k - cols, -1)
    src, dst = [], []
    for j in range(4):
        ok = free & (neighbours[:, j] >= 0)
        ok[ok] &= free[neighbours[ok, j]]
        src.append(k[ok])
        dst.append(neighbours[ok, j])
    s, d = np.concatenate(src), np.concatenate(dst)
    graph = csr_matrix((np.full(len(s), CELL), (s, d)), shape=(rows * cols, rows * cols))
    grid = FrontierGrid((float(m.origin[0]), float(m.origin[1])), (rows, cols), free, centres,
                        neighbours, graph)
    _GRIDS[key] = grid
    return grid


@dataclass
class FrontierState:
    """Each robot's own record (one row, or list entry, per robot)."""

    grid: FrontierGrid
    ids: NDArray[np.int64]
    seen: NDArray[np.bool_]  # (N, K)
    others: NDArray[np.float64]  # (N, swarm_size, 2): where each robot last heard the others
    goal: NDArray[np.int64]  # (N,) flat cell, -1: none
    since: NDArray[np.int64]  # (N,) steps on the goal
    paths: list[NDArray[np.int64]]  # each robot's path to its goal (flat cells)
    along: NDArray[np.int64]  # (N,) where each robot is along its path
    gas: NDArray[np.float64]  # (N,) the highest gas reading each robot knows of (-inf none)
    gas_at: NDArray[np.float64]  # (N, 2) where it was taken
    goals_chosen: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))


class Frontier(Strategy):
    """Frontier-based coordinated exploration of the known map."""

    description: ClassVar[str] = ('frontier-based coordinated exploration of the known map '
                                  '(no signals beyond found)')
    needs_map: ClassVar[bool] = True
    fusion: ClassVar[dict[str, Any]] = {'broadcast_always': True}
    localise: ClassVar[bool] = True  # plans on the map: drives on a pose corrected against it
    follows_gas: ClassVar[bool] = False

    def start(self, setup: StrategySetup) -> FrontierState:
        if setup.map is None:
            msg = 'frontier needs the known map'
            raise ValueError(msg)
        grid = grid_of(setup.map)
        n, k = len(setup.ids), len(grid.free)
        return FrontierState(
            grid=grid, ids=setup.ids.copy(), seen=np.zeros((n, k), dtype=bool),
            others=np.full((n, setup.swarm_size, 2), np.nan), goal=np.full(n, -1, np.int64),
            since=np.zeros(n, np.int64), paths=[np.zeros(0, np.int64) for _ in range(n)],
            along=np.zeros(n, np.int64), gas=np.full(n, -np.inf), gas_at=np.zeros((n, 2)),
            goals_chosen=np.zeros(n, np.int64))

    def step(self, state: FrontierState, inputs: StrategyInputs) -> NDArray[np.float64]:
        out = np.empty((len(inputs.pose), 2))
        for i in range(len(inputs.pose)):
            out[i] = self._one(state, inputs, i)
        return out

    def _one(self, st: FrontierState, inp: StrategyInputs, i: int) -> NDArray[np.float64]:
        """Robot i's expected position: its own rows of the state and inputs only."""
        self.observe(st, inp, i)
        return self.explore(st, inp, i)

    def observe(self, st: FrontierState, inp: StrategyInputs, i: int) -> None:
        """What robot i learns this step: where the robots it heard are, the cells they and
        it see, and (frontier-gas) the strongest gas reading known."""
        grid = st.grid
        x, y = float(inp.pose[i, 0]), float(inp.pose[i, 1])
        mine = np.flatnonzero(inp.heard_by == i)
        for b in mine:
            sender = int(inp.heard_id[b])
            px, py = inp.heard_position[b]
            if 0 <= sender < st.others.shape[1] and math.isfinite(px) and math.isfinite(py):
                st.others[i, sender] = (px, py)
                st.seen[i, grid.within(float(px), float(py), VIEW_RADIUS)] = True
        st.seen[i, grid.within(x, y, VIEW_RADIUS)] = True
        if self.follows_gas:
            self._smell(st, inp, i, mine)

    def explore(self, st: FrontierState, inp: StrategyInputs, i: int) -> NDArray[np.float64]:
        """Robot i's next point towards its frontier goal (a new goal when it needs one)."""
        grid = st.grid
        x, y = float(inp.pose[i, 0]), float(inp.pose[i, 1])
        goal = int(st.goal[i])
        if goal < 0 or st.seen[i, goal] or st.since[i] >= GOAL_STEPS or \
                self._off_path(st, i, x, y):
            if goal >= 0 and st.since[i] >= GOAL_STEPS:
                st.seen[i, goal] = True  # given up: counted as seen
            self._choose(st, i, x, y)
        st.since[i] += 1
        path = st.paths[i]
        if len(path) == 0:  # nothing left to explore: stay
            return np.array([x, y])
        # Where it is along the path: the nearest of the next few cells (never back).
        a = int(st.along[i])
        ahead = path[a:a + 2 * LOOKAHEAD + 2]
        d = np.hypot(grid.centres[ahead, 0] - x, grid.centres[ahead, 1] - y)
        st.along[i] = a = a + int(np.argmin(d))
        return grid.centres[path[min(a + LOOKAHEAD, len(path) - 1)]].copy()

    def _off_path(self, st: FrontierState, i: int, x: float, y: float) -> bool:
        path = st.paths[i]
        if len(path) == 0:
            return False
        c = st.grid.centres[path[min(int(st.along[i]), len(path) - 1)]]
        return bool(math.hypot(c[0] - x, c[1] - y) > OFF_PATH)

    def _smell(self, st: FrontierState, inp: StrategyInputs, i: int,
               mine: NDArray[np.int64]) -> None:
        """Keep the highest gas reading robot i knows of, and where it was taken."""
        readings = [(float(inp.gas[i]), inp.position[i])]
        readings += [(float(inp.heard_gas[b]), inp.heard_position[b]) for b in mine]
        for value, at in readings:
            if math.isfinite(value) and value > st.gas[i] and np.isfinite(at).all():
                st.gas[i], st.gas_at[i] = value, at

    def _cost(self, st: FrontierState, i: int, cand: NDArray[np.int64],
              dist: NDArray[np.float64]) -> NDArray[np.float64]:
        """The cost of robot i's candidate goals ``cand``: path length, crowding by the
        others it knows of, and (frontier-gas) the distance from the strongest reading."""
        c = st.grid.centres[cand]
        cost = dist[cand].copy()
        for j in range(st.others.shape[1]):
            if j == st.ids[i] or not np.isfinite(st.others[i, j, 0]):
                continue
            ox, oy = st.others[i, j]
            cost += COORDINATION * np.maximum(0.0, SPREAD - np.hypot(c[:, 0] - ox, c[:, 1] - oy))
        if self.follows_gas and math.isfinite(st.gas[i]):
            gx, gy = st.gas_at[i]
            cost += GAS_WEIGHT * np.hypot(c[:, 0] - gx, c[:, 1] - gy)
        return cost

    def _choose(self, st: FrontierState, i: int, x: float, y: float) -> None:
        """A new goal and the shortest path to it for robot i (none when nothing is left)."""
        grid = st.grid
        start = grid.nearest_free(x, y)
        dist, pred = dijkstra(grid.graph, indices=start, return_predecessors=True)
        seen = st.seen[i]
        unseen = grid.free & ~seen & np.isfinite(dist)
        nb = grid.neighbours
        touching = ((nb >= 0) & seen[np.maximum(nb, 0)]).any(axis=1)
        cand = np.flatnonzero(unseen & touching)
        if len(cand) == 0:
            cand = np.flatnonzero(unseen)  # seen parts apart from the rest: any unseen cell
        if len(cand) == 0:  # all seen and the miner not found: sweep again from here
            seen[:] = False
            seen[grid.within(x, y, VIEW_RADIUS)] = True
            cand = np.flatnonzero(grid.free & ~seen & np.isfinite(dist))
        if len(cand) == 0:  # nowhere to go
            st.goal[i], st.paths[i], st.along[i], st.since[i] = -1, np.zeros(0, np.int64), 0, 0
            return
        far = cand[dist[cand] >= MIN_GOAL]
        if len(far):
            cand = far
        goal = int(cand[int(np.argmin(self._cost(st, i, cand, dist)))])
        path = [goal]
        while path[-1] != start:
            path.append(int(pred[path[-1]]))
        st.goal[i], st.paths[i] = goal, np.array(path[::-1], dtype=np.int64)
        st.along[i], st.since[i] = 0, 0
        st.goals_chosen[i] += 1


class FrontierGas(Frontier):
    """Frontier exploration drawn to the strongest gas reading known."""

    description: ClassVar[str] = ('frontier exploration drawn to the strongest gas reading '
                                  'known (gas-following mode)')
    follows_gas: ClassVar[bool] = True
