"""Drawing helpers shared by the ``swarm paper`` figures: maps and trajectories."""

from __future__ import annotations

from typing import Any

import numpy as np

from swarm_sim.world.maps import OccupancyMap

__all__ = ['draw_map', 'pyplot']


def pyplot() -> Any:
    """matplotlib.pyplot on the non-interactive Agg backend."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def draw_map(ax: Any, grid: OccupancyMap) -> None:
    """Walls dark grey, free space white, unknown light grey, in map coordinates."""
    x0, y0, x1, y1 = grid.bounds
    shade = np.where(grid.values == 0, 1.0, np.where(grid.values < 0, 0.8, 0.25))
    ax.imshow(shade, origin='lower', extent=(x0, x1, y0, y1), cmap='gray', vmin=0, vmax=1,
              interpolation='nearest')
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect('equal')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
