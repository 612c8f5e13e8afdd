"""``swarm rerun``: feed a fresh fusion or controller node one robot's recorded inputs and
compare its outputs with the recorded ones, message by message.

The inputs are published as the recorded bytes (serialized publishing), step by step in
lockstep order, in a private ROS domain; rosbag2 is not on the package registry, the bag is
read with rosbags.
"""

from __future__ import annotations

import math
import os
import random
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarm_sim.errors import SimError
from swarm_sim.progress import progress
from swarm_sim.ros.bags import open_bag

__all__ = ['RERUN_INPUTS', 'RERUN_OUTPUTS', 'RerunResult', 'node_parameters_of', 'rerun']


#: What a node of each kind takes (robot-namespace topics; odom last: the step's trigger) and
#: what it answers with. The fusion's beacons go on /swarm/neighbourhood (its own only).
RERUN_INPUTS = {'fusion': ('signals', 'neighbours', 'odom'),
                'controller': ('scan', 'fusion', 'neighbours', 'odom')}
RERUN_OUTPUTS = {'fusion': ('fusion', '/swarm/neighbourhood'),
                 'controller': ('controller_state', 'cmd_vel')}


@dataclass
class RerunResult:
    """How a rerun's outputs compare with the recorded ones."""

    compared: int = 0  # recorded messages compared
    identical: int = 0  # of them, byte for byte equal
    by_topic: dict[str, int] = field(default_factory=dict)
    first_difference: str | None = None  # 'step K: topic field: recorded A, rerun B'
    steps: int = 0


def node_parameters_of(bag: Path, node: str, robot: int, params_file: Path | None = None
                       ) -> dict[str, Any]:
    """The parameters robot ``robot``'s ``node`` ran with: from the run folder's params.yaml
    beside the bag, or rebuilt from the bag's manifest; then ``params_file``'s values over
    them (a flat mapping, or a ROS parameters file naming the node or ``/**``)."""
    from swarm_sim.scenario.scenario import robot_node_parameters
    from swarm_sim.yaml_files import read_yaml_mapping

    name = f'/robot_{robot}/{node}'
    beside = bag.parent / 'params.yaml'
    params: dict[str, Any] | None = None
    if beside.exists():
        data = read_yaml_mapping(beside, 'parameters')
        entry = data.get(name)
        if isinstance(entry, dict):
            params = dict(entry.get('ros__parameters') or {})
    if params is None:
        s = _scenario_of_manifest(bag)
        if not 0 <= robot < s.robots.count:
            msg = f'--robot: no robot {robot} in this run (robots are 0..{s.robots.count - 1})'
            raise SimError(msg)
        params = robot_node_parameters(s, robot, _manifest(bag).get('mode') != 'realtime')[node]
    if params_file is not None:
        data = read_yaml_mapping(params_file, 'parameters')
        over: Any = data
        for key in (name, name.lstrip('/'), node, '/**'):
            if isinstance(data.get(key), dict) and 'ros__parameters' in data[key]:
                over = data[key]['ros__parameters']
                break
        if not isinstance(over, dict) or any('ros__parameters' in str(k) for k in over):
            msg = f'{params_file}: no parameters for {name} (a flat mapping or {name}: ' \
                  'ros__parameters: ...)'
            raise SimError(msg)
        for key, value in over.items():
            base = params.get(key)
            # 1 for a parameter that is a double: what a person writing YAML means by it
            if isinstance(base, float) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            elif isinstance(base, list) and isinstance(value, list) and base \
                    and all(isinstance(b, float) for b in base):
                value = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                         for v in value]
            params[key] = value
    return params


def _manifest(bag: Path) -> dict[str, Any]:
    import json

    from swarm_fusion.typestore import swarm_typestore

    reader = open_bag(bag)
    try:
        conns = [c for c in reader.connections if c.topic == '/swarm/manifest']
        for _, _, raw in reader.messages(connections=conns):
            return dict(json.loads(swarm_typestore().deserialize_cdr(
                raw, 'std_msgs/msg/String').data))
    finally:
        reader.close()
    msg = f'{bag}: no /swarm/manifest in the bag, and no params.yaml beside it'
    raise SimError(msg)


def _scenario_of_manifest(bag: Path) -> Any:
    import yaml

    from swarm_sim.scenario.scenario import apply_strategy, scenario_from_mapping

    m = _manifest(bag)
    try:
        data = yaml.safe_load(m.get('scenario') or '')
    except yaml.YAMLError as err:
        msg = f"{bag}: the manifest's scenario is not YAML: {err}"
        raise SimError(msg) from None
    if not isinstance(data, dict):
        msg = f'{bag}: the manifest holds no scenario'
        raise SimError(msg)
    s = scenario_from_mapping(data, Path(m.get('scenario_file') or 'scenario.yaml'))
    return apply_strategy(s, m.get('strategy', 'fusion-pso')).with_overrides(
        robots=m.get('robots'), seed=m.get('seed'), max_steps=m.get('max_steps'),
        world=m.get('world', 'nominal'))


def _step_of(topic: str, msg: Any, dt: float) -> int | None:
    """The step a recorded message belongs to (None: a message without one, cmd_vel)."""
    if hasattr(msg, 'step'):
        return int(msg.step)
    header = getattr(msg, 'header', None)
    if header is None:
        return None
    return round((header.stamp.sec + header.stamp.nanosec * 1e-9) / dt)


def _recorded(bag: Path, node: str, robot: int, dt: float
              ) -> tuple[dict[int, list[tuple[str, bytes]]], list[tuple[str, int | None, bytes]],
                         bytes | None, dict[str, tuple[str, ...]]]:
    """Robot ``robot``'s recorded inputs of ``node`` by step (in the bag's order within a
    step), its recorded outputs in order (topic, step, bytes), the /map's bytes, and for each
    output recorded in an older layout the fields it did not have (not compared)."""
    from swarm_fusion.typestore import swarm_typestore

    store = swarm_typestore()
    ns = f'/robot_{robot}'
    inputs = {f'{ns}/{t}': t for t in RERUN_INPUTS[node]}
    outputs = {(t if t.startswith('/') else f'{ns}/{t}') for t in RERUN_OUTPUTS[node]}
    by_step: dict[int, list[tuple[str, bytes]]] = {}
    out: list[tuple[str, int | None, bytes]] = []
    grid: bytes | None = None
    reader = open_bag(bag)
    try:
        conns = [c for c in reader.connections
                 if c.topic in inputs or c.topic in outputs or c.topic == '/map']
        if not any(c.topic == f'{ns}/odom' for c in conns):
            msg = f'{bag}: no {ns}/odom in the bag (is there a robot {robot}?)'
            raise SimError(msg)
        from swarm_sim.ros.old_messages import ADDED, upgrades

        fix = upgrades(bag, conns)  # an older layout's messages as the nodes take them now
        for conn, _, raw in reader.messages(connections=conns):
            if conn.topic == '/map':
                grid = bytes(raw)
                continue
            if conn.id in fix:
                raw = fix[conn.id](raw)
            msg = store.deserialize_cdr(raw, conn.msgtype)
            step = _step_of(conn.topic, msg, dt)
            if conn.topic in inputs and step is not None:
                by_step.setdefault(step, []).append((inputs[conn.topic], bytes(raw)))
            elif conn.topic in outputs:
                if conn.topic == '/swarm/neighbourhood' and int(msg.robot_id) != robot:
                    continue
                out.append((conn.topic, step, bytes(raw)))
    finally:
        reader.close()
    older = {c.topic: ADDED[c.msgtype] for c in conns if c.id in fix and c.topic in outputs}
    return by_step, out, grid, older


def rerun(bag: Path, node: str, robot: int, params_file: Path | None = None,
          answer_timeout: float = 30.0, quiet: bool = False) -> RerunResult:
    """Feed a fresh ``node`` ('fusion' or 'controller') robot ``robot``'s recorded inputs,
    step by step in lockstep order, in a private ROS domain; compare what it publishes with
    what was recorded, message by message."""
    import rclpy
    from swarm_fusion.ros.node_tools import make_executor

    if node not in RERUN_INPUTS:
        msg = f"--node must be 'fusion' or 'controller', got {node!r}"
        raise SimError(msg)
    params = node_parameters_of(bag, node, robot, params_file)
    _check_rerunnable(params, node, robot)
    dt = float(params.get('dt', 0.1))
    by_step, recorded, grid, older = _recorded(bag, node, robot, dt)
    wanted = max((k for _, _, k in _stepped(recorded)), default=-1)
    if not recorded:
        msg = f'{bag}: robot {robot} recorded no {node} output to compare with'
        raise SimError(msg)
    kind = _node_class(node)

    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    domain = random.SystemRandom().randint(101, 200)  # private: nothing else of a run hears it
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain,
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    ns = f'robot_{robot}'
    made: Any = None
    feeder: Any = None
    result = RerunResult()
    try:
        made = _node_under_test(kind, context, ns, node, params)
        feeder = rclpy.create_node('swarm_rerun', namespace=ns, context=context)
        pubs, got = _connect_feeder(feeder, node, ns, grid)
        executor = make_executor(context)
        executor.add_node(made)
        executor.add_node(feeder)
        _spin_until(executor, lambda: all(p.get_subscription_count() > 0
                                          for t, p in pubs.items()
                                          if t in _used_inputs(made, node))
                    and all(s.get_publisher_count() > 0 for s in feeder.subscriptions),
                    answer_timeout, 'the node under test did not connect')
        steps = sorted(k for k in by_step if k <= wanted)
        _feed(executor, steps, by_step, pubs, got, _answers_expected(recorded),
              answer_timeout, quiet)
        result.steps = len(steps)
        _compare(recorded, got, result, older)
    finally:
        for n in (made, feeder):
            if n is not None:
                n.destroy_node()
        rclpy.try_shutdown(context=context)
    return result


def _check_rerunnable(params: dict[str, Any], node: str, robot: int) -> None:
    """Raise SimError unless a node that ran with ``params`` can be rerun from the bag: on the
    odometry, fed by the world's radio, in lockstep."""
    if params.get('odom_topic', 'odom') != 'odom':
        msg = (f"robot {robot}'s {node} drives on its localiser's pose "
               f"({params['odom_topic']}), which the bag does not hold: rerun it with the "
               'fusion-pso family of strategies, or record the localiser')
        raise SimError(msg)
    if float(params.get('comm_range', 0.0)) > 0:
        msg = 'the fusion took beacons from /swarm/neighbourhood itself (comm_range > 0): ' \
              'rerun feeds what the world delivered on neighbours only'
        raise SimError(msg)
    if not bool(params.get('lockstep', True)):
        msg = 'a realtime run cannot be rerun step by step (its nodes took the latest inputs)'
        raise SimError(msg)


def _node_class(node: str) -> Any:
    """The class of the node ``node`` ('fusion' or 'controller')."""
    if node == 'fusion':
        from swarm_fusion.ros.fusion_node import FusionNode as Made
    else:
        from swarm_pso_apf.ros.controller_node import ControllerNode as Made  # type: ignore[assignment]
    return Made


def _node_under_test(kind: Any, context: Any, ns: str, node: str, params: dict[str, Any]
                     ) -> Any:
    """A fresh node of class ``kind`` in namespace ``ns`` with the parameters ``params``,
    every one of which it must have (else SimError)."""
    from rclpy.exceptions import ParameterException
    from rclpy.parameter import Parameter

    try:
        made = kind(context=context, namespace=ns,
                    parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    except (ValueError, TypeError, ParameterException) as err:
        msg = f'/{ns}/{node}: bad parameter: {err}'
        raise SimError(msg) from None
    unknown = sorted(k for k in params if not made.has_parameter(k))
    if unknown:
        made.destroy_node()  # (the caller has no node to destroy yet)
        msg = f'/{ns}/{node} has no parameter {", ".join(unknown)}'
        raise SimError(msg)
    return made


def _connect_feeder(feeder: Any, node: str, ns: str, grid: bytes | None
                    ) -> tuple[dict[str, Any], dict[str, list[bytes]]]:
    """The feeder's publishers of the inputs of ``node`` (and, for the controller, the
    recorded /map, latched), and what it receives of the node's outputs, by topic (filled as
    they come)."""
    from swarm_fusion.ros.qos import LATCHED, STEP

    from swarm_sim.topics import ROBOT_TOPICS, message_class

    kinds = {**ROBOT_TOPICS}
    pubs = {t: feeder.create_publisher(message_class(kinds[t]), t, STEP)
            for t in RERUN_INPUTS[node]}
    if grid is not None and node == 'controller':
        map_pub = feeder.create_publisher(message_class('nav_msgs/msg/OccupancyGrid'),
                                          '/map', LATCHED)
        map_pub.publish(grid)
    got: dict[str, list[bytes]] = {}
    for t in RERUN_OUTPUTS[node]:
        topic = t if t.startswith('/') else f'/{ns}/{t}'
        kind = 'swarm_msgs/msg/Beacon' if topic == '/swarm/neighbourhood' else kinds[t]
        feeder.create_subscription(message_class(kind), topic,
                                   lambda raw, topic=topic: got.setdefault(
                                       topic, []).append(bytes(raw)), STEP, raw=True)
    return pubs, got


def _feed(executor: Any, steps: list[int], by_step: dict[int, list[tuple[str, bytes]]],
          pubs: dict[str, Any], got: dict[str, list[bytes]],
          expected: dict[int, dict[str, int]], answer_timeout: float, quiet: bool) -> None:
    """Publish each step's recorded inputs and spin until the node's answers to it (as many as
    ``expected``) have come."""
    with progress(total=len(steps), desc='rerun', unit='step', disable=quiet) as bar:
        for k in steps:
            for topic, raw in by_step[k]:
                pubs[topic].publish(raw)
            need = expected.get(k, {})
            _spin_until(executor, lambda need=need: all(
                sum(1 for _ in got.get(t, ())) >= n for t, n in need.items()),
                answer_timeout, f'no answer to step {k}')
            bar.update(1)


def _used_inputs(node: Any, kind: str) -> set[str]:
    """The input topics a node of ``kind`` subscribes (explore adds neighbours for the
    controller)."""
    names = {s.topic_name.rsplit('/', 1)[-1] for s in node.subscriptions}
    return {t for t in RERUN_INPUTS[kind] if t in names}


def _answers_expected(recorded: list[tuple[str, int | None, bytes]]) -> dict[int, dict[str, int]]:
    """For each step, how many messages of each output topic must have come by the end of it
    (cumulative), from the recorded outputs (cmd_vel has no step: the controller answers every
    step, so its n-th message answers step n)."""
    per: dict[str, dict[int, int]] = {}
    for topic, _, k in _stepped(recorded):
        per.setdefault(topic, {})
        per[topic][k] = per[topic].get(k, 0) + 1
    steps = sorted({k for counts in per.values() for k in counts})
    out: dict[int, dict[str, int]] = {}
    total = dict.fromkeys(per, 0)
    for k in steps:
        for topic, counts in per.items():
            total[topic] += counts.get(k, 0)
        out[k] = dict(total)
    return out


def _stepped(recorded: list[tuple[str, int | None, bytes]]
             ) -> Iterator[tuple[str, int | None, int]]:
    """(topic, recorded step, the step it answers) of every recorded output."""
    nth: dict[str, int] = {}
    for topic, step, _ in recorded:
        i = nth.get(topic, 0)
        nth[topic] = i + 1
        yield topic, step, step if step is not None else i


def _spin_until(executor: Any, done: Callable[[], bool], timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not done():
        if time.monotonic() > end:
            msg = f'{what} within {timeout:g} s'
            raise SimError(msg)
        executor.spin_once(timeout_sec=0.05)


def _compare(recorded: list[tuple[str, int | None, bytes]], got: dict[str, list[bytes]],
             result: RerunResult, older: dict[str, tuple[str, ...]]) -> None:
    seen: dict[str, int] = {}
    for (topic, _, raw), (_, _, k) in zip(recorded, _stepped(recorded), strict=True):
        i = seen.get(topic, 0)
        seen[topic] = i + 1
        new = got.get(topic, [])
        result.compared += 1
        # Equal bytes, or (CDR's padding bytes are not always zeroed) equal fields.
        difference = None if i < len(new) and new[i] == raw else \
            _field_difference(topic, raw, new[i], older.get(topic, ())) if i < len(new) else \
            'recorded, but the rerun published nothing'
        if difference is None:
            result.identical += 1
            result.by_topic[topic] = result.by_topic.get(topic, 0) + 1
        elif result.first_difference is None:
            result.first_difference = f'step {k}: {topic}: {difference}'


def _field_difference(topic: str, recorded: bytes, rerun: bytes, skip: tuple[str, ...] = ()
                      ) -> str | None:
    """The first field in which two serialized messages of ``topic`` differ, with both values
    (None: every field is equal, the bytes differ only in padding); the fields ``skip`` (an
    older recording's missing ones) are not compared."""
    from swarm_fusion.typestore import swarm_typestore

    from swarm_sim.topics import ROBOT_TOPICS

    store = swarm_typestore()
    kind = 'swarm_msgs/msg/Beacon' if topic == '/swarm/neighbourhood' else \
        ROBOT_TOPICS[topic.rsplit('/', 1)[-1]]
    a, b = store.deserialize_cdr(recorded, kind), store.deserialize_cdr(rerun, kind)
    for name in skip:  # the recording never had them: the rerun's stand
        setattr(a, name, getattr(b, name))
    path = _first_diff(a, b, '')
    if path is None:
        return None
    name, x, y = path
    return f'field {name}: recorded {x!r}, rerun {y!r}'


def _first_diff(a: Any, b: Any, prefix: str) -> tuple[str, Any, Any] | None:
    import dataclasses

    import numpy as np

    if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b):
        for f in dataclasses.fields(a):
            if f.name == '__msgtype__':
                continue
            d = _first_diff(getattr(a, f.name), getattr(b, f.name),
                            f'{prefix}.{f.name}' if prefix else f.name)
            if d is not None:
                return d
        return None
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        if x.shape != y.shape:
            return prefix, x.tolist(), y.tolist()
        bad = np.flatnonzero(~((x == y) | (np.isnan(x) & np.isnan(y)))) \
            if x.dtype.kind == 'f' else np.flatnonzero(x != y)
        return None if bad.size == 0 else (f'{prefix}[{bad[0]}]', x.flat[bad[0]].item(),
                                           y.flat[bad[0]].item())
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f'{prefix} (length)', len(a), len(b)
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            d = _first_diff(x, y, f'{prefix}[{i}]')
            if d is not None:
                return d
        return None
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return None
    return None if a == b else (prefix, a, b)
