"""The ``world`` node's /swarm/markers: the run for a viewer (robots, target, its detection
ranges, and each robot's expected position and bests).

The markers are made once (:func:`first_markers`; a Marker costs tens of microseconds to build)
and refilled with the run as it stands (:func:`refill_markers`): the target and its rings do not
move.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from swarm_msgs.msg import FusionState
from visualization_msgs.msg import Marker, MarkerArray

from swarm_sim.scenario.scenario import Scenario
from swarm_sim.sim.world import World

__all__ = ['first_markers', 'refill_markers']


def refill_markers(out: MarkerArray, w: World, expected: np.ndarray,
                   bests: list[FusionState | None], stamp: Any) -> MarkerArray:
    """``out`` (made by :func:`first_markers`) with the run as it is now: each robot's true
    position and whether it is live, the finite ``expected`` positions, the personal and
    neighbourhood ``bests`` heard, every marker stamped ``stamp``."""
    robots, exp, best, nbest = out.markers[:w.n], *out.markers[-3:]
    for i, mk in enumerate(robots):
        mk.pose.position.x, mk.pose.position.y = float(w.truth[i, 0]), float(w.truth[i, 1])
        mk.color.r, mk.color.g, mk.color.b = (0.1, 0.4, 0.9) if w.alive[i] else \
            (0.5, 0.5, 0.5)
    exp.points = [Point(x=float(e[0]), y=float(e[1])) for e in expected
                  if np.isfinite(e).all()]
    heard = [f for f in bests if f is not None]
    best.points = [Point(x=f.personal_best.x, y=f.personal_best.y) for f in heard]
    nbest.points = [Point(x=f.neighbourhood_best.x, y=f.neighbourhood_best.y)
                    for f in heard]
    for mk in out.markers:
        mk.header.stamp = stamp
    return out


def first_markers(s: Scenario, n: int) -> MarkerArray:
    """The markers of a run of scenario ``s`` with ``n`` robots, their constant fields set:
    one cylinder a robot, the target, three rings (its capture radius, the RF and the call
    detection ranges) and the sphere lists of the expected positions and the bests."""
    out = MarkerArray()

    def marker(ns: str, mid: int, kind: int, colour: tuple[float, float, float, float]
               ) -> Marker:
        mk = Marker(ns=ns, id=mid, type=kind, action=Marker.ADD)
        mk.header.frame_id = 'map'
        mk.color = ColorRGBA(r=colour[0], g=colour[1], b=colour[2], a=colour[3])
        mk.pose.orientation.w = 1.0
        return mk

    for i in range(n):
        r = float(s.radii[i])
        mk = marker('robots', i, Marker.CYLINDER, (0.1, 0.4, 0.9, 1.0))
        mk.pose.position.z = 0.1
        mk.scale.x = mk.scale.y = 2 * r
        mk.scale.z = 0.2
        out.markers.append(mk)
    tgt = marker('target', 0, Marker.SPHERE, (0.9, 0.1, 0.1, 1.0))
    tgt.pose.position = Point(x=s.target.position[0], y=s.target.position[1], z=0.3)
    tgt.scale.x = tgt.scale.y = tgt.scale.z = 0.6
    out.markers.append(tgt)
    for mid, (radius, colour) in enumerate(((s.target.capture_radius, (0.9, 0.1, 0.1, 0.8)),
                                            (s.signals.rf.detection_range,
                                             (0.2, 0.7, 0.2, 0.5)),
                                            (s.signals.call.detection_range,
                                             (0.9, 0.6, 0.1, 0.5)))):
        ring = marker('ranges', mid, Marker.LINE_STRIP, colour)
        ring.scale.x = 0.1
        for a in np.linspace(0, 2 * np.pi, 73):
            ring.points.append(Point(x=s.target.position[0] + radius * math.cos(a),
                                     y=s.target.position[1] + radius * math.sin(a)))
        out.markers.append(ring)
    for ns, colour in (('expected_positions', (0.1, 0.8, 0.9, 0.9)),
                       ('personal_bests', (0.9, 0.8, 0.1, 0.9)),
                       ('neighbourhood_bests', (0.9, 0.2, 0.8, 0.9))):
        mk = marker(ns, 0, Marker.SPHERE_LIST, colour)
        mk.scale.x = mk.scale.y = mk.scale.z = 0.3
        out.markers.append(mk)
    return out
