"""``/diagnostics`` from a robot's nodes (diagnostic_msgs/DiagnosticArray, REP 107's topic).

Every node of a robot (fusion, controller, localiser) publishes one DiagnosticStatus a period
(``diagnostics_period``, 1 s of wall time by default) named ``<namespace>/<node>`` (for
instance ``robot_3/controller``), with ``hardware_id`` the robot's namespace. It gives, for each
input, the rate it came at over the period and the age of the newest one (wall time), and the
node's own figures (:meth:`Diagnostics.value`). The level:

* ERROR: an input never came, or came last more than ``ERROR_AFTER`` (10 s) ago, once the node
  has been up that long;
* WARN: an input came last more than its own staleness limit ago (``STALE_AFTER``: 1 s for the
  per-step streams, 2 s for the signals sampled every 0.4 s), or the node reports a problem of
  the period (beacons rejected, inputs dropped, commands held at zero);
* OK otherwise.

Node layer (rclpy); the pure modules never import this.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from swarm_fusion.ros.node_tools import declare

__all__ = ['ERROR', 'ERROR_AFTER', 'OK', 'STALE_AFTER', 'WARN', 'Diagnostics']

OK, WARN, ERROR = (int.from_bytes(DiagnosticStatus.OK, 'little'),
                   int.from_bytes(DiagnosticStatus.WARN, 'little'),
                   int.from_bytes(DiagnosticStatus.ERROR, 'little'))

#: Wall seconds after which an input counts as stale (WARN), by input; 1 s for any other.
STALE_AFTER = {'signals': 2.0}
#: Wall seconds of silence (or of never having heard an input) after which it is an ERROR.
ERROR_AFTER = 10.0


class Diagnostics:
    """A node's inputs watched and its status published on ``/diagnostics``.

    ``inputs``: the names of the inputs the node needs (each call to :meth:`seen` counts one);
    ``extra``: called each period for the node's own (key, value) pairs and the problems of
    the period (each one a WARN; text for the status message).
    """

    def __init__(self, node: Node, inputs: Iterable[str],
                 extra: Callable[[], tuple[list[tuple[str, str]], list[str]]] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.node = node
        self.clock = clock
        self.inputs = list(inputs)
        self.extra = extra
        self.count = dict.fromkeys(self.inputs, 0)
        self.last: dict[str, float | None] = dict.fromkeys(self.inputs, None)
        self.started = clock()
        self.period_start = self.started
        self.name = node.get_fully_qualified_name().lstrip('/')
        self.hardware_id = node.get_namespace().strip('/') or self.name
        period = float(declare(node, 'diagnostics_period', 1.0, 'seconds (wall time) between '
                               'two /diagnostics statuses of this node (0: none)', 0.0, 3600.0))
        self.pub = None
        if period > 0:
            self.pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
            node.create_timer(period, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def seen(self, name: str) -> None:
        """One message of input ``name`` came now."""
        self.count[name] += 1
        self.last[name] = self.clock()

    def status(self) -> DiagnosticStatus:
        """The status of the period that ends now (and a new period begins)."""
        now = self.clock()
        span = max(now - self.period_start, 1e-9)
        level, problems = OK, []
        values: list[tuple[str, str]] = []
        for name in self.inputs:
            last = self.last[name]
            age = None if last is None else now - last
            values.append((f'{name} rate (Hz)', f'{self.count[name] / span:.1f}'))
            values.append((f'{name} age (s)', 'never' if age is None else f'{age:.2f}'))
            if (age is None and now - self.started > ERROR_AFTER) or (
                    age is not None and age > ERROR_AFTER):
                level = ERROR
                problems.append(f'no {name}' if age is None else f'{name} stale')
            elif age is None or age > STALE_AFTER.get(name, 1.0):
                level = max(level, WARN)
                problems.append(f'no {name} yet' if age is None else f'{name} stale')
            self.count[name] = 0
        if self.extra is not None:
            more, warnings = self.extra()
            values += more
            if warnings:
                level = max(level, WARN)
                problems += warnings
        self.period_start = now
        return DiagnosticStatus(
            level=level.to_bytes(1, 'little'), name=self.name, hardware_id=self.hardware_id,
            message='; '.join(problems) if problems else 'OK',
            values=[KeyValue(key=k, value=v) for k, v in values])

    def publish(self) -> None:
        """Publish this period's status (the timer's callback)."""
        if self.pub is None:
            return
        msg = DiagnosticArray(status=[self.status()])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
