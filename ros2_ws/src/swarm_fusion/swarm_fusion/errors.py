"""The errors of the swarm packages: one base class, one subclass per package."""

from __future__ import annotations

__all__ = ['FusionError', 'SwarmError']


class SwarmError(Exception):
    """An invalid value reached one of the swarm packages; the message names it.

    swarm_fusion, swarm_pso_apf and swarm_sim each raise their own subclass, so a caller (the
    ``swarm`` command, a node) can catch every one of them as a ``SwarmError``.
    """


class FusionError(SwarmError):
    """An invalid value reached swarm_fusion; the message names it."""
