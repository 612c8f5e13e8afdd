"""The ``fusion`` node: one per robot, in its namespace (Algorithm 1).

Subscribes ``signals`` (swarm_msgs/SignalReadings), ``odom`` (nav_msgs/Odometry: where the
robot is; ``odom_topic`` names another, such as the ``localised`` pose of the robust-fusion
strategy's localiser node) and ``neighbours`` (swarm_msgs/BeaconArray, delivered by the world's
radio); publishes ``fusion``
(swarm_msgs/FusionState) every control step and, when its joint event is not 000, a
swarm_msgs/Beacon on ``/swarm/neighbourhood``. On a real fleet with no world node, set
``comm_range`` > 0: the node then listens to ``/swarm/neighbourhood`` itself and keeps the
beacons from senders within that range.

In lockstep (``lockstep: true``) step k is processed once its odom, its neighbours and, on a
sampling step, its signal reading have all arrived, whatever their order. Otherwise every odom
triggers a step with the latest reading. Malformed or implausible beacons are dropped with a
warning and counted (``beacons_rejected``, and by reason); the node never dies of a message.
With ``key_file`` (a fleet key, ``swarm keygen``) it signs its beacons and rejects unsigned,
wrong-key, forged and replayed ones (:mod:`swarm_fusion.ros.beacons`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from swarm_msgs.msg import Beacon, BeaconArray, FusionState, SignalReadings

from swarm_fusion.errors import FusionError
from swarm_fusion.frames import raw_readings, yaw_of
from swarm_fusion.fusion import (
    FusionMemory,
    FusionParams,
    beacon_problem,
    hear,
    initial_memory,
    must_sense,
    sense,
    warm_up,
    weights,
)
from swarm_fusion.ieee_math import hypot
from swarm_fusion.ros.beacons import BeaconSigner, key_of_parameter
from swarm_fusion.ros.cdr import subscribe_decoded
from swarm_fusion.ros.diagnostics import Diagnostics
from swarm_fusion.ros.node_tools import (
    StepSlots,
    StepTime,
    declare,
    declare_from,
    run_nodes,
    stamp_of,
    time_msg,
)
from swarm_fusion.ros.qos import ROBOT_LINK, STEP, pose_qos, sensor_qos
from swarm_fusion.ros.templates import STAMP_FIELDS, Template

__all__ = ['FusionNode', 'main']

#: The fields of the fusion state that change from step to step, in the order
#: :meth:`FusionNode._state` gives them (then the rejected counts, when there are any).
STATE_FIELDS = (*STAMP_FIELDS, ('step', 'I'),
                ('event_code', 'B'), ('normalised', '3d'), ('fusion', 'd'), ('position.x', 'd'),
                ('position.y', 'd'), ('personal_best.x', 'd'), ('personal_best.y', 'd'),
                ('personal_best_fusion', 'd'), ('neighbourhood_best.x', 'd'),
                ('neighbourhood_best.y', 'd'), ('neighbourhood_best_fusion', 'd'),
                ('neighbourhood_best_id', 'i'), ('broadcast', '?'), ('beacons_heard', 'I'),
                ('beacons_rejected', 'I'), ('range_bound', 'd'), ('gas_concentration', 'd'),
                ('rf_rssi', 'd'), ('sound_energy', 'd'), ('wind.x', 'd'), ('wind.y', 'd'))

#: The description of each parameter of :class:`FusionParams` (``declare_from``).
FUSION_DESCRIPTIONS = {
    'thresholds': 'detection thresholds [gas kg/m^3, RF dBm, call sensor units]',
    'rf_intensity': 'lambda_RF (1/s), Eq. 14',
    'call_intensity': 'lambda_C (1/s), Eq. 15',
    'sample_period': 'signal sampling period dt of Eq. 13-15 (s)',
    'a': 'Eq. 16 entropy coefficient, (0, 1]',
    'b': 'Eq. 16 localisation-type coefficient, (0, 1]',
    'c': 'Eq. 16 accuracy coefficient, (0, 1]',
    'kappa': 'localisation type [gas, RF, call]: 0 indirect, 1 direct',
    'tau': 'localisation accuracy [gas, RF, call] (m), Table 3',
    'best_decay': 'remembered best fusions are multiplied by this every sampling '
                  'period, (0, 1]',
    'signals_used': 'signals in the fitness [gas, RF, call] (baselines use one)',
    'broadcast_always': 'send a beacon every sampling period, also with nothing '
                        'sensed (robust-fusion)',
    'tag_power_d0': "range bounds: the miner's tag's RSSI at 1 m (dBm)",
    'tag_loss_rate': "range bounds: the tag's path-loss exponent (free space: 2)",
    'rf_margin': 'range bounds: shadowing allowed for (dB)',
    'call_energy': "range bounds: the call's source energy g s (sensor units m^alpha)",
    'call_decay': "range bounds: the call's decay exponent alpha",
    'call_margin': "range bounds: the sound sensor's noise allowance (sensor units)",
}


@dataclass
class _Step:
    position: tuple[float, float] | None = None
    heading: float = math.nan  # the pose's (rad): the wind is turned into the map by it
    readings: tuple[float, float, float] | None = None
    wind: tuple[float, float] = (math.nan, math.nan)  # the anemometer's, in base_link
    missing: bool = False
    beacons: list[Beacon] | None = None


@dataclass
class _Counters:
    rejected: int = 0
    by_reason: dict[str, int] = field(default_factory=dict)


#: sense()'s answer for a step it is not called in: no beacon to send
_NO_BROADCAST = np.zeros(1, dtype=bool)


class FusionNode(Node):
    """Signal fusion and election for one robot."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('fusion', **kwargs)
        self.robot_id = int(declare(self, 'robot_id', 0, "this robot's unique ID", 0, 2**31 - 1))
        self.frame_id = str(declare(self, 'frame_id', 'map', 'frame of every position'))
        self.dt = float(declare(self, 'dt', 0.1, 'control period (s)', 1e-3, 10.0))
        self.lockstep = bool(declare(self, 'lockstep', True,
                                     "wait for all of a step's inputs before fusing it"))
        self.params = declare_from(self, FusionParams, FUSION_DESCRIPTIONS, error=FusionError)
        self.comm_range = float(declare(
            self, 'comm_range', 0.0, 'take beacons from /swarm/neighbourhood within this range '
            '(m); 0: the world delivers them on neighbours', 0.0, 1e6))
        self._declare_beacon_checks()
        qos_name = str(declare(self, 'sensor_qos', 'reliable',
                               'QoS of the odom and signals subscriptions: reliable|best_effort'))
        odom_topic = str(declare(self, 'odom_topic', 'odom', "the robot's pose: odom, or a "
                                 "localiser's localised"))
        self.signer = BeaconSigner(key_of_parameter(str(declare(
            self, 'key_file', '', "the fleet's key file: sign beacons, accept only signed ones "
            "('': unsigned)"))))
        self.get_logger().debug(f'signing {self.signer.describe()}')
        # Lockstep: the world steps once it has every robot's beacon of the step; a beacon lost
        # on the way (a flood can make DDS drop it from a full reader) is sent again, the same
        # bytes, until the world steps (the radio drops the copies it already has).
        self.resend_s = float(declare(
            self, 'beacon_resend_s', 0.5, "lockstep: send the step's beacon again after this "
            "long (s, wall clock) while the world has not stepped (0: never)", 0.0, 3600.0))
        self.unanswered: Beacon | None = None
        self.unanswered_since = 0.0
        self.resent = 0
        self.samples_every = max(1, round(self.params.sample_period / self.dt))
        self.clock_steps = StepTime(self, self.dt)
        self.w = weights(self.params)

        self.memory: FusionMemory | None = None
        self.lapse = False  # the last step sensed: this step's bound and gas reading lapse
        self.elect = False  # sensed since the last election (one that failed half-way too)
        self.steps: StepSlots[_Step] = StepSlots(_Step)
        self.latest_readings: tuple[float, float, float] | None = None
        self.latest_wind = (math.nan, math.nan)
        #: this step's raw readings besides the gas: RSSI, sound, the wind in the map frame
        self.raw = (math.nan, math.nan, math.nan, math.nan)
        self.range_buffer: list[Beacon] = []
        self.last_seen: dict[int, tuple[float, float, float]] = {}
        self.counters = _Counters()
        self.undecodable = 0  # inputs that were no message of their type (cdr.py)

        warm_up()  # the compiled kernels loaded before the node's topics announce it
        self._open_topics(qos_name, odom_topic)

    def _declare_beacon_checks(self) -> None:
        """The plausibility checks of heard beacons: the ids they may come from, the box
        their positions must lie in, the fastest a sender may move."""
        ids = declare(self, 'known_robot_ids', [-1], 'IDs beacons may come from ([-1]: any)')
        self.known_ids = None if list(ids) == [-1] else frozenset(int(i) for i in ids)
        bounds = declare(self, 'map_bounds', [0.0], '[xmin, ymin, xmax, ymax] beacons must lie '
                         'in ([0.0]: no check) (m)')
        self.bounds = tuple(float(b) for b in bounds) if len(bounds) == 4 else None
        vmax = float(declare(self, 'max_speed', 0.0, 'fastest a sender can move (m/s); beacons '
                             'jumping faster are rejected (0: no check)', 0.0, 1e3))
        self.max_speed = vmax if vmax > 0 else None

    def _open_topics(self, qos_name: str, odom_topic: str) -> None:
        """The publishers, the raw subscriptions (odom last), diagnostics and the resend
        timer."""
        self.pub_state = self.create_publisher(FusionState, 'fusion', ROBOT_LINK)
        self.state_msg = FusionState(robot_id=self.robot_id, weights=[float(w) for w in self.w])
        self.state_msg.header.frame_id = self.frame_id
        self.state_bytes: Template
        self.state_reasons: tuple[str, ...] = ()
        self._state_template(())  # now, not in step 0
        self.pub_beacon = self.create_publisher(Beacon, '/swarm/neighbourhood', STEP)
        # Inputs are taken raw and decoded by rosbags (cdr.py: a third of rclpy's cost).
        subscribe_decoded(self, SignalReadings, 'signals', self._on_signals,
                          sensor_qos(qos_name))
        if self.comm_range > 0:
            subscribe_decoded(self, Beacon, '/swarm/neighbourhood', self._on_beacon, STEP)
        else:
            subscribe_decoded(self, BeaconArray, 'neighbours', self._on_neighbours, STEP)
        # odom last: when several inputs are ready at once the executor takes them in order.
        subscribe_decoded(self, Odometry, odom_topic, self._on_odom,
                          pose_qos(odom_topic, qos_name))
        self.pose_input = odom_topic
        self.heard_ids: set[int] = set()  # senders of beacons accepted in this period
        self.rejected_before = 0
        self.missing_readings = 0  # readings with NaN (a sensor that produced nothing)
        self.diagnostics = Diagnostics(
            self, [odom_topic, 'signals', *(() if self.comm_range > 0 else ('neighbours',))],
            self._diagnosed)
        if self.lockstep and self.resend_s > 0:
            self.create_timer(self.resend_s / 2, self._resend,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _diagnosed(self) -> tuple[list[tuple[str, str]], list[str]]:
        """The fusion's own figures for /diagnostics, and the problems of the period."""
        c = self.counters
        values = [('neighbours heard', str(len(self.heard_ids))),
                  ('neighbour ids', ' '.join(str(i) for i in sorted(self.heard_ids)) or '-'),
                  ('beacons rejected', str(c.rejected)),
                  *((f'beacons rejected: {why}', str(k)) for why, k in c.by_reason.items()),
                  ('readings missing', str(self.missing_readings)),
                  ('undecodable', str(self.undecodable)),
                  ('beacons resent', str(self.resent))]
        problems = []
        if c.rejected > self.rejected_before:
            problems.append(f'{c.rejected - self.rejected_before} beacons rejected')
        self.rejected_before = c.rejected
        self.heard_ids = set()
        return values, problems

    def _resend(self) -> None:
        b = self.unanswered
        if b is not None and time.monotonic() - self.unanswered_since >= self.resend_s:
            self.pub_beacon.publish(b)
            self.unanswered_since = time.monotonic()
            self.resent += 1
            self.get_logger().info(f'beacon of step {b.step} sent again: the world has not '
                                   f'stepped in {self.resend_s} s ({self.resent} resent so far)',
                                   throttle_duration_sec=5.0)

    # --- inputs: convert, check, store --------------------------------------------------------

    def _on_odom(self, msg: Odometry) -> None:
        self.diagnostics.seen(self.pose_input)
        x, y = msg.pose.pose.position.x, msg.pose.pose.position.y
        if not (math.isfinite(x) and math.isfinite(y)):
            self.get_logger().warning('odom with a non-finite position dropped')
            return
        step = self.clock_steps.step(msg.header.stamp)
        slot = self.steps.slot(step)
        if slot is None:
            return
        slot.position = (x, y)
        q = msg.pose.pose.orientation
        slot.heading = yaw_of(q.x, q.y, q.z, q.w) if all(
            math.isfinite(v) for v in (q.x, q.y, q.z, q.w)) else math.nan
        if self.comm_range > 0:
            slot.beacons = self._take_in_range(x, y)
        self._try(step)

    def _on_signals(self, msg: SignalReadings) -> None:
        self.diagnostics.seen('signals')
        readings = (msg.gas_concentration, msg.rf_rssi, msg.sound_energy)
        missing = any(math.isnan(r) for r in readings)  # a sensor that produced nothing
        if missing:
            self.missing_readings += 1
            self.get_logger().warning('signal readings with NaN: no reading this period',
                                      throttle_duration_sec=5.0)
        else:
            self.latest_readings = readings
            self.latest_wind = (msg.wind.x, msg.wind.y)
        step = self.clock_steps.step(msg.header.stamp)
        slot = self.steps.slot(step)
        if slot is not None:
            slot.readings = readings
            slot.wind = (msg.wind.x, msg.wind.y)
            slot.missing = missing
            self._try(step)

    def _on_neighbours(self, msg: BeaconArray) -> None:
        self.diagnostics.seen('neighbours')
        if self.steps.fill(int(msg.step), beacons=list(msg.beacons)):
            self._try(int(msg.step))

    def _on_beacon(self, msg: Beacon) -> None:
        if msg.robot_id != self.robot_id:
            self.range_buffer.append(msg)

    def _take_in_range(self, x: float, y: float) -> list[Beacon]:
        taken = [b for b in self.range_buffer
                 if hypot(b.position.x - x, b.position.y - y) <= self.comm_range]
        self.range_buffer = []
        return taken

    def _accept(self, b: Beacon) -> bool:
        t = b.header.stamp.sec + b.header.stamp.nanosec * 1e-9
        problem = self.signer.rejection(b) or beacon_problem(
            int(b.robot_id), b.header.frame_id, b.position.x, b.position.y, b.fusion,
            b.personal_best.x, b.personal_best.y, b.personal_best_fusion, self.params,
            self.frame_id, own_id=self.robot_id, known_ids=self.known_ids,
            bounds=self.bounds,  # type: ignore[arg-type]
            last=self.last_seen.get(int(b.robot_id)), time=t, max_speed=self.max_speed)
        if problem is None:
            self.last_seen[int(b.robot_id)] = (b.position.x, b.position.y, t)
            self.heard_ids.add(int(b.robot_id))
            self.signer.accept(b)
            return True
        self.counters.rejected += 1
        self.counters.by_reason[problem] = self.counters.by_reason.get(problem, 0) + 1
        self.get_logger().warning(
            f'beacon from robot {b.robot_id} rejected: {problem} '
            f'({self.counters.rejected} rejected so far)', throttle_duration_sec=5.0)
        return False

    # --- one step of Algorithm 1 ----------------------------------------------------------------

    def _try(self, step: int) -> None:
        slot = self.steps.get(step)
        if slot is None or slot.position is None:
            return
        sampling = step % self.samples_every == 0
        if self.lockstep and (slot.beacons is None or (sampling and slot.readings is None)):
            return
        try:
            self._process(step, slot, sampling)
        except Exception as err:  # a callback must never kill the spin loop
            self.get_logger().error(f'step {step} could not be fused: {err}')
        self.steps.finish(step)

    def _process(self, step: int, slot: _Step, sampling: bool) -> None:
        assert slot.position is not None
        pos = np.array([slot.position])
        if self.memory is None:
            self.memory = initial_memory(pos)
        readings = slot.readings if self.lockstep else self.latest_readings
        fresh = readings is not None and not (self.lockstep and slot.missing) \
            and (sampling or not self.lockstep)
        if not self.lockstep:
            self.latest_readings = None
        broadcast = _NO_BROADCAST
        if must_sense(fresh, self.lapse):
            r = np.array([readings if readings is not None else (0.0, -math.inf, 0.0)])
            self.memory, broadcast = sense(self.memory, r, pos, np.array([fresh]), self.params)
        self.lapse = fresh
        self.elect = self.elect or fresh
        # the step's raw readings beside the fusion's gas, for the state and the beacon
        raw = (*(readings if readings is not None else (0.0, -math.inf, 0.0)),
               *(slot.wind if self.lockstep else self.latest_wind))
        rssi, sound, wind = raw_readings(np.array([raw]), np.array([fresh]),
                                         np.array([slot.heading]))
        self.raw = (float(rssi[0]), float(sound[0]), float(wind[0, 0]), float(wind[0, 1]))
        self.unanswered = None  # a new step: the world has everything of the last one
        if broadcast[0]:
            beacon = self._beacon(step, time_msg(self.clock_steps.seconds(step)))
            self.pub_beacon.publish(beacon)
            if self.lockstep:
                self.unanswered, self.unanswered_since = beacon, time.monotonic()
        good = [b for b in (slot.beacons or []) if self._accept(b)]
        m = len(good)
        # With no beacon and nothing sensed since the last election it would change nothing:
        # the own best, its only candidate, stood in that one (as the batch engine, which
        # skips it then too).
        if self.elect or m:
            self.memory = hear(
                self.memory, np.array([self.robot_id]),
                np.array([[(b.personal_best.x, b.personal_best.y) for b in good]]
                         ).reshape(1, m, 2),
                np.array([[b.personal_best_fusion for b in good]]).reshape(1, m),
                np.array([[int(b.robot_id) for b in good]], dtype=np.int64).reshape(1, m))
            self.elect = False
        self.pub_state.publish(self._state(step, bool(broadcast[0]), m))

    # --- outputs --------------------------------------------------------------------------------

    def _beacon(self, step: int, stamp: Any) -> Beacon:
        mem = self.memory
        assert mem is not None
        b = Beacon()
        b.header.stamp, b.header.frame_id = stamp, self.frame_id
        b.robot_id, b.step = self.robot_id, step
        b.position = Point(x=float(mem.position[0, 0]), y=float(mem.position[0, 1]))
        b.fusion, b.event_code = float(mem.fusion[0]), int(mem.code[0])
        b.personal_best = Point(x=float(mem.personal_best[0, 0]),
                                y=float(mem.personal_best[0, 1]))
        b.personal_best_fusion = float(mem.personal_best_fusion[0])
        b.range_bound = float(mem.bound[0])
        b.gas_concentration = float(mem.gas[0])
        b.rf_rssi, b.sound_energy, b.wind.x, b.wind.y = self.raw
        self.signer.seal(b, self.clock_steps.seconds(step))
        return b

    def _state_template(self, reasons: tuple[str, ...]) -> None:
        """The template of the fusion state with these rejection reasons."""
        s = self.state_msg
        s.rejected_reasons, s.rejected_counts = list(reasons), [0] * len(reasons)
        self.state_bytes = Template(s, STATE_FIELDS + (
            (('rejected_counts', f'{len(reasons)}I'),) if reasons else ()))
        self.state_reasons = reasons

    def _state(self, step: int, broadcast: bool, heard: int) -> bytes:
        """This step's FusionState, as bytes (swarm_fusion.ros.templates): the kept message
        gives the fields that do not change, a template the rest; the template is made again
        when the reasons beacons were rejected for change (their strings are in the layout)."""
        mem = self.memory
        assert mem is not None
        reasons = tuple(self.counters.by_reason)
        if self.state_reasons != reasons:
            self._state_template(reasons)
        nb = mem.neighbourhood
        counts = (tuple(self.counters.by_reason.values()),) if reasons else ()
        return self.state_bytes.fill(
            *stamp_of(self.clock_steps.seconds(step)), step, int(mem.code[0]),
            mem.normalised[0].tolist(),
            float(mem.fusion[0]), float(mem.position[0, 0]), float(mem.position[0, 1]),
            float(mem.personal_best[0, 0]), float(mem.personal_best[0, 1]),
            float(mem.personal_best_fusion[0]), float(nb.position[0, 0]),
            float(nb.position[0, 1]), float(nb.fusion[0]), int(nb.robot_id[0]), broadcast,
            heard, self.counters.rejected, float(mem.bound[0]), float(mem.gas[0]), *self.raw,
            *counts)


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``fusion`` executable."""
    return run_nodes([FusionNode], args, name='fusion: error')
