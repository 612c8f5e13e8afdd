"""``swarm play``, ``swarm rerun`` and ``swarm view``: a run's bag back into a graph, and the
live view."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm_sim.cli.options import Command, finite_number, port_number

__all__ = ['COMMANDS']


def _play_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('bag', type=Path, metavar='BAG', help='the rosbag2 directory of a run')
    p.add_argument('--rate', type=finite_number, default=1.0, metavar='R',
                   help='sim seconds per wall second (default 1: real time; 10: ten times '
                        'faster)')
    p.add_argument('--start', type=finite_number, default=0.0, metavar='S',
                   help='start at sim time S (s); what came before is skipped, except the '
                        'latched map and manifest')
    p.add_argument('--topics', metavar='REGEX',
                   help='play only the topics this regular expression finds (re.search); '
                        '/clock is always played')
    p.add_argument('--loop', action='store_true', help='play again from the start until Ctrl-C')
    p.add_argument('--delay', type=finite_number, default=1.0, metavar='S',
                   help='wall seconds between advertising the topics and the first message, '
                        'for subscribers to be matched (default 1)')
    p.add_argument('--wait-for', type=lambda v: tuple(t for t in v.split(',') if t),
                   default=(), metavar='TOPIC[,TOPIC...]',
                   help='start only once each of these topics has a subscriber (up to 60 s): '
                        'a node under test gets the first message too')
    p.add_argument('--quiet', action='store_true', help='no progress bar')


def _play(args: argparse.Namespace) -> int:
    import os
    import sys

    from swarm_sim.ros.play import PlayOptions, play

    opts = PlayOptions(rate=args.rate, start=args.start, topics=args.topics, loop=args.loop,
                       delay=args.delay, wait_for=args.wait_for,
                       quiet=args.quiet or not sys.stderr.isatty())
    print(f'swarm play: {args.bag} at {args.rate:g}x sim time, ROS_DOMAIN_ID='
          f'{os.environ.get("ROS_DOMAIN_ID", "0")}' + (' (looping)' if args.loop else ''),
          flush=True)
    result = play(args.bag, opts)
    n = sum(result.published.values())
    print(f'{"stopped" if result.interrupted else "played"}: {n:,} messages on '
          f'{len(result.published)} topics, {result.sim_span_s:.1f} s of sim time'
          + (f', {result.passes} complete passes' if args.loop else ''))
    return 130 if result.interrupted else 0




def _rerun_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('bag', type=Path, metavar='BAG', help='the rosbag2 directory of a lockstep run')
    p.add_argument('--node', required=True, choices=('fusion', 'controller'),
                   help='the node to rerun')
    p.add_argument('--robot', type=int, required=True, metavar='N', help='the robot whose '
                   'inputs it is fed')
    p.add_argument('--params', type=Path, metavar='FILE',
                   help="parameters over the run's (YAML: a flat mapping, or a ROS parameters "
                        'file naming /robot_N/NODE or /**)')
    p.add_argument('--timeout', type=finite_number, default=30.0, metavar='S',
                   help='longest wait for the node to answer one step (default 30 s)')


def _rerun(args: argparse.Namespace) -> int:
    import sys

    from swarm_sim.ros.rerun import rerun

    result = rerun(args.bag, args.node, args.robot, args.params, args.timeout,
                   quiet=not sys.stderr.isatty())
    what = ', '.join(f'{t} {n}' for t, n in result.by_topic.items())
    if result.first_difference is None:
        print(f'identical: {result.identical} of {result.compared} messages ({what}); '
              f'{result.steps} steps of robot {args.robot} fed to a fresh {args.node} node')
        return 0
    print(f'differs at {result.first_difference}')
    print(f'identical: {result.identical} of {result.compared} messages')
    return 1




def _view_arguments(p: argparse.ArgumentParser) -> None:
    from swarm_sim.ros.foxglove_view import DEFAULT_PORT

    p.add_argument('port', type=port_number, nargs='?', default=DEFAULT_PORT, metavar='PORT',
                   help=f'WebSocket port (default {DEFAULT_PORT})')
    p.add_argument('--host', default='127.0.0.1',
                   help='address to listen on (default 127.0.0.1: this machine only; 0.0.0.0: '
                        'every interface)')
    p.add_argument('--write-layout', type=Path, metavar='FILE',
                   help='write a Foxglove layout for --robots robots to FILE and exit')
    p.add_argument('--robots', type=int, default=5, help='robots in the layout (default 5)')


def _view(args: argparse.Namespace) -> int:
    import os
    import signal

    if args.write_layout is not None:
        from swarm_sim.ros.foxglove_layout import layout_json

        args.write_layout.parent.mkdir(parents=True, exist_ok=True)
        args.write_layout.write_text(layout_json(args.robots))
        print(f'wrote {args.write_layout} (Foxglove: Layouts > Import from file)')
        return 0
    import rclpy
    from rclpy.task import Future
    from swarm_fusion.ros.node_tools import make_executor

    from swarm_sim.ros.foxglove_view import FoxgloveView

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')),
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop: Future = Future()

    def on_signal(signum: int, frame: object) -> None:
        if not stop.done():
            stop.set_result(True)

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = rclpy.create_node('swarm_view', context=context)
    view = None
    try:
        view = FoxgloveView(node, args.port, args.host)
        view.discover()
        print(f'swarm view: serving ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")} on '
              f'ws://{args.host}:{view.port} (Foxglove: Open connection > Foxglove WebSocket); '
              'Ctrl-C stops', flush=True)
        executor = make_executor(context)
        executor.add_node(node)
        while not stop.done():
            executor.spin_until_future_complete(stop, timeout_sec=0.5)
    finally:
        if view is not None:
            view.close()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        for sig, handler in old.items():
            signal.signal(sig, handler)
    return 0


COMMANDS = (
    Command('play', "republish a recorded run (as 'ros2 bag play'), paced by its sim time",
            'Republish the messages of a bag into the ROS domain of the environment '
            '(ROS_DOMAIN_ID), with their topic names, types and QoS, and the /clock of the run '
            '(sim time), at --rate times real time: for any node or viewer in the domain. '
            'Ctrl-C stops it cleanly.',
            _play_arguments, _play),
    Command('rerun', "feed a fresh fusion or controller node a robot's recorded inputs and "
            'compare', "Feed a fresh fusion or controller node robot N's recorded inputs, step "
            'by step in lockstep order (in a private ROS domain), collect what it publishes and '
            "compare it message by message with the bag: 'identical: K of K messages' and exit "
            '0, or the first differing step and field and exit 1. The node runs with the '
            "run's parameters (params.yaml beside the bag, or the bag's manifest), --params "
            'over them.',
            _rerun_arguments, _rerun),
    Command('view', 'serve the running graph to Foxglove (WebSocket), as foxglove_bridge',
            'Serve every topic of the ROS graph in the domain of the environment '
            '(ROS_DOMAIN_ID) over the Foxglove WebSocket protocol, with its ROS 2 message '
            'definition: open ws://HOST:PORT in Foxglove (Open connection > Foxglove '
            'WebSocket) and import the layout of --write-layout. Until Ctrl-C.',
            _view_arguments, _view),
)
