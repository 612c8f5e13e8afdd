"""The QoS profiles of the swarm's topics, named once (nav2's convention), for every package.

* ``STEP``: the per-step streams of the lockstep graph (odom, scan, signals, neighbours,
  fusion, beacons, cmd_vel): reliable and keep-all, so that no message is lost even for a
  subscriber that falls behind (the recorder, on two busy cores): the writer keeps what is
  not yet acknowledged instead of overwriting it. A reliable publisher also serves
  best-effort subscribers (RViz, Foxglove, a fleet's tools).
* ``SENSOR_BEST_EFFORT``: what a node subscribes with when its ``sensor_qos`` parameter is
  ``best_effort``, to take sensor streams from a real robot's best-effort drivers.
* ``LATCHED``: static data (the map, the run manifest): reliable, transient local, depth 1.
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

__all__ = ['LATCHED', 'ROBOT_LINK', 'SENSOR_BEST_EFFORT', 'STEP', 'pose_qos', 'radio_qos',
           'sensor_qos']

STEP = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.VOLATILE)
SENSOR_BEST_EFFORT = qos_profile_sensor_data
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


#: A robot's own links between its nodes (the localiser's pose to the fusion and the
#: controller; the fusion's state, published so for any transient-local reader): reliable, and
#: transient local with a deep history, so that a node whose subscription is matched late
#: (processes starting side by side) still gets the first steps' messages instead of waiting
#: for ever for step 0. Volatile subscribers (the recorder, the controller's fusion input)
#: match it too.
ROBOT_LINK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


def radio_qos(robots: int) -> QoSProfile:
    """The radio's subscription to ``/swarm/neighbourhood`` (the world node's): reliable and
    keep-last, room for 16 steps of every robot's beacons and 4,096 more (most of a second
    of the test's flood). What a flood can queue in the radio is bounded by it; when a flood
    outruns the radio, DDS drops the oldest samples, genuine ones too, and the robots send
    their step's beacon again (``beacon_resend_s``) until the world steps."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=16 * robots + 4096,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def pose_qos(topic: str, name: str) -> QoSProfile:
    """The subscription profile of a node's pose topic: the localiser's ``localised``
    :data:`ROBOT_LINK` (it publishes so), any other (the world's ``odom``, a fleet's own
    pose) by the ``sensor_qos`` parameter."""
    return ROBOT_LINK if topic == 'localised' else sensor_qos(name)


def sensor_qos(name: str) -> QoSProfile:
    """The subscription profile for a ``sensor_qos`` parameter value (reliable|best_effort)."""
    if name == 'reliable':
        return STEP
    if name == 'best_effort':
        return SENSOR_BEST_EFFORT
    msg = f"sensor_qos must be 'reliable' or 'best_effort', got {name!r}"
    raise ValueError(msg)
