"""The errors of swarm_sim."""

from __future__ import annotations

__all__ = ['SimError']


class SimError(Exception):
    """An invalid value reached swarm_sim; the message names it."""
