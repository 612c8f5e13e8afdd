"""The errors of swarm_fusion."""

from __future__ import annotations

__all__ = ['FusionError']


class FusionError(Exception):
    """An invalid value reached swarm_fusion; the message names it."""

