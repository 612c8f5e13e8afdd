"""Scenarios: one YAML file each, loaded into frozen dataclasses and validated field by field.

A scenario names the map, the target and its signals, the robots and their limits, the fusion
parameters and the run's length (docs/scenarios.md). Every problem raises
:class:`SimError` as ``<file>: <field>: <what is wrong>``. The shipped scenarios are in
``swarm_sim/scenarios``; :func:`find_scenario` takes a name or a path.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from swarm_fusion import ieee_arrays
from swarm_fusion.fusion import FusionParams
from swarm_pso_apf.keyed_random import Stream, uniform
from swarm_pso_apf.motion import Body, MotionParams
from swarm_pso_apf.pso import PsoParams

from swarm_sim.errors import SimError
from swarm_sim.scenario.config import from_mapping
from swarm_sim.scenario.mismatch import WORLDS, belief_parameter, mismatched
from swarm_sim.scenario.strategies import strategy_changes
from swarm_sim.world.cell_fields import SignalFields
from swarm_sim.world.fields import signal_fields
from swarm_sim.world.maps import FIG10_GRID, OccupancyMap, grid_from_rows, load_map_yaml
from swarm_sim.world.robots import disc_hits_wall
from swarm_sim.world.signals import SignalParams
from swarm_sim.world.spatial import near_pairs
from swarm_sim.yaml_files import read_yaml_mapping

__all__ = ['PER_ROBOT', 'RobotParams', 'Scenario', 'apply_strategy', 'find_scenario',
           'load_scenario', 'robot_node_parameters', 'scenario_from_mapping',
           'scenario_names', 'uses_localiser']

SCENARIO_DIR = Path(__file__).resolve().parents[1] / 'scenarios'
_TOP_KEYS = ('name', 'description', 'seed', 'map', 'target', 'signals', 'belief', 'robots',
             'comm_range', 'fusion', 'pso', 'motion', 'run')


#: The per-robot fields of ``robots``: one value for the whole swarm, or one per robot.
PER_ROBOT = ('radius', 'v_max', 'omega_max')


@dataclass(frozen=True)
class RobotParams:
    """The swarm: how many robots, their size, limits, sensors and where they start.

    ``radius``, ``v_max`` and ``omega_max`` are one value for all, or a list of one per robot
    (unequal robots, Fig. 12); they are kept as tuples. ``start_poses`` ([x, y, theta] each)
    places the robots explicitly; otherwise they are put at random (keyed by the seed) inside
    ``start_region`` [xmin, ymin, xmax, ymax].
    """

    count: int = 5
    radius: float | tuple[float, ...] = (0.3,)  # (m)
    v_max: float | tuple[float, ...] = (1.0,)  # (m/s), Eq. 2
    omega_max: float | tuple[float, ...] = (2.0,)  # (rad/s), Eq. 2
    axle_length: float = 0.4  # distance between the wheels (m)
    sensor_range: float = 2.0  # S_R of the 16 proximity sensors (m)
    ray_noise_std: float = 0.01  # std of the range noise (m)
    odometry_noise: float = 0.01  # std of each encoder's error, fraction of its increment (-)
    start_region: tuple[float, float, float, float] | None = None  # (m)
    start_poses: tuple[tuple[float, float, float], ...] | None = None  # (m, m, rad)

    def __post_init__(self) -> None:
        if self.count < 1:
            msg = f'robots.count must be at least 1, got {self.count}'
            raise SimError(msg)
        for name in PER_ROBOT:
            value = getattr(self, name)
            values = tuple(value) if isinstance(value, tuple | list) else (float(value),)
            object.__setattr__(self, name, values)
            if not values or any(not (math.isfinite(v) and v > 0) for v in values):
                msg = f'robots.{name} must be positive, got {list(values)}'
                raise SimError(msg)
            if len(values) not in (1, self.count):
                msg = (f'robots.{name} must be one value or {self.count} (one per robot), '
                       f'got {len(values)}')
                raise SimError(msg)
        for name in ('axle_length', 'sensor_range'):
            if getattr(self, name) <= 0:
                msg = f'robots.{name} must be positive, got {getattr(self, name)}'
                raise SimError(msg)
        for name in ('ray_noise_std', 'odometry_noise'):
            if getattr(self, name) < 0:
                msg = f'robots.{name} must be >= 0, got {getattr(self, name)}'
                raise SimError(msg)
        if (self.start_region is None) == (self.start_poses is None):
            msg = 'robots: give exactly one of start_region and start_poses'
            raise SimError(msg)
        if self.start_poses is not None and len(self.start_poses) != self.count:
            msg = (f'robots.start_poses must hold {self.count} poses (robots.count), '
                   f'got {len(self.start_poses)}')
            raise SimError(msg)
        if self.start_region is not None:
            x0, y0, x1, y1 = self.start_region
            if not (x1 > x0 and y1 > y0):
                msg = ('robots.start_region must be [xmin, ymin, xmax, ymax], '
                       f'got {list(self.start_region)}')
                raise SimError(msg)

    def per_robot(self, name: str) -> NDArray[np.float64]:
        """(N,) the per-robot field ``name`` (radius, v_max or omega_max) for every robot."""
        return np.broadcast_to(np.asarray(getattr(self, name), dtype=np.float64),
                               (self.count,)).copy()

    @property
    def body(self) -> Body:
        """(N,) every robot's radius and limits, as the controller and the world take them."""
        return Body(*(self.per_robot(name) for name in PER_ROBOT))


@dataclass(frozen=True)
class RunParams:
    """Time: the control period and when a run ends."""

    dt: float = 0.1  # control period (s), section 4.3
    max_steps: int = 3000  # the run stops here if the target is not found (-)

    def __post_init__(self) -> None:
        if not self.dt > 0:
            msg = f'run.dt must be positive, got {self.dt}'
            raise SimError(msg)
        if self.max_steps < 1:
            msg = f'run.max_steps must be at least 1, got {self.max_steps}'
            raise SimError(msg)


@dataclass(frozen=True)
class TargetParams:
    """The trapped miner: where, and how near a robot must come to find them."""

    position: tuple[float, float] = (0.0, 0.0)  # (m)
    capture_radius: float = 2.0  # (m)

    def __post_init__(self) -> None:
        if not self.capture_radius > 0:
            msg = f'target.capture_radius must be positive, got {self.capture_radius}'
            raise SimError(msg)


@dataclass(frozen=True)
class MapParams:
    """The map: an inline 0/1 grid (``grid``: rows, or ``fig10``) or a map_server ``file``."""

    grid: tuple[str, ...] | str | None = None
    file: str | None = None
    resolution: float = 1.0  # cell size of an inline grid (m)
    origin: tuple[float, float] = (0.0, 0.0)  # lower-left corner of an inline grid (m)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; ``start_poses`` are resolved (N, 3)."""

    name: str
    path: Path
    description: str
    seed: int
    grid: OccupancyMap
    target: TargetParams
    signals: SignalParams
    robots: RobotParams
    comm_range: float
    fusion: FusionParams
    pso: PsoParams
    motion: MotionParams
    run: RunParams
    start_poses: NDArray[np.float64] = field(repr=False)
    body: Body = field(repr=False)
    source: dict[str, Any] = field(repr=False, default_factory=dict)
    strategy: str = 'fusion-pso'  # set by swarm_sim.scenario.strategies.apply_strategy
    fields: SignalFields | None = field(repr=False, default=None)  # the roadway signal fields
    #: What the strategies are told of the signals (``belief:`` over ``signals:``); None: the
    #: signals themselves. The world samples ``signals``, the truth.
    belief: SignalParams | None = field(repr=False, default=None)
    world: str = 'nominal'  # or 'mismatch': the truth drawn around the belief, by the seed

    def __post_init__(self) -> None:
        if self.belief is None:
            object.__setattr__(self, 'belief', self.signals)

    @property
    def told(self) -> SignalParams:
        """The belief (never None once built)."""
        assert self.belief is not None
        return self.belief

    @property
    def radii(self) -> NDArray[np.float64]:
        """(N,) robot radii (m)."""
        return self.body.radius

    def with_overrides(self, robots: int | None = None, seed: int | None = None,
                       max_steps: int | None = None, world: str | None = None) -> Scenario:
        """The same scenario with another robot count, seed, step limit or kind of world
        (:data:`~swarm_sim.scenario.mismatch.WORLDS`; re-validated)."""
        data = {k: v for k, v in self.source.items()}
        if robots is not None:
            rob = dict(data.get('robots') or {})
            rob['count'] = robots
            for name in PER_ROBOT:  # a list of one per robot is cycled to the new count
                values = rob.get(name)
                if isinstance(values, list) and len(values) not in (1, robots):
                    rob[name] = [values[i % len(values)] for i in range(robots)]
            if rob.get('start_poses') is not None and len(rob['start_poses']) != robots:
                msg = (f'{self.path}: robots.start_poses lists {len(rob["start_poses"])} poses; '
                       f'--robots {robots} needs a scenario with a start_region')
                raise SimError(msg)
            data['robots'] = rob
        if seed is not None:
            data['seed'] = seed
        if max_steps is not None:
            data['run'] = {**(data.get('run') or {}), 'max_steps': max_steps}
        return apply_strategy(_build(data, self.path, world or self.world), self.strategy)


def apply_strategy(s: Scenario, name: str) -> Scenario:
    """The scenario with the strategy's parameters (and its name in ``strategy``): see
    :mod:`swarm_sim.scenario.strategies`."""
    for part, values in strategy_changes(name, s.told, s.fusion, s.run.dt):
        s = dataclasses.replace(s, **{part: dataclasses.replace(getattr(s, part), **values)})
    return dataclasses.replace(s, strategy=name)


def scenario_names() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob('*.yaml'))


def find_scenario(name_or_path: str) -> Path:
    """A scenario file from a shipped name (``fig10_mine``) or a path."""
    path = Path(name_or_path)
    if path.suffix in ('.yaml', '.yml') or path.exists():
        return path
    shipped = SCENARIO_DIR / f'{name_or_path}.yaml'
    if shipped.exists():
        return shipped
    msg = (f'{name_or_path}: no such scenario file or shipped scenario '
           f'(shipped: {", ".join(scenario_names())})')
    raise SimError(msg)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario (a shipped name or a YAML path)."""
    path = find_scenario(str(name_or_path))
    data = read_yaml_mapping(path, 'scenario')
    return _build(data, path)


def scenario_from_mapping(data: dict[str, Any], path: Path) -> Scenario:
    """Validate a scenario given as a mapping (as read from YAML); ``path`` names it in errors
    and anchors relative map files."""
    return _build(data, path)


def _build(data: dict[str, Any], path: Path, world: str = 'nominal') -> Scenario:
    try:
        return _build_unchecked(data, path, world)
    except SimError as err:
        text = str(err)
        if text.startswith(str(path)):
            raise
        raise SimError(f'{path}: {text}') from err


def _build_unchecked(data: dict[str, Any], path: Path, world: str) -> Scenario:
    for key in data:
        if key not in _TOP_KEYS:
            msg = f'{key}: unknown key (expected one of {", ".join(_TOP_KEYS)})'
            raise SimError(msg)
    name = data.get('name', path.stem)
    description = data.get('description', '')
    seed = data.get('seed', 1)
    if not isinstance(name, str) or not isinstance(description, str):
        msg = 'name and description must be strings'
        raise SimError(msg)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        msg = f'seed: must be a non-negative integer, got {seed!r}'
        raise SimError(msg)

    grid = _load_map(from_mapping(MapParams, data.get('map'), 'map'), path)
    target = from_mapping(TargetParams, data.get('target'), 'target')
    signals = _signals(data.get('signals'), target)
    belief = _belief(data.get('signals'), data.get('belief'), target)
    if world not in WORLDS:
        msg = f"world: must be one of {', '.join(WORLDS)}, got {world!r}"
        raise SimError(msg)
    if world == 'mismatch':
        signals = mismatched(signals, belief, seed)
    robots = from_mapping(RobotParams, data.get('robots'), 'robots')
    run = from_mapping(RunParams, data.get('run'), 'run')
    comm = data.get('comm_range', 20.0)
    if isinstance(comm, bool) or not isinstance(comm, int | float) or not comm > 0 \
            or not math.isfinite(comm):
        msg = f'comm_range: must be a positive number (m), got {comm!r}'
        raise SimError(msg)
    fusion = _fusion(data.get('fusion'), belief)

    pso = from_mapping(PsoParams, data.get('pso'), 'pso')
    motion = from_mapping(MotionParams, data.get('motion'), 'motion', dt=run.dt,
                          sensor_range=robots.sensor_range)
    if grid.is_blocked(np.asarray([target.position]))[0]:
        msg = f'target.position: {list(target.position)} is inside a wall or outside the map'
        raise SimError(msg)
    body = robots.body
    starts = _start_poses(robots, grid, body.radius, seed)
    fields = signal_fields(grid, signals)  # solved once, cached (roadway models only)
    return Scenario(name, path, description, seed, grid, target, signals, robots, float(comm),
                    fusion, pso, motion, run, starts, body, dict(data), fields=fields,
                    belief=belief, world=world)


def _fusion(data: Any, belief: SignalParams) -> FusionParams:
    """The fusion's parameters: its thresholds, the signals' rates and the sampling period
    from the belief (fixed), and what it knows of the emitters (the tag's power at 1 m, its
    path-loss exponent, the call's energy and decay) from the belief unless ``fusion:`` says
    otherwise."""
    if data is not None and not isinstance(data, dict):
        msg = f'fusion: must be a mapping, got {data!r}'
        raise SimError(msg)
    known = {'tag_power_d0': belief.rf.power_d0, 'tag_loss_rate': belief.rf.loss_rate,
             'call_energy': belief.call.source_energy, 'call_decay': belief.call.decay}
    return from_mapping(
        FusionParams, {**known, **(data or {})}, 'fusion',
        thresholds=(belief.gas.threshold, belief.rf.threshold, belief.call.threshold),
        rf_intensity=belief.rf.intensity, call_intensity=belief.call.mean_intensity,
        sample_period=belief.sample_period)


def _load_map(m: MapParams, path: Path) -> OccupancyMap:
    if (m.grid is None) == (m.file is None):
        msg = 'map: give exactly one of grid (inline rows or fig10) and file (map_server YAML)'
        raise SimError(msg)
    if m.file is not None:
        file = Path(m.file)
        if not file.is_absolute():
            local = path.parent / file
            file = local if local.exists() else SCENARIO_DIR.parent / 'maps' / file.name
        return load_map_yaml(file)
    if m.resolution <= 0:
        msg = f'map.resolution: must be positive, got {m.resolution}'
        raise SimError(msg)
    rows: Any = FIG10_GRID if m.grid == 'fig10' else m.grid
    if isinstance(rows, str):
        msg = f'map.grid: must be a list of rows of 0 and 1, or fig10, got {rows!r}'
        raise SimError(msg)
    return grid_from_rows(list(rows), m.resolution, m.origin, where='map.grid')


def _no_target(data: Any, where: str, why: str) -> None:
    """A section that must be a mapping, and holds no ``target`` (``why``)."""
    if data is not None and not isinstance(data, dict):
        msg = f'{where}: must be a mapping, got {data!r}'
        raise SimError(msg)
    if data and 'target' in data:
        msg = f'{where}.target: unknown key ({why})'
        raise SimError(msg)


def _signals(data: Any, target: TargetParams) -> SignalParams:
    _no_target(data, 'signals', 'the target is set in target.position')
    return from_mapping(SignalParams, data, 'signals', target=target.position)


def _merged(base: Any, over: Any) -> Any:
    """``over`` laid on ``base``, mapping by mapping (a value of ``over`` wins)."""
    if not isinstance(base, dict) or not isinstance(over, dict):
        return over
    return {**base, **{k: _merged(base.get(k), v) for k, v in over.items()}}


def _belief(signals: Any, belief: Any, target: TargetParams) -> SignalParams:
    """What the strategies are told of the signals: the ``belief:`` section laid over the
    ``signals:`` one (by default the belief is the nominal models, the signals themselves);
    its errors name the belief's field."""
    _no_target(belief, 'belief', 'the miner is not known: it is searched for')
    try:
        return _signals(_merged(signals or {}, belief or {}), target)
    except SimError as err:
        text = str(err)
        raise SimError('belief' + text[len('signals'):] if text.startswith('signals')
                       else f'belief: {text}') from None


def _start_poses(robots: RobotParams, grid: OccupancyMap, radii: NDArray[np.float64],
                 seed: int) -> NDArray[np.float64]:
    n = robots.count
    if robots.start_poses is not None:
        poses = np.asarray(robots.start_poses, dtype=np.float64)
        xmin, ymin, xmax, ymax = grid.bounds
        for i, (x, y, _) in enumerate(poses):
            where = f'robots.start_poses[{i}]'
            if not (xmin + radii[i] <= x <= xmax - radii[i]
                    and ymin + radii[i] <= y <= ymax - radii[i]):
                msg = f'{where}: ({x}, {y}) is outside the map {list(grid.bounds)}'
                raise SimError(msg)
        walls = disc_hits_wall(grid, poses[:, :2], radii)
        if walls.any():
            i = int(np.flatnonzero(walls)[0])
            msg = f'robots.start_poses[{i}]: robot {i} starts inside a wall'
            raise SimError(msg)
        pairs = near_pairs(poses[:, :2], 2.0 * float(radii.max()))
        if len(pairs):
            a, b = pairs[:, 0], pairs[:, 1]
            gaps = ieee_arrays.hypot(*(poses[a, :2] - poses[b, :2]).T)
            clash = (a > b) & (gaps < radii[a] + radii[b])
            if clash.any():
                k = int(np.flatnonzero(clash)[0])
                msg = f'robots.start_poses[{a[k]}]: robot {a[k]} overlaps robot {b[k]}'
                raise SimError(msg)
        return poses
    assert robots.start_region is not None
    x0, y0, x1, y1 = robots.start_region
    placed = np.zeros((n, 3))
    # Robots placed so far, bucketed by cell of side 2 r_max + gap: a candidate can only clash
    # with robots in its own and the 8 surrounding buckets.
    gap = 0.05
    side = 2.0 * float(radii.max()) + gap
    buckets: dict[tuple[int, int], list[int]] = {}
    attempts = 200
    for i in range(n):
        u = uniform(seed, i, np.arange(attempts), Stream.START_POSE, 3)
        cand = np.stack([x0 + (x1 - x0) * u[:, 0], y0 + (y1 - y0) * u[:, 1],
                         -np.pi + 2 * np.pi * u[:, 2]], axis=-1)
        ok = ~disc_hits_wall(grid, cand[:, :2], np.full(attempts, radii[i]))
        cells = np.floor(cand[:, :2] / side).astype(np.int64)
        near = sorted({j for cx, cy in {(int(a), int(b)) for a, b in cells[ok]}
                       for dx in (-1, 0, 1) for dy in (-1, 0, 1)
                       for j in buckets.get((cx + dx, cy + dy), ())})
        for j in near:
            ok &= ieee_arrays.hypot(*(cand[:, :2] - placed[j, :2]).T) >= radii[i] + radii[j] + gap
        if not ok.any():
            msg = (f'robots.start_region: no free place for robot {i} of {n} in '
                   f'{list(robots.start_region)} (too small, walled, or crowded)')
            raise SimError(msg)
        placed[i] = cand[int(np.argmax(ok))]
        key = (int(np.floor(placed[i, 0] / side)), int(np.floor(placed[i, 1] / side)))
        buckets.setdefault(key, []).append(i)
    return placed


def _plain(value: Any) -> Any:
    """A parameter value as a ROS parameter file holds it (tuples as lists)."""
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def beacon_bounds(s: Scenario) -> list[float]:
    """[xmin, ymin, xmax, ymax] beacon positions must lie in: the map, with room for honest
    odometry drift (a robot's estimate wanders off the map's edge long before a spoofed
    position would)."""
    x0, y0, x1, y1 = s.grid.bounds
    slack = max(5.0, 0.25 * max(x1 - x0, y1 - y0))
    return [x0 - slack, y0 - slack, x1 + slack, y1 + slack]


def uses_localiser(s: Scenario) -> bool:
    """True when each robot runs a localiser node (robust-fusion: exploring, localised; a
    plug-in strategy that asks for it)."""
    return s.motion.search in ('explore', 'external') and s.motion.localise


def robot_node_parameters(s: Scenario, robot: int, lockstep: bool = True
                          ) -> dict[str, dict[str, Any]]:
    """The parameters of robot ``robot``'s nodes, ``{'fusion': {...}, 'controller': {...}}``
and, when the strategy localises (robust-fusion), ``'localiser': {...}``: then the fusion and
controller nodes take the localiser's ``localised`` pose instead of ``odom``.

    Built from the very fields the batch engine runs every robot with (``s.fusion``,
    ``s.pso``, ``s.motion``, the seed) and robot ``robot``'s row of ``s.body`` (its radius and
    limits), so that the graph's robots are configured as the engine's are: the launcher
    writes these into params.yaml, ``swarm robot`` passes them to its nodes.
    """
    body = s.body
    common = {'robot_id': robot, 'lockstep': lockstep, 'use_sim_time': True}
    fusion = {k: _plain(v) for k, v in dataclasses.asdict(s.fusion).items()}
    controller = {k: _plain(v) for k, v in dataclasses.asdict(s.motion).items()}
    controller.update({k: _plain(v) for k, v in dataclasses.asdict(s.pso).items()})
    controller.update({name: float(getattr(body, name)[robot]) for name in PER_ROBOT})
    out: dict[str, dict[str, Any]] = {
        'fusion': {**common, **fusion, 'dt': s.run.dt, 'frame_id': 'map',
                   'known_robot_ids': list(range(s.robots.count)),
                   'map_bounds': beacon_bounds(s), 'max_speed': float(body.v_max.max())},
        'controller': {**common, **controller, 'seed': s.seed, 'swarm_size': s.robots.count},
    }
    if s.motion.search == 'external':  # a plug-in strategy is told the belief
        out['controller']['belief'] = belief_parameter(s.told)
    if uses_localiser(s):
        out['localiser'] = {**common, 'dt': s.run.dt, 'frame_id': 'map',
                            'free_range': s.motion.free_range}
        out['fusion']['odom_topic'] = out['controller']['odom_topic'] = 'localised'
    return out
