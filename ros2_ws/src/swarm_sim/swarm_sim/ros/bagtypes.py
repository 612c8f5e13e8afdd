"""The rosbags typestore of a run: ROS 2 Jazzy's types plus swarm_msgs, from its .msg files.

The store itself lives with the nodes that decode their inputs with it
(:mod:`swarm_fusion.ros.cdr`); this module keeps the name the bag tools import.
"""

from __future__ import annotations

from swarm_fusion.ros.cdr import swarm_typestore

__all__ = ['swarm_typestore']
