"""The errors of swarm_pso_apf."""

from __future__ import annotations

__all__ = ['MotionError']


class MotionError(Exception):
    """An invalid value reached swarm_pso_apf; the message names it."""
