"""Metrics and pictures of a run from its bag alone (rosbag2 directory, MCAP storage).

The bag is read with rosbags, which takes every message definition from the bag itself, so
a bag recorded here is analysed without this workspace's messages being installed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader

from swarm_sim.errors import SimError

__all__ = ['BagRun', 'plot_trajectories', 'read_bag']


@dataclass
class BagRun:
    """What a bag holds about a run."""

    topics: dict[str, int]  # message count per topic
    truth: dict[int, NDArray[np.float64]]  # robot -> (K, 4) t, x, y, yaw
    status: list[Any] = field(default_factory=list)
    manifest: dict[str, Any] = field(default_factory=dict)
    grid: Any = None  # the /map message
    fusion: dict[int, list[Any]] = field(default_factory=dict)

    @property
    def target(self) -> tuple[float, float] | None:
        """The target position from the manifest's scenario, if there."""
        try:
            data = yaml.safe_load(self.manifest.get('scenario', '')) or {}
            x, y = data['target']['position']
            return float(x), float(y)
        except (KeyError, TypeError, ValueError, yaml.YAMLError):
            return None


def read_bag(path: Path, fusion: bool = False) -> BagRun:
    """Read a run's bag (ground truth, status, map, manifest; fusion states if asked)."""
    if not (path / 'metadata.yaml').exists():
        msg = f'{path}: not a rosbag2 directory (no metadata.yaml)'
        raise SimError(msg)
    from swarm_sim.bagtypes import swarm_typestore
    truth: dict[int, list[tuple[float, float, float, float]]] = {}
    run = BagRun(topics={}, truth={})
    with AnyReader([path], default_typestore=swarm_typestore()) as reader:
        for c in reader.connections:
            run.topics[c.topic] = run.topics.get(c.topic, 0) + c.msgcount
        wanted = [c for c in reader.connections
                  if c.topic.endswith('/ground_truth') or c.topic in (
                      '/swarm/status', '/swarm/manifest', '/map')
                  or (fusion and c.topic.endswith('/fusion'))]
        for conn, _, raw in reader.messages(connections=wanted):
            message: Any = reader.deserialize(raw, conn.msgtype)
            if conn.topic.endswith('/ground_truth'):
                robot = int(conn.topic.split('/')[1].split('_')[1])
                q = message.pose.pose.orientation
                yaw = float(np.arctan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2)))
                t = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
                truth.setdefault(robot, []).append(
                    (t, message.pose.pose.position.x, message.pose.pose.position.y, yaw))
            elif conn.topic == '/swarm/status':
                run.status.append(message)
            elif conn.topic == '/swarm/manifest':
                run.manifest = json.loads(message.data)
            elif conn.topic == '/map':
                run.grid = message
            else:
                robot = int(conn.topic.split('/')[1].split('_')[1])
                run.fusion.setdefault(robot, []).append(message)
    for robot, rows in truth.items():
        arr = np.asarray(sorted(rows))
        run.truth[robot] = arr
    run.status.sort(key=lambda s: s.step)
    return run


def plot_trajectories(bag: Path, out: Path) -> None:
    """Map, every robot's path, the target, and where it was found, as a PNG."""
    from swarm_sim.paper.figures import pyplot

    run = read_bag(bag)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 7))
    if run.grid is not None:
        g = run.grid
        values = np.asarray(g.data, dtype=np.int16).reshape(g.info.height, g.info.width)
        x0, y0 = g.info.origin.position.x, g.info.origin.position.y
        x1, y1 = x0 + g.info.width * g.info.resolution, y0 + g.info.height * g.info.resolution
        shade = np.where(values == 0, 1.0, np.where(values < 0, 0.8, 0.25))
        ax.imshow(shade, origin='lower', extent=(x0, x1, y0, y1), cmap='gray', vmin=0, vmax=1,
                  interpolation='nearest')
    cmap = plt.get_cmap('tab10')
    for robot, t in sorted(run.truth.items()):
        ax.plot(t[:, 1], t[:, 2], lw=1.2, color=cmap(robot % 10), label=f'robot {robot}')
        ax.plot(t[0, 1], t[0, 2], 'o', ms=5, color=cmap(robot % 10))
    target = run.target
    last = run.status[-1] if run.status else None
    if target is not None:
        ax.plot(*target, '*', ms=18, color='red', label='target (miner)')
    if last is not None and last.found and last.finder_id in run.truth:
        t = run.truth[last.finder_id]
        ax.plot(t[-1, 1], t[-1, 2], 'X', ms=12, color='black',
                label=f'found by robot {last.finder_id}')
    title = run.manifest.get('scenario_file', str(bag))
    if last is not None:
        title = (f'{Path(title).stem}: {"found" if last.found else "not found"} at step '
                 f'{last.step} ({last.sim_time:.1f} s), {last.total_distance:.0f} m driven, '
                 f'{last.collisions} contacts')
    ax.set_title(title, fontsize=10)
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_aspect('equal')
    ax.legend(loc='best', fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
