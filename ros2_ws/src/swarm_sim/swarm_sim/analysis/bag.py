"""Metrics and pictures of a run from its bag alone (rosbag2 directory, MCAP storage).

The bag is read with rosbags, which takes every message definition from the bag itself, so
a bag recorded here is analysed without this workspace's messages being installed.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader
from swarm_fusion import ieee_arrays

from swarm_sim.analysis.ground_truth import is_truth_topic, truth_of
from swarm_sim.errors import SimError
from swarm_sim.world.maps import OccupancyMap
from swarm_sim.world.robots import wall_distance

__all__ = ['BagRun', 'fusion_against_distance', 'metrics', 'occupancy_of', 'read_bag']


@dataclass
class BagRun:
    """What a bag holds about a run."""

    topics: dict[str, int]  # message count per topic
    truth: dict[int, NDArray[np.float64]]  # robot -> (K, 4) t, x, y, yaw
    status: list[Any] = field(default_factory=list)
    manifest: dict[str, Any] = field(default_factory=dict)
    grid: Any = None  # the /map message
    fusion: dict[int, list[Any]] = field(default_factory=dict)
    delivered: int = 0  # beacons delivered, summed over the neighbours messages
    beacons: int = 0  # distinct beacons on /swarm/neighbourhood (a resend is the same bytes)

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
    """Read a run's bag (ground truth, status, map, manifest; if ``fusion``, also the fusion
    states and the beacons delivered)."""
    if not (path / 'metadata.yaml').exists():
        msg = f'{path}: not a rosbag2 directory (no metadata.yaml)'
        raise SimError(msg)
    from swarm_fusion.typestore import swarm_typestore
    truth: dict[int, list[tuple[float, float, float, float]]] = {}
    run = BagRun(topics={}, truth={})
    with AnyReader([path], default_typestore=swarm_typestore()) as reader:
        for c in reader.connections:
            run.topics[c.topic] = run.topics.get(c.topic, 0) + c.msgcount
        wanted = [c for c in reader.connections
                  if is_truth_topic(c.topic) or c.topic in (
                      '/swarm/status', '/swarm/manifest', '/map', '/swarm/neighbourhood')
                  or (fusion and (c.topic.endswith('/fusion')
                                  or c.topic.endswith('/neighbours')))]
        seen: set[bytes] = set()
        for conn, _, raw in reader.messages(connections=wanted):
            if conn.topic == '/swarm/neighbourhood':  # counted, not decoded
                seen.add(hashlib.blake2b(raw, digest_size=16).digest())
                continue
            message: Any = reader.deserialize(raw, conn.msgtype)
            if is_truth_topic(conn.topic):
                for t, robot, x, y, yaw in truth_of(conn.topic, message):
                    truth.setdefault(robot, []).append((t, x, y, yaw))
            elif conn.topic == '/swarm/status':
                run.status.append(message)
            elif conn.topic == '/swarm/manifest':
                run.manifest = json.loads(message.data)
            elif conn.topic == '/map':
                run.grid = message
            elif conn.topic.endswith('/neighbours'):
                run.delivered += len(message.beacons)
            else:
                robot = int(conn.topic.split('/')[1].split('_')[1])
                run.fusion.setdefault(robot, []).append(message)
    run.beacons = len(seen)
    for robot, rows in truth.items():
        arr = np.asarray(sorted(rows))
        run.truth[robot] = arr
    run.status.sort(key=lambda s: s.step)
    return run


def fusion_against_distance(run: BagRun) -> dict[int, NDArray[np.float64]]:
    """Per robot, (M, 3) rows step, true distance to the target (m), fusion, for every fusion
    state with a detection (fusion > 0): the distance from where the robot truly was at that
    step (the ground truth of the same stamp), not from its drifting estimate. Empty when the
    bag names no target; a state whose step has no ground truth is left out."""
    target = run.target
    out: dict[int, NDArray[np.float64]] = {}
    for robot, states in run.fusion.items():
        truth = run.truth.get(robot)
        rows: list[tuple[float, float, float]] = []
        if target is not None and truth is not None and len(truth):
            for st in states:
                if not st.fusion > 0:
                    continue
                t = st.header.stamp.sec + st.header.stamp.nanosec * 1e-9
                k = int(np.searchsorted(truth[:, 0], t - 1e-6))
                if k < len(truth) and abs(truth[k, 0] - t) < 1e-6:
                    rows.append((float(st.step), float(ieee_arrays.hypot(truth[k, 1] - target[0],
                                                                truth[k, 2] - target[1])),
                                 float(st.fusion)))
        out[robot] = np.asarray(rows, dtype=np.float64).reshape(-1, 3)
    return out


def occupancy_of(grid_msg: Any) -> OccupancyMap:
    """The OccupancyMap of a nav_msgs/OccupancyGrid."""
    values = np.asarray(grid_msg.data, dtype=np.int8).reshape(grid_msg.info.height,
                                                              grid_msg.info.width)
    return OccupancyMap(values, float(grid_msg.info.resolution),
                        (float(grid_msg.info.origin.position.x),
                         float(grid_msg.info.origin.position.y)))


def _radii(run: BagRun, n: int) -> NDArray[np.float64]:
    try:
        data = yaml.safe_load(run.manifest.get('scenario', '')) or {}
        radius = data.get('robots', {}).get('radius', [0.3])
        radius = radius if isinstance(radius, list) else [radius]
    except (yaml.YAMLError, AttributeError):
        radius = [0.3]
    return np.array([float(radius[i % len(radius)]) for i in range(n)])


def metrics(run: BagRun) -> dict[str, Any]:
    """Every metric of a run that its bag gives (see ``swarm analyze``)."""
    robots = sorted(run.truth)
    n = len(robots)
    last = run.status[-1] if run.status else None
    k = min(len(run.truth[i]) for i in robots) if robots else 0
    pos = np.stack([run.truth[i][:k, 1:3] for i in robots], axis=1) if k else np.zeros((0, 0, 2))
    per_robot = {int(i): float(np.sum(ieee_arrays.hypot(*np.diff(run.truth[i][:, 1:3], axis=0).T)))
                 for i in robots}
    radii = _radii(run, n)
    wall_clear = robot_gap = float('inf')
    if run.grid is not None and k:
        grid = occupancy_of(run.grid)
        d = wall_distance(grid, pos.reshape(-1, 2), 5.0).reshape(k, n) - radii[None, :]
        wall_clear = float(d.min())
    if n > 1 and k:
        diff = pos[:, :, None, :] - pos[:, None, :, :]
        gap = (ieee_arrays.hypot(diff[..., 0], diff[..., 1]) - radii[None, :, None]
               - radii[None, None, :])
        gap[:, np.arange(n), np.arange(n)] = np.inf
        robot_gap = float(gap.min())
    first = -1
    for states in run.fusion.values():
        for st in states:
            if st.event_code and (first < 0 or st.step < first):
                first = int(st.step)
    corr = None
    arr = np.concatenate([a[:, 1:] for a in fusion_against_distance(run).values()]) \
        if run.fusion else np.zeros((0, 2))
    if len(arr) > 2:
        ranks = np.argsort(np.argsort(arr, axis=0), axis=0).astype(float)
        corr = float(np.corrcoef(ranks[:, 0], ranks[:, 1])[0, 1])
    return {
        'found': bool(last.found) if last else False,
        'finder': int(last.finder_id) if last else -1,
        'steps': int(last.step) if last else 0,
        'sim_time_s': round(float(last.sim_time), 6) if last else 0.0,
        'first_detection_step': first,
        'distance_per_robot_m': {str(i): round(v, 3) for i, v in per_robot.items()},
        'total_distance_m': round(sum(per_robot.values()), 3),
        # None: nothing within 5 m of any robot (walls) or a single robot.
        'min_wall_clearance_m': round(wall_clear, 4) if np.isfinite(wall_clear) else None,
        'min_robot_gap_m': round(robot_gap, 4) if np.isfinite(robot_gap) else None,
        'contacts': int(last.collisions) if last else 0,
        'wall_contacts': int(last.wall_contacts) if last else 0,
        'robot_contacts': int(last.robot_contacts) if last else 0,
        # Distinct beacons: a fusion node's resend of its step's beacon (the world had not
        # stepped in beacon_resend_s, as at a run's end) is the same bytes, counted once.
        'beacons_sent': run.beacons,
        'beacons_resent': run.topics.get('/swarm/neighbourhood', 0) - run.beacons,
        'beacons_delivered': run.delivered,
        'beacons_rejected': sum(int(states[-1].beacons_rejected)
                                for states in run.fusion.values() if states),
        'fusion_distance_rank_correlation': None if corr is None else round(corr, 4),
        'robots_lost': [int(i) for i in last.robots_lost] if last else [],
        'topics': run.topics,
    }
