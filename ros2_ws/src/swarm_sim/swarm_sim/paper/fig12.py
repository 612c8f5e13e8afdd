"""Fig. 12: two robots of unequal size drive head-on to each other's start; each is deflected
by the other through its own proximity rays (sensor-based APF), with no contact."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from swarm_pso_apf.motion import Body, MotionParams

from swarm_sim.analysis.plots import draw_map, pyplot
from swarm_sim.batch.drive import DriveResult, drive_to_goals
from swarm_sim.world.maps import OccupancyMap

NAME = 'fig12'
HELP = 'two unequal robots avoiding each other head-on (Fig. 12)'

RADII = np.array([0.3, 0.5])  # (m)
STARTS = np.array([[2.0, 5.0, 0.0], [14.0, 5.0, np.pi]])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``swarm paper fig12`` (none beyond --out)."""


def simulate() -> tuple[OccupancyMap, DriveResult, np.ndarray]:
    """The Fig. 12 drive: a 16 m x 10 m open hall at 0.1 m a cell."""
    grid = OccupancyMap(np.zeros((100, 160), dtype=np.int8), 0.1)
    goals = STARTS[::-1, :2].copy()
    m = MotionParams(sensor_range=2.0)
    body = Body(RADII, np.full(len(RADII), 1.0), np.full(len(RADII), 2.0))
    return grid, drive_to_goals(grid, STARTS.copy(), body, goals, m), goals


def run(args: argparse.Namespace) -> int:
    """Write DIR/fig12.png and DIR/fig12.json."""
    grid, res, goals = simulate()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summary = {'min_gap_m': round(res.min_robot_gap, 4),
               'contacts': res.wall_contacts + res.robot_contacts,
               'reached': [bool(r) for r in res.reached],
               'steps': [int(s) for s in res.steps],
               'path_length_m': [round(float(v), 3) for v in res.path_length]}
    (out / 'fig12.json').write_text(json.dumps(summary, indent=2) + '\n')
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 5.2))
    draw_map(ax, grid)
    colours = ('tab:blue', 'tab:red')
    for i in range(2):
        t = res.trajectories[:, i]
        ax.plot(t[:, 0], t[:, 1], color=colours[i], lw=1.5,
                label=f'robot {i} (radius {RADII[i]} m)')
        for k in range(0, len(t), 15):
            ax.add_patch(plt.Circle(t[k, :2], RADII[i], fill=False, color=colours[i],
                                    alpha=0.35, lw=0.8))
        ax.plot(*goals[i], marker='*', ms=14, color=colours[i])
        ax.plot(*STARTS[i, :2], marker='o', ms=6, color=colours[i])
    ax.set_title(f'Fig. 12: unequal robots head-on, sensor-based APF (min gap '
                 f'{res.min_robot_gap:.2f} m, contacts {summary["contacts"]})')
    ax.legend(loc='upper right')
    fig.tight_layout()
    fig.savefig(out / 'fig12.png', dpi=110)
    plt.close(fig)
    print(json.dumps(summary))
    print(f'wrote {out / "fig12.png"} and {out / "fig12.json"}')
    return 0 if all(summary['reached']) and summary['contacts'] == 0 else 1
