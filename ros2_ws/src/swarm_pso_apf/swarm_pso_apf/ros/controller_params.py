"""The ``controller`` node's parameters (:func:`declare_controller`, each with its
description and range) and the fields of what it publishes every step."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from rclpy.node import Node
from swarm_fusion.ros.node_tools import base_frame_of, declare, declare_from
from swarm_fusion.ros.templates import STAMP_FIELDS

from swarm_pso_apf.errors import MotionError
from swarm_pso_apf.motion import Body, MotionParams
from swarm_pso_apf.pso import PsoParams

__all__ = ['CMD_FIELDS', 'MOTION_DESCRIPTIONS', 'PSO_DESCRIPTIONS', 'STAMPED_FIELDS',
           'STATE_FIELDS', 'ControllerSettings', 'declare_controller']

#: The fields of cmd_vel and controller_state that change from step to step, in the order
#: :meth:`ControllerNode._answer` gives them (every other field is the same every step).
CMD_FIELDS = (('linear.x', 'd'), ('angular.z', 'd'))
#: ... and of cmd_vel as TwistStamped (``cmd_vel_stamped``).
STAMPED_FIELDS = (*STAMP_FIELDS, ('twist.linear.x', 'd'), ('twist.angular.z', 'd'))
STATE_FIELDS = (*STAMP_FIELDS, ('step', 'I'),
                ('expected_position.x', 'd'), ('expected_position.y', 'd'), ('mode', 'B'),
                ('blind', '?'), ('generations', 'I'), ('pose_position.x', 'd'),
                ('pose_position.y', 'd'), ('pose_yaw', 'd'))

#: The description of each parameter of :class:`MotionParams` (``declare_from``).
MOTION_DESCRIPTIONS = {
    'dt': 'control period (s)',
    'sensor_range': 'S_R of the proximity sensors (m)',
    'attraction_gain': "gain of (x' - x) / dt in Eq. 19",
    'repulsion_gain': "gain of the rays' increments in Eq. 19 (1/s)",
    'escape': 'local-minimum escape: wall_follow or random_walk',
    'use_apf': 'use the potential field (false: the no-apf baseline)',
    'search': 'pso (the paper), random_walk, or explore (robust-fusion: coverage of '
              'the known map, needs /map and neighbours)',
    'explore_cell': 'explore: side of a coverage cell (m)',
    'cover_radius': 'explore: a robot this near a cell centre covers it (m)',
    'evidence_weight': 'explore: pull of the neighbourhood best on goals (-)',
    'goal_steps': 'explore: the most control steps one goal may take',
    'lookahead': 'explore: distance along the planned path to the expected position (m)',
    'goal_reach': 'explore: a goal this near counts as reached (m)',
    'goal_distance': 'explore: how far along the roadways a new goal is at least (m)',
    'use_bounds': 'explore: goals among the cells the fewest range bounds rule out',
    'bound_slack': 'explore: a cell farther than a bound plus this is ruled out (m)',
    'climb_area': "explore: climb the gas's slope while the cells the bounds leave "
                  'cover more than this (m^2; .inf: never)',
    'climb_step': "explore: length of one step up the gas's slope (m)",
    'climb_steps': 'explore: the most control steps one climbing step may take',
    'sink_radius': "explore: no climbing within this of where the gas's slope pointed "
                   'into rock (m)',
    'sight_range': 'explore: cells this near a robot that hears no RF burst gain '
                   'evidence that the miner is not there (m; 0: off)',
    'sight_walls': 'explore: that needs a line of sight (the RF does not pass rock)',
    'sight_evidence': 'explore: evidence a cell gains per view in sight (nats)',
    'sight_needed': 'explore: evidence that covers a cell (nats)',
    'sight_every': 'explore: control steps between two views of the silence',
    'sight_detected': 'explore: a detection starts the evidence of the cells in its '
                      'sight within its bound and this again (m)',
    'sight_near': 'explore: ... and no nearer than this times its bound (-)',
    'sight_spread': 'explore: > 0: a detection weighs the cells in its sight by the tag law '
                    'instead, the shadowing deviate per unit of log distance (-)',
    'gain_overhead': 'explore: 0: the nearest cell left is the next goal; > 0: the cell whose '
                     'way there passes over the most left to search per metre of its '
                     'distance plus this (m)',
    'gain_horizon': 'explore: ... among the cells at most this far along the roadways (m)',
    'evidence_source': 'explore: what pulls the goals: fusion (the neighbourhood best) or gas '
                       '(the strongest gas reading known, own or heard)',
    'nearest_on_gas': 'explore: once a gas reading is known, the nearest cell left (plus the '
                      'pull) is the next goal instead of goals by gain',
    'plugin': "external: the plug-in strategy's entry-point name (swarm strategies lists "
              'them)',
    'free_rays': "explore: the localiser's free_range is the sensor range (the localiser "
                 'node takes it as its own parameter)',
    'localise': 'explore: the strategy localises: a localiser node corrects the '
                'odometry against /map and this node drives on its pose (odom_topic: '
                'localised; the node corrects nothing itself)',
}

#: The description of each parameter of :class:`PsoParams` (``declare_from``).
PSO_DESCRIPTIONS = {
    'inertia': 'zeta_0 of Eq. 7', 'inertia_decay': 'c3 of Algorithm 2 line 27',
    'inertia_floor': 'lowest zeta', 'c1': 'cognitive constant', 'c2': 'social constant',
    'gain': 'local controller gain K of Eq. 7',
    'max_step': 'longest displacement of one PSO iteration (m)',
    'iteration_steps': 'most control steps one PSO iteration may take',
    'reach': 'an expected position this near counts as reached (m)',
}


@dataclass(frozen=True)
class ControllerSettings:
    """The controller's parameters, as :func:`declare_controller` reads them."""

    robot_id: int
    seed: int
    lockstep: bool
    frame_id: str
    base_frame: str
    stamped: bool  # cmd_vel as TwistStamped
    scan_yaw: float
    scan_timeout: float
    qos_name: str  # of the odom and scan subscriptions
    motion: MotionParams
    body: Body
    pso: PsoParams
    swarm_size: int
    odom_topic: str
    belief: dict[str, Any]  # a plug-in strategy's StrategySetup.belief


def declare_controller(node: Node) -> ControllerSettings:
    """Declare every parameter of the controller node ``node`` and return their values; a
    value out of range raises ValueError."""
    def text(name: str, default: str, what: str) -> str:
        return str(declare(node, name, default, what))

    motion = declare_from(node, MotionParams, MOTION_DESCRIPTIONS, error=MotionError)
    try:
        body = Body.one(
            float(declare(node, 'radius', 0.3, "this robot's radius (m)", 1e-3, 100.0)),
            float(declare(node, 'v_max', 1.0, 'speed limit (m/s), Eq. 2', 1e-3, 100.0)),
            float(declare(node, 'omega_max', 2.0, 'turn-rate limit (rad/s), Eq. 2',
                          1e-3, 100.0)))
    except MotionError as err:
        raise ValueError(str(err)) from err
    return ControllerSettings(
        robot_id=int(declare(node, 'robot_id', 0, "this robot's unique ID", 0, 2**31 - 1)),
        seed=int(declare(node, 'seed', 1, 'seed of the keyed randomness (r1, r2, random walk)',
                         0, 2**62)),
        lockstep=bool(declare(node, 'lockstep', True,
                              "wait for all of a step's inputs before answering it")),
        frame_id=text('frame_id', 'map', 'frame of the expected position'),
        base_frame=base_frame_of(node, text(
            'base_frame', '', "the robot's body frame, of a stamped cmd_vel ('': "
            "<namespace>/base_link, REP 105 with the robot's prefix)")),
        stamped=bool(declare(node, 'cmd_vel_stamped', False, 'publish cmd_vel as '
                             'geometry_msgs/TwistStamped (nav2, ros2_control) instead of '
                             'Twist')),
        scan_yaw=float(declare(node, 'scan_yaw', 0.0, "yaw of the scan's frame in the robot's "
                               "base frame (rad; a lidar mounted backwards: pi)", -7.0, 7.0)),
        scan_timeout=float(declare(
            node, 'scan_timeout', 1.0, 'out of lockstep: command zero while no scan has come '
            'for this long (s, wall time; 0: never)', 0.0, 3600.0)),
        qos_name=text('sensor_qos', 'reliable',
                      'QoS of the odom and scan subscriptions: reliable|best_effort'),
        motion=motion, body=body,
        pso=declare_from(node, PsoParams, PSO_DESCRIPTIONS, error=MotionError),
        swarm_size=int(declare(node, 'swarm_size', 64, 'explore: how many robot ids the swarm '
                               'has (beacons from higher ids are ignored)', 1, 100000)),
        odom_topic=text('odom_topic', 'odom', "the pose it drives on: odom, or a localiser's "
                        'localised'),
        belief=_belief(text('belief', '{}', "external: what the plug-in strategy is told of "
                            "the signals (JSON of the scenario's believed signals section)")))


def _belief(value: str) -> dict[str, Any]:
    """The ``belief`` parameter's object; not a JSON object raises ValueError (one line)."""
    try:
        out = json.loads(value)
    except json.JSONDecodeError as err:
        msg = f'parameter belief: not JSON ({err})'
        raise ValueError(msg) from None
    if not isinstance(out, dict):
        msg = f'parameter belief: a JSON object is needed, not {type(out).__name__}'
        raise ValueError(msg)
    return out
