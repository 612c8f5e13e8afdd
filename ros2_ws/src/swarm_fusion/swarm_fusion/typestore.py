"""The rosbags typestore of the swarm: ROS 2 Jazzy's message types plus every swarm_msgs type,
read from its .msg files. The bag tools write and read bags with it, and the nodes decode their
inputs with it (:mod:`swarm_fusion.ros.cdr`). Pure: rosbags only, no rclpy."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ['swarm_typestore']


def _msg_dir() -> Path:
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('swarm_msgs')) / 'msg'
    except Exception:  # no ament index: the source tree next to this package
        return Path(__file__).resolve().parents[2] / 'swarm_msgs' / 'msg'


@lru_cache(maxsize=1)
def swarm_typestore() -> Typestore:
    """Jazzy's message types and every swarm_msgs type, for writing and reading bags."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(_msg_dir().glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'swarm_msgs/msg/{path.stem}'))
    store.register(types)
    return store
