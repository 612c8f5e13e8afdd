"""Signals that follow the roadways: the ventilation's airflow, the gas it carries, and the
distance a call travels along the roadway network. Pure numpy and scipy, on the occupancy grid.

* **Ventilation** (potential flow): the air pressure potential phi solves Laplace's equation on
  the free cells (4-neighbour finite volumes), phi = 1 at the intakes and 0 at the returns, no
  flux into walls. The air crossing the face between two free cells is proportional to the
  difference of phi across it, so the discrete flow is divergence-free in every cell that is
  neither an intake nor a return (to the solver's precision), and solid cells carry none. The
  field is scaled so that the mean speed over the ventilated free cells is ``air_speed``.
* **Gas transport**: the steady advection-diffusion equation div(u c) - D lap(c) = S on the same
  cells (depth-averaged over the roadway height), the miner's cell the source of Q kg/s. Face
  fluxes by the Scharfetter-Gummel (exponential fitting) scheme: exact at the cell centres for a
  1-D duct, upwind at high cell Peclet numbers, and an M-matrix, so that c >= 0. Intakes bring
  fresh air (c = 0); at a return the air leaves with the gas it carries; walls take no flux.
* **Roadway distance**: the shortest path through free cells from the miner (Dijkstra on the
  16-neighbour grid of cell centres; a move is allowed when its segment crosses free cells
  only). A path through cell centres in 16 directions is up to about 5 % longer than the true
  shortest path (it cannot hug a corner closer than half a cell).

Grid convention as :class:`swarm_sim.world.maps.OccupancyMap`: ``[row, col]``, row 0 at the
lowest y, cell centre ``(ox + (col + 0.5) res, oy + (row + 0.5) res)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage, sparse
from scipy.sparse import csgraph
from swarm_fusion import ieee_arrays
from swarm_fusion.ieee_math import hypot

from swarm_sim.errors import SimError
from swarm_sim.world.linear_solve import solve
from swarm_sim.world.maps import OccupancyMap

__all__ = ['EDGES', 'Flow', 'cells_of', 'gas_and_age', 'gas_transport', 'roadway_distance',
           'ventilation']

EDGES = ('west', 'east', 'south', 'north')

Opening = str | tuple[float, float]


@dataclass(frozen=True)
class Flow:
    """A steady airflow on the grid.

    Attributes:
        phi: (H, W) the potential (1 at the intakes, 0 at the returns, NaN where no air is).
        u_east: (H, W - 1) face velocity from cell (r, c) to (r, c + 1) (m/s).
        u_north: (H - 1, W) face velocity from cell (r, c) to (r + 1, c) (m/s).
        intake, outlet: (H, W) the intake and return cells.
        ventilated: (H, W) free cells the flow reaches (a component with an intake and a
            return).
        flow_rate: air entering at the intakes (m^3/s), = leaving at the returns.
        height: roadway height, the depth of the 2-D cells (m).
        resolution: the cell size (m).
    """

    phi: NDArray[np.float64]
    u_east: NDArray[np.float64]
    u_north: NDArray[np.float64]
    intake: NDArray[np.bool_]
    outlet: NDArray[np.bool_]
    ventilated: NDArray[np.bool_]
    flow_rate: float
    height: float
    resolution: float

    def cell_velocity(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(vx, vy) (H, W) at the cell centres: the mean of the two faces on each axis (walls
        and the map's edge count as faces with no flow)."""
        h, w = self.phi.shape
        east = np.zeros((h, w + 1))
        east[:, 1:-1] = self.u_east
        north = np.zeros((h + 1, w))
        north[1:-1, :] = self.u_north
        return 0.5 * (east[:, :-1] + east[:, 1:]), 0.5 * (north[:-1, :] + north[1:, :])

    def net_outflow(self) -> NDArray[np.float64]:
        """(H, W) air leaving each cell through its faces (m^3/s): 0 in every cell but the
        intakes (> 0) and the returns (< 0) for a divergence-free flow."""
        area = self.face_area
        out = np.zeros(self.phi.shape)
        out[:, :-1] += self.u_east * area
        out[:, 1:] -= self.u_east * area
        out[:-1, :] += self.u_north * area
        out[1:, :] -= self.u_north * area
        return out

    @property
    def face_area(self) -> float:
        """Area of one cell face (m^2): cell size times the roadway height."""
        return float(self.resolution * self.height)


def cells_of(grid: OccupancyMap, openings: tuple[Opening, ...], where: str) -> NDArray[np.bool_]:
    """(H, W) the free cells of intakes or returns: a map edge ('west', 'east', 'south',
    'north': its free border cells) or a point [x, y] (the free cell it lies in)."""
    free = ~grid.occupied
    out = np.zeros(grid.shape, dtype=bool)
    for k, o in enumerate(openings):
        if isinstance(o, str):
            if o not in EDGES:
                msg = f'{where}[{k}]: {o!r} is not a map edge ({", ".join(EDGES)}) or a point'
                raise SimError(msg)
            edge = np.zeros(grid.shape, dtype=bool)
            if o in ('west', 'east'):
                edge[:, 0 if o == 'west' else -1] = True
            else:
                edge[0 if o == 'south' else -1, :] = True
            cells = edge & free
            if not cells.any():
                msg = f'{where}[{k}]: the {o} edge of the map has no free cell'
                raise SimError(msg)
        else:
            x, y = o
            col = math.floor((x - grid.origin[0]) / grid.resolution)
            row = math.floor((y - grid.origin[1]) / grid.resolution)
            if not (0 <= row < grid.shape[0] and 0 <= col < grid.shape[1]) or not free[row, col]:
                msg = f'{where}[{k}]: {list(o)} is not in a free cell of the map'
                raise SimError(msg)
            cells = np.zeros(grid.shape, dtype=bool)
            cells[row, col] = True
        out |= cells
    return out


def _faces(free: NDArray[np.bool_]) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Open faces: (H, W - 1) east faces and (H - 1, W) north faces between free cells."""
    return free[:, :-1] & free[:, 1:], free[:-1, :] & free[1:, :]


def ventilation(grid: OccupancyMap, intakes: tuple[Opening, ...], returns: tuple[Opening, ...],
                air_speed: float, height: float, where: str = 'signals.ventilation') -> Flow:
    """The potential flow from ``intakes`` to ``returns``, scaled to ``air_speed`` (m/s)."""
    free = ~grid.occupied
    inlet = cells_of(grid, intakes, f'{where}.intakes')
    outlet = cells_of(grid, returns, f'{where}.returns')
    if (inlet & outlet).any():
        msg = f'{where}: a cell is both an intake and a return'
        raise SimError(msg)
    labels, _ = ndimage.label(free)  # 4-connected components of the free space
    both = np.intersect1d(np.unique(labels[inlet]), np.unique(labels[outlet]))
    ventilated = np.isin(labels, both[both > 0])
    if not ventilated.any():
        msg = (f'{where}: no intake is connected to a return through free cells: the air '
               'reaches no free cell')
        raise SimError(msg)
    inlet &= ventilated
    outlet &= ventilated
    h, w = grid.shape
    index = np.full((h, w), -1, dtype=np.int64)
    unknown = ventilated & ~inlet & ~outlet
    index[unknown] = np.arange(int(unknown.sum()))
    fixed = np.where(inlet, 1.0, 0.0)
    east, north = _faces(ventilated)
    rows, cols, vals = [], [], []
    rhs = np.zeros(int(unknown.sum()))
    # Each open face adds (phi_a - phi_b) to a's balance and (phi_b - phi_a) to b's.
    for (ra, ca), (rb, cb) in _face_pairs(east, north):
        ia, ib = index[ra, ca], index[rb, cb]
        for i, j, rj, cj in ((ia, ib, rb, cb), (ib, ia, ra, ca)):
            keep = i >= 0
            rows.append(i[keep])
            cols.append(i[keep])
            vals.append(np.ones(int(keep.sum())))
            inner = keep & (j >= 0)
            rows.append(i[inner])
            cols.append(j[inner])
            vals.append(-np.ones(int(inner.sum())))
            edge = keep & (j < 0)
            np.add.at(rhs, i[edge], fixed[rj[edge], cj[edge]])
    n = len(rhs)
    phi = np.full((h, w), np.nan)
    phi[inlet], phi[outlet] = 1.0, 0.0
    if n:
        a = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                      np.concatenate(cols))), shape=(n, n))
        phi[unknown] = solve(a, rhs)
    p = np.where(ventilated, phi, 0.0)
    u_east = np.where(east, p[:, :-1] - p[:, 1:], 0.0)
    u_north = np.where(north, p[:-1, :] - p[1:, :], 0.0)
    flow = Flow(phi, u_east, u_north, inlet, outlet, ventilated, 0.0, height, grid.resolution)
    vx, vy = flow.cell_velocity()
    speed = ieee_arrays.hypot(vx, vy)[ventilated & ~inlet & ~outlet]
    scale = air_speed / float(speed.mean()) if speed.size and speed.mean() > 0 else 0.0
    flow = Flow(phi, u_east * scale, u_north * scale, inlet, outlet, ventilated, 0.0, height,
                grid.resolution)
    rate = float(np.sum(flow.net_outflow()[inlet]))
    return Flow(phi, flow.u_east, flow.u_north, inlet, outlet, ventilated, rate, height,
                grid.resolution)


def _face_pairs(east: NDArray[np.bool_], north: NDArray[np.bool_]
                ) -> list[tuple[tuple[NDArray[np.intp], NDArray[np.intp]],
                                tuple[NDArray[np.intp], NDArray[np.intp]]]]:
    """The cells on both sides of every open face: [((rows a, cols a), (rows b, cols b))] for
    the east faces (b east of a) and the north faces (b north of a)."""
    er, ec = np.nonzero(east)
    nr, nc = np.nonzero(north)
    return [((er, ec), (er, ec + 1)), ((nr, nc), (nr + 1, nc))]


def _bernoulli(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """B(x) = x / (e^x - 1), with B(0) = 1 (the Scharfetter-Gummel weight)."""
    small = np.abs(x) < 1e-8
    with np.errstate(over='ignore', invalid='ignore', divide='ignore'):
        b = np.where(small, 1.0 - 0.5 * x, x / ieee_arrays.expm1(np.where(small, 1.0, x)))
    return np.asarray(np.where(np.isfinite(b), b, 0.0))


def gas_transport(grid: OccupancyMap, flow: Flow, source: tuple[float, float], rate: float,
                  diffusivity: float) -> NDArray[np.float64]:
    """(H, W) steady concentration (kg/m^3) of ``rate`` kg/s released at ``source`` (m).

    Zero outside the ventilated cells and at the intakes. Raises SimError when the source is
    not in a ventilated cell (no air reaches it, so no steady state exists).
    """
    return gas_and_age(grid, flow, source, rate, diffusivity, age=False)[0]


def gas_and_age(grid: OccupancyMap, flow: Flow, source: tuple[float, float], rate: float,
                diffusivity: float, age: bool = True
                ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """:func:`gas_transport`'s concentration and, with ``age``, the mean age of the gas in each
    cell (s, 0 where there is none): the age-weighted concentration A = a c solves the same
    transport with each cell's gas as its source, M A = c V (the mean age of a steady
    release, as ventilation engineers compute the age of the air), a = A / c."""
    res = grid.resolution
    col = math.floor((source[0] - grid.origin[0]) / res)
    row = math.floor((source[1] - grid.origin[1]) / res)
    if not (0 <= row < grid.shape[0] and 0 <= col < grid.shape[1]) \
            or not flow.ventilated[row, col]:
        msg = (f'target.position: {list(source)} is in a cell no air reaches (no ventilated '
               'roadway connects it to an intake and a return)')
        raise SimError(msg)
    if flow.intake[row, col]:
        msg = f'target.position: {list(source)} is in an intake cell (fresh air, c = 0)'
        raise SimError(msg)
    a, cells, index = _transport_matrix(grid, flow, diffusivity)
    rhs = np.zeros(a.shape[0])
    rhs[index[row, col]] = rate
    conc = np.zeros(grid.shape)
    conc[cells] = np.maximum(solve(a, rhs), 0.0)
    if not age:
        return conc, None
    weighted = np.zeros(grid.shape)
    weighted[cells] = np.maximum(solve(a, conc[cells] * (res * res * flow.height)), 0.0)
    with np.errstate(divide='ignore', invalid='ignore'):
        mean_age = np.where(conc > 0, weighted / np.where(conc > 0, conc, 1.0), 0.0)
    return conc, mean_age


def _transport_matrix(grid: OccupancyMap, flow: Flow, diffusivity: float
                      ) -> tuple[sparse.csr_matrix, NDArray[np.bool_], NDArray[np.int64]]:
    """The steady advection-diffusion's matrix M (m^3/s) over the ventilated cells that are
    no intake (``cells``, numbered by ``index``): M c = the sources (kg/s)."""
    res = grid.resolution
    h, w = grid.shape
    cells = flow.ventilated & ~flow.intake
    index = np.full((h, w), -1, dtype=np.int64)
    index[cells] = np.arange(int(cells.sum()))
    n = int(cells.sum())
    g = diffusivity * flow.face_area / res  # diffusive conductance of a face (m^3/s)
    east, north = _faces(flow.ventilated)
    rows, cols, vals = [], [], []
    for ((ra, ca), (rb, cb)), u in zip(_face_pairs(east, north),
                                       (flow.u_east[east], flow.u_north[north]), strict=True):
        pe = u * res / diffusivity  # cell Peclet number of the face, a -> b positive
        ia, ib = index[ra, ca], index[rb, cb]
        # Flux a -> b: g (B(-Pe) c_a - B(Pe) c_b); b's balance gets the opposite.
        for i, j, wi, wj in ((ia, ib, _bernoulli(-pe), _bernoulli(pe)),
                             (ib, ia, _bernoulli(pe), _bernoulli(-pe))):
            keep = i >= 0
            rows.append(i[keep])
            cols.append(i[keep])
            vals.append(g * wi[keep])
            inner = keep & (j >= 0)  # j < 0: an intake, c = 0
            rows.append(i[inner])
            cols.append(j[inner])
            vals.append(-g * wj[inner])
    # At a return the air leaves the map with the gas it carries.
    exit_rate = np.maximum(-flow.net_outflow(), 0.0)
    out = cells & flow.outlet
    rows.append(index[out])
    cols.append(index[out])
    vals.append(exit_rate[out])
    a = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(n, n))
    return a, cells, index


# Moves of the 16-neighbour grid (drow, dcol), one of each opposite pair, with the cells
# (offsets from the start) the segment between the two centres crosses besides its ends.
_MOVES: tuple[tuple[int, int, tuple[tuple[int, int], ...]], ...] = (
    (0, 1, ()), (1, 0, ()),
    (1, 1, ((1, 0), (0, 1))), (1, -1, ((1, 0), (0, -1))),  # no cutting of a wall's corner
    (1, 2, ((0, 1), (1, 1))), (1, -2, ((0, -1), (1, -1))),
    (2, 1, ((1, 0), (1, 1))), (2, -1, ((1, 0), (1, -1))),
)


def _shifted(a: NDArray[np.bool_], dr: int, dc: int, box: tuple[int, int, int, int]
             ) -> NDArray[np.bool_]:
    r0, r1, c0, c1 = box
    return a[r0 + dr:r1 + dr, c0 + dc:c1 + dc]


def roadway_distance(grid: OccupancyMap, source: tuple[float, float]) -> NDArray[np.float64]:
    """(H, W) length of the shortest path through free cells from ``source`` to every cell
    centre (m); inf where no path is, and in solid cells."""
    free = ~grid.occupied
    h, w = grid.shape
    res = grid.resolution
    idx = np.arange(h * w).reshape(h, w)
    rows: list[NDArray[np.int64]] = []
    cols: list[NDArray[np.int64]] = []
    lengths: list[NDArray[np.float64]] = []
    for dr, dc, via in _MOVES:
        box = (max(0, -dr, *(-r for r, _ in via)), h - max(0, dr, *(r for r, _ in via)),
               max(0, -dc, *(-c for _, c in via)), w - max(0, dc, *(c for _, c in via)))
        ok = _shifted(free, 0, 0, box) & _shifted(free, dr, dc, box)
        for r, c in via:
            ok &= _shifted(free, r, c, box)
        src = idx[box[0]:box[1], box[2]:box[3]][ok]
        dst = idx[box[0] + dr:box[1] + dr, box[2] + dc:box[3] + dc][ok]
        step = res * hypot(dr, dc)
        rows += [src, dst]
        cols += [dst, src]
        lengths += [np.full(len(src), step), np.full(len(src), step)]
    # A virtual node h * w joins the source to the free cells around it, in a straight line.
    sx = (source[0] - grid.origin[0]) / res
    sy = (source[1] - grid.origin[1]) / res
    near_r = np.arange(max(0, math.floor(sy) - 1), min(h, math.floor(sy) + 2))
    near_c = np.arange(max(0, math.floor(sx) - 1), min(w, math.floor(sx) + 2))
    rr, cc = np.meshgrid(near_r, near_c, indexing='ij')
    ok = free[rr, cc]
    rows.append(np.full(int(ok.sum()), h * w))
    cols.append(idx[rr, cc][ok])
    lengths.append(res * ieee_arrays.hypot(cc[ok] + 0.5 - sx, rr[ok] + 0.5 - sy))
    graph = sparse.csr_matrix((np.concatenate(lengths), (np.concatenate(rows),
                                                         np.concatenate(cols))),
                              shape=(h * w + 1, h * w + 1))
    dist = csgraph.dijkstra(graph, directed=True, indices=h * w)
    out = np.asarray(dist[:h * w].reshape(h, w))
    return np.where(free, out, np.inf)
