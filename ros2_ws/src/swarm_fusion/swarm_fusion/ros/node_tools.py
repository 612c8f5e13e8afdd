"""Small helpers every node of the swarm shares: parameters, sim-time steps, ``main()``.

Node layer (rclpy); the pure modules never import this.
"""

from __future__ import annotations

import dataclasses
import gc
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, Generic, TypeVar

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future

__all__ = ['StepSlots', 'StepTime', 'base_frame_of', 'declare', 'declare_from', 'executor_of',
           'freeze_startup', 'run_nodes', 'share_clock', 'stamp_of', 'step_of', 'time_msg']

T = TypeVar('T')
S = TypeVar('S')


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


def base_frame_of(node: Node, value: str) -> str:
    """A robot's body frame: ``value``, or for '' REP 105's ``base_link`` with the node's
    namespace as its prefix (``robot_3/base_link``, as the world's /tf names it)."""
    ns = node.get_namespace().strip('/')
    return value or (f'{ns}/base_link' if ns else 'base_link')


def step_of(stamp: Time, dt: float) -> int:
    """The control step k whose sim time is ``stamp`` (k dt, rounded)."""
    return round((stamp.sec + stamp.nanosec * 1e-9) / dt)


class StepTime:
    """A node's control steps and their stamps. On sim time (``use_sim_time``, every run of the
    project) step k is the stamp k dt, as :func:`step_of` gives it. On the wall clock (a fleet's
    drivers stamp with the time since 1970, whose k would not fit a message's uint32 step) k
    counts from the whole second of the first stamp the node takes, and :meth:`seconds` gives
    the stamp of a step back in the same time."""

    def __init__(self, node: Node, dt: float) -> None:
        self.dt = dt
        sim = node.has_parameter('use_sim_time') and bool(node.get_parameter('use_sim_time').value)
        self.origin: float | None = 0.0 if sim else None

    def step(self, stamp: Time) -> int:
        """The control step of ``stamp`` (a stamp before the origin gives a negative step)."""
        t = stamp.sec + stamp.nanosec * 1e-9
        if self.origin is None:
            self.origin = float(stamp.sec)
        return round((t - self.origin) / self.dt)

    def seconds(self, step: int) -> float:
        """The stamp of step ``step`` (s)."""
        return (self.origin or 0.0) + step * self.dt


def stamp_of(seconds: float) -> tuple[int, int]:
    """(sec, nanosec) of a builtin_interfaces/Time for ``seconds`` of sim time."""
    ns = round(seconds * 1e9)
    return ns // 1_000_000_000, ns % 1_000_000_000


def time_msg(seconds: float) -> Time:
    """A builtin_interfaces/Time for ``seconds`` of sim time."""
    sec, nanosec = stamp_of(seconds)
    return Time(sec=sec, nanosec=nanosec)


def make_executor(context: Any = None) -> Any:
    """The executor every process of the project spins: rclpy's EventsExecutor (its C++
    event loop; the SingleThreadedExecutor rebuilds a wait set over every entity of every node
    for each batch of callbacks, which grows with the robots in a process), or the
    SingleThreadedExecutor when ``SWARM_EXECUTOR=single`` or the events executor is missing."""
    if os.environ.get('SWARM_EXECUTOR', 'events') != 'single':
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def share_clock(nodes: Sequence[Node]) -> int:
    """Let the nodes of one process that follow /clock (``use_sim_time``) share the first such
    node's subscription to it, as a component container shares one clock: each node keeps its
    own clock, parameter and ROS time, but /clock is delivered (and handled) once per process,
    not once per node (a lockstep robot process took it twice a step). Returns how many
    subscriptions were saved. A node whose ``use_sim_time`` is later set to false goes back to
    the system time by itself; setting it on the first node changes it for all of them."""
    def sim(n: Node) -> bool:
        return bool(n.has_parameter('use_sim_time') and n.get_parameter('use_sim_time').value)

    followers = [n for n in nodes if sim(n) and hasattr(n, '_time_source')]
    saved = 0
    for n in followers[1:]:
        n._time_source.detach_node()  # its /clock subscription goes
        followers[0]._time_source.attach_clock(n.get_clock())
        saved += 1
    return saved


def freeze_startup() -> None:
    """Move everything made so far (modules, compiled kernels, message classes, the nodes)
    out of the cyclic garbage collector's sight (``gc.freeze``): a node makes short-lived
    messages every step, and each full collection would otherwise walk the hundreds of
    thousands of objects of start-up again. Measured on a 10-robot ``--processes`` run: some
    9 % less CPU in the robots' processes. Whoever calls it gives them back with
    ``gc.unfreeze()`` when its nodes are gone."""
    gc.collect()
    gc.freeze()


def executor_of(nodes: Sequence[Node], context: Any = None) -> Any:
    """The executor a process spins its ``nodes`` on, once they are all made: one /clock
    subscription among them (:func:`share_clock`), :func:`make_executor` with every node added,
    and start-up frozen (:func:`freeze_startup`; call ``gc.unfreeze()`` once they are gone)."""
    share_clock(nodes)
    executor = make_executor(context)
    for n in nodes:
        executor.add_node(n)
    freeze_startup()
    return executor


def run_nodes(factories: Sequence[Callable[[], Node]], args: Sequence[str] | None = None,
              done: Callable[[list[Node]], bool] | None = None,
              on_exit: Callable[[list[Node]], None] | None = None, name: str = 'error') -> int:
    """init, create the nodes, spin until Ctrl-C, shutdown or ``done``, then clean up.

    The ros2/examples pattern. ``on_exit`` runs before the nodes are destroyed, however the
    spin ended (to close a bag, write a summary). A bad parameter gives one line and exit 2;
    a node that sets its ``failure`` (a sentence: a plug-in strategy failed) stops the spin,
    and the process says it in one line and exits 3.
    """
    rclpy.init(args=list(args) if args is not None else sys.argv)
    nodes: list[Node] = []
    failure: str | None = None
    try:
        nodes = [make() for make in factories]
        executor = executor_of(nodes)
        # The executor's own loop, a tenth of a second at a time (the events executor's
        # spin() without a timeout delivers nothing in this rclpy; the loop also checks done).
        never: Future = Future()
        while rclpy.ok() and not (done is not None and done(nodes)):
            executor.spin_until_future_complete(never, timeout_sec=0.1)
            failure = next((f for f in (getattr(n, 'failure', None) for n in nodes) if f),
                           None)
            if failure is not None:
                break
        for _ in range(5):  # let the last messages go out
            executor.spin_once(timeout_sec=0.02)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as err:  # a bad parameter value
        print(f'{name}: {err}', file=sys.stderr)
        return 2
    finally:
        if on_exit is not None and nodes:
            on_exit(nodes)
        for n in nodes:
            n.destroy_node()
        gc.unfreeze()
        rclpy.try_shutdown()
    if failure is not None:
        print(f'{name.split(":")[0]}: {failure}', file=sys.stderr, flush=True)
        return 3
    return 0


def declare_from(node: Node, cls: type[T], descriptions: dict[str, str],
                 fixed: dict[str, Any] | None = None, error: type[Exception] = ValueError) -> T:
    """Declare one parameter per field of the frozen dataclass ``cls`` and build it.

    Defaults come from the dataclass (tuples become arrays); ``fixed`` fields are not
    declared. A value the dataclass rejects raises ``ValueError`` naming it.
    """
    fixed = fixed or {}
    values: dict[str, Any] = dict(fixed)
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        if not f.init or f.name in fixed:
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        value = declare(node, f.name, list(default) if isinstance(default, tuple) else default,
                        descriptions.get(f.name, f'{cls.__name__}.{f.name}'))
        values[f.name] = tuple(value) if isinstance(default, tuple) else value
    try:
        return cls(**values)
    except error as err:
        raise ValueError(str(err)) from err


class StepSlots(Generic[S]):
    """A lockstep node's inbox: each step's inputs gathered in one slot, whatever the order.

    ``slot(k)`` is step k's slot (made on first use) or None once k is done; ``finish(k)``
    marks k done and drops every slot up to it.
    """

    def __init__(self, make: Callable[[], S]) -> None:
        self._make = make
        self._slots: dict[int, S] = {}
        self.last_done = -1

    def slot(self, step: int) -> S | None:
        """Step ``step``'s slot, or None when that step is already done."""
        if step <= self.last_done:
            return None
        if step not in self._slots:
            self._slots[step] = self._make()
        return self._slots[step]

    def fill(self, step: int, **inputs: Any) -> bool:
        """Put ``inputs`` (attribute = value) into step ``step``'s slot; False (and nothing
        stored) when that step is already done."""
        slot = self.slot(step)
        if slot is None:
            return False
        for name, value in inputs.items():
            setattr(slot, name, value)
        return True

    def pending(self) -> list[int]:
        """The steps with a slot that are not done yet."""
        return list(self._slots)

    def get(self, step: int) -> S | None:
        """Step ``step``'s slot if it exists (does not make one)."""
        return self._slots.get(step)

    def finish(self, step: int) -> None:
        """Step ``step`` is answered: forget it and every earlier step."""
        self.last_done = step
        for k in [k for k in self._slots if k <= step]:
            del self._slots[k]
