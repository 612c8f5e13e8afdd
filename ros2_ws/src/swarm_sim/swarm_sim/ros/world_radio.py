"""The ``world`` node's radio: which beacons of /swarm/neighbourhood it takes and relays.

A beacon is read and checked raw, without building the message first (a flood of bad beacons
then costs microseconds each, :func:`swarm_fusion.ros.beacons.parse_beacon`); only the ones
that pass are decoded. The radio relays genuine beacons only, and one copy of each.
"""

from __future__ import annotations

from swarm_fusion.ros.beacons import BeaconSigner, parse_beacon

from swarm_sim.ros.world_summary import Counters

__all__ = ['Radio']


class Radio:
    """The checks of the beacons the robots send, with what the radio took of each sender."""

    def __init__(self, n: int, signer: BeaconSigner, counters: Counters) -> None:
        self.n = n
        self.signer = signer
        self.counters = counters
        self.taken: dict[int, tuple[int, int]] = {}  # sender: (step, timestamp) last taken

    def takes(self, raw: bytes, step: int | None) -> bool:
        """Whether the radio takes the serialized beacon ``raw``: well formed, from a robot
        of the run, genuine, no copy of the one last taken from its sender and, in lockstep
        (``step``: the world's step; None in realtime), of this step. A beacon taken is the
        one last taken from its sender; one refused is counted by why."""
        b = parse_beacon(raw)
        c = self.counters
        if b is None:
            c.radio_rejected['malformed'] = c.radio_rejected.get('malformed', 0) + 1
            return False
        if not 0 <= b.robot_id < self.n:
            c.beacons_unknown += 1
            return False
        reason = self.signer.raw_rejection(b)
        if reason in (None, 'replayed') and self.taken.get(b.robot_id) == (b.step, b.timestamp_ns):
            # The beacon this radio already took from that sender, again (a resend: the robot
            # had not seen the world step yet): relayed once, answered once.
            c.beacons_duplicate += 1
            return False
        if reason is not None:  # the radio relays genuine beacons only
            c.radio_rejected[reason] = c.radio_rejected.get(reason, 0) + 1
            return False
        if step is not None and b.step != step:
            c.beacons_late += 1
            return False
        self.taken[b.robot_id] = (b.step, b.timestamp_ns)
        return True
