"""The ``world`` node's parameters and the world they make.

:func:`declare_world` declares the run's settings, :func:`declare_signer` the fleet's key,
:func:`declare_faults` the injected faults; :func:`make_world` loads the scenario with its
strategy and overrides and builds the :class:`~swarm_sim.sim.world.World` of the run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from rclpy.node import Node
from swarm_fusion.ros.beacons import BeaconSigner, key_of_parameter
from swarm_fusion.ros.node_tools import declare

from swarm_sim.scenario.mismatch import WORLDS
from swarm_sim.scenario.scenario import Scenario, apply_strategy, load_scenario
from swarm_sim.sim.world import World
from swarm_sim.world.outcome import Faults

__all__ = ['WorldParams', 'declare_faults', 'declare_signer', 'declare_world', 'make_world']


@dataclass(frozen=True)
class WorldParams:
    """The world node's settings, as its parameters give them (:func:`declare_world`)."""

    scenario: str  # scenario name or YAML file
    robots: int  # 0: the scenario's
    seed: int  # -1: the scenario's
    max_steps: int  # 0: the scenario's
    strategy: str
    world: str  # nominal or mismatch (swarm_sim.scenario.mismatch)
    mode: str  # lockstep or realtime
    lost_timeout: float  # a robot silent this long (wall s) is marked lost
    start_timeout: float  # how long to wait for the robots and their answers to step 0 (s)
    wait_recorder: bool
    markers_every: int  # 0: never
    summary_file: str  # '': none
    kill: Any  # robot ids to stop answering ([-1]: none), as declared


def declare_world(node: Node) -> WorldParams:
    """Declare the world's parameters but for the key and the faults, and return them; a
    ``mode`` other than lockstep or realtime raises ValueError."""
    path = str(declare(node, 'scenario', 'fig10_mine', 'scenario name or YAML file'))
    robots = int(declare(node, 'robots', 0, "robot count (0: the scenario's)", 0, 100000))
    seed = int(declare(node, 'seed', -1, "seed (-1: the scenario's)", -1, 2**62))
    max_steps = int(declare(node, 'max_steps', 0, "step limit (0: the scenario's)",
                            0, 10**9))
    strategy = str(declare(node, 'strategy', 'fusion-pso', "the robots' strategy (named in "
                           'the summary)'))
    mode = str(declare(node, 'mode', 'lockstep', 'lockstep or realtime'))
    if mode not in ('lockstep', 'realtime'):
        msg = f"mode must be 'lockstep' or 'realtime', got {mode!r}"
        raise ValueError(msg)
    world = str(declare(node, 'world', 'nominal', 'nominal, or mismatch: the truth drawn '
                        'around the belief by the seed'))
    if world not in WORLDS:
        msg = f"world must be one of {', '.join(WORLDS)}, got {world!r}"
        raise ValueError(msg)
    return WorldParams(
        path, robots, seed, max_steps, strategy, world, mode,
        lost_timeout=float(declare(node, 'lost_timeout', 5.0, 'a robot silent this '
                                   'long (wall s) is marked lost (from step 1)', 0.1, 3600.0)),
        start_timeout=float(declare(node, 'start_timeout', 60.0, 'how long to wait for '
                                    'the robots (and recorder) to appear, and for '
                                    'their answers to step 0 (s)', 0.1, 3600.0)),
        wait_recorder=bool(declare(node, 'wait_for_recorder', False,
                                   'do not start before a recorder listens')),
        markers_every=int(declare(node, 'markers_every', 5, 'publish markers every N '
                                  'steps (0: never)', 0, 10**6)),
        summary_file=str(declare(node, 'summary_file', '', 'write the run summary here '
                                 '(JSON) when the run ends')),
        kill=declare(node, 'kill', [-1], 'robot ids to stop answering ([-1]: none)'))


def declare_signer(node: Node) -> BeaconSigner:
    """Declare the fleet's key file and return the radio's signer of it (logged)."""
    signer = BeaconSigner(key_of_parameter(str(declare(
        node, 'key_file', '', "the fleet's key file: relay only signed beacons, and only "
        "those count as a robot's answer ('': unsigned)"))))
    node.get_logger().info(f'beacon signing: {signer.describe()}')
    return signer


def declare_faults(node: Node, kills: Any) -> Faults:
    """Declare the injected faults and return them, killing the robots ``kills`` (the ``kill``
    parameter; -1 is none); a value :class:`Faults` rejects raises SimError."""
    return Faults(
        beacon_loss=float(declare(node, 'beacon_loss', 0.0, 'probability a beacon '
                                  'misses a receiver', 0.0, 1.0)),
        occlusion=bool(declare(node, 'occlusion', False, 'walls block beacons')),
        sensor_dropout=float(declare(node, 'sensor_dropout', 0.0, 'probability a '
                                     'signal reading is missing', 0.0, 1.0)),
        kill=tuple(int(k) for k in kills if int(k) != -1),
        kill_at_step=int(declare(node, 'kill_at_step', 0, 'first step the killed '
                                 'robots do not take part in', 0, 10**9)))


def make_world(scenario: Scenario | None, p: WorldParams, faults: Faults
               ) -> tuple[Scenario, World]:
    """The run's scenario (``scenario``, or the one ``p`` names, with its strategy and
    overrides) and its world, whose step kernels are loaded already; a bad scenario raises
    SimError."""
    s = scenario if scenario is not None else load_scenario(p.scenario)
    s = apply_strategy(s, p.strategy).with_overrides(
        robots=p.robots or None, seed=None if p.seed < 0 else p.seed,
        max_steps=p.max_steps or None, world=p.world)
    world = World(s, s.seed, faults)
    # A step's kernels load (numba's cache) on their first call, some 0.1 s: a
    # throwaway copy of the world takes one step now, so that step 0 does not wait.
    spare = World(s, s.seed, faults)
    spare.observe()
    spare.advance(np.zeros(spare.n), np.zeros(spare.n))
    return s, world
