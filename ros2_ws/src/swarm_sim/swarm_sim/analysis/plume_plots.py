"""Pictures of a filament plume (``swarm field`` of a filament scenario): a film of a minute of
it beside the gas sensor's trace at three probes downstream (``filaments.gif``), and the share
of time above the detection threshold, mapped (``intermittency.png``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarm_sim.analysis.plots import draw_map, pyplot
from swarm_sim.sim.plume import PlumeRun
from swarm_sim.world.maps import OccupancyMap

__all__ = ['plot_intermittency', 'plume_film']

#: The probes' colours, nearest the miner first.
_COLOURS = ('tab:red', 'tab:orange', 'tab:purple')


def _mark(ax: Any, run: PlumeRun, target: tuple[float, float]) -> None:
    ax.plot(*target, '*', ms=13, color='red', mec='white', mew=0.6, zorder=5)
    for k, (x, y) in enumerate(run.probes[:len(_COLOURS)]):
        ax.plot(x, y, 'o', ms=7, color=_COLOURS[k], mec='white', mew=0.8, zorder=5)


def plot_intermittency(out: Path, grid: OccupancyMap, run: PlumeRun,
                       steady: NDArray[np.float64], target: tuple[float, float],
                       title: str) -> None:
    """The share of sampling periods above the threshold at every cell (the plume's
    intermittency), with the contour where the steady field (the filaments' time-mean) is at
    the threshold, the miner and the probes."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(11, 5.6))
    draw_map(ax, grid)
    x0, y0, x1, y1 = grid.bounds
    shown = np.ma.masked_where(grid.occupied | (run.above <= 0), run.above)
    im = ax.imshow(shown, origin='lower', extent=(x0, x1, y0, y1), cmap='magma', vmin=0.0,
                   vmax=1.0, interpolation='nearest')
    fig.colorbar(im, ax=ax, shrink=0.85,
                 label=f'share of {run.period:g} s periods above {run.threshold:g} kg/m$^3$')
    centres = grid.cell_centres()
    ax.contour(centres[0, :, 0], centres[:, 0, 1], np.where(grid.occupied, np.nan, steady),
               levels=[run.threshold], colors='deepskyblue', linewidths=1.0)
    _mark(ax, run, target)
    ax.set_title(f'{title}\nblue: where the steady field (the time-mean) is at the threshold; '
                 'dots: the probes of filaments.gif', fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plume_film(out: Path, grid: OccupancyMap, run: PlumeRun, target: tuple[float, float],
               distances: tuple[float, ...], title: str, frame_every: int) -> None:
    """``run``'s frames as a film: the concentration (log scale) on the map, and beside it
    the concentration and the gas sensor's reading at the probes (``distances`` m along the
    roadways from the miner) over the film's time, a cursor at the frame's."""
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.colors import LogNorm

    plt = pyplot()
    frames = run.frames
    n = len(frames) * frame_every
    t = np.arange(n) * run.period
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.4), gridspec_kw={'width_ratios': [1.6, 1]})
    draw_map(ax, grid)
    x0, y0, x1, y1 = grid.bounds
    top = max(float(frames.max()), run.threshold * 10)
    norm = LogNorm(vmin=run.threshold / 100, vmax=top)
    def shown(frame: NDArray[np.float64]) -> Any:
        return np.ma.masked_where(grid.occupied | (frame <= run.threshold / 100), frame)

    im = ax.imshow(shown(frames[0]), origin='lower', extent=(x0, x1, y0, y1), cmap='viridis',
                   norm=norm, interpolation='nearest')
    fig.colorbar(im, ax=ax, shrink=0.8, label='gas (kg/m$^3$)')
    _mark(ax, run, target)
    clock = ax.set_title('', fontsize=9)
    for k, d in enumerate(distances[:len(_COLOURS)]):
        bx.semilogy(t, np.maximum(run.at_probes[:n, k], 1e-9), color=_COLOURS[k], lw=0.6,
                    alpha=0.45)
        bx.semilogy(t, np.maximum(run.sensed[:n, k], 1e-9), color=_COLOURS[k], lw=1.6,
                    label=f'{d:g} m downstream: sensor (thin: the air)')
    bx.axhline(run.threshold, color='k', ls='--', lw=0.8, label='detection threshold')
    bx.set_ylim(run.threshold / 100, top * 3)
    bx.set_xlabel('time (s)')
    bx.set_ylabel('gas (kg/m$^3$)')
    bx.legend(fontsize=7, loc='lower right')
    bx.grid(alpha=0.3)
    cursor = bx.axvline(0.0, color='grey', lw=1.0)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()

    def draw(i: int) -> tuple[Any, ...]:
        im.set_data(shown(frames[i]))
        now = i * frame_every * run.period
        clock.set_text(f'filaments at t = {now:.1f} s')
        cursor.set_xdata([now, now])
        return im, clock, cursor

    FuncAnimation(fig, draw, frames=len(frames), blit=False).save(
        out, writer=PillowWriter(fps=max(1, round(1.0 / (frame_every * run.period)))), dpi=72)
    plt.close(fig)
