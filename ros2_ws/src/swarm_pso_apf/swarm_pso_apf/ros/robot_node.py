"""The ``robot`` executable: one robot's fusion and controller nodes in one process.

What a real robot of the swarm runs (``ros2 run swarm_pso_apf robot --ros-args
-r __ns:=/robot_3 -p robot_id:=3``); both nodes read the process's parameters. With the
robust-fusion strategy (``localise``) the robot also runs the ``localiser`` executable, with
the same arguments, and both nodes take ``odom_topic: localised``.
"""

from __future__ import annotations

from swarm_fusion.ros.fusion_node import FusionNode
from swarm_fusion.ros.node_tools import run_nodes

from swarm_pso_apf.ros.controller_node import ControllerNode

__all__ = ['main']


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``robot`` executable."""
    return run_nodes([FusionNode, ControllerNode], args, name='robot: error')
