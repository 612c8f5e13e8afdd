"""The benchmark's scenario, which grows with the swarm at constant robot density: the paper's
Fig. 10 mine section (30 m x 30 m of 3 m roadways, ``fig10_mine``) tiled into a square of
``ceil(N / 5)`` sections, five robots per section as in the demo, all 16 rays, the three
signals, fusion, PSO and APF at dt = 0.1 s. The miner is in the middle section with a 1 cm
capture radius, so that no run ends early and every run steps the same count.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from swarm_sim.scenario.scenario import Scenario, scenario_from_mapping
from swarm_sim.world.maps import FIG10_GRID

__all__ = ['ROBOTS_PER_SECTION', 'SECTION', 'tiled_mine', 'tiled_mine_mapping']


ROBOTS_PER_SECTION = 5

SECTION = 30.0  # m, fig10 at 3 m a cell

def tiled_mine_mapping(n: int, steps: int) -> dict[str, Any]:
    """The scenario (as YAML data) of ``n`` robots in ``ceil(n / 5)`` tiled Fig. 10 sections."""
    sections = math.ceil(n / ROBOTS_PER_SECTION)
    cols = math.ceil(math.sqrt(sections))
    rows = math.ceil(sections / cols)
    grid = [line * cols for _ in range(rows) for line in FIG10_GRID]
    width, height = SECTION * cols, SECTION * rows
    target = [(cols // 2) * SECTION + 25.5, (rows - 1 - rows // 2) * SECTION + 22.5]
    return {
        'name': f'tiled_mine_{n}',
        'description': f'{rows} x {cols} Fig. 10 sections, {n} robots (benchmark)',
        'seed': 1,
        'map': {'grid': grid, 'resolution': 3.0, 'origin': [0.0, 0.0]},
        'target': {'position': target, 'capture_radius': 0.01},
        'signals': {'wind_direction': -2.236, 'sample_period': 0.4},
        'robots': {'count': n, 'radius': [0.3], 'v_max': 1.0, 'omega_max': 2.0,
                   'sensor_range': 1.5, 'start_region': [0.5, 0.5, width - 0.5, height - 0.5]},
        'comm_range': 15.0,
        'run': {'dt': 0.1, 'max_steps': steps},
    }

def tiled_mine(n: int, steps: int) -> Scenario:
    """:func:`tiled_mine_mapping` validated."""
    return scenario_from_mapping(tiled_mine_mapping(n, steps), Path(f'tiled_mine_{n}.yaml'))
