"""``swarm play``: a recorded run's bag republished into a graph, paced by its sim time.

rosbag2 and its ``ros2 bag play`` are not on the package registry; this does what a user of a
run's bag needs of it, with rclpy and rosbags. It publishes the recorded bytes as they are
(serialized publishing): nothing is decoded and encoded again on the way.
"""

from __future__ import annotations

import math
import os
import random
import re
import signal
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarm_sim.errors import SimError
from swarm_sim.progress import progress
from swarm_sim.ros.bags import open_bag
from swarm_sim.topics import LATCHED_TOPICS

__all__ = ['PlayOptions', 'PlayResult', 'play']


@dataclass(frozen=True)
class PlayOptions:
    """What ``swarm play`` was asked for."""

    rate: float = 1.0  # sim seconds per wall second
    start: float = 0.0  # skip what was recorded before this sim time (s); latched data kept
    topics: str | None = None  # a regular expression; only matching topics are played
    loop: bool = False
    delay: float = 1.0  # wall seconds between advertising and the first message (discovery)
    wait_for: tuple[str, ...] = ()  # topics that must have a subscriber before the first message
    wait_timeout: float = 60.0
    quiet: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate) and self.rate > 0):
            msg = f'--rate must be a positive number, got {self.rate}'
            raise SimError(msg)
        if not (math.isfinite(self.start) and self.start >= 0):
            msg = f'--start must be a non-negative number of seconds, got {self.start}'
            raise SimError(msg)
        if not (math.isfinite(self.delay) and self.delay >= 0):
            msg = f'--delay must be a non-negative number of seconds, got {self.delay}'
            raise SimError(msg)
        if self.topics is not None:
            try:
                re.compile(self.topics)
            except re.error as err:
                msg = f'--topics: not a regular expression: {self.topics!r} ({err})'
                raise SimError(msg) from None


@dataclass
class PlayResult:
    """What a play published."""

    published: dict[str, int] = field(default_factory=dict)
    passes: int = 0  # complete passes through the bag
    interrupted: bool = False
    sim_span_s: float = 0.0


def _qos_of(connection: Any) -> Any:
    """The profile a topic is republished with: latched (transient local) for the run's
    static data or what the bag says was offered transient local, else the per-step profile
    (reliable, keep all)."""
    from swarm_fusion.ros.qos import LATCHED, STEP

    if connection.topic in LATCHED_TOPICS:
        return LATCHED
    offered = getattr(getattr(connection, 'ext', None), 'offered_qos_profiles', '') or ''
    return LATCHED if 'transient_local' in str(offered).lower() else STEP


def _sim_times(reader: Any, connections: list[Any]) -> Iterator[tuple[Any, int, bytes, float]]:
    """Every message of ``connections`` in the bag's order with the sim time it belongs to:
    the last /clock at or before it (the world publishes /clock first in each step), or its
    log time from the first message on in a bag without /clock."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    has_clock = any(c.topic == '/clock' for c in reader.connections)
    wanted = {c.id for c in connections}
    clock_conns = [c for c in reader.connections if c.topic == '/clock']
    conns = list({c.id: c for c in [*connections, *clock_conns]}.values())
    sim = 0.0
    first_log: int | None = None
    for conn, log_time, raw in reader.messages(connections=conns):
        if first_log is None:
            first_log = log_time
        if conn.topic == '/clock':
            stamp = store.deserialize_cdr(raw, 'rosgraph_msgs/msg/Clock').clock
            sim = stamp.sec + stamp.nanosec * 1e-9
        elif not has_clock:
            sim = (log_time - first_log) * 1e-9
        if conn.id in wanted:
            yield conn, log_time, raw, sim


def play(bag: Path, opts: PlayOptions, on_start: Callable[[], None] | None = None
         ) -> PlayResult:
    """Republish ``bag`` into the ROS domain of the environment, paced by its sim time at
    ``opts.rate``, with its /clock (made from the log time for a bag that has none), topic
    names, types and QoS. Ctrl-C or SIGTERM stops it cleanly (``interrupted``)."""
    import rclpy
    from rclpy.duration import Duration
    from rosgraph_msgs.msg import Clock
    from swarm_fusion.ros.qos import STEP

    from swarm_sim.topics import message_class

    reader = open_bag(bag)
    try:
        pattern = re.compile(opts.topics) if opts.topics is not None else None
        chosen = [c for c in reader.connections
                  if pattern is None or pattern.search(c.topic) or c.topic == '/clock']
        if pattern is not None and not any(pattern.search(c.topic) for c in chosen):
            msg = f'--topics {opts.topics!r} matches no topic of {bag}'
            raise SimError(msg)
        has_clock = any(c.topic == '/clock' for c in reader.connections)
        total = sum(c.msgcount for c in chosen)
        os.environ.setdefault('ROS_DOMAIN_ID', '0')
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']),
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        result = PlayResult()
        stop = {'flag': False}

        def on_signal(signum: int, frame: Any) -> None:
            stop['flag'] = True

        old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
        node = rclpy.create_node(f'swarm_play_{random.SystemRandom().randint(0, 99999)}',
                                 context=context)
        try:
            pubs: dict[int, Any] = {}
            by_topic: dict[str, Any] = {}
            for c in chosen:
                if c.topic not in by_topic:
                    try:
                        kind = message_class(c.msgtype)
                    except (ImportError, AttributeError, ValueError):
                        msg = (f'{bag}: type {c.msgtype} of {c.topic} is not available here '
                               '(source the workspace of the run: scripts/env)')
                        raise SimError(msg) from None
                    by_topic[c.topic] = node.create_publisher(kind, c.topic, _qos_of(c))
                pubs[c.id] = by_topic[c.topic]
            clock_pub = by_topic.get('/clock') or node.create_publisher(Clock, '/clock', STEP)
            from swarm_sim.ros.old_messages import upgrades

            fix = upgrades(bag, chosen)  # an older layout's messages, as today's nodes take them
            if on_start is not None:
                on_start()
            _wait(opts.delay, stop)
            _wait_for_subscribers(by_topic, opts, stop)
            with progress(total=total * (1 if not opts.loop else 0) or None, desc='play',
                          unit='msg', disable=opts.quiet) as bar:
                while not stop['flag']:
                    _one_pass(reader, chosen, pubs, clock_pub, has_clock, opts, stop, result,
                              bar, fix)
                    result.passes += not stop['flag']
                    if not opts.loop:
                        break
            for pub in by_topic.values():  # the last messages reach every reader
                pub.wait_for_all_acked(Duration(seconds=2.0))
            result.interrupted = stop['flag']
        finally:
            node.destroy_node()
            rclpy.try_shutdown(context=context)
            for sig, handler in old.items():
                signal.signal(sig, handler)
    finally:
        reader.close()
    return result


def _wait_for_subscribers(by_topic: dict[str, Any], opts: PlayOptions,
                          stop: dict[str, bool]) -> None:
    """Block until every topic of ``opts.wait_for`` has a matched subscriber (discovery on a
    busy machine can take seconds; a volatile reader matched late misses what came before)."""
    missing = [t for t in opts.wait_for if t not in by_topic]
    if missing:
        msg = f'--wait-for: {", ".join(missing)} is not a played topic'
        raise SimError(msg)
    end = time.monotonic() + opts.wait_timeout
    while not stop['flag']:
        waiting = [t for t in opts.wait_for if by_topic[t].get_subscription_count() < 1]
        if not waiting:
            return
        if time.monotonic() > end:
            msg = (f'--wait-for: no subscriber of {", ".join(waiting)} after '
                   f'{opts.wait_timeout:g} s')
            raise SimError(msg)
        time.sleep(0.05)


def _wait(seconds: float, stop: dict[str, bool]) -> None:
    end = time.monotonic() + seconds
    while not stop['flag'] and (left := end - time.monotonic()) > 0:
        time.sleep(min(left, 0.05))


def _one_pass(reader: Any, chosen: list[Any], pubs: dict[int, Any], clock_pub: Any,
              has_clock: bool, opts: PlayOptions, stop: dict[str, bool], result: PlayResult,
              bar: Any, fix: dict[int, Any]) -> None:
    from rosgraph_msgs.msg import Clock
    from swarm_fusion.ros.node_tools import time_msg

    t0_wall: float | None = None
    sim0 = opts.start
    last_sim = -math.inf
    for conn, _, raw, sim in _sim_times(reader, chosen):
        if stop['flag']:
            return
        if sim < opts.start and conn.topic not in LATCHED_TOPICS:
            continue
        if t0_wall is None:
            t0_wall = time.monotonic()
            sim0 = max(opts.start, sim)
        if sim > last_sim:
            # Pace by sim time: this message's time comes (sim - sim0) / rate after the start.
            _wait(t0_wall + (sim - sim0) / opts.rate - time.monotonic(), stop)
            if stop['flag']:
                return
            if not has_clock:
                clock_pub.publish(Clock(clock=time_msg(sim)))
                result.published['/clock'] = result.published.get('/clock', 0) + 1
            last_sim = sim
        pubs[conn.id].publish(fix[conn.id](raw) if conn.id in fix else raw)
        result.published[conn.topic] = result.published.get(conn.topic, 0) + 1
        result.sim_span_s = max(result.sim_span_s, sim - sim0)
        bar.update(1)
