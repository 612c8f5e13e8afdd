"""The ``world`` node: physics, sensors and the radio of one run (swarm_sim.sim.world.World).

Publishes ``/clock``, ``/map`` (transient local), ``/swarm/status``, ``/swarm/markers``,
``/swarm/manifest`` (transient local), ``/swarm/ground_truth`` (every live robot's true pose,
one message a step), ``/tf`` (tf2_msgs/TFMessage, every step: ``map -> robot_<id>/odom``, where
the robot's drifting odometry starts in the map, and ``robot_<id>/odom -> robot_<id>/base_link``,
its odometry; REP 105) and, per robot ``/robot_<id>/``: ``odom`` (its own drifting estimate,
Eq. 5), ``scan`` (16 rays, REP 117), ``signals`` (every sampling period) and ``neighbours``
(the beacons heard): what a robot's drivers and radio would give it. Subscribes per robot
``cmd_vel``, ``fusion`` and ``controller_state``, and ``/swarm/neighbourhood``.

``mode: lockstep``: step k + 1 is published when every live robot has answered step k (its
cmd_vel, its fusion state and, if that state says so, its beacon); a robot silent for
``lost_timeout`` seconds is marked lost. ``mode: realtime``: the world steps every dt of wall
time with the latest commands (zero-order hold) and never waits.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from geometry_msgs.msg import Point, TransformStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import LaserScan
from std_msgs.msg import ColorRGBA, Empty, String
from swarm_fusion.ros.beacons import BeaconSigner, key_of_parameter, parse_beacon
from swarm_fusion.ros.cdr import subscribe_decoded
from swarm_fusion.ros.node_tools import declare, run_nodes, time_msg
from swarm_fusion.ros.qos import LATCHED, STEP, radio_qos
from swarm_fusion.ros.templates import STAMP_FIELDS, Template
from swarm_msgs.msg import (
    Beacon,
    BeaconArray,
    ControllerState,
    FusionState,
    GroundTruth,
    SearchStatus,
    SignalReadings,
)
from swarm_pso_apf.geometry import SENSOR_ANGLES, odom_in_map, quaternions_of
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from swarm_sim.errors import SimError
from swarm_sim.scenario.manifest import manifest
from swarm_sim.scenario.scenario import Scenario, apply_strategy, load_scenario, uses_localiser
from swarm_sim.sim.world import World
from swarm_sim.topics import READY_TOPIC, robot_ns
from swarm_sim.world.outcome import Faults
from swarm_sim.world.spatial import row_starts

__all__ = ['WorldNode', 'main']


@dataclass
class _Answers:
    cmd: tuple[float, float] | None = None
    fusion: FusionState | None = None
    beacon: Beacon | None = None

    def complete(self) -> bool:
        if self.cmd is None or self.fusion is None:
            return False
        return not self.fusion.broadcast or self.beacon is not None


#: The rays of a scan (Table 1's 16 sensors) and the fields of the scan and the odometry that
#: change from step to step, in the order :meth:`WorldNode._publish_step` gives them.
N_RAYS = len(SENSOR_ANGLES)
SCAN_FIELDS = (*STAMP_FIELDS, ('ranges', f'{N_RAYS}f'))
ODOM_FIELDS = (*STAMP_FIELDS,
               ('pose.pose.position.x', 'd'), ('pose.pose.position.y', 'd'),
               ('pose.pose.orientation.z', 'd'), ('pose.pose.orientation.w', 'd'),
               ('twist.twist.linear.x', 'd'), ('twist.twist.angular.z', 'd'))


#: The fields of the other messages sent every step that change from step to step: a robot's
#: beacons when it heard none (else the message is built), its signal readings, /clock and the
#: status (one template for each set of robots lost).
NO_BEACONS_FIELDS = (*STAMP_FIELDS, ('step', 'I'))
SIGNALS_FIELDS = (*STAMP_FIELDS, ('gas_concentration', 'd'), ('rf_rssi', 'd'),
                  ('sound_energy', 'd'))
CLOCK_FIELDS = (('clock.sec', 'i'), ('clock.nanosec', 'I'))
STATUS_FIELDS = (*STAMP_FIELDS, ('step', 'I'), ('sim_time', 'd'), ('found', '?'),
                 ('finder_id', 'i'), ('collisions', 'I'), ('wall_contacts', 'I'),
                 ('robot_contacts', 'I'), ('total_distance', 'd'), ('finished', '?'))

def truth_fields(n: int) -> tuple[tuple[str, str], ...]:
    """The fields of the ground truth of ``n`` robots that change from step to step."""
    return (*STAMP_FIELDS, ('step', 'I'), ('x', f'{n}d'), ('y', f'{n}d'), ('yaw', f'{n}d'))


#: The fields of each transform of /tf that change from step to step.
TF_FIELDS = (*STAMP_FIELDS,
             ('transform.translation.x', 'd'), ('transform.translation.y', 'd'),
             ('transform.rotation.z', 'd'), ('transform.rotation.w', 'd'))


@dataclass
class _RobotMsgs:
    """The messages the world sends one robot every step, made once: templates of their bytes
    (the beacons it heard as a message refilled, a template when it heard none)."""

    scan: Template
    odom: Template
    neighbours: BeaconArray
    no_neighbours: Template
    signals: Template


@dataclass
class _Counters:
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


class WorldNode(Node):
    """One run's world, stepped in lockstep or in real time."""

    def __init__(self, scenario: Scenario | None = None, **kwargs: Any) -> None:
        super().__init__('world', **kwargs)
        path = str(declare(self, 'scenario', 'fig10_mine', 'scenario name or YAML file'))
        robots = int(declare(self, 'robots', 0, "robot count (0: the scenario's)", 0, 100000))
        seed = int(declare(self, 'seed', -1, "seed (-1: the scenario's)", -1, 2**62))
        max_steps = int(declare(self, 'max_steps', 0, "step limit (0: the scenario's)",
                                0, 10**9))
        strategy = str(declare(self, 'strategy', 'fusion-pso', "the robots' strategy (named in "
                               'the summary)'))
        self.mode = str(declare(self, 'mode', 'lockstep', 'lockstep or realtime'))
        if self.mode not in ('lockstep', 'realtime'):
            msg = f"mode must be 'lockstep' or 'realtime', got {self.mode!r}"
            raise ValueError(msg)
        self.lost_timeout = float(declare(self, 'lost_timeout', 5.0, 'a robot silent this '
                                          'long (wall s) is marked lost (from step 1)', 0.1,
                                          3600.0))
        self.start_timeout = float(declare(self, 'start_timeout', 60.0, 'how long to wait for '
                                           'the robots (and recorder) to appear, and for '
                                           'their answers to step 0 (s)', 0.1, 3600.0))
        self.wait_recorder = bool(declare(self, 'wait_for_recorder', False,
                                          'do not start before a recorder listens'))
        self.markers_every = int(declare(self, 'markers_every', 5, 'publish markers every N '
                                         'steps (0: never)', 0, 10**6))
        self.summary_file = str(declare(self, 'summary_file', '', 'write the run summary here '
                                        '(JSON) when the run ends'))
        kills = declare(self, 'kill', [-1], 'robot ids to stop answering ([-1]: none)')
        self.signer = BeaconSigner(key_of_parameter(str(declare(
            self, 'key_file', '', "the fleet's key file: relay only signed beacons, and only "
            "those count as a robot's answer ('': unsigned)"))))
        self.get_logger().info(f'beacon signing: {self.signer.describe()}')
        try:
            faults = Faults(
                beacon_loss=float(declare(self, 'beacon_loss', 0.0, 'probability a beacon '
                                          'misses a receiver', 0.0, 1.0)),
                occlusion=bool(declare(self, 'occlusion', False, 'walls block beacons')),
                sensor_dropout=float(declare(self, 'sensor_dropout', 0.0, 'probability a '
                                             'signal reading is missing', 0.0, 1.0)),
                kill=tuple(int(k) for k in kills if int(k) != -1),
                kill_at_step=int(declare(self, 'kill_at_step', 0, 'first step the killed '
                                         'robots do not take part in', 0, 10**9)))
            s = scenario if scenario is not None else load_scenario(path)
            s = apply_strategy(s, strategy).with_overrides(
                robots=robots or None, seed=None if seed < 0 else seed,
                max_steps=max_steps or None)
            self.world = World(s, s.seed, faults)
            # A step's kernels load (numba's cache) on their first call, some 0.1 s: a
            # throwaway copy of the world takes one step now, so that step 0 does not wait.
            spare = World(s, s.seed, faults)
            spare.observe()
            spare.advance(np.zeros(spare.n), np.zeros(spare.n))
        except SimError as err:
            raise ValueError(str(err)) from err
        self.scenario = s
        self._kept: dict[int, _RobotMsgs] = {}
        self.clock_bytes = Template(ClockMsg(), CLOCK_FIELDS)
        self.truth_msg = GroundTruth()
        self.truth_msg.header.frame_id = 'map'
        self.localised = uses_localiser(s)  # each robot has a localiser to wait for
        self.dt = s.run.dt
        self.n = self.world.n
        self.counters = _Counters()
        self.undecodable = 0  # robot answers that were no message of their type (cdr.py)
        self.finished = False
        self.started = False
        self.answers: list[_Answers] = [_Answers() for _ in range(self.n)]
        self.waiting: set[int] = set()  # live robots that have not answered the step yet
        self.last_heard = np.full(self.n, time.monotonic())
        self.outbox: list[Beacon] = []  # beacons of the current step, delivered at the next
        self.taken: dict[int, tuple[int, int]] = {}  # sender: (step, timestamp) last taken
        self.latest_cmd = np.zeros((self.n, 2))
        self.fresh_cmd = np.zeros(self.n, dtype=bool)
        self.last_tick = 0.0
        self.expected = np.full((self.n, 2), np.nan)
        self.bests: list[FusionState | None] = [None] * self.n
        self.status_msg = SearchStatus(robots=self.n)
        self.status_msg.header.frame_id = 'map'
        self._status_bytes = Template(self.status_msg, STATUS_FIELDS)
        self._status_lost: list[int] = []
        self._marker_msg: MarkerArray | None = None

        self.pub_clock = self.create_publisher(ClockMsg, '/clock', STEP)
        self.pub_map = self.create_publisher(OccupancyGrid, '/map', LATCHED)
        self.pub_manifest = self.create_publisher(String, '/swarm/manifest', LATCHED)
        self.pub_status = self.create_publisher(SearchStatus, '/swarm/status', STEP)
        self.pub_markers = self.create_publisher(MarkerArray, '/swarm/markers', STEP)
        self.pub_truth = self.create_publisher(GroundTruth, '/swarm/ground_truth', STEP)
        self.pub_tf = self.create_publisher(TFMessage, '/tf', STEP)
        self._tf_bytes: Template | None = None
        self._tf_ids: tuple[int, ...] = ()
        self._truth_bytes: Template | None = None
        self._truth_ids: tuple[int, ...] = ()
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
            subscribe_decoded(self, Twist, f'{ns}/cmd_vel',
                              lambda m, i=i: self._on_cmd(i, m), STEP)
            subscribe_decoded(self, FusionState, f'{ns}/fusion',
                              lambda m, i=i: self._on_fusion(i, m), STEP)
            subscribe_decoded(self, ControllerState, f'{ns}/controller_state',
                              lambda m, i=i: self._on_controller(i, m), STEP)
        # Every template made now, not in step 0 (some 40 ms for 30 robots: a realtime run's
        # first ticks would be late).
        for i in range(self.n):
            self._robot_msgs(i)
        everyone = tuple(range(self.n))
        self._tf_template(everyone)
        self._truth_template(everyone)
        # Raw: a beacon is read and checked without building the message first (a flood of
        # bad beacons then costs microseconds each); only the ones that pass are decoded.
        self.create_subscription(Beacon, '/swarm/neighbourhood', self._on_raw_beacon,
                                 radio_qos(self.n), raw=True)
        self.recorder_ready = False
        self.create_subscription(Empty, READY_TOPIC, self._on_recorder_ready, LATCHED)

        self.pub_map.publish(self._map_msg())
        self.manifest_text = manifest(
            s.path, s.seed, self.mode, self.n, s.run.max_steps,
            {'beacon_loss': faults.beacon_loss, 'occlusion': faults.occlusion,
             'sensor_dropout': faults.sensor_dropout, 'kill': list(faults.kill),
             'kill_at_step': faults.kill_at_step}, strategy=s.strategy)
        self.pub_manifest.publish(String(data=self.manifest_text))
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.t_start = time.monotonic()
        self.graph_timer = self.create_timer(0.05, self._wait_for_graph, clock=self.wall)
        self.step_timer = None
        self.ready_since: float | None = None

    # --- start-up: wait until every robot (and the recorder) is there ---------------------------

    def missing(self) -> list[str]:
        """What the world still waits for before step 0 (in realtime: only the recorder)."""
        out = []
        for i in range(self.n if self.mode == 'lockstep' else 0):
            ns = robot_ns(i)
            if (self.count_publishers(f'{ns}/cmd_vel') < 1
                    or self.count_publishers(f'{ns}/fusion') < 1
                    or self.count_subscribers(f'{ns}/odom') < 1
                    or (self.localised and (
                        self.count_publishers(f'{ns}/localised') < 1
                        # the robot's fusion and controller take the localiser's pose: a
                        # step-0 pose sent before they are matched is lost, and the robot
                        # never answers step 0 (seen now and then with --processes)
                        or self.count_subscribers(f'{ns}/localised') < 2))):
                out.append(f'robot_{i}')
        if self.wait_recorder:
            # The recorder must be matched to everything, or the first steps go unrecorded:
            # it says when it has matched every publisher (recorder_ready), and the world
            # sees it among the subscribers of its own and the robots' topics.
            mine = [self.pub_clock, self.pub_status, self.pub_markers, self.pub_truth, self.pub_tf,
                    *(p for pubs in self.pubs for p in pubs.values())]
            theirs = [f'{robot_ns(i)}/{t}' for i in range(self.n)
                      for t in ('cmd_vel', 'fusion', 'controller_state')]
            if not self.recorder_ready or any(p.get_subscription_count() < 1 for p in mine) \
                    or any(self.count_subscribers(t) < 2 for t in theirs):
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
        if missing and waited < self.start_timeout:
            if int(waited * 20) % 100 == 99:
                self.get_logger().info(f'waiting for {", ".join(missing)}')
            return
        if missing:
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

    def _on_cmd(self, i: int, msg: Twist) -> None:
        v, w = msg.linear.x, msg.angular.z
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
        b = parse_beacon(raw)
        c = self.counters
        if b is None:
            c.radio_rejected['malformed'] = c.radio_rejected.get('malformed', 0) + 1
            return
        if not 0 <= b.robot_id < self.n:
            c.beacons_unknown += 1
            return
        reason = self.signer.raw_rejection(b)
        if reason in (None, 'replayed') and self.taken.get(b.robot_id) == (b.step, b.timestamp_ns):
            # The beacon this radio already took from that sender, again (a resend: the robot
            # had not seen the world step yet): relayed once, answered once.
            c.beacons_duplicate += 1
            return
        if reason is not None:  # the radio relays genuine beacons only
            c.radio_rejected[reason] = c.radio_rejected.get(reason, 0) + 1
            return
        if self.mode == 'lockstep' and b.step != self.world.step:
            c.beacons_late += 1
            return
        self.taken[b.robot_id] = (b.step, b.timestamp_ns)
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
        if self.finished or not self.started:
            return
        now = time.monotonic()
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
        self.pub_clock.publish(self.clock_bytes.fill(sec, nanosec))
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
            m = self._robot_msgs(i)
            if cut[i] == cut[i + 1]:
                self.pubs[i]['neighbours'].publish(m.no_neighbours.fill(sec, nanosec, k))
            else:
                arr = m.neighbours
                arr.step, arr.header.stamp = k, stamp
                arr.beacons = [inbox[j] for j in heard[cut[i]:cut[i + 1], 1].tolist()]
                self.pubs[i]['neighbours'].publish(arr)
            if obs.readings is not None:
                # A dropped-out sensor still reports the period, with NaN: no reading.
                r = obs.readings[i].tolist() if obs.reading_ok[i] else [math.nan] * 3
                self.pubs[i]['signals'].publish(m.signals.fill(sec, nanosec, *r))
            self.pubs[i]['scan'].publish(m.scan.fill(sec, nanosec, ranges[i]))
            # odom last: a robot's nodes treat it as the step's trigger.
            self.pubs[i]['odom'].publish(m.odom.fill(
                sec, nanosec, odometry[i][0], odometry[i][1], qz[i], qw[i], *commands[i]))
        pose = w.truth[live]
        self.pub_truth.publish(self._truth(live, pose, stamp))
        self.pub_tf.publish(self._tf(live, pose, obs.odometry[live], stamp))
        self.pub_status.publish(self._status(stamp))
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
        c = self.counters
        # A run stopped before step 0 (still waiting for its nodes) has run nothing: say so.
        waiting = {} if self.started else {'waiting_for': self.missing()}
        return {
            **self.world.result().as_dict(), 'mode': self.mode, 'started': self.started,
            **waiting,
            'cmd_vel_rejected': c.cmd_rejected, 'beacons_late': c.beacons_late,
            'beacons_duplicate': c.beacons_duplicate,
            'beacons_unknown_sender': c.beacons_unknown,
            'answers_undecodable': self.undecodable,
            'signing': self.signer.describe(),
            'beacons_rejected_by_radio': dict(c.radio_rejected),
            'wall_time_s': round(time.monotonic() - self.t_start, 3),
            **({'deadline': {
                'steps': c.ticks, 'steps_missed': c.steps_missed, 'ticks_late': c.ticks_late,
                'stale_commands': c.stale_commands,
                'missed_fraction': round(c.steps_missed / max(1, c.ticks), 4),
            }} if self.mode == 'realtime' else {}),
        }

    # --- messages --------------------------------------------------------------------------------

    def _robot_msgs(self, i: int) -> _RobotMsgs:
        """Robot i's messages, their constant fields set (made once)."""
        if i not in self._kept:
            ns = f'robot_{i}'
            scan = LaserScan(angle_min=-7 * math.pi / 8, angle_max=math.pi,
                             angle_increment=math.pi / 8, time_increment=0.0,
                             scan_time=self.dt, range_min=0.0,
                             range_max=float(self.scenario.robots.sensor_range),
                             ranges=[0.0] * N_RAYS)
            scan.header.frame_id = f'{ns}/base_link'
            odom = Odometry()
            odom.header.frame_id, odom.child_frame_id = f'{ns}/odom', f'{ns}/base_link'
            arr = BeaconArray()
            arr.header.frame_id = 'map'
            sig = SignalReadings(robot_id=i, sample_period=self.scenario.signals.sample_period)
            sig.header.frame_id = f'{ns}/base_link'
            self._kept[i] = _RobotMsgs(Template(scan, SCAN_FIELDS), Template(odom, ODOM_FIELDS),
                                       arr, Template(arr, NO_BEACONS_FIELDS),
                                       Template(sig, SIGNALS_FIELDS))
        return self._kept[i]

    def _tf(self, live: np.ndarray, truth: np.ndarray, odometry: np.ndarray, stamp: Any
            ) -> bytes | TFMessage:
        """/tf of one step: each live robot's map -> odom (the drift) and odom -> base_link
        (its odometry), as bytes from a template made once (again when a robot is lost)."""
        ids = tuple(live.tolist())
        if not ids:
            return TFMessage()
        if self._tf_bytes is None or self._tf_ids != ids:
            self._tf_template(ids)
        assert self._tf_bytes is not None
        # rows: robot 0's map -> odom, robot 0's odom -> base_link, robot 1's ...
        poses = np.stack([odom_in_map(truth, odometry), odometry], axis=1).reshape(-1, 3)
        qz, qw = quaternions_of(poses[:, 2])
        values: list[Any] = []
        for (x, y, _), z, w in zip(poses.tolist(), qz, qw, strict=True):
            values += (stamp.sec, stamp.nanosec, x, y, z, w)
        return self._tf_bytes.fill(*values)

    def _tf_template(self, ids: tuple[int, ...]) -> None:
        """The template of /tf with the robots ``ids`` (none: no template)."""
        msg = TFMessage()
        for i in ids:
            ns = f'robot_{i}'
            frames = (TransformStamped(), TransformStamped())
            frames[0].header.frame_id, frames[0].child_frame_id = 'map', f'{ns}/odom'
            frames[1].header.frame_id, frames[1].child_frame_id = f'{ns}/odom', \
                f'{ns}/base_link'
            msg.transforms.extend(frames)
        self._tf_bytes = Template(msg, [(f'transforms.{t}.{path}', code)
                                        for t in range(2 * len(ids)) for path, code in TF_FIELDS]
                                  ) if ids else None
        self._tf_ids = ids

    def _truth_template(self, ids: tuple[int, ...]) -> None:
        """The template of the ground truth with the robots ``ids`` (none: no template)."""
        n, truth = len(ids), self.truth_msg
        truth.robot_id, truth.x, truth.y, truth.yaw = list(ids), [0.0] * n, [0.0] * n, \
            [0.0] * n
        self._truth_bytes = Template(truth, truth_fields(n)) if ids else None
        self._truth_ids = ids

    def _truth(self, live: np.ndarray, pose: np.ndarray, stamp: Any) -> bytes | GroundTruth:
        """/swarm/ground_truth of one step, as bytes from a template made once (again when a
        robot is lost)."""
        ids = tuple(live.tolist())
        truth = self.truth_msg
        if not ids:
            truth.header.stamp, truth.step = stamp, self.world.step
            truth.robot_id, truth.x, truth.y, truth.yaw = [], [], [], []
            return truth
        if self._truth_bytes is None or self._truth_ids != ids:
            self._truth_template(ids)
        assert self._truth_bytes is not None
        return self._truth_bytes.fill(stamp.sec, stamp.nanosec, self.world.step,
                                      pose[:, 0].tolist(), pose[:, 1].tolist(),
                                      pose[:, 2].tolist())

    def _status(self, stamp: Any) -> bytes:
        """The run's status, as bytes from a template (a new one when a robot is lost: the
        robots lost are a sequence of the layout)."""
        w = self.world
        lost = np.flatnonzero(~w.alive).tolist()
        if lost != self._status_lost:
            self.status_msg.robots_lost = lost
            self._status_bytes = Template(self.status_msg, STATUS_FIELDS)
            self._status_lost = lost
        return self._status_bytes.fill(
            stamp.sec, stamp.nanosec, w.step, w.sim_time, bool(w.found), int(w.finder),
            int(w.contacts.total), int(w.contacts.wall), int(w.contacts.robot),
            float(w.distance.sum()), bool(w.done))

    def _map_msg(self) -> OccupancyGrid:
        g = self.scenario.grid
        m = OccupancyGrid()
        m.header.frame_id = 'map'
        m.info.resolution = float(g.resolution)
        m.info.height, m.info.width = g.shape
        m.info.origin.position.x, m.info.origin.position.y = g.origin
        m.info.origin.orientation.w = 1.0
        m.data = g.values.astype(np.int8).ravel().tolist()
        return m

    def _markers(self, stamp: Any) -> MarkerArray:
        """The run for a viewer: robots, target, its detection ranges, and each robot's
        expected position and bests. Made once and refilled (a Marker costs tens of
        microseconds to build): the target and its rings do not move."""
        if self._marker_msg is None:
            self._marker_msg = self._first_markers()
        out, w = self._marker_msg, self.world
        robots, exp, best, nbest = out.markers[:self.n], *out.markers[-3:]
        for i, mk in enumerate(robots):
            mk.pose.position.x, mk.pose.position.y = float(w.truth[i, 0]), float(w.truth[i, 1])
            mk.color.r, mk.color.g, mk.color.b = (0.1, 0.4, 0.9) if w.alive[i] else \
                (0.5, 0.5, 0.5)
        exp.points = [Point(x=float(e[0]), y=float(e[1])) for e in self.expected
                      if np.isfinite(e).all()]
        bests = [f for f in self.bests if f is not None]
        best.points = [Point(x=f.personal_best.x, y=f.personal_best.y) for f in bests]
        nbest.points = [Point(x=f.neighbourhood_best.x, y=f.neighbourhood_best.y)
                        for f in bests]
        for mk in out.markers:
            mk.header.stamp = stamp
        return out

    def _first_markers(self) -> MarkerArray:
        out = MarkerArray()
        s = self.scenario

        def marker(ns: str, mid: int, kind: int, colour: tuple[float, float, float, float]
                   ) -> Marker:
            mk = Marker(ns=ns, id=mid, type=kind, action=Marker.ADD)
            mk.header.frame_id = 'map'
            mk.color = ColorRGBA(r=colour[0], g=colour[1], b=colour[2], a=colour[3])
            mk.pose.orientation.w = 1.0
            return mk

        for i in range(self.n):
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
