"""Occupancy maps: map_server YAML + image, and inline 0/1 grids as in the paper's Fig. 10.

Convention (as ROS ``nav_msgs/OccupancyGrid``): ``occupied[row, col]`` with row 0 at the bottom
of the map (the lowest y); cell ``(row, col)`` covers
``x in [ox + col*res, ox + (col+1)*res)``, ``y in [oy + row*res, oy + (row+1)*res)``.
Unknown cells are impassable for the simulator (a robot never drives into what it cannot know).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarm_sim.errors import SimError
from swarm_sim.yaml_files import read_yaml_mapping

__all__ = ['FIG10_GRID', 'OccupancyMap', 'grid_from_rows', 'load_map_yaml', 'occupancy_values']

#: The paper's Fig. 10(b): 0 passable, 1 not; the first row is the top of the picture.
FIG10_GRID: tuple[str, ...] = (
    '0001000000',
    '0001001110',
    '0101000100',
    '0100000000',
    '0101001000',
    '0101001010',
    '0001111011',
    '0000000010',
    '1111001000',
    '0000001000',
)

FREE = 0
OCCUPIED = 100
UNKNOWN = -1


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A 2-D occupancy grid in the map frame.

    Attributes:
        values: (H, W) int8 OccupancyGrid values: 0 free, 100 occupied, -1 unknown, or in
            between (scale mode); row 0 at the bottom.
        resolution: cell size (m).
        origin: (x, y) of the lower-left corner of cell (0, 0) in the map frame (m).
    """

    values: NDArray[np.int8]
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)
    occupied: NDArray[np.bool_] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.values.ndim != 2 or min(self.values.shape) < 1:
            msg = f'a map needs a 2-D grid of at least one cell, got shape {self.values.shape}'
            raise SimError(msg)
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            msg = f'map resolution must be positive, got {self.resolution}'
            raise SimError(msg)
        object.__setattr__(self, 'occupied', np.ascontiguousarray(self.values != FREE))

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        rows, cols = self.values.shape
        return int(rows), int(cols)

    @property
    def kernel_args(self) -> tuple[NDArray[np.bool_], float, float, float]:
        """(occupied, origin x, origin y, resolution): the map as the compiled kernels take it
        (:mod:`swarm_sim.world.kernels`)."""
        return self.occupied, float(self.origin[0]), float(self.origin[1]), float(self.resolution)

    @property
    def size(self) -> tuple[float, float]:
        """(width, height) of the map (m)."""
        rows, cols = self.shape
        return cols * self.resolution, rows * self.resolution

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) in the map frame (m)."""
        w, h = self.size
        return self.origin[0], self.origin[1], self.origin[0] + w, self.origin[1] + h

    def cell_of(self, points: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(row, col) index arrays of the cells holding ``points`` (..., 2); may be outside."""
        col = np.floor((points[..., 0] - self.origin[0]) / self.resolution).astype(np.intp)
        row = np.floor((points[..., 1] - self.origin[1]) / self.resolution).astype(np.intp)
        return row, col

    def is_blocked(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """True where a point (..., 2) lies in a non-free cell or outside the map."""
        row, col = self.cell_of(points)
        rows, cols = self.shape
        inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        out = np.ones(row.shape, dtype=bool)
        out[inside] = self.occupied[row[inside], col[inside]]
        return out

    def cell_centres(self) -> NDArray[np.float64]:
        """(H, W, 2) centres of every cell (m)."""
        rows, cols = self.shape
        xs = self.origin[0] + (np.arange(cols) + 0.5) * self.resolution
        ys = self.origin[1] + (np.arange(rows) + 0.5) * self.resolution
        gx, gy = np.meshgrid(xs, ys)
        return np.stack([gx, gy], axis=-1)


def grid_from_rows(rows: list[str] | list[list[int]] | tuple[str, ...], resolution: float,
                   origin: tuple[float, float] = (0.0, 0.0), where: str = 'map.grid'
                   ) -> OccupancyMap:
    """An inline 0/1 grid (first row = top of the picture) as an :class:`OccupancyMap`."""
    parsed: list[list[int]] = []
    for i, row in enumerate(rows):
        cells: list[Any] = list(row.replace(' ', '')) if isinstance(row, str) else list(row)
        try:
            values = [int(c) for c in cells]
        except (TypeError, ValueError):
            msg = f'{where}: row {i + 1} must hold only 0 and 1, got {row!r}'
            raise SimError(msg) from None
        if any(v not in (0, 1) for v in values):
            msg = f'{where}: row {i + 1} must hold only 0 and 1, got {row!r}'
            raise SimError(msg)
        parsed.append(values)
    if not parsed or any(len(r) != len(parsed[0]) for r in parsed) or not parsed[0]:
        msg = f'{where}: rows must be non-empty and all of one length'
        raise SimError(msg)
    top_first = np.array(parsed, dtype=np.int8) * OCCUPIED
    return OccupancyMap(np.ascontiguousarray(top_first[::-1]), float(resolution), origin)


def occupancy_values(pixels: NDArray[np.float64], alpha: NDArray[np.float64] | None, mode: str,
                     negate: bool, occupied_thresh: float, free_thresh: float
                     ) -> NDArray[np.int8]:
    """map_server's interpretation of image pixels (0-255, row 0 = top) as OccupancyGrid values.

    p = (255 - v) / 255 (v / 255 with ``negate``); trinary: p > occupied_thresh is 100,
    p < free_thresh is 0, else -1; scale: as trinary, with 99 (p - free) / (occ - free) in
    between and -1 where the pixel is transparent; raw: v itself. Returns row 0 at the bottom.
    """
    if mode == 'raw':
        out = np.clip(np.rint(pixels), -128, 127).astype(np.int8)
        return np.ascontiguousarray(out[::-1])
    p = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
    out = np.full(pixels.shape, UNKNOWN, dtype=np.int8)
    if mode == 'scale':
        between = (p >= free_thresh) & (p <= occupied_thresh)
        scaled = np.rint(99.0 * (p - free_thresh) / (occupied_thresh - free_thresh))
        out[between] = scaled[between].astype(np.int8)
    out[p > occupied_thresh] = OCCUPIED
    out[p < free_thresh] = FREE
    if mode == 'scale' and alpha is not None:
        out[alpha < 255] = UNKNOWN
    return np.ascontiguousarray(out[::-1])


_MAP_KEYS = {'image', 'resolution', 'origin', 'negate', 'occupied_thresh', 'free_thresh', 'mode'}


def load_map_yaml(path: Path) -> OccupancyMap:
    """Load a map_server map (YAML + PGM/PNG), interpreted exactly as map_server does."""
    from PIL import Image, UnidentifiedImageError

    data = read_yaml_mapping(path, 'map')
    unknown = sorted(set(data) - _MAP_KEYS)
    if unknown:
        msg = f'{path}: unknown key {unknown[0]!r} (expected {", ".join(sorted(_MAP_KEYS))})'
        raise SimError(msg)
    for key in ('image', 'resolution', 'origin', 'negate', 'occupied_thresh', 'free_thresh'):
        if key not in data:
            msg = f'{path}: missing field {key!r}'
            raise SimError(msg)

    def number(key: str) -> float:
        value = data[key]
        if (isinstance(value, bool) or not isinstance(value, int | float)
                or not math.isfinite(value)):
            msg = f'{path}: field {key!r} must be a number, got {value!r}'
            raise SimError(msg)
        return float(value)

    resolution = number('resolution')
    if resolution <= 0:
        msg = f"{path}: field 'resolution' must be positive, got {resolution}"
        raise SimError(msg)
    occ, free = number('occupied_thresh'), number('free_thresh')
    if not 0.0 <= free <= occ <= 1.0:
        msg = f'{path}: need 0 <= free_thresh <= occupied_thresh <= 1, got {free} and {occ}'
        raise SimError(msg)
    negate = data['negate']
    if negate not in (0, 1, True, False):
        msg = f"{path}: field 'negate' must be 0 or 1, got {negate!r}"
        raise SimError(msg)
    mode = data.get('mode', 'trinary')
    if mode not in ('trinary', 'scale', 'raw'):
        msg = f"{path}: field 'mode' must be trinary, scale or raw, got {mode!r}"
        raise SimError(msg)
    origin = data['origin']
    if (not isinstance(origin, list) or len(origin) != 3
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in origin)):
        msg = f"{path}: field 'origin' must be [x, y, yaw], got {origin!r}"
        raise SimError(msg)
    if origin[2] != 0:
        msg = f"{path}: field 'origin': a non-zero yaw ({origin[2]}) is not supported"
        raise SimError(msg)
    image = data['image']
    if not isinstance(image, str):
        msg = f"{path}: field 'image' must be a file name, got {image!r}"
        raise SimError(msg)
    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    try:
        with Image.open(image_path) as img:
            img.load()
            alpha = np.asarray(img.getchannel('A'), dtype=np.float64) if 'A' in img.getbands() \
                else None
            gray = img.convert('RGB') if img.mode not in ('L', 'LA', 'I', 'P', '1') else img
            if gray.mode in ('P', '1', 'LA'):
                gray = gray.convert('L')
            pixels = np.asarray(gray, dtype=np.float64)
    except FileNotFoundError as err:
        msg = f"{path}: field 'image': file not found: {image_path}"
        raise SimError(msg) from err
    except (UnidentifiedImageError, OSError, ValueError) as err:
        msg = f"{path}: field 'image': {image_path} is not a readable image ({err})"
        raise SimError(msg) from err
    if pixels.ndim == 3:  # colour: map_server averages the channels
        pixels = pixels[..., :3].mean(axis=-1)
    values = occupancy_values(pixels, alpha, mode, bool(negate), occ, free)
    return OccupancyMap(values, resolution, (float(origin[0]), float(origin[1])))
