"""Fig. 13: one robot reaching a fixed goal past three kinds of obstacle, with the
sensor-based APF and the local-minimum escape: a straight wall, a concave U-shaped trap facing
the robot, and a narrow gap in a long wall."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from swarm_pso_apf.motion import Body, MotionParams

from swarm_sim.analysis.plots import draw_map, pyplot
from swarm_sim.batch.drive import DriveResult, drive_to_goals
from swarm_sim.world.maps import OccupancyMap

NAME = 'fig13'
HELP = 'one robot past a wall, a U-trap and a narrow gap (Fig. 13)'

RES = 0.1  # m per cell
SIZE = (16.0, 10.0)  # m
START = np.array([[2.0, 5.0, 0.0]])
GOAL = np.array([[14.0, 5.0]])
BODY = Body.one(radius=0.3, v_max=1.0, omega_max=2.0)
# The random-walk escape needs thousands of steps to leave the U-trap by chance (5823 in the
# shipped set-up); wall following needs a few hundred.
MAX_STEPS = 8000

# Obstacles as rectangles (x0, y0, x1, y1) in metres.
CASES: dict[str, list[tuple[float, float, float, float]]] = {
    'straight_wall': [(7.0, 2.5, 7.4, 7.5)],
    'u_trap': [(8.6, 2.8, 9.0, 7.2), (5.6, 2.8, 9.0, 3.2), (5.6, 6.8, 9.0, 7.2)],
    'narrow_gap': [(7.0, 0.0, 7.4, 6.2), (7.0, 7.6, 7.4, 10.0)],
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``swarm paper fig13``."""
    parser.add_argument('--escape', choices=('wall_follow', 'random_walk'),
                        default='wall_follow', help='local-minimum escape (default wall_follow)')


def case_map(rects: list[tuple[float, float, float, float]]) -> OccupancyMap:
    """A walled-in 16 m x 10 m hall with the given obstacles."""
    cols, rows = int(SIZE[0] / RES), int(SIZE[1] / RES)
    values: NDArray[np.int8] = np.zeros((rows, cols), dtype=np.int8)
    for x0, y0, x1, y1 in rects:
        values[round(y0 / RES):round(y1 / RES), round(x0 / RES):round(x1 / RES)] = 100
    return OccupancyMap(values, RES)


def simulate(escape: str = 'wall_follow') -> dict[str, tuple[OccupancyMap, DriveResult]]:
    """Every case's map and drive."""
    m = MotionParams(sensor_range=1.5, escape=escape)
    out = {}
    for name, rects in CASES.items():
        grid = case_map(rects)
        out[name] = (grid, drive_to_goals(grid, START.copy(), BODY, GOAL, m,
                                          max_steps=MAX_STEPS))
    return out


def run(args: argparse.Namespace) -> int:
    """Write DIR/fig13.png and DIR/fig13.csv."""
    results = simulate(args.escape)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, (_, r) in results.items():
        rows.append({'case': name, 'reached': bool(r.reached[0]), 'steps': int(r.steps[0]),
                     'path_length_m': round(float(r.path_length[0]), 3),
                     'min_clearance_m': round(float(r.min_wall_clearance[0]), 4),
                     'contacts': r.wall_contacts + r.robot_contacts})
    with (out / 'fig13.csv').open('w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    plt = pyplot()
    fig, axes = plt.subplots(1, len(results), figsize=(6 * len(results), 4.4))
    for ax, (name, (grid, r)), row in zip(axes, results.items(), rows, strict=True):
        draw_map(ax, grid)
        t = r.trajectories[:, 0]
        ax.plot(t[:, 0], t[:, 1], color='tab:blue', lw=1.6)
        ax.plot(*START[0, :2], 'o', color='tab:blue', ms=6)
        ax.plot(*GOAL[0], '*', color='tab:green', ms=15)
        ax.set_title(f'{name.replace("_", " ")}: reached {row["reached"]}, {row["steps"]} '
                     f'steps\npath {row["path_length_m"]:.1f} m, clearance '
                     f'{row["min_clearance_m"]:.2f} m, contacts {row["contacts"]}', fontsize=9)
    fig.suptitle(f'Fig. 13: one robot to a fixed goal with the sensor-based APF '
                 f'({args.escape.replace("_", " ")} escape)')
    fig.tight_layout()
    fig.savefig(out / 'fig13.png', dpi=100)
    plt.close(fig)
    for row in rows:
        print(row)
    print(f'wrote {out / "fig13.png"} and {out / "fig13.csv"}')
    return 0 if all(r['reached'] and r['contacts'] == 0 for r in rows) else 1
