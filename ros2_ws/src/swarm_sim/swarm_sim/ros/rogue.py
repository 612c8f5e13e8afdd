"""A rogue node, to try a fleet's beacon signing (the tests and ``swarm bench`` use it).

It reads /swarm/status and, every step, publishes beacons that claim robot ``--victim``'s id
(unsigned, and signed with a key of its own), replays genuine beacons it heard earlier, and,
from step ``--flood-at`` on, floods /swarm/neighbourhood for ``--flood-seconds`` as fast as it
can (taking what came in between bursts, so that the spoofs and replays of each step go on
during the flood). Prints what it sent as one JSON line when the world leaves (or on SIGINT /
SIGTERM).

    python -m swarm_sim.ros.rogue --victim 1 --x 13.8 --y 1.8 --other-key K --flood-at 40

It runs in the ROS_DOMAIN_ID of its environment, prints ``rogue: ready`` once it is up, and
with ``--burn`` only burns CPU in the flood window (what one busy process costs the run, to
compare a flood with).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from swarm_fusion.ros.beacons import BeaconSigner
from swarm_fusion.ros.node_tools import time_msg
from swarm_fusion.ros.qos import STEP
from swarm_fusion.signing import load_key
from swarm_msgs.msg import Beacon, SearchStatus

#: The fusion every spoof claims (high enough to win an election); it also tells the rogue its
#: own spoofs apart from the run's beacons when it hears them.
SPOOF_FUSION = 1.7


def _spoof(victim: int, step: int, x: float, y: float, signer: BeaconSigner) -> Beacon:
    b = Beacon(robot_id=victim, step=step, fusion=SPOOF_FUSION,
               personal_best_fusion=SPOOF_FUSION, event_code=6,
               range_bound=float('inf'), gas_concentration=0.003)
    b.header.stamp, b.header.frame_id = time_msg(step * 0.1), 'map'
    b.position.x, b.position.y = x, y
    b.personal_best.x, b.personal_best.y = x, y
    signer.seal(b, step * 0.1)
    return b


def _arguments() -> argparse.Namespace:
    """The rogue's options (what each does: the module's docstring)."""
    p = argparse.ArgumentParser()
    p.add_argument('--victim', type=int, default=1)
    p.add_argument('--x', type=float, required=True)
    p.add_argument('--y', type=float, required=True)
    p.add_argument('--other-key', type=Path, required=True)
    p.add_argument('--flood-at', type=int, default=-1, help='first step of the flood (-1: none)')
    p.add_argument('--flood-seconds', type=float, default=10.0)
    p.add_argument('--burn', action='store_true', help='in the flood window only burn CPU (for '
                   'comparison: what one busy process costs the run)')
    return p.parse_args()


def _flood(executor: SingleThreadedExecutor, flood: Any, args: argparse.Namespace,
           state: dict[str, Any], sent: dict[str, Any], other: BeaconSigner,
           unsigned: BeaconSigner) -> None:
    """Flood /swarm/neighbourhood with ``flood`` for ``args.flood_seconds`` (or with
    ``--burn`` only burn CPU that long), as fast as it can: a spoof signed with the other key
    and a forged one, over and over, taking what came in between bursts."""
    t0 = time.monotonic()
    b = _spoof(args.victim, state['step'], args.x, args.y, other)
    forged = _spoof(args.victim, state['step'], args.x, args.y, unsigned)
    while args.burn and time.monotonic() - t0 < args.flood_seconds:
        sum(range(10_000))
    while not args.burn and time.monotonic() - t0 < args.flood_seconds \
            and not state['stop']:
        for _ in range(100):
            try:
                flood.publish(b)
                flood.publish(forged)
                sent['flood'] += 2
            except RCLError:  # the middleware refused: go on
                sent['refused'] = sent.get('refused', 0) + 1
        # Between bursts, what came in: each new step's spoofs and replays go on
        # during the flood too (a run can end inside the flood window).
        for _ in range(2):
            executor.spin_once(timeout_sec=0)
    sent['flood_s'] = round(time.monotonic() - t0, 2)


def main() -> int:
    """Entry point of ``python -m swarm_sim.ros.rogue``: runs until the world leaves (or
    SIGINT / SIGTERM), then prints what it sent as one JSON line."""
    args = _arguments()
    unsigned, other = BeaconSigner(None), BeaconSigner(load_key(args.other_key))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')),
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node('rogue', context=context)
    pub = node.create_publisher(Beacon, '/swarm/neighbourhood', STEP)
    # The flood: reliable (a best-effort writer would not even match the run's reliable
    # readers) and keep-last, so that it never waits for acknowledgements: as fast as it can.
    flood = node.create_publisher(Beacon, '/swarm/neighbourhood', QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE))
    heard: list[Beacon] = []
    sent = {'spoofed': 0, 'replayed': 0, 'stale': 0, 'flood': 0, 'first_step': -1,
            'flood_s': 0.0}
    newest: dict[int, tuple[int, int]] = {}  # sender: (step, timestamp) of its newest heard
    state: dict[str, Any] = {'step': -1, 'flooded': False, 'stop': False, 'seen_world': False}

    def on_beacon(b: Beacon) -> None:
        # Not its own spoofs (it hears its own publications): those it replays are the run's.
        own = b.robot_id == args.victim and b.fusion == SPOOF_FUSION and \
            (b.position.x, b.position.y) == (args.x, args.y)
        if not own and (b.robot_id == args.victim or len(heard) < 5000):
            heard.append(b)
        if not own:
            key = (int(b.step), int(b.timestamp_ns))
            newest[int(b.robot_id)] = max(newest.get(int(b.robot_id), key), key)

    def on_status(msg: SearchStatus) -> None:
        k = int(msg.step)
        if k == state['step']:
            return
        state['step'] = k
        if sent['first_step'] < 0:
            sent['first_step'] = k
        try:
            for signer in (unsigned, other):
                pub.publish(_spoof(args.victim, k, args.x, args.y, signer))
                sent['spoofed'] += 1
            for old in heard[-3:]:  # genuine beacons again: the latest and two before
                pub.publish(old)
                sent['replayed'] += 1
                # stale: its sender sent a newer one since (a radio must call it replayed)
                sent['stale'] += int((int(old.step), int(old.timestamp_ns))
                                     < newest[int(old.robot_id)])
        except RCLError:  # the middleware refused (its queue for the readers is full)
            sent['refused'] = sent.get('refused', 0) + 1
        if msg.finished:
            state['stop'] = True

    def on_signal(signum: int, frame: Any) -> None:
        state['stop'] = True

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    node.create_subscription(SearchStatus, '/swarm/status', on_status, STEP)
    node.create_subscription(Beacon, '/swarm/neighbourhood', on_beacon, STEP)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    print('rogue: ready', flush=True)
    try:
        while not state['stop']:
            executor.spin_once(timeout_sec=0.05)
            present = node.count_publishers('/swarm/status') > 0
            state['seen_world'] = state['seen_world'] or present
            if state['seen_world'] and not present:
                break
            if args.flood_at >= 0 and not state['flooded'] and state['step'] >= args.flood_at:
                state['flooded'] = True
                _flood(executor, flood, args, state, sent, other, unsigned)
    finally:
        print(json.dumps(sent), flush=True)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return 0


if __name__ == '__main__':
    sys.exit(main())
