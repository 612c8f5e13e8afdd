"""The run's topics, named once: what the world, the recorder and the launcher agree on."""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ['CMD_VEL_STAMPED', 'GLOBAL_TOPICS', 'LATCHED_TOPICS', 'LEGACY_GROUND_TRUTH',
           'READY_TOPIC', 'ROBOT_TOPICS', 'message_class', 'robot_ns', 'run_topics']

#: Topics of the whole run and their types. The ground truth is one message for the swarm
#: (bags of earlier versions have ``/robot_<id>/ground_truth`` Odometry instead; the analysis
#: reads both, see :data:`LEGACY_GROUND_TRUTH`).
GLOBAL_TOPICS: dict[str, str] = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/map': 'nav_msgs/msg/OccupancyGrid',
    '/swarm/manifest': 'std_msgs/msg/String',
    '/swarm/status': 'swarm_msgs/msg/SearchStatus',
    '/swarm/markers': 'visualization_msgs/msg/MarkerArray',
    '/swarm/neighbourhood': 'swarm_msgs/msg/Beacon',
    '/swarm/ground_truth': 'swarm_msgs/msg/GroundTruth',
    '/tf': 'tf2_msgs/msg/TFMessage',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}

#: Topics in every robot's namespace and their types.
ROBOT_TOPICS: dict[str, str] = {
    'odom': 'nav_msgs/msg/Odometry',
    'scan': 'sensor_msgs/msg/LaserScan',
    'signals': 'swarm_msgs/msg/SignalReadings',
    'neighbours': 'swarm_msgs/msg/BeaconArray',
    'fusion': 'swarm_msgs/msg/FusionState',
    'cmd_vel': 'geometry_msgs/msg/Twist',
    'controller_state': 'swarm_msgs/msg/ControllerState',
}

#: The recorder says here (latched, std_msgs/Empty) that it has matched every publisher of the
#: run; a world that waits for its recorder starts only then. Not recorded.
READY_TOPIC = '/swarm/recorder_ready'

#: Topics published once and kept for late joiners (transient local).
LATCHED_TOPICS = frozenset({'/map', '/swarm/manifest'})


#: The per-robot ground-truth topic of bags recorded before /swarm/ground_truth.
LEGACY_GROUND_TRUTH = '/ground_truth'


def robot_ns(robot: int) -> str:
    """The namespace of robot ``robot``: ``/robot_<id>``."""
    return f'/robot_{robot}'


#: The type of ``cmd_vel`` from controllers with ``cmd_vel_stamped`` (nav2, ros2_control).
CMD_VEL_STAMPED = 'geometry_msgs/msg/TwistStamped'


def run_topics(robots: int, stamped: bool = False) -> dict[str, str]:
    """Every topic of a run with ``robots`` robots, with its type (``stamped``: the robots'
    ``cmd_vel`` is TwistStamped)."""
    out = dict(GLOBAL_TOPICS)
    for i in range(robots):
        for name, kind in ROBOT_TOPICS.items():
            out[f'{robot_ns(i)}/{name}'] = CMD_VEL_STAMPED if stamped and name == 'cmd_vel' \
                else kind
    return out


def message_class(kind: str) -> Any:
    """The Python message class of a type name such as ``nav_msgs/msg/Odometry``."""
    package, _, name = kind.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)
