"""Small helpers every node of the swarm shares: parameters, sim-time steps, ``main()``.

Node layer (rclpy); the pure modules never import this.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

__all__ = ['declare', 'run_nodes', 'step_of', 'time_msg']


def declare(node: Node, name: str, default: Any, description: str,
            low: float | None = None, high: float | None = None) -> Any:
    """Declare a parameter with a descriptor (description and range) and return its value."""
    desc = ParameterDescriptor(description=description)
    if low is not None and high is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        elif isinstance(default, float):
            desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                            to_value=float(high), step=0.0)]
    return node.declare_parameter(name, default, desc).value


def step_of(stamp: Time, dt: float) -> int:
    """The control step k whose sim time is ``stamp`` (k dt, rounded)."""
    return round((stamp.sec + stamp.nanosec * 1e-9) / dt)


def time_msg(seconds: float) -> Time:
    """A builtin_interfaces/Time for ``seconds`` of sim time."""
    ns = round(seconds * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def run_nodes(factories: Sequence[Callable[[], Node]], args: Sequence[str] | None = None) -> int:
    """init, create the nodes, spin until Ctrl-C or shutdown, then clean up (ros2/examples)."""
    rclpy.init(args=list(args) if args is not None else sys.argv)
    nodes: list[Node] = []
    try:
        nodes = [make() for make in factories]
        executor = SingleThreadedExecutor()
        for n in nodes:
            executor.add_node(n)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as err:  # a bad parameter value
        print(f'error: {err}', file=sys.stderr)
        return 2
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
    return 0
