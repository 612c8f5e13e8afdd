"""A run's bag, read back: the rosbags reader that ``swarm play`` and ``swarm rerun`` open a
rosbag2 directory with (rosbag2 and its ``ros2 bag`` are not on the package registry)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from swarm_sim.errors import SimError

__all__ = ['open_bag']


def open_bag(path: Path) -> Any:
    """A rosbags reader of the rosbag2 directory ``path`` (opened), or one clear error."""
    from rosbags.rosbag2 import Reader

    if not (path / 'metadata.yaml').exists():
        msg = f'{path}: not a rosbag2 directory (no metadata.yaml)'
        raise SimError(msg)
    reader = Reader(path)
    try:
        reader.open()
    except Exception as err:  # rosbags raises its own errors for damaged bags
        msg = f'{path}: cannot read the bag: {err}'
        raise SimError(msg) from None
    return reader
