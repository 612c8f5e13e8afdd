"""What the robot's nodes read out of their sensor messages, written once for all of them."""

from __future__ import annotations

import math

import numpy as np
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan

from swarm_pso_apf.apf import scan_to_sensors
from swarm_pso_apf.geometry import yaw_of

__all__ = ['free_of', 'pose_of', 'sensors_of']


def pose_of(msg: Odometry) -> tuple[float, float, float]:
    """(x, y, heading) of an odometry message (possibly not finite: the caller checks). A
    quaternion with a non-finite part has no heading (NaN), even where its atan2 would give
    one (z = inf, w = 1e17: 3 pi / 4)."""
    p = msg.pose.pose
    q = p.orientation
    if not all(math.isfinite(v) for v in (q.x, q.y, q.z, q.w)):
        return p.position.x, p.position.y, math.nan
    return p.position.x, p.position.y, yaw_of(q.x, q.y, q.z, q.w)


def sensors_of(msg: LaserScan, yaw: float = 0.0, reach: float = math.inf) -> np.ndarray:
    """The 16 Table-1 sensor readings (16,) of any planar scan (:func:`scan_to_sensors`) whose
    frame is turned by ``yaw`` (rad) from the robot's base frame (a lidar mounted backwards:
    pi), returns beyond ``reach`` (the sensors' S_R: a lidar sees much farther) none (+inf).
    A scan whose range_max is ``reach`` as float32 (the world's) keeps its own."""
    limit = float(msg.range_max)
    if limit > np.float32(reach):
        limit = reach
    return scan_to_sensors(msg.angle_min + yaw, msg.angle_increment,
                           np.asarray(msg.ranges, dtype=np.float64), msg.range_min, limit)


def free_of(msg: OccupancyGrid) -> tuple[np.ndarray, tuple[float, float], float]:
    """(free cells (rows, cols) bool, origin (m), resolution (m)) of a map message: free where
    the occupancy is 0 (unknown and occupied are not). ValueError when data and size differ."""
    free = np.asarray(msg.data, dtype=np.int16).reshape(msg.info.height, msg.info.width) == 0
    origin = (float(msg.info.origin.position.x), float(msg.info.origin.position.y))
    return free, origin, float(msg.info.resolution)
