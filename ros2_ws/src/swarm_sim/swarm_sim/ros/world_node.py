"""The ``world`` node: physics, sensors and the radio of one run (swarm_sim.sim.world.World).

Publishes ``/clock``, ``/map`` (transient local), ``/swarm/status``, ``/swarm/markers``,
``/swarm/manifest`` (transient local), ``/swarm/ground_truth`` (every live robot's true pose,
one message a step), ``/tf`` (tf2_msgs/TFMessage, every step: ``map -> robot_<id>/odom``, where
the robot's drifting odometry starts in the map, and ``robot_<id>/odom -> robot_<id>/base_link``,
its odometry; REP 105) and, per robot ``/robot_<id>/``: ``odom`` (its own drifting estimate,
Eq. 5), ``scan`` (16 rays, REP 117), ``signals`` (every sampling period) and ``neighbours``
(the beacons heard): what a robot's drivers and radio would give it. Subscribes per robot
``cmd_vel`` (Twist or TwistStamped, as the robot advertises it: :mod:`swarm_sim.ros.cmd_vel`),
``fusion`` and ``controller_state``, and ``/swarm/neighbourhood``.

``mode: lockstep``: step k + 1 is published when every live robot has answered step k (its
cmd_vel, its fusion state and, if that state says so, its beacon); a robot silent for
``lost_timeout`` seconds is marked lost (a pause of the world's own process, :data:`STALL`,
is not counted as its silence). ``mode: realtime``: the world steps every dt of wall
time with the latest commands (zero-order hold) and never waits for a robot: it serves any
that publishes ``cmd_vel``. With a recorder (``wait_for_recorder``) it waits before step 0 until
the recorder has subscribed to the world's own topics, at most :data:`RECORDER_WAIT` seconds
(logged), and the recorder records what the robots publish from when they appear.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Empty, String
from swarm_fusion.ros.cdr import subscribe_decoded
from swarm_fusion.ros.node_tools import declare, run_nodes, time_msg
from swarm_fusion.ros.qos import LATCHED, STEP, radio_qos
from swarm_msgs.msg import (
    Beacon,
    BeaconArray,
    ControllerState,
    FusionState,
    GroundTruth,
    SearchStatus,
    SignalReadings,
)
from swarm_pso_apf.geometry import quaternions_of
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from swarm_sim.errors import SimError
from swarm_sim.ros.cmd_vel import CLASSES, CmdVelInputs, velocity_of
from swarm_sim.ros.world_markers import first_markers, refill_markers
from swarm_sim.ros.world_messages import StepMessages, map_msg
from swarm_sim.ros.world_params import declare_faults, declare_signer, declare_world, make_world
from swarm_sim.ros.world_radio import Radio
from swarm_sim.ros.world_start import recorder_missing, robots_missing
from swarm_sim.ros.world_summary import Counters, run_summary
from swarm_sim.scenario.manifest import manifest
from swarm_sim.scenario.scenario import Scenario, uses_localiser
from swarm_sim.topics import READY_TOPIC, robot_ns
from swarm_sim.world.outcome import Faults
from swarm_sim.world.spatial import row_starts

__all__ = ['RECORDER_WAIT', 'STALL', 'WorldNode', 'main']

#: In real time, the longest the world waits for the recorder before step 0 (s).
RECORDER_WAIT = 10.0
#: Lockstep: a gap this long (s) between two of the world's checks for lost robots (run every
#: 0.1 s) is a pause of the world's own process (a kernel compiled in it, swapping, a stopped
#: terminal), not a silence of the robots: the time it lasted is not counted against them.
STALL = 1.0


@dataclass
class _Answers:
    cmd: tuple[float, float] | None = None
    fusion: FusionState | None = None
    beacon: Beacon | None = None

    def complete(self) -> bool:
        if self.cmd is None or self.fusion is None:
            return False
        return not self.fusion.broadcast or self.beacon is not None


class WorldNode(Node):
    """One run's world, stepped in lockstep or in real time."""

    def __init__(self, scenario: Scenario | None = None, **kwargs: Any) -> None:
        super().__init__('world', **kwargs)
        p = declare_world(self)
        self.mode, self.lost_timeout, self.start_timeout = p.mode, p.lost_timeout, \
            p.start_timeout
        self.wait_recorder, self.markers_every = p.wait_recorder, p.markers_every
        self.summary_file = p.summary_file
        self.signer = declare_signer(self)
        try:
            faults = declare_faults(self, p.kill)
            s, self.world = make_world(scenario, p, faults)
        except SimError as err:
            raise ValueError(str(err)) from err
        self.scenario = s
        self.localised = uses_localiser(s)  # each robot has a localiser to wait for
        self.exploring = s.motion.search == 'explore'  # its controller takes neighbours too
        self.dt = s.run.dt
        self.n = self.world.n
        self.counters = Counters()
        self.undecodable = 0  # robot answers that were no message of their type (cdr.py)
        self.finished = False
        self.started = False
        self.answers: list[_Answers] = [_Answers() for _ in range(self.n)]
        self.waiting: set[int] = set()  # live robots that have not answered the step yet
        self.last_heard = np.full(self.n, time.monotonic())
        self.last_check = time.monotonic()
        self.outbox: list[Beacon] = []  # beacons of the current step, delivered at the next
        self.radio = Radio(self.n, self.signer, self.counters)
        self.latest_cmd = np.zeros((self.n, 2))
        self.fresh_cmd = np.zeros(self.n, dtype=bool)
        self.last_tick = 0.0
        self.expected = np.full((self.n, 2), np.nan)
        self.bests: list[FusionState | None] = [None] * self.n
        self._marker_msg: MarkerArray | None = None

        self._advertise()
        self._connect_robots()
        # Every template made now, not in step 0 (some 40 ms for 30 robots: a realtime run's
        # first ticks would be late).
        self.msgs = StepMessages(s, self.n)
        self._listen()
        self._publish_static(faults)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.t_start = time.monotonic()
        self.graph_timer = self.create_timer(0.05, self._wait_for_graph, clock=self.wall)
        self.step_timer = None
        self.ready_since: float | None = None

    def _advertise(self) -> None:
        """The world's own topics."""
        self.pub_clock = self.create_publisher(ClockMsg, '/clock', STEP)
        self.pub_map = self.create_publisher(OccupancyGrid, '/map', LATCHED)
        self.pub_manifest = self.create_publisher(String, '/swarm/manifest', LATCHED)
        self.pub_status = self.create_publisher(SearchStatus, '/swarm/status', STEP)
        self.pub_markers = self.create_publisher(MarkerArray, '/swarm/markers', STEP)
        self.pub_truth = self.create_publisher(GroundTruth, '/swarm/ground_truth', STEP)
        self.pub_tf = self.create_publisher(TFMessage, '/tf', STEP)

    def _connect_robots(self) -> None:
        """Each robot's topics: what the world gives it and what it answers with."""
        self.pubs: list[dict[str, Any]] = []
        for i in range(self.n):
            ns = robot_ns(i)
            self.pubs.append({
                'odom': self.create_publisher(Odometry, f'{ns}/odom', STEP),
                'scan': self.create_publisher(LaserScan, f'{ns}/scan', STEP),
                'signals': self.create_publisher(SignalReadings, f'{ns}/signals', STEP),
                'neighbours': self.create_publisher(BeaconArray, f'{ns}/neighbours', STEP),
            })
            # The robots' answers, taken raw and decoded by rosbags (swarm_fusion.ros.cdr).
            subscribe_decoded(self, FusionState, f'{ns}/fusion',
                              lambda m, i=i: self._on_fusion(i, m), STEP)
            subscribe_decoded(self, ControllerState, f'{ns}/controller_state',
                              lambda m, i=i: self._on_controller(i, m), STEP)

        stamped = bool(declare(self, 'cmd_vel_stamped', False, "the robots' cmd_vel is "
                               'TwistStamped at first (each robot then as it advertises it)'))
        self.cmd_inputs = CmdVelInputs(
            self, [f'{robot_ns(i)}/cmd_vel' for i in range(self.n)], stamped,
            lambda i, kind: subscribe_decoded(self, CLASSES[kind], f'{robot_ns(i)}/cmd_vel',
                                              lambda m, i=i: self._on_cmd(i, m), STEP))

    def destroy_node(self) -> None:
        inputs = getattr(self, 'cmd_inputs', None)
        if inputs is not None:
            inputs.close()
        super().destroy_node()

    def _listen(self) -> None:
        """The robots' beacons (the radio) and the recorder's word that it listens."""
        # Raw: a beacon is read and checked without building the message first (a flood of
        # bad beacons then costs microseconds each); only the ones that pass are decoded.
        self.create_subscription(Beacon, '/swarm/neighbourhood', self._on_raw_beacon,
                                 radio_qos(self.n), raw=True)
        self.recorder_ready = False
        self.create_subscription(Empty, READY_TOPIC, self._on_recorder_ready, LATCHED)

    def _publish_static(self, faults: Faults) -> None:
        """/map and /swarm/manifest, once (latched)."""
        s = self.scenario
        self.pub_map.publish(map_msg(s.grid))
        self.manifest_text = manifest(
            s.path, s.seed, self.mode, self.n, s.run.max_steps,
            {'beacon_loss': faults.beacon_loss, 'occlusion': faults.occlusion,
             'sensor_dropout': faults.sensor_dropout, 'kill': list(faults.kill),
             'kill_at_step': faults.kill_at_step}, strategy=s.strategy, world=s.world)
        self.pub_manifest.publish(String(data=self.manifest_text))

    # --- start-up: wait until every robot (and the recorder) is there ---------------------------

    def missing(self) -> list[str]:
        """What the world still waits for before step 0: in lockstep every robot and the
        recorder (matched to the robots' topics too); in realtime only the recorder, on the
        world's own topics (a robot may never come, or publish only cmd_vel)."""
        realtime = self.mode == 'realtime'
        out = robots_missing(self, 0 if realtime else self.n, self.localised, self.exploring)
        if self.wait_recorder:
            mine = [self.pub_clock, self.pub_status, self.pub_markers, self.pub_truth, self.pub_tf,
                    *(p for pubs in self.pubs for p in pubs.values())]
            if realtime:
                if any(p.get_subscription_count() < 1 for p in mine):
                    out.append('recorder')
            elif recorder_missing(self, self.n, mine, self.recorder_ready):
                out.append('recorder')
        return out

    def _on_recorder_ready(self, msg: Empty) -> None:
        self.recorder_ready = True

    def _wait_for_graph(self) -> None:
        if self.started:
            return
        missing = self.missing()
        waited = time.monotonic() - self.t_start
        if not missing and self.ready_since is None:
            self.ready_since = time.monotonic()  # let discovery settle before step 0
        if missing:
            self.ready_since = None
        elif time.monotonic() - self.ready_since < 0.5:
            return
        limit = min(self.start_timeout, RECORDER_WAIT) if self.mode == 'realtime' \
            else self.start_timeout
        if missing and waited < limit:
            if int(waited * 20) % 100 == 99:
                self.get_logger().info(f'waiting for {", ".join(missing)}')
            return
        if missing and self.mode == 'realtime':
            self.get_logger().warning(f'realtime: no recorder on every topic after {limit:.0f} '
                                      's; stepping without waiting for it')
        elif missing:
            self.get_logger().error(f'after {self.start_timeout:.0f} s still missing: '
                                    f'{", ".join(missing)}; they are marked lost')
            for name in missing:
                if name.startswith('robot_'):
                    self.world.mark_lost(int(name.split('_')[1]))
        self.started = True
        self.graph_timer.cancel()  # started: the graph is not waited for again
        self.t_start = time.monotonic()
        if self.mode == 'realtime':
            self.step_timer = self.create_timer(self.dt, self._realtime_tick, clock=self.wall)
            self.last_tick = time.monotonic()
            self._publish_step()
        else:
            self.create_timer(0.1, self._check_lost, clock=self.wall)
            self._publish_step()

    # --- inputs ----------------------------------------------------------------------------------

    def _on_cmd(self, i: int, msg: Any) -> None:
        v, w = velocity_of(msg)
        if not (math.isfinite(v) and math.isfinite(w)) or abs(v) > 1e3 or abs(w) > 1e3:
            self.counters.cmd_rejected += 1
            self.get_logger().warning(f'robot_{i}: implausible cmd_vel ({v}, {w}) ignored '
                                      f'({self.counters.cmd_rejected} so far)',
                                      throttle_duration_sec=5.0)
            v, w = 0.0, 0.0
        self.latest_cmd[i] = (v, w)
        self.fresh_cmd[i] = True
        self.last_heard[i] = time.monotonic()
        if self.mode == 'lockstep' and self.answers[i].cmd is None:
            self.answers[i].cmd = (v, w)
            self._maybe_advance(i)

    def _on_fusion(self, i: int, msg: FusionState) -> None:
        self.bests[i] = msg
        self.last_heard[i] = time.monotonic()
        if self.mode == 'lockstep' and msg.step == self.world.step:
            self.answers[i].fusion = msg
            self._maybe_advance(i)

    def _on_controller(self, i: int, msg: ControllerState) -> None:
        p = msg.expected_position
        if math.isfinite(p.x) and math.isfinite(p.y):
            self.expected[i] = (p.x, p.y)
        self.world.generations[i] = max(int(self.world.generations[i]), int(msg.generations))

    def _on_raw_beacon(self, raw: bytes) -> None:
        if self.radio.takes(raw, self.world.step if self.mode == 'lockstep' else None):
            self._on_beacon(deserialize_message(raw, Beacon))

    def _on_beacon(self, msg: Beacon) -> None:
        """A beacon that passed :meth:`_on_raw_beacon`'s checks: this step's answer of its
        sender (lockstep) and, in every mode, relayed with the step's others."""
        self.outbox.append(msg)
        self.signer.accept(msg)
        if self.mode == 'lockstep':
            self.answers[int(msg.robot_id)].beacon = msg
            self._maybe_advance(int(msg.robot_id))

    # --- stepping --------------------------------------------------------------------------------

    def _maybe_advance(self, robot: int | None = None) -> None:
        """Step once every live robot has answered. ``robot``: the one that just sent
        something (only its answer is looked at again: a step's answers then cost O(N), not
        O(N^2)); None: look at every robot still waited for (one may have been lost)."""
        if self.finished or not self.started:
            return
        for i in list(self.waiting) if robot is None else list(self.waiting & {robot}):
            if not self.world.alive[i] or self.answers[i].complete():
                self.waiting.discard(i)
        if self.waiting:
            return
        v = np.array([a.cmd[0] if a.cmd else 0.0 for a in self.answers])
        w = np.array([a.cmd[1] if a.cmd else 0.0 for a in self.answers])
        self._advance(v, w)

    def _check_lost(self) -> None:
        now = time.monotonic()
        gap, self.last_check = now - self.last_check, now
        if gap > STALL:  # the world itself did not run: the robots could not be heard either
            self.last_heard += gap
        if self.finished or not self.started:
            return
        # A robot's first step also loads what it computes with (the map's planning graph, the
        # compiled kernels), which on a busy machine can take longer than a step: it has the
        # start timeout for step 0, the lost timeout from then on.
        limit = max(self.lost_timeout, self.start_timeout) if self.world.step == 0 \
            else self.lost_timeout
        for i in range(self.n):
            if self.world.alive[i] and not self.answers[i].complete() \
                    and now - self.last_heard[i] > limit:
                self.world.mark_lost(i)
                self.get_logger().warning(f'robot_{i} did not answer step {self.world.step} '
                                          f'within {limit} s: marked lost')
        self._maybe_advance()

    def _realtime_tick(self) -> None:
        if self.finished:
            return
        now, c = time.monotonic(), self.counters
        late = now - self.last_tick > 1.5 * self.dt
        stale = int(np.sum(self.world.alive & ~self.fresh_cmd))
        c.ticks += 1
        c.ticks_late += int(late)
        c.stale_commands += stale
        c.steps_missed += int(late or stale > 0)
        self.last_tick = now
        self.fresh_cmd[:] = False
        self._advance(self.latest_cmd[:, 0].copy(), self.latest_cmd[:, 1].copy())

    def _advance(self, v: np.ndarray, w: np.ndarray) -> None:
        # The step's beacons, in sender order (the order they arrived in is the network's).
        outbox = sorted(self.outbox, key=lambda b: int(b.robot_id))
        self.outbox = []
        self.world.transmit(np.array([b.robot_id for b in outbox], dtype=np.int64), outbox)
        alive = self.world.alive.copy()
        self.world.advance(v, w)
        for robot in np.flatnonzero(alive & ~self.world.alive):
            self.get_logger().warning(f'robot_{robot} killed at step {self.world.step}')
        self.answers = [_Answers() for _ in range(self.n)]
        now = time.monotonic()
        self.last_heard = np.maximum(self.last_heard, now)
        self._publish_step()

    def _publish_step(self) -> None:
        w, k = self.world, self.world.step
        stamp = time_msg(k * self.dt)
        sec, nanosec = stamp.sec, stamp.nanosec
        self.pub_clock.publish(self.msgs.clock_bytes.fill(sec, nanosec))
        obs = w.observe()
        heard, inbox = obs.heard, obs.inbox or []
        # heard is sorted by receiver: robot i's beacons are one slice of it.
        cut = row_starts(heard[:, 0], self.n)
        live = np.flatnonzero(w.alive)
        self.waiting = set(live.tolist())  # the robots whose answers to step k are due
        odometry, ranges, commands = (obs.odometry.tolist(), obs.ranges.tolist(),
                                      self.latest_cmd.tolist())
        qz, qw = quaternions_of(obs.odometry[:, 2])
        # The robots' messages first: each robot starts its step as soon as its odometry is
        # out, while the world goes on with the next robot's and then with what only the
        # recorder and the viewers take (ground truth, /tf, status, markers). Each robot's
        # messages are sent as bytes from their templates, but for the beacons it heard (a
        # message kept and refilled: publishing serialises it there and then).
        for i in live.tolist():
            m = self.msgs.robot(i)
            if cut[i] == cut[i + 1]:
                self.pubs[i]['neighbours'].publish(m.no_neighbours.fill(sec, nanosec, k))
            else:
                arr = m.neighbours
                arr.step, arr.header.stamp = k, stamp
                arr.beacons = [inbox[j] for j in heard[cut[i]:cut[i + 1], 1].tolist()]
                self.pubs[i]['neighbours'].publish(arr)
            if obs.readings is not None:
                # A dropped-out sensor still reports the period, with NaN: no reading.
                r = obs.readings[i].tolist() if obs.reading_ok[i] else [math.nan] * 5
                self.pubs[i]['signals'].publish(m.signals.fill(sec, nanosec, *r))
            self.pubs[i]['scan'].publish(m.scan.fill(sec, nanosec, ranges[i]))
            # odom last: a robot's nodes treat it as the step's trigger.
            self.pubs[i]['odom'].publish(m.odom.fill(
                sec, nanosec, odometry[i][0], odometry[i][1], qz[i], qw[i], *commands[i]))
        pose = w.truth[live]
        self.pub_truth.publish(self.msgs.truth(live, pose, stamp, w.step))
        self.pub_tf.publish(self.msgs.tf(live, pose, obs.odometry[live], stamp))
        self.pub_status.publish(self.msgs.status(w, stamp))
        if self.markers_every and k % self.markers_every == 0:
            self.pub_markers.publish(self._markers(stamp))
        if w.done:
            self._finish()

    def _finish(self) -> None:
        self.finished = True
        w = self.world
        if w.found:
            self.get_logger().info(f'target found by robot_{w.finder} at step {w.step}')
        else:
            self.get_logger().info(f'run ended at step {w.step} without finding the target')
        self.write_summary()

    def flush(self, timeout: float = 2.0) -> None:
        """Wait (up to ``timeout`` s) until every subscriber has acknowledged the last status:
        robots in other processes learn that the run is over before the world leaves."""
        from rclpy.duration import Duration

        self.pub_status.wait_for_all_acked(Duration(seconds=timeout))

    def write_summary(self) -> None:
        """Write the summary file (if one was asked for) with the run as it stands."""
        if self.summary_file:
            Path(self.summary_file).parent.mkdir(parents=True, exist_ok=True)
            Path(self.summary_file).write_text(json.dumps(self.summary(), indent=2) + '\n')

    def summary(self) -> dict[str, Any]:
        """The run's outcome (:class:`RunResult`) and what only the graph knows."""
        # A run stopped before step 0 (still waiting for its nodes) has run nothing: say so.
        return run_summary(self.world, self.mode, self.started,
                           [] if self.started else self.missing(), self.counters,
                           self.undecodable, self.signer.describe(), self.t_start)

    def _markers(self, stamp: Any) -> MarkerArray:
        """The run for a viewer: robots, target, its detection ranges, and each robot's
        expected position and bests. Made once and refilled (a Marker costs tens of
        microseconds to build): the target and its rings do not move."""
        if self._marker_msg is None:
            self._marker_msg = first_markers(self.scenario, self.n)
        return refill_markers(self._marker_msg, self.world, self.expected, self.bests, stamp)


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``world`` executable: runs until the search ends."""
    def finish(nodes: list[Any]) -> None:
        world = nodes[0]
        if not world.finished:  # interrupted: the run as far as it went
            world.finished = True
            world.write_summary()
        world.flush()

    return run_nodes([WorldNode], args, done=lambda nodes: nodes[0].finished,
                     on_exit=finish, name='world: error')
