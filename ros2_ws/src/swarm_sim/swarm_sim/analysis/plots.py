"""Pictures of a run: the map with every robot's path, fusion over time, an animation.

The trajectory picture is drawn from ground truth however it was had (a bag, or the batch
engine's world), so that every run folder gets the same ``trajectories.png``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarm_sim.analysis.bag import BagRun, fusion_against_distance, occupancy_of, read_bag
from swarm_sim.world.maps import OccupancyMap

__all__ = ['animate', 'draw_map', 'plot_bag', 'plot_fields', 'plot_fusion', 'plot_trajectories',
           'pyplot']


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


def plot_trajectories(out: Path, grid: OccupancyMap | None,
                      truth: dict[int, NDArray[np.float64]],
                      target: tuple[float, float] | None, title: str,
                      finder: int = -1) -> None:
    """Map, every robot's path, the target, and where it was found, as a PNG.

    Args:
        truth: robot -> (K, 3+) rows of (time or step, x, y, ...).
        finder: the robot that found the target (its last position is marked), or -1.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 7))
    if grid is not None:
        draw_map(ax, grid)
    cmap = plt.get_cmap('tab10')
    for robot, t in sorted(truth.items()):
        ax.plot(t[:, 1], t[:, 2], lw=1.2, color=cmap(robot % 10), label=f'robot {robot}')
        ax.plot(t[0, 1], t[0, 2], 'o', ms=5, color=cmap(robot % 10))
    if target is not None:
        ax.plot(*target, '*', ms=18, color='red', label='target (miner)')
    if finder in truth:
        t = truth[finder]
        ax.plot(t[-1, 1], t[-1, 2], 'X', ms=12, color='black', label=f'found by robot {finder}')
    ax.set_title(title, fontsize=10)
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_aspect('equal')
    ax.legend(loc='best', fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def run_title(name: str, found: bool, step: int, sim_time: float, distance: float,
              contacts: int) -> str:
    """The title of a run's trajectory picture."""
    return (f'{name}: {"found" if found else "not found"} at step {step} ({sim_time:.1f} s), '
            f'{distance:.0f} m driven, {contacts} contacts')


def plot_bag(bag: Path, out: Path) -> None:
    """:func:`plot_trajectories` of a recorded run, from its bag alone."""
    run = read_bag(bag)
    last = run.status[-1] if run.status else None
    title = Path(run.manifest.get('scenario_file', str(bag))).stem
    if last is not None:
        title = run_title(title, bool(last.found), int(last.step), float(last.sim_time),
                          float(last.total_distance), int(last.collisions))
    plot_trajectories(out, occupancy_of(run.grid) if run.grid is not None else None,
                      run.truth, run.target, title,
                      int(last.finder_id) if last is not None and last.found else -1)


def plot_fusion(run: BagRun, out: Path) -> None:
    """Fusion over time per robot, and fusion against the true distance to the target."""
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.4))
    against = fusion_against_distance(run)
    for robot, states in sorted(run.fusion.items()):
        t = [s.step for s in states]
        a1.plot(t, [s.fusion for s in states], lw=0.8, label=f'robot {robot}')
        a2.scatter(against[robot][:, 1], against[robot][:, 2], s=6, alpha=0.5)
    a1.set_xlabel('step')
    a1.set_ylabel('fusion')
    a1.legend(fontsize=8)
    a2.set_xlabel('true distance to the target (m)')
    a2.set_ylabel('fusion (readings with a detection)')
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def animate(run: BagRun, out: Path, frames: int = 120) -> None:
    """The run as a GIF: map, robots, target (and bests, from the fusion states)."""
    from matplotlib.animation import FuncAnimation, PillowWriter


    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    if run.grid is not None:
        draw_map(ax, occupancy_of(run.grid))
    robots = sorted(run.truth)
    k = min(len(run.truth[i]) for i in robots)
    idx = np.unique(np.linspace(0, k - 1, min(frames, k)).astype(int))
    if run.target is not None:
        ax.plot(*run.target, '*', ms=16, color='red')
    dots = ax.scatter([], [], s=40, c='tab:blue', zorder=3)
    bests = ax.scatter([], [], s=25, c='gold', marker='D', zorder=2)
    trails = [ax.plot([], [], lw=0.8)[0] for _ in robots]
    title = ax.set_title('')
    best_at = {r: {s.step: (s.neighbourhood_best.x, s.neighbourhood_best.y)
                   for s in run.fusion.get(r, [])} for r in robots}

    def frame(j: int) -> list[Any]:
        step = int(idx[j])
        xy = np.array([run.truth[r][step, 1:3] for r in robots])
        dots.set_offsets(xy)
        b = [best_at[r][step] for r in robots if step in best_at[r]]
        bests.set_offsets(np.array(b) if b else np.zeros((0, 2)))
        for line, r in zip(trails, robots, strict=True):
            line.set_data(run.truth[r][:step + 1, 1], run.truth[r][:step + 1, 2])
        title.set_text(f'step {step}')
        return [dots, bests, title, *trails]

    anim = FuncAnimation(fig, frame, frames=len(idx), blit=False)
    out.parent.mkdir(parents=True, exist_ok=True)
    anim.save(out, writer=PillowWriter(fps=10))
    plt.close(fig)


def plot_fields(out: Path, grid: OccupancyMap, fields: dict[str, NDArray[np.float64]],
                target: tuple[float, float], title: str,
                thresholds: tuple[float, float, float]) -> None:
    """What the robots will sense, before any run: gas, call and RF over the map (log colour
    scales; the detection threshold drawn as a contour), and the airflow as streamlines."""
    from matplotlib.colors import LogNorm

    plt = pyplot()
    x0, y0, x1, y1 = grid.bounds
    extent = (x0, x1, y0, y1)
    solid = grid.occupied
    fig, axes = plt.subplots(2, 2, figsize=(13, 7.5))
    centres = grid.cell_centres()
    xs, ys = centres[0, :, 0], centres[:, 0, 1]
    speed = np.hypot(fields['flow_x'], fields['flow_y'])
    # Streamlines where the air moves (dead ends hold still air: no loops drawn in it).
    moving = speed > 1e-3 * max(float(speed.max()), 1e-12)
    ux, uy = np.where(moving, fields['flow_x'], 0.0), np.where(moving, fields['flow_y'], 0.0)
    panels = (('gas', 'gas (kg/m$^3$)', thresholds[0], True),
              ('call', 'call energy (sensor units)', thresholds[2], True),
              ('rf', 'RF burst RSSI (dBm)', thresholds[1], False),
              ('speed', 'air speed (m/s) and streamlines', None, False))
    for ax, (key, label, threshold, log) in zip(axes.ravel(), panels, strict=True):
        value = speed if key == 'speed' else fields[key]
        shown = np.ma.masked_where(solid | ~np.isfinite(value) | ((value <= 0) & log), value)
        norm: Any = None
        if log and shown.count():
            top = float(shown.max())
            norm = LogNorm(vmin=max(float(shown.min()), top * 1e-6), vmax=top)
        elif key == 'rf' and shown.count():  # dB already: from 40 dB below the threshold
            from matplotlib.colors import Normalize
            norm = Normalize(vmin=threshold - 40.0 if threshold is not None else None,
                             vmax=float(shown.max()))
        ax.imshow(np.where(solid, 0.25, 1.0), origin='lower', extent=extent, cmap='gray',
                  vmin=0, vmax=1, interpolation='nearest')
        im = ax.imshow(shown, origin='lower', extent=extent, norm=norm, cmap='viridis',
                       interpolation='nearest')
        fig.colorbar(im, ax=ax, shrink=0.85, label=label)
        if threshold is not None and np.isfinite(value).any():
            ax.contour(xs, ys, np.where(solid, np.nan, value), levels=[threshold],
                       colors='red', linewidths=0.8)
        if key in ('gas', 'speed') and speed.max() > 0:
            ax.streamplot(xs, ys, ux, uy, color='white', density=1.6, linewidth=0.5,
                          arrowsize=0.6)
        ax.plot(*target, '*', ms=12, color='red')
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect('equal')
        ax.set_title(label + ('; red: detection threshold' if threshold is not None else ''),
                     fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
