"""``ground_truth.csv``: every live robot's true pose at every step, in every run folder.

One row per (step, robot) for the robots alive at that step, sorted by step then robot, with
columns ``step,robot,x,y,theta`` (m, m, rad; map frame). Floats are written as the shortest
text that reads back to the same double, so two runs with the same trajectories give
byte-identical files, whichever driver ran them: the graph's file is written from its bag
(the ``/swarm/ground_truth`` messages, which carry the world's doubles as they are), the
engine's from its world. (Bags of earlier versions, with a ``/robot_<id>/ground_truth``
Odometry per robot, are read too: their heading went through a quaternion.)
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from swarm_pso_apf.geometry import yaw_of

from swarm_sim.errors import SimError
from swarm_sim.sim.world import World
from swarm_sim.topics import LEGACY_GROUND_TRUTH

__all__ = ['COLUMNS', 'FILE', 'TRUTH_TOPIC', 'GroundTruthLog', 'by_robot', 'ground_truth_of_bag',
           'ground_truth_text', 'is_truth_topic', 'read_ground_truth', 'truth_of',
           'write_ground_truth']

FILE = 'ground_truth.csv'
#: The ground truth of a run, one message a step for the swarm.
TRUTH_TOPIC = '/swarm/ground_truth'
COLUMNS = ('step', 'robot', 'x', 'y', 'theta')

Row = tuple[int, int, float, float, float]


class GroundTruthLog:
    """The engine's side: called with the world at every step (``simulate(on_step=...)``)."""

    def __init__(self) -> None:
        self.rows: list[Row] = []

    def __call__(self, world: World) -> None:
        alive = np.flatnonzero(world.alive)
        pose = world.truth[alive]
        theta = pose[:, 2]
        k = world.step
        self.rows.extend((k, int(i), float(x), float(y), float(t))
                         for i, x, y, t in zip(alive, pose[:, 0], pose[:, 1], theta, strict=True))

    def trajectories(self) -> dict[int, NDArray[np.float64]]:
        """robot -> (K, 4) step, x, y, theta."""
        return by_robot(self.rows)


def by_robot(rows: Iterable[Row]) -> dict[int, NDArray[np.float64]]:
    """robot -> (K, 4) step, x, y, theta, from ground-truth rows."""
    out: dict[int, list[tuple[float, float, float, float]]] = {}
    for k, i, x, y, t in rows:
        out.setdefault(i, []).append((k, x, y, t))
    return {i: np.asarray(v, dtype=np.float64) for i, v in sorted(out.items())}


def is_truth_topic(topic: str) -> bool:
    """A topic with ground truth: ``/swarm/ground_truth``, or an earlier version's per-robot
    ``/robot_<id>/ground_truth``."""
    return topic == TRUTH_TOPIC or topic.endswith(LEGACY_GROUND_TRUTH)


def truth_of(topic: str, message: Any) -> list[tuple[float, int, float, float, float]]:
    """(sim time (s), robot, x, y, yaw) of every robot in one ground-truth message of
    :func:`is_truth_topic`: a swarm_msgs/GroundTruth, or a legacy nav_msgs/Odometry whose
    robot is in its topic's namespace (yaw from its quaternion)."""
    t = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
    if topic == TRUTH_TOPIC:
        return [(t, int(i), float(x), float(y), float(a)) for i, x, y, a in zip(
            message.robot_id, message.x, message.y, message.yaw, strict=True)]
    robot = int(topic.split('/')[1].split('_')[1])
    p, q = message.pose.pose.position, message.pose.pose.orientation
    return [(t, robot, float(p.x), float(p.y), yaw_of(q.x, q.y, q.z, q.w))]


def ground_truth_of_bag(bag: Path, dt: float) -> list[Row]:
    """The rows of a recorded run: its ground-truth messages (steps from their sim-time
    stamps, ``dt`` apart)."""
    from rosbags.highlevel import AnyReader
    from swarm_fusion.typestore import swarm_typestore

    if not (bag / 'metadata.yaml').exists():
        msg = f'{bag}: not a rosbag2 directory (no metadata.yaml)'
        raise SimError(msg)
    rows: list[Row] = []
    with AnyReader([bag], default_typestore=swarm_typestore()) as reader:
        wanted = [c for c in reader.connections if is_truth_topic(c.topic)]
        for conn, _, raw in reader.messages(connections=wanted):
            m: Any = reader.deserialize(raw, conn.msgtype)
            rows.extend((round(t / dt), i, x, y, a) for t, i, x, y, a in truth_of(conn.topic, m))
    return sorted(rows)


def ground_truth_text(rows: Iterable[Row]) -> str:
    """The text of ground_truth.csv for ``rows`` (sorted by step, then robot)."""
    lines = [','.join(COLUMNS)]
    lines += [f'{k},{i},{x!r},{y!r},{t!r}' for k, i, x, y, t in sorted(rows)]
    return '\n'.join(lines) + '\n'


def write_ground_truth(path: Path, rows: Iterable[Row]) -> None:
    """Write ``rows`` as ground_truth.csv."""
    path.write_text(ground_truth_text(rows))


def read_ground_truth(path: Path) -> list[Row]:
    """The rows of a ground_truth.csv."""
    try:
        lines = path.read_text().splitlines()
    except OSError as err:
        msg = f'{path}: cannot read ({err.strerror})'
        raise SimError(msg) from err
    if not lines or lines[0] != ','.join(COLUMNS):
        msg = f'{path}: not a ground_truth.csv (header {",".join(COLUMNS)})'
        raise SimError(msg)
    out: list[Row] = []
    for line in lines[1:]:
        k, i, x, y, t = line.split(',')
        out.append((int(k), int(i), float(x), float(y), float(t)))
    return out
