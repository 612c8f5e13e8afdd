"""The roadway signal fields of a scenario, solved once and cached by the scenario's content.

:func:`signal_fields` returns the steady gas concentration and the roadway distance from the
miner on the grid (:mod:`swarm_sim.world.roadway`) for a scenario whose gas or call model is
``roadway``, and None when both are the open-space models. The World calls it, so the batch
engine and the world node sample the very same arrays. Solutions are kept in this process and
on disk (``$SWARM_CACHE``, default ``~/.cache/swarm-search/fields``), named by a hash of
everything they depend on: the grid, the miner's position, the ventilation, the gas constants,
and :data:`SOLVER_VERSION`.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from swarm_sim.world.air import AirStates, air_states
from swarm_sim.world.cell_fields import SignalFields
from swarm_sim.world.maps import OccupancyMap
from swarm_sim.world.roadway import Flow, gas_and_age, roadway_distance, ventilation
from swarm_sim.world.signals import (
    SignalParams,
    gas_expected,
    rf_expected,
    sound_expected,
    walls_crossed,
)

__all__ = ['cache_dir', 'expected_fields', 'signal_fields']

_MEMORY: dict[str, SignalFields] = {}


def cache_dir() -> Path:
    """Where solved fields are kept: $SWARM_CACHE, or ~/.cache/swarm-search/fields."""
    root = os.environ.get('SWARM_CACHE')
    if root:
        return Path(root)
    base = Path(os.environ.get('XDG_CACHE_HOME') or Path.home() / '.cache')
    return base / 'swarm-search' / 'fields'


#: Part of every cache key: raised whenever the solution's bits change (2: the band solver of
#: :mod:`swarm_sim.world.linear_solve` in place of scipy's SuperLU; 3: the ventilation's states
#: for the filaments and the anemometer), so that no solution of an older solver is read back.
SOLVER_VERSION = 3


def _key(grid: OccupancyMap, p: SignalParams) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(grid.occupied).tobytes())
    h.update(json.dumps({
        'shape': grid.shape, 'resolution': grid.resolution, 'origin': list(grid.origin),
        'target': list(p.target), 'gas': [p.gas.model, p.gas.release_rate, p.gas.diffusivity],
        'call': p.call.model, 'air': _needs_air(p),
        'ventilation': None if p.ventilation is None else asdict(p.ventilation),
        'version': SOLVER_VERSION,
    }, sort_keys=True, default=list).encode())
    return h.hexdigest()[:24]


def _needs_air(p: SignalParams) -> bool:
    """Whether the signals need the ventilation's states (the filaments, or an anemometer in a
    ventilated mine)."""
    return p.ventilation is not None and (p.gas.model == 'filaments' or p.anemometer.enabled)


def signal_fields(grid: OccupancyMap, p: SignalParams) -> SignalFields | None:
    """The roadway fields of a scenario (its grid and signals), or None if it needs none."""
    if p.gas.model != 'roadway' and p.call.model != 'roadway' and not _needs_air(p):
        return None
    key = _key(grid, p)
    if key in _MEMORY:  # as this process first had it (solved, or from the disk)
        return _MEMORY[key]
    path = cache_dir() / f'{key}.npz'
    f = _read(path, grid)
    if f is None:
        f = _solve(grid, p)
        _write(path, f)
    _MEMORY[key] = f
    return f


def _solve(grid: OccupancyMap, p: SignalParams) -> SignalFields:
    t0 = time.perf_counter()
    gas = flow_x = flow_y = age = None
    rate = 0.0
    flow: Flow | None = None
    if p.follows_roadways:
        v = p.ventilation
        assert v is not None  # SignalParams insists on one for the roadway gas
        flow = ventilation(grid, v.intakes, v.returns, v.air_speed, v.height)
        # The filaments start from their time-mean, the steady field, and its mean age.
        gas, age = gas_and_age(grid, flow, p.target, p.gas.release_rate, p.gas.diffusivity,
                               age=p.gas.model == 'filaments')
        flow_x, flow_y = flow.cell_velocity()
        rate = flow.flow_rate
    air = None
    if _needs_air(p):
        assert p.ventilation is not None
        if flow is None:  # the filaments' or the anemometer's air, at the cell centres
            v = p.ventilation
            flow = ventilation(grid, v.intakes, v.returns, v.air_speed, v.height)
            flow_x, flow_y = flow.cell_velocity()
            rate = flow.flow_rate
        air = air_states(grid, p.ventilation, flow)
    distance = roadway_distance(grid, p.target) if p.call.model == 'roadway' else None
    cells = int((~grid.occupied).sum())
    return SignalFields(grid, gas, distance, flow_x, flow_y, rate, cells,
                        time.perf_counter() - t0, 'solved', air, age)


_AIR = ('times', 'east', 'north', 'kind', 'leave', 'clear')
_FIELDS = ('gas', 'distance', 'flow_x', 'flow_y', 'age')


def _write(path: Path, f: SignalFields) -> None:
    arrays = {k: getattr(f, k) for k in _FIELDS if getattr(f, k) is not None}
    if f.air is not None:
        arrays.update({f'air_{k}': getattr(f.air, k) for k in _AIR})
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f'.{os.getpid()}.tmp.npz')
        np.savez(tmp, flow_rate=np.array(f.flow_rate), cells=np.array(f.cells), **arrays)
        tmp.replace(path)  # atomic: parallel workers never read half a file
    except OSError:
        pass  # no cache then: the next process solves again


def _read(path: Path, grid: OccupancyMap) -> SignalFields | None:
    try:
        with np.load(path) as z:
            arrays = {k: (np.array(z[k]) if k in z else None) for k in _FIELDS}
            rate, cells = float(z['flow_rate']), int(z['cells'])
            air = AirStates(*(np.array(z[f'air_{k}']) for k in _AIR)) \
                if 'air_kind' in z else None
    except (OSError, ValueError, KeyError):
        return None
    if any(a is not None and a.shape != grid.shape for a in arrays.values()) or (
            air is not None and air.kind.shape[1:] != grid.shape):
        return None
    return SignalFields(grid, arrays['gas'], arrays['distance'], arrays['flow_x'],
                        arrays['flow_y'], rate, cells, 0.0, 'disk', air, arrays['age'])


def expected_fields(grid: OccupancyMap, p: SignalParams, fields: SignalFields | None
                    ) -> dict[str, NDArray[np.float64]]:
    """The noise-free value of every signal at every cell centre, (H, W) each, row 0 at the
    map origin: ``gas`` (kg/m^3, 0 in solid cells), ``call`` (sensor units, a call in
    progress), ``rf`` (dBm, a burst in progress, walls included), ``flow_x`` and ``flow_y``
    (m/s, 0 where no air moves)."""
    centres = grid.cell_centres().reshape(-1, 2)
    shape = grid.shape
    walls = None
    if p.counts_walls:
        walls = walls_crossed(grid, centres, p.target)
    gas = np.where(grid.occupied, 0.0, gas_expected(centres, p, fields).reshape(shape))
    zero = np.zeros(shape)
    fx = fields.flow_x if fields is not None else None
    fy = fields.flow_y if fields is not None else None
    return {
        'gas': gas,
        'call': sound_expected(centres, p, walls, fields).reshape(shape),
        'rf': rf_expected(centres, p, walls).reshape(shape),
        'flow_x': fx if fx is not None else zero,
        'flow_y': fy if fy is not None else zero,
    }
