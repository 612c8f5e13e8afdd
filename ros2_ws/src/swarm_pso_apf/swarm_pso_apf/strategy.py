"""Search strategies from other packages: the interface a plug-in implements, and how the
project finds one (Python entry points, group :data:`GROUP`).

A plug-in strategy decides where its robots go; the project does the rest, as for its own
strategies: the world and its signals, the fusion (the paper's, with the settings the strategy
asks for in :attr:`Strategy.fusion`), the radio and its beacons, and each robot's controller,
whose potential field (Eq. 19) and kinematic control drive the robot to the point the strategy
gives, around walls and other robots. One class serves every robot: :meth:`Strategy.step` takes
arrays with a robot axis, all robots of a run in the batch engine, one in a robot's
``controller`` node. A strategy whose answer for a robot depends only on that robot's own inputs
and state (never on another row's) gives the engine's run in the ROS graph, byte for byte.

Each step, for its N robots, a strategy is given :class:`StrategyInputs` (poses, proximity rays,
the fusion's state, the beacons each robot heard this step, the step) and its own state (what
:meth:`Strategy.start` made, with the map when it asks for one), and returns an (N, 2) array:
each robot's expected position (m, in the map frame), a point along a way it planned (the
controller drives towards it with the field's repulsion; it does not escape local minima of the
field: a strategy that plans on the map goes round the walls itself). A robot's beacon is the
fusion's: its position, personal best and its fusion, range bound and gas reading; with
``broadcast_always`` (the default here) every sampling period, so that every robot hears where
the others are.

A strategy that raises, returns another shape or a non-finite point is stopped: the run ends
with one line naming the strategy and the step (:class:`StrategyError`).
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from swarm_pso_apf.errors import MotionError

__all__ = ['GROUP', 'PluginInfo', 'Strategy', 'StrategyError', 'StrategyInputs', 'StrategyMap',
           'StrategySetup', 'checked_goals', 'load_strategy', 'plugin_strategies', 'run_step',
           'started']

#: The entry-point group a package registers its strategies in: ``name = module:Class``.
GROUP = 'swarm_search.strategies'


class StrategyError(MotionError):
    """A plug-in strategy could not be loaded, or failed on a step; the message names it."""


@dataclass(frozen=True)
class StrategyMap:
    """The known map, as the controller node has it from ``/map`` and the batch engine from
    the scenario: ``free`` (rows, cols) is True where the occupancy is 0; row r, column c is
    the square of side ``resolution`` whose lower-left corner is ``origin`` + (c, r) x
    ``resolution`` (m)."""

    free: NDArray[np.bool_]
    origin: tuple[float, float]
    resolution: float


@dataclass(frozen=True)
class StrategySetup:
    """What a strategy is told once, before step 0.

    ``ids`` (N,) the robots' ids; ``pose`` (N, 3) their first poses (m, m, rad); ``map`` the
    known map (None unless :attr:`Strategy.needs_map`); ``swarm_size`` how many robot ids the
    swarm has (ids are 0 .. swarm_size - 1); ``seed`` (N,) each robot's run's seed (runs stepped
    together in the engine are rows of one call, each with its own seed); ``dt`` the control period
    (s); ``v_max`` (N,) and ``radius`` (N,) each robot's speed limit (m/s) and radius (m);
    ``sensor_range`` the proximity rays' reach (m); ``belief`` what the strategy is told of
    the signals: the scenario's believed ``signals`` section with every field filled in (plain
    values: ``belief['rf']['power_d0']``, ``belief['gas']['model']``, ...; docs/scenarios.md),
    never the truth of a world not as believed, and without the miner's position."""

    ids: NDArray[np.int64]
    pose: NDArray[np.float64]
    map: StrategyMap | None
    swarm_size: int
    seed: NDArray[np.int64]
    dt: float
    v_max: NDArray[np.float64]
    radius: NDArray[np.float64]
    sensor_range: float
    belief: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class StrategyInputs:
    """One control step's inputs for N robots (each array's first axis; the heard beacons'
    arrays have one row per beacon heard, ``heard_by`` saying which of the N heard it).

    * ``step``: the control step (int).
    * ``pose`` (N, 3): each robot's pose (m, m, rad): its odometry, or with
      :attr:`Strategy.localise` the odometry corrected against the map.
    * ``ranges`` (N, 16): the proximity rays of Table 1 (m; inf for no return), ray j at
      -7 pi / 8 + j pi / 8 from the heading.
    * ``personal_best``, ``neighbourhood_best`` (N, 2): the fusion's bests (m);
      ``evidence`` (N,): whether the neighbourhood best's fusion is above zero (some robot
      sensed something).
    * ``position`` (N, 2): where the fusion last sensed; ``bound`` (N,): this step's range
      bound on the miner from it (m, inf when none); ``gas`` (N,): this step's gas reading
      (NaN when none this step).
    * ``heard_by`` (M,) index into the N robots; ``heard_id`` (M,) the sender's id;
      ``heard_position`` (M, 2) where it was; ``heard_bound`` (M,), ``heard_gas`` (M,) its
      range bound and gas reading (inf, NaN when none).
    * The step's raw readings besides ``gas`` (NaN for a robot with no reading this step: not
      a sampling step, or it did not arrive): ``rssi`` (N,) the tag's RSSI (dBm; -inf: no
      burst heard), ``sound`` (N,) the call's acoustic energy (sensor units), ``wind`` (N, 2)
      the anemometer's reading turned into the map frame by the pose (m/s; NaN also with no
      anemometer); and those the heard beacons carry, taken where they were sent from:
      ``heard_rssi`` (M,), ``heard_sound`` (M,), ``heard_wind`` (M, 2). (Left out when the
      inputs are made by hand, they are NaN.)
    """

    step: int
    pose: NDArray[np.float64]
    ranges: NDArray[np.float64]
    personal_best: NDArray[np.float64]
    neighbourhood_best: NDArray[np.float64]
    evidence: NDArray[np.bool_]
    position: NDArray[np.float64]
    bound: NDArray[np.float64]
    gas: NDArray[np.float64]
    heard_by: NDArray[np.int64]
    heard_id: NDArray[np.int64]
    heard_position: NDArray[np.float64]
    heard_bound: NDArray[np.float64]
    heard_gas: NDArray[np.float64]
    rssi: NDArray[np.float64] = None  # type: ignore[assignment]  # NaN: __post_init__
    sound: NDArray[np.float64] = None  # type: ignore[assignment]  # NaN: __post_init__
    wind: NDArray[np.float64] = None  # type: ignore[assignment]  # NaN: __post_init__
    heard_rssi: NDArray[np.float64] = None  # type: ignore[assignment]  # NaN: __post_init__
    heard_sound: NDArray[np.float64] = None  # type: ignore[assignment]  # NaN: __post_init__
    heard_wind: NDArray[np.float64] = None  # type: ignore[assignment]  # NaN: __post_init__

    def __post_init__(self) -> None:
        n, m = len(self.pose), len(self.heard_by)
        for name, shape in (('rssi', (n,)), ('sound', (n,)), ('wind', (n, 2)),
                            ('heard_rssi', (m,)), ('heard_sound', (m,)),
                            ('heard_wind', (m, 2))):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(shape, np.nan))


class Strategy:
    """The base of a plug-in strategy. A subclass sets the class attributes and implements
    :meth:`start` and :meth:`step`; the project makes one instance per process (``Class()``,
    no arguments) and calls it for every run and robot there, with each run's own state."""

    #: One line: what the strategy does (``swarm strategies`` shows it).
    description: ClassVar[str] = ''
    #: Whether :meth:`start` is given the known map (``/map`` in the graph).
    needs_map: ClassVar[bool] = True
    #: Fields of the fusion's parameters (swarm_fusion.fusion.FusionParams) the strategy sets,
    #: e.g. ``{'signals_used': (True, False, False)}``; beacons every sampling period unless
    #: it sets ``broadcast_always`` False.
    fusion: ClassVar[dict[str, Any]] = {}
    #: Whether the robots drive on their odometry corrected against the known map (the
    #: project's localiser, :mod:`swarm_pso_apf.localise`; in the graph a ``localiser`` node per
    #: robot): ``pose`` is then the localised pose, for the fusion too.
    localise: ClassVar[bool] = False

    def start(self, setup: StrategySetup) -> Any:
        """The strategy's state for these robots before step 0 (any object; arrays with a
        robot axis, so that one robot's state is its rows)."""
        raise NotImplementedError

    def step(self, state: Any, inputs: StrategyInputs) -> NDArray[np.float64]:
        """Each robot's expected position (N, 2) this step; ``state`` may be updated in
        place."""
        raise NotImplementedError


@dataclass(frozen=True)
class PluginInfo:
    """A strategy registered by an installed package: its name, the distribution that
    registers it, its entry point's value (``module:Class``)."""

    name: str
    package: str
    target: str
    _entry: Any = field(default=None, repr=False, compare=False)


def plugin_strategies() -> dict[str, PluginInfo]:
    """Every strategy registered in :data:`GROUP` by an installed package, by name (not
    loaded: a broken one is named here, and fails only when it is used)."""
    out: dict[str, PluginInfo] = {}
    for ep in importlib.metadata.entry_points(group=GROUP):
        package = ep.dist.name if ep.dist is not None else '?'
        out.setdefault(ep.name, PluginInfo(ep.name, package, ep.value, ep))
    return out


_LOADED: dict[str, Strategy] = {}


def load_strategy(name: str) -> Strategy:
    """The instance of plug-in strategy ``name`` (one per process); a :class:`StrategyError`
    in one line when none is installed by that name or it does not load."""
    if name in _LOADED:
        return _LOADED[name]
    info = plugin_strategies().get(name)
    if info is None:
        msg = f'no plug-in strategy {name!r} is installed (entry-point group {GROUP})'
        raise StrategyError(msg)
    try:
        cls = info._entry.load()
        instance = cls()
    except Exception as err:  # any failure of someone else's import: one line, named
        msg = (f'strategy {name!r} ({info.package}, {info.target}) does not load: '
               f'{type(err).__name__}: {err}')
        raise StrategyError(msg) from None
    if not isinstance(instance, Strategy):
        msg = (f'strategy {name!r} ({info.package}, {info.target}) is no '
               'swarm_pso_apf.strategy.Strategy')
        raise StrategyError(msg)
    _LOADED[name] = instance
    return instance


def checked_goals(name: str, step: int, goals: object, n: int) -> NDArray[np.float64]:
    """``goals`` as an (n, 2) float64 array, or a :class:`StrategyError` naming the strategy
    and the step when it is another shape or not finite."""
    try:
        out = np.asarray(goals, dtype=np.float64)
    except (TypeError, ValueError):
        msg = (f'strategy {name!r} failed at step {step}: returned {type(goals).__name__}, '
               f'not an ({n}, 2) array')
        raise StrategyError(msg) from None
    if out.shape != (n, 2):
        msg = f'strategy {name!r} failed at step {step}: returned shape {out.shape}, not ({n}, 2)'
        raise StrategyError(msg)
    if not np.isfinite(out).all():
        msg = f'strategy {name!r} failed at step {step}: returned a non-finite position'
        raise StrategyError(msg)
    return np.ascontiguousarray(out)


def run_step(name: str, strategy: Strategy, state: Any,
             inputs: StrategyInputs) -> NDArray[np.float64]:
    """One step of ``strategy`` for N robots, checked: its goals, or a :class:`StrategyError`
    naming the strategy and the step whatever went wrong in it."""
    n = len(inputs.pose)
    try:
        goals = strategy.step(state, inputs)
    except Exception as err:  # someone else's code: whatever it raises, one line
        msg = f'strategy {name!r} failed at step {inputs.step}: {type(err).__name__}: {err}'
        raise StrategyError(msg) from None
    return checked_goals(name, inputs.step, goals, n)


def started(name: str, strategy: Strategy, setup: StrategySetup) -> Any:
    """``strategy.start(setup)``, or a :class:`StrategyError` naming it."""
    try:
        return strategy.start(setup)
    except Exception as err:
        msg = f'strategy {name!r} failed at its start: {type(err).__name__}: {err}'
        raise StrategyError(msg) from None
