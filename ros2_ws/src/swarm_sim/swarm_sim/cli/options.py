"""What the ``swarm`` subcommands share: their shape, and the options several of them take.

Every subcommand is a :class:`Command` (name, help, arguments, run), as ``swarm paper``'s
figures are. The options that several commands take are declared here once (the scenario, the
swarm, the faults), and turned into the data classes that validate them (:class:`Scenario`,
:class:`Faults`): so every command rejects a bad value with the same one line and exit 2.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass

from swarm_sim.scenario.mismatch import WORLDS
from swarm_sim.scenario.scenario import Scenario, apply_strategy, load_scenario
from swarm_sim.scenario.strategies import strategy_names
from swarm_sim.world.outcome import Faults

__all__ = ['Command', 'add_fault_options', 'add_scenario', 'add_swarm_options',
           'add_world_option', 'at_least',
           'faults_of', 'finite_number', 'int_list', 'port_number', 'scenario_of']


@dataclass(frozen=True)
class Command:
    """One ``swarm`` subcommand."""

    name: str
    help: str
    description: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


def at_least(low: int, high: int | None = None, what: str = 'an integer'
             ) -> Callable[[str], int]:
    """An argparse type: an integer >= ``low`` (and <= ``high`` if given)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            msg = f'expected {what}, got {text!r}'
            raise argparse.ArgumentTypeError(msg) from None
        if value < low or (high is not None and value > high):
            msg = f'must be at least {low}, got {value}' if high is None else \
                f'must be {low}-{high}, got {value}'
            raise argparse.ArgumentTypeError(msg)
        return value
    return parse


#: An argparse type: a TCP port.
port_number = at_least(1, 65535, 'a port number')


def finite_number(text: str) -> float:
    """An argparse type: a finite number."""
    try:
        value = float(text)
    except ValueError:
        msg = f'expected a number, got {text!r}'
        raise argparse.ArgumentTypeError(msg) from None
    if not math.isfinite(value):
        msg = f'expected a finite number, got {text!r}'
        raise argparse.ArgumentTypeError(msg)
    return value


def int_list(low: int | None = None) -> Callable[[str], tuple[int, ...]]:
    """An argparse type: integers separated by commas (each >= ``low`` if given)."""
    def parse(text: str) -> tuple[int, ...]:
        try:
            values = tuple(int(v) for v in text.split(','))
        except ValueError:
            msg = f'expected integers separated by commas, got {text!r}'
            raise argparse.ArgumentTypeError(msg) from None
        if low is not None and any(v < low for v in values):
            msg = f'every value must be at least {low}, got {text}'
            raise argparse.ArgumentTypeError(msg)
        return values
    return parse


def add_scenario(p: argparse.ArgumentParser, default: str | None = None) -> None:
    """The positional SCENARIO (optional when ``default`` is given)."""
    if default is None:
        p.add_argument('scenario', metavar='SCENARIO', help='shipped scenario name or YAML file')
    else:
        p.add_argument('scenario', metavar='SCENARIO', nargs='?', default=default,
                       help=f'shipped scenario name or YAML file (default {default})')


def add_swarm_options(p: argparse.ArgumentParser, robots_list: bool = False) -> None:
    """--robots, --seed, --max-steps and --strategy (one value, or lists for sweeps)."""
    if robots_list:
        p.add_argument('--robots', type=int_list(1), metavar='N[,N...]',
                       help="swarm sizes, e.g. 3,5,8,10 (default: the scenario's)")
        p.add_argument('--strategy', type=lambda v: v.split(','), default=['fusion-pso'],
                       metavar='NAME[,NAME...]',
                       help=f'strategies (default fusion-pso): {strategy_names()}')
    else:
        p.add_argument('--robots', type=at_least(1), help="robot count (default: the scenario's)")
        p.add_argument('--strategy', default='fusion-pso', metavar='NAME',
                       help=f'default fusion-pso; {strategy_names()}')
    p.add_argument('--seed', type=at_least(0), help="seed (default: the scenario's)")
    p.add_argument('--max-steps', type=at_least(1), help="step limit (default: the scenario's)")
    add_world_option(p)


def add_world_option(p: argparse.ArgumentParser) -> None:
    """--world nominal|mismatch: the truth as believed, or drawn around the belief."""
    p.add_argument('--world', choices=WORLDS, default='nominal',
                   help='nominal (default): the signals are as the strategies are told; '
                        "mismatch: each run's truth (tag power, path loss, shadowing, burst "
                        'interval, gas release, diffusivity, call energy) drawn around the '
                        'belief, keyed by the seed (docs/scenarios.md)')


def add_fault_options(p: argparse.ArgumentParser) -> None:
    """The injected faults of :class:`Faults`, the same for every command that takes them."""
    g = p.add_argument_group('faults')
    g.add_argument('--beacon-loss', type=float, default=0.0, metavar='P',
                   help='probability that a beacon misses a receiver (default 0)')
    g.add_argument('--occlusion', action='store_true', help='walls block beacons')
    g.add_argument('--sensor-dropout', type=float, default=0.0, metavar='P',
                   help='probability that a signal reading is missing (default 0)')
    g.add_argument('--kill', type=int_list(), default=(), metavar='IDS',
                   help='robots that die (stop answering), e.g. 1,3')
    g.add_argument('--kill-at-step', type=int, default=100, metavar='K',
                   help='the first step the killed robots miss (default 100; 0: never start)')


def faults_of(args: argparse.Namespace) -> Faults:
    """The :class:`Faults` of the fault options (validated there)."""
    return Faults(beacon_loss=args.beacon_loss, occlusion=args.occlusion,
                  sensor_dropout=args.sensor_dropout, kill=tuple(args.kill),
                  kill_at_step=args.kill_at_step)


def scenario_of(args: argparse.Namespace, robots: int | None = None,
                strategy: str | None = None) -> Scenario:
    """The scenario of SCENARIO with the swarm options (or the given robot count and
    strategy, for sweeps) applied."""
    s = load_scenario(args.scenario)
    s = apply_strategy(s, strategy if strategy is not None else args.strategy)
    if robots is None and isinstance(getattr(args, 'robots', None), int):
        robots = args.robots
    return s.with_overrides(robots=robots, seed=getattr(args, 'seed', None),
                            max_steps=getattr(args, 'max_steps', None),
                            world=getattr(args, 'world', None))
