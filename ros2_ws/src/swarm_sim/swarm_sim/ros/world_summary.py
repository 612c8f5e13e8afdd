"""What the ``world`` node counts during a run, and the run's summary (``summary.json``): the
outcome of the world (:class:`~swarm_sim.world.outcome.RunResult`) and what only the graph
knows (answers rejected, beacons the radio refused, a realtime run's missed deadlines)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from swarm_sim.sim.world import World

__all__ = ['Counters', 'run_summary']


@dataclass
class Counters:
    """What the world counts of the robots' answers and, in realtime, of its own ticks."""

    cmd_rejected: int = 0
    beacons_late: int = 0
    beacons_duplicate: int = 0  # copies of a beacon already taken (a robot's resend)
    beacons_unknown: int = 0
    radio_rejected: dict[str, int] = field(default_factory=dict)  # by signing reason
    extra: dict[str, int] = field(default_factory=dict)
    # realtime mode: steps whose 100 ms (dt) deadline was missed
    ticks: int = 0
    ticks_late: int = 0  # the world itself fell behind: a tick came more than dt / 2 late
    stale_commands: int = 0  # a live robot's command for the step had not arrived at the tick
    steps_missed: int = 0  # steps with a late tick or at least one stale command


def run_summary(world: World, mode: str, started: bool, waiting_for: list[str], c: Counters,
                undecodable: int, signing: str, t_start: float) -> dict[str, Any]:
    """The summary of a run of ``world`` in ``mode``, with the counters ``c``, the answers that
    did not decode, the radio's ``signing`` and the wall time since ``t_start`` (monotonic);
    a run not ``started`` (still waiting for its nodes) has run nothing and names what it
    was ``waiting_for``."""
    waiting = {} if started else {'waiting_for': waiting_for}
    return {
        **world.result().as_dict(), 'mode': mode, 'started': started,
        **waiting,
        'cmd_vel_rejected': c.cmd_rejected, 'beacons_late': c.beacons_late,
        'beacons_duplicate': c.beacons_duplicate,
        'beacons_unknown_sender': c.beacons_unknown,
        'answers_undecodable': undecodable,
        'signing': signing,
        'beacons_rejected_by_radio': dict(c.radio_rejected),
        'wall_time_s': round(time.monotonic() - t_start, 3),
        **({'deadline': {
            'steps': c.ticks, 'steps_missed': c.steps_missed, 'ticks_late': c.ticks_late,
            'stale_commands': c.stale_commands,
            'missed_fraction': round(c.steps_missed / max(1, c.ticks), 4),
        }} if mode == 'realtime' else {}),
    }
