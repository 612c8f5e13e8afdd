"""The errors of swarm_sim."""

from __future__ import annotations

from swarm_fusion.errors import SwarmError

__all__ = ['SimError']


class SimError(SwarmError):
    """An invalid value reached swarm_sim; the message names it."""
