"""The run folder of ``swarm run``: what a run was asked for (:class:`RunOptions`), every node's
parameters (:func:`node_parameters`) and the folder that holds them (:func:`prepare_run`:
``<run>/params.yaml``, beside which the run writes its bag, summary and ground truth).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import yaml

from swarm_sim.analysis.ground_truth import FILE as GROUND_TRUTH
from swarm_sim.errors import SimError
from swarm_sim.scenario.scenario import Scenario, robot_node_parameters
from swarm_sim.topics import robot_ns
from swarm_sim.world.outcome import Faults

__all__ = ['RunOptions', 'default_run_dir', 'node_parameters', 'prepare_run', 'unfinished']


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """What ``swarm run`` (``world``, ``robot``) was asked for, beyond the scenario."""

    mode: str = 'lockstep'
    processes: bool = False
    engine: bool = False  # the batch engine instead of the graph, into the same run folder
    record: Path | None = None
    faults: Faults = dataclasses.field(default_factory=Faults)
    lost_timeout: float = 5.0
    quiet: bool = False
    part: str = 'all'  # 'all'; 'world' (world and recorder only); 'robot' (robot_id only)
    robot_id: int = 0
    start_timeout: float = 60.0  # how long the world waits for the robots to appear (s)
    plot: bool = True  # draw <run>/trajectories.png
    foxglove: int | None = None  # serve the run live to Foxglove on this port
    foxglove_host: str = '127.0.0.1'
    key: Path | None = None  # the fleet's key file: signed beacons (swarm keygen)
    cmd_vel_stamped: bool = False  # the controllers publish TwistStamped (nav2, ros2_control)
    world_timeout: float | None = None  # swarm robot: how long to wait for a world (s; None: ever)

    def __post_init__(self) -> None:
        if self.mode not in ('lockstep', 'realtime'):
            msg = f"mode must be 'lockstep' or 'realtime', got {self.mode!r}"
            raise SimError(msg)
        if self.engine and self.foxglove is not None:
            msg = '--foxglove shows a ROS graph: not with --engine'
            raise SimError(msg)
        if self.engine and (self.processes or self.mode != 'lockstep' or self.part != 'all'):
            msg = '--engine runs the lockstep run headless: not with --processes or realtime'
            raise SimError(msg)
        for name in ('lost_timeout', 'start_timeout', 'world_timeout'):
            value = getattr(self, name)
            if value is not None and not value > 0:
                msg = f'{name} must be positive, got {value}'
                raise SimError(msg)


class _NoAliases(yaml.SafeDumper):
    """rcl's parameter-file parser does not support YAML aliases: never write them."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def node_parameters(s: Scenario, opts: RunOptions, run_dir: Path) -> dict[str, dict[str, Any]]:
    """Parameters of every node of the run, by fully qualified node name."""
    n = s.robots.count
    f = opts.faults
    out: dict[str, dict[str, Any]] = {
        '/world': {
            'scenario': str(s.path), 'robots': n, 'seed': s.seed, 'strategy': s.strategy,
            'world': s.world,
            'mode': opts.mode, 'max_steps': s.run.max_steps, 'lost_timeout': opts.lost_timeout,
            'wait_for_recorder': opts.record is not None,
            'summary_file': str(run_dir / 'summary.json'),
            'beacon_loss': f.beacon_loss, 'occlusion': f.occlusion,
            'sensor_dropout': f.sensor_dropout,
            'kill': list(f.kill) or [-1], 'kill_at_step': f.kill_at_step,
            'start_timeout': opts.start_timeout, 'cmd_vel_stamped': opts.cmd_vel_stamped,
        },
        '/recorder': {'output': str(run_dir / 'bag'), 'robots': n,
                      'cmd_vel_stamped': opts.cmd_vel_stamped, 'exit_after_run': True},
    }
    for i in range(n):
        for node, params in robot_node_parameters(s, i, opts.mode == 'lockstep').items():
            out[f'{robot_ns(i)}/{node}'] = params
        if opts.cmd_vel_stamped:
            out[f'{robot_ns(i)}/controller']['cmd_vel_stamped'] = True
    if opts.key is not None:  # the path only: the key itself is never written anywhere
        for name in [k for k in out if k == '/world' or k.endswith('/fusion')]:
            out[name]['key_file'] = str(opts.key.resolve())
    return out


def default_run_dir(name: str) -> Path:
    """The run folder of a run of scenario ``name`` not given one: ``runs/<name>-<time>``."""
    return Path('runs') / f'{name}-{time.strftime("%Y%m%d-%H%M%S")}'


def prepare_run(s: Scenario, opts: RunOptions) -> tuple[Path, RunOptions,
                                                        dict[str, dict[str, Any]]]:
    """The run folder of a run (``opts.record``, or ``runs/<scenario>-<time>``), made and
    holding ``params.yaml``, with the options that name it and every node's parameters; a
    :class:`SimError` when it holds a run already."""
    opts.faults.check(s.robots.count)
    if opts.key is not None:
        from swarm_fusion.signing import load_key

        load_key(opts.key)  # a bad key file is one line before anything starts
    run_dir = opts.record or default_run_dir(s.name)
    for name in ('bag', GROUND_TRUTH):
        if (run_dir / name).exists():
            msg = f'{run_dir / name} already exists: choose another --record folder'
            raise SimError(msg)
    run_dir.mkdir(parents=True, exist_ok=True)
    opts = dataclasses.replace(opts, record=run_dir)
    params = node_parameters(s, opts, run_dir)
    (run_dir / 'params.yaml').write_text(yaml.dump(
        {name: {'ros__parameters': p} for name, p in params.items()}, Dumper=_NoAliases,
        sort_keys=False))
    return run_dir, opts, params


def unfinished(summary: dict[str, Any], failure: str | None) -> dict[str, Any]:
    """``summary`` of a run that stopped before its end (Ctrl-C, or its strategy failed:
    ``failure``, the one line): ``interrupted``, ``failure`` when one, and no ``efficiency``
    (None: steps / T* counts a miss at the step limit, which a run cut short never reached).
    Both drivers (the engine's run, the graph's) end such a run by this one rule."""
    summary['interrupted'] = True
    summary['efficiency'] = None
    if failure is not None:
        summary['failure'] = failure
    return summary
