"""Mine layouts generated from a seed (``swarm mine``): a map_server map and a scenario.

A family is a function of a seeded :class:`numpy.random.Generator` and its parameters that
returns the free cells of a mine (row 0 at the lowest y) with its portal on the west edge. The
scenario puts the robots at the portal, the miner at a random free place at least
``miner_distance`` along the roadways from it, the ventilation from the portal to a return at
the free place farthest from it, and the roadway signal models (``signals='open'``: the
paper's open-space models). The same family, parameters and seed give the same bytes.

Families:

* ``room-and-pillar``: a district of pillars of irregular sizes (``pillar`` metres a side,
  each row and column its own) between roadways ``road`` metres wide, a share ``blocked`` of
  the crosscuts between two pillars stopped (filled), the portal at the west end of a roadway
  near the middle.
* ``longwall``: three main entries near the portal and longwall panels off them, each a solid
  block between two pairs of gate roads joined by crosscuts (``blocked`` of them stopped) and,
  at the far end, by the set-up room.
* ``drift``: tunnels at arbitrary angles from the portal, ``road`` wide: a main drift that
  turns as it goes, branches off it at 30-80 degrees (``blocked`` of them short dead-end
  headings instead), and a few loops where two tunnel ends come near each other.

In every family the parts the portal cannot reach are rock.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from swarm_fusion.ieee_math import cos, hypot, sin
from swarm_pso_apf.planner import FreeGrid, nearest_field

from swarm_sim.errors import SimError

__all__ = ['FAMILIES', 'Layout', 'MineParams', 'generate', 'room_and_pillar', 'write_mine']

RESOLUTION = 0.5  # m per cell of a generated map


@dataclass(frozen=True)
class MineParams:
    """What a family is asked for (m): the district's size, its roadways and pillars."""

    width: float = 200.0
    height: float = 120.0
    road: tuple[float, float] = (4.0, 5.0)  # roadway widths, least and most
    pillar: tuple[float, float] = (10.0, 24.0)  # pillar sides, least and most
    blocked: float = 0.15  # share of crosscuts stopped
    miner_distance: float = 45.0  # least distance of the miner from the portal (roadways)

    def check(self) -> None:
        """Raise :class:`SimError` naming the first parameter that cannot make a mine."""
        if not (math.isfinite(self.width) and math.isfinite(self.height)) or \
                self.width < 30.0 or self.height < 30.0 or self.width * self.height > 4e6:
            msg = (f'size {self.width:g} m x {self.height:g} m: each side must be at least 30 m '
                   'and the area at most 4 km^2')
            raise SimError(msg)
        for name in ('road', 'pillar'):
            lo, hi = getattr(self, name)
            if not (0 < lo <= hi and math.isfinite(hi)):
                msg = f'{name} {lo:g}-{hi:g} m: the least must be positive and at most the most'
                raise SimError(msg)
        if self.road[0] < 2.0:
            msg = f'road {self.road[0]:g} m: a roadway must be at least 2 m wide'
            raise SimError(msg)
        if not 0.0 <= self.blocked < 1.0:
            msg = f'blocked {self.blocked:g}: must be in [0, 1)'
            raise SimError(msg)
        if not (math.isfinite(self.miner_distance) and self.miner_distance >= 0):
            msg = f'miner distance {self.miner_distance:g} m: must be >= 0'
            raise SimError(msg)


@dataclass(frozen=True)
class Layout:
    """A generated mine: its free cells and where its portal is."""

    free: NDArray[np.bool_]  # (H, W), row 0 at y = 0
    portal: tuple[float, float, float, float]  # the robots' start region (m)
    portal_point: tuple[float, float]  # the middle of the portal (m)


def _spans(rng: np.random.Generator, length: float, road: tuple[float, float],
           pillar: tuple[float, float]) -> list[tuple[int, int]]:
    """The roadways (first cell, end cell) across ``length`` metres: a roadway, a pillar, a
    roadway, ..., ending with a roadway at least a pillar's least side from the end."""
    cells = round(length / RESOLUTION)
    out = []
    at = 2  # a metre of rock at the edge
    while True:
        w = max(4, round(rng.uniform(*road) / RESOLUTION))
        if at + w > cells - 2:
            break
        out.append((at, at + w))
        at += w + max(4, round(rng.uniform(*pillar) / RESOLUTION))
        if at > cells - 2 - max(4, round(road[0] / RESOLUTION)):
            break
    return out


def room_and_pillar(rng: np.random.Generator, p: MineParams) -> Layout:
    """A room-and-pillar district (see the module docstring)."""
    h, w = round(p.height / RESOLUTION), round(p.width / RESOLUTION)
    cols = _spans(rng, p.width, p.road, p.pillar)
    rows = _spans(rng, p.height, p.road, p.pillar)
    if len(cols) < 2 or len(rows) < 2:
        msg = (f'size {p.width:g} m x {p.height:g} m holds fewer than two roadways each way '
               f'with pillars of {p.pillar[0]:g}-{p.pillar[1]:g} m')
        raise SimError(msg)
    free = np.zeros((h, w), dtype=bool)
    x0, x1 = cols[0][0], cols[-1][1]
    y0, y1 = rows[0][0], rows[-1][1]
    for a, b in rows:
        free[a:b, x0:x1] = True
    for a, b in cols:
        free[y0:y1, a:b] = True
    # Stoppings: the stretch of a roadway between two crossings, filled.
    for r in range(len(rows)):
        for c in range(len(cols) - 1):
            if rng.random() < p.blocked:
                free[rows[r][0]:rows[r][1], cols[c][1]:cols[c + 1][0]] = False
    for c in range(len(cols)):
        for r in range(len(rows) - 1):
            if rng.random() < p.blocked:
                free[rows[r][1]:rows[r + 1][0], cols[c][0]:cols[c][1]] = False
    # The portal: the west end of the roadway nearest the middle.
    mid = min(range(len(rows)), key=lambda k: abs(sum(rows[k]) / 2 - h / 2))
    a, b = rows[mid]
    free[a:b, 0:x0] = True
    lo, hi = a * RESOLUTION, b * RESOLUTION
    return _reachable(Layout(free, (0.5, float(lo) + 0.5, 5.0, float(hi) - 0.5),
                             (0.25, float(lo + hi) / 2)))


def _reachable(layout: Layout) -> Layout:
    """The layout with every free cell the portal cannot reach made rock."""
    grid = FreeGrid(layout.free, (0.0, 0.0), RESOLUTION)
    road = nearest_field(grid, np.array([layout.portal_point]))
    return Layout(np.isfinite(road), layout.portal, layout.portal_point)


def _cells(m: float) -> int:
    return max(1, round(m / RESOLUTION))


def longwall(rng: np.random.Generator, p: MineParams) -> Layout:
    """Longwall panels off a set of mains: three parallel main entries run north-south near
    the portal; from them, panels run east, each between two gate roads (a roadway ``road``
    wide on either side of the solid block the face takes out, three to six times the least
    ``pillar`` wide and at most 40 % of the height; the first panel narrower, down to 10 m,
    where the district is too low for that), joined every 25-40 m to a second gate
    entry by crosscuts (``blocked`` of them stopped), and at the far end by the set-up room.
    The portal is the west end of the middle panel's first gate road."""
    h, w = _cells(p.height), _cells(p.width)
    free = np.zeros((h, w), dtype=bool)
    road = [max(4, _cells(rng.uniform(*p.road))) for _ in range(3)]
    x0 = _cells(8.0)
    pillar = max(4, _cells(rng.uniform(*p.pillar)))
    # The mains: three entries, north-south.
    mains = []
    x = x0
    for width in road:
        mains.append((x, x + width))
        free[2:h - 2, x:x + width] = True
        x += width + pillar
    east = x  # the panels start here
    # Cross entries of the mains, where each panel's gate roads leave them.
    y = 2 + _cells(4.0)
    panels: list[tuple[int, int, int, int]] = []
    while True:
        gate = max(4, _cells(rng.uniform(*p.road)))
        block = _cells(min(rng.uniform(3.0, 6.0) * p.pillar[0], 0.4 * p.height))
        chain = max(4, _cells(rng.uniform(*p.pillar)))
        top = y + 2 * gate + chain + block + 2 * gate + chain
        if top > h - 2 - _cells(4.0):
            room = block - (top - (h - 2 - _cells(4.0)))
            if not panels and room >= _cells(10.0):  # the first panel, narrowed to fit
                panels.append((y, gate, chain, room))
            break
        panels.append((y, gate, chain, block))
        y = top + max(4, _cells(rng.uniform(*p.pillar)))
    if not panels:
        msg = (f'size {p.width:g} m x {p.height:g} m holds no longwall panel with pillars of '
               f'{p.pillar[0]:g}-{p.pillar[1]:g} m')
        raise SimError(msg)
    for y, gate, chain, block in panels:
        length = _cells(rng.uniform(0.6, 0.95) * (p.width - (east - 2) * RESOLUTION))
        end = min(w - 2, east + length)
        # Gate entries on either side of the block: two roads and a chain pillar between.
        rows = (y, y + gate + chain, y + 2 * gate + chain + block,
                y + 3 * gate + 2 * chain + block)
        for r in rows:
            free[r:r + gate, mains[0][0]:end] = True
        # Crosscuts through the chain pillars, the set-up room at the far end.
        for lo, hi in ((rows[0] + gate, rows[1]), (rows[2] + gate, rows[3])):
            x = east + _cells(rng.uniform(10.0, 25.0))
            while x + gate < end:
                if rng.random() >= p.blocked:
                    free[lo:hi, x:x + gate] = True
                x += _cells(rng.uniform(25.0, 40.0))
        free[rows[0]:rows[3] + gate, end - gate:end] = True
    middle = mains[1]
    portal_row = panels[len(panels) // 2][0]
    gate = panels[len(panels) // 2][1]
    free[portal_row:portal_row + gate, 0:middle[1]] = True
    south, north = float(portal_row * RESOLUTION), float((portal_row + gate) * RESOLUTION)
    return _reachable(Layout(free, (0.5, south + 0.5, 5.0, north - 0.5),
                             (0.25, (south + north) / 2)))


def _draw_segment(free: NDArray[np.bool_], a: tuple[float, float], b: tuple[float, float],
                  width: float) -> None:
    """Mark the cells whose centres lie within ``width`` / 2 of the segment a-b (m)."""
    h, w = free.shape
    half = width / 2
    lo_c = max(0, int((min(a[0], b[0]) - half) / RESOLUTION))
    hi_c = min(w, int((max(a[0], b[0]) + half) / RESOLUTION) + 2)
    lo_r = max(0, int((min(a[1], b[1]) - half) / RESOLUTION))
    hi_r = min(h, int((max(a[1], b[1]) + half) / RESOLUTION) + 2)
    if lo_c >= hi_c or lo_r >= hi_r:
        return
    cx = (np.arange(lo_c, hi_c) + 0.5) * RESOLUTION
    cy = (np.arange(lo_r, hi_r) + 0.5) * RESOLUTION
    px, py = np.meshgrid(cx, cy)
    dx, dy = b[0] - a[0], b[1] - a[1]
    length2 = dx * dx + dy * dy
    t = np.clip(((px - a[0]) * dx + (py - a[1]) * dy) / length2, 0.0, 1.0) if length2 > 0 \
        else np.zeros_like(px)
    ex, ey = px - a[0] - t * dx, py - a[1] - t * dy
    d2 = ex * ex + ey * ey
    free[lo_r:hi_r, lo_c:hi_c] |= d2 <= half * half


def drift(rng: np.random.Generator, p: MineParams) -> Layout:
    """A drift mine: tunnels at arbitrary angles from a portal on the west edge. A main drift
    heads east (its heading turning by up to 25 degrees a stretch of 20-60 m); branches leave
    it and each other at 30-80 degrees, some of them ending in dead-end headings; a few loops
    join the ends of two branches that come near each other. Tunnels are ``road`` wide
    (3-5 m by default for this family); ``blocked`` is the share of branches that end at once
    in a heading."""
    h, w = _cells(p.height), _cells(p.width)
    free = np.zeros((h, w), dtype=bool)
    margin = 3.0
    ends: list[tuple[float, float]] = []

    def inside(q: tuple[float, float]) -> bool:
        return margin < q[0] < p.width - margin and margin < q[1] < p.height - margin

    def tunnel(start: tuple[float, float], heading: float, budget: float, depth: int) -> None:
        at, left = start, budget
        width = rng.uniform(*p.road)
        while left > 0:
            step = min(left, rng.uniform(20.0, 60.0))
            heading += math.radians(rng.uniform(-25.0, 25.0))
            nxt = (at[0] + step * cos(heading), at[1] + step * sin(heading))
            if not inside(nxt):
                break
            _draw_segment(free, at, nxt, width)
            left -= step
            if depth < 3 and rng.random() < 0.55:
                turn = math.radians(rng.uniform(30.0, 80.0)) * (1 if rng.random() < 0.5 else -1)
                if rng.random() >= p.blocked:
                    tunnel(nxt, heading + turn, budget * rng.uniform(0.3, 0.6), depth + 1)
                else:  # a short dead-end heading
                    stub = (nxt[0] + 8.0 * cos(heading + turn),
                            nxt[1] + 8.0 * sin(heading + turn))
                    if inside(stub):
                        _draw_segment(free, nxt, stub, width)
            at = nxt
        ends.append(at)

    y0 = rng.uniform(0.35, 0.65) * p.height
    width0 = rng.uniform(*p.road)
    _draw_segment(free, (0.0, y0), (margin + 2.0, y0), width0)  # the portal
    tunnel((margin + 2.0, y0), math.radians(rng.uniform(-15.0, 15.0)), 1.6 * p.width, 0)
    # A few loops: the ends of two tunnels that came within 40 m of each other, joined.
    joined = 0
    for i in range(len(ends)):
        for j in range(i + 1, len(ends)):
            a, b = ends[i], ends[j]
            if joined < 3 and 5.0 < hypot(a[0] - b[0], a[1] - b[1]) < 40.0:
                _draw_segment(free, a, b, rng.uniform(*p.road))
                joined += 1
    half = width0 / 2
    return _reachable(Layout(free, (0.5, y0 - half + 0.5, 5.0, y0 + half - 0.5),
                             (0.25, y0)))


#: The families, by the name ``swarm mine`` takes.
FAMILIES: dict[str, Callable[[np.random.Generator, MineParams], Layout]] = {
    'room-and-pillar': room_and_pillar,
    'longwall': longwall,
    'drift': drift,
}


def generate(family: str, seed: int, p: MineParams) -> Layout:
    """The layout of ``family`` for ``seed``."""
    if family not in FAMILIES:
        msg = f'unknown mine family {family!r} (known: {", ".join(FAMILIES)})'
        raise SimError(msg)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        msg = f'seed {seed!r}: must be a non-negative integer'
        raise SimError(msg)
    p.check()
    return FAMILIES[family](np.random.default_rng([seed, _family_key(family)]), p)


def _family_key(family: str) -> int:
    """A number of the family's name, so that two families draw differently for one seed."""
    return int.from_bytes(family.encode()[:8].ljust(8, b'\0'), 'little')


def _places(layout: Layout, rng: np.random.Generator, p: MineParams
            ) -> tuple[tuple[float, float], tuple[float, float], float]:
    """(miner, return, the miner's roadway distance from the portal): the miner at a random
    free cell centre at least ``miner_distance`` along the roadways from the portal (and with
    a metre of free space round it), the return at the free cell farthest from the portal."""
    grid = FreeGrid(layout.free, (0.0, 0.0), RESOLUTION)
    road = nearest_field(grid, np.array([layout.portal_point]))
    from scipy import ndimage

    clear = ndimage.binary_erosion(layout.free, iterations=2)
    rows, cols = np.nonzero(clear & (road >= p.miner_distance) & np.isfinite(road))
    if len(rows) == 0:
        msg = (f'no place {p.miner_distance:g} m or more along the roadways from the portal '
               f'(the farthest is {float(np.max(road[np.isfinite(road)])):.1f} m)')
        raise SimError(msg)
    k = int(rng.integers(len(rows)))
    miner = (float(cols[k] + 0.5) * RESOLUTION, float(rows[k] + 0.5) * RESOLUTION)
    far = np.unravel_index(int(np.argmax(np.where(clear, road, -1.0))), road.shape)
    ret = (float(far[1] + 0.5) * RESOLUTION, float(far[0] + 0.5) * RESOLUTION)
    return miner, ret, float(road[rows[k], cols[k]])


def _start_region(layout: Layout, robots: int) -> list[float]:
    """The portal's start region, longer into the roadway for a larger swarm (about 4 m^2 a
    robot)."""
    x0, y0, x1, y1 = layout.portal
    length = max(x1 - x0, 4.0 * robots / max(y1 - y0, 1.0))
    return [round(v, 3) for v in (x0, y0, x0 + length, y1)]


def _preview(path: Path, free: NDArray[np.bool_], region: list[float],
             miner: tuple[float, float]) -> None:
    """A picture of the layout (at most 900 pixels wide): roadways white, rock dark, the start
    region blue, the miner red."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(np.where(free[::-1], 235, 40).astype(np.uint8), mode='L')
    image = image.convert('RGB')
    h = free.shape[0]
    draw = ImageDraw.Draw(image)
    x0, y0, x1, y1 = (v / RESOLUTION for v in region)
    draw.rectangle([x0, h - y1, x1, h - y0], fill=(30, 140, 255))
    mx, my = miner[0] / RESOLUTION, h - miner[1] / RESOLUTION
    size = max(4.0, free.shape[1] / 150)
    draw.ellipse([mx - size, my - size, mx + size, my + size], fill=(230, 30, 30))
    scale = min(1.0, 900 / free.shape[1])
    if scale < 1.0:
        image = image.resize((round(free.shape[1] * scale), round(h * scale)),
                             Image.Resampling.LANCZOS)
    image.save(path)


def write_mine(family: str, seed: int, out: Path, p: MineParams, signals: str = 'roadway',
               robots: int = 5, max_steps: int = 6000, gas: str = 'roadway') -> dict[str, Any]:
    """Write ``out/<name>.pgm``, ``out/<name>.yaml`` (map_server), ``out/<name>_scenario.yaml``
    and a picture ``out/<name>.png``; returns what was written (paths, sizes, the miner's
    place). ``gas``: with roadway signals, the steady field (``roadway``) or ``filaments``."""
    from PIL import Image

    if signals not in ('roadway', 'open'):
        msg = f"signals {signals!r}: 'roadway' or 'open'"
        raise SimError(msg)
    layout = generate(family, seed, p)
    miner, ret, distance = _places(layout, np.random.default_rng([seed, 1]), p)
    name = f'{family.replace("-", "_")}_{seed}'
    out.mkdir(parents=True, exist_ok=True)
    pixels = np.where(layout.free[::-1], 254, 0).astype(np.uint8)  # row 0 of a PGM: the top
    Image.fromarray(pixels, mode='L').save(out / f'{name}.pgm')
    (out / f'{name}.yaml').write_text(yaml.safe_dump({
        'image': f'{name}.pgm', 'mode': 'trinary', 'resolution': RESOLUTION,
        'origin': [0.0, 0.0, 0.0], 'negate': 0, 'occupied_thresh': 0.65,
        'free_thresh': 0.25}, sort_keys=False))
    scenario: dict[str, Any] = {
        'name': name,
        'description': (f'swarm mine {family} --seed {seed}: {p.width:g} m x {p.height:g} m, '
                        f'miner {distance:.0f} m along the roadways from the west portal, '
                        f'{signals} signals'),
        'seed': seed,
        'map': {'file': f'{name}.yaml'},
        'target': {'position': [round(miner[0], 3), round(miner[1], 3)],
                   'capture_radius': 2.0},
    }
    if signals == 'roadway':
        scenario['signals'] = {
            'ventilation': {'intakes': ['west'], 'returns': [[round(ret[0], 3),
                                                              round(ret[1], 3)]],
                            'air_speed': 1.0, 'height': 3.0},
            'gas': {'release_rate': 0.05, 'diffusivity': 1.0,
                    **({'model': 'filaments'} if gas == 'filaments' else {})},
            'rf': {'wall_loss': 40.0},
            'call': {'wall_factor': 0.001, 'detour_limit': 60.0},
        }
    scenario.update({
        'robots': {'count': robots, 'radius': [0.3], 'v_max': 1.0, 'omega_max': 2.0,
                   'sensor_range': 2.0, 'start_region': _start_region(layout, robots)},
        'comm_range': 20.0,
        'run': {'dt': 0.1, 'max_steps': max_steps},
    })
    path = out / f'{name}_scenario.yaml'
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    _preview(out / f'{name}.png', layout.free, scenario['robots']['start_region'], miner)
    return {'scenario': path, 'map': out / f'{name}.yaml', 'preview': out / f'{name}.png',
            'cells': layout.free.shape,
            'free_cells': int(layout.free.sum()), 'miner': miner,
            'miner_distance_m': distance}
