"""The errors of swarm_pso_apf."""

from __future__ import annotations

from swarm_fusion.errors import SwarmError

__all__ = ['MotionError']


class MotionError(SwarmError):
    """An invalid value reached swarm_pso_apf; the message names it."""
