"""Search strategies to compare on the same scenarios and seeds: the paper's and baselines.

Each strategy is the paper's system with one thing changed, as parameters of the same models
(so the ROS graph and the batch engine run every strategy the same way):

* ``fusion-pso``: the paper's: fused fitness, extended PSO, sensor-based APF.
* ``gas-only-pso`` / ``rf-only-pso``: the fitness is one signal only (earlier PSO search work).
* ``no-apf``: PSO without the potential field, nor the speed governor that goes with it: the
  robots drive into walls and each other (the motion stops at contact, and counts it).
* ``random-walk``: each iteration heads to a random point, whatever the signals say; APF on.
* ``robust-fusion``: the project's own: the paper's fusion and election, beacons every
  sampling period carrying range bounds, coordinated coverage of the known map drawn to the
  evidence and confined by the bounds, along planned paths, with the APF
  (:mod:`swarm_pso_apf.explore`), on odometry corrected against the map
  (:mod:`swarm_pso_apf.localise`).
* ``robust-fusion-v2``: robust-fusion that also takes the tag's silence as evidence: a cell
  that stayed in sight of the swarm's robots for long enough without a burst heard is
  covered without a robot going there (:func:`sight_settings`); and that chooses each goal by
  what the way there passes over of what is left to search, per metre (:data:`GAIN_OVERHEAD`),
  instead of the nearest cell left; and where the gas follows the roadways (gas model
  ``roadway``), that is drawn to the strongest gas reading known and, once there is one,
  sweeps outward from it by the nearest cell left (:func:`plume_settings`).

And ``robust-fusion-no-bounds``, ``-no-localise``, ``-no-climb`` (never up the gas's slope),
``-no-evidence`` (no pull towards the neighbourhood best) and ``-paper-beacons`` (beacons only
on a detection, as the paper's): one part of robust-fusion taken out each, to measure what it
contributes. ``robust-fusion-no-signals`` takes out every use of the signals (no bounds, no
evidence, no climbing): the coordinated coverage of the known map alone, the frontier-style
baseline a search must beat to show that its signals help. ``robust-fusion-v2-nearest`` is v2
with robust-fusion's goal rule (the nearest cell left) everywhere, ``robust-fusion-v2-no-plume``
v2 without the plume rule (the fusion's best pulls the goals, by gain, whatever the gas model),
``robust-fusion-v2-plume-gain`` v2 drawn to the strongest gas reading but by gain throughout.

A strategy here is data: :func:`strategy_changes` says which parameters of which part of a
scenario it sets; :func:`swarm_sim.scenario.scenario.apply_strategy` applies them. A strategy
from another package (:mod:`swarm_pso_apf.strategy`, registered in the entry-point group
``swarm_search.strategies``) is motion search ``external`` with its name, on the fusion
settings it asks for (beacons every sampling period unless it says otherwise).
"""

from __future__ import annotations

import functools
import math

from swarm_fusion import ieee_math
from swarm_fusion.fusion import FusionParams
from swarm_pso_apf.strategy import StrategyError, load_strategy, plugin_strategies

from swarm_sim.errors import SimError
from swarm_sim.world.signals import SignalParams

__all__ = ['ABLATIONS', 'DESCRIPTIONS', 'GAIN_OVERHEAD', 'SIGHT_DETECTION', 'SIGHT_PERIODS',
           'STRATEGIES', 'Changes', 'known_strategies', 'plume_settings', 'sight_settings',
           'strategy_changes', 'strategy_names']

STRATEGIES = ('fusion-pso', 'gas-only-pso', 'rf-only-pso', 'no-apf', 'random-walk',
              'robust-fusion', 'robust-fusion-v2')

#: The chance that the tag's burst is detected at the sight range (2 standard deviations of
#: the shadowing above the threshold: the normal distribution's 97.7 %).
SIGHT_DETECTION = 0.9772
#: The least shadowing std (dB) a detection is weighed with: a model without shadowing still
#: leaves the cells round the level's distance a margin.
MIN_SHADOWING = 0.5
#: Sampling periods between two views of the silence (each worth as many periods).
SIGHT_PERIODS = 4
#: robust-fusion-v2's ``motion.gain_overhead`` (m): what a goal costs beyond its way there,
#: chosen on the dev split of suite v2 (docs/time-to-find.md).
GAIN_OVERHEAD = 10.0

#: What a strategy changes, in order: (part of the scenario, its fields and their values).
Changes = list[tuple[str, dict[str, object]]]


def sight_settings(signals: SignalParams, fusion: FusionParams, dt: float) -> dict[str, object]:
    """robust-fusion-v2's sight parameters from the RF model it is told (the scenario's
    belief): the range at which
    the expected RSSI is two shadowing deviations above the threshold (a burst from there is
    detected 97.7 % of the time), a line of sight where walls attenuate the signal, a view
    every :data:`SIGHT_PERIODS` sampling periods, the evidence such a view's silence gives a
    cell in sight (-log(1 - P(a burst in a period) x 0.977) a period). A detection is weighed
    by the tag's law (``sight_spread``: the shadowing's deviate per unit of ln distance, 10 x
    the path-loss exponent / (the shadowing's std x ln 10), the std at least
    :data:`MIN_SHADOWING`) about the distance its level says (its bound less the fusion's
    margin of shadowing: ``sight_near`` is the bound less twice that margin, over the bound).
    ``dt`` is the run's time step (s)."""
    rf = signals.rf
    sight = rf.range_at(2.0 * rf.shadowing_std)
    burst = -ieee_math.expm1(-rf.intensity * signals.sample_period)
    period_steps = max(1, round(signals.sample_period / dt))
    return {'sight_range': sight,
            'sight_walls': rf.wall_loss > 0.0,
            'sight_every': SIGHT_PERIODS * period_steps,
            'sight_evidence': -SIGHT_PERIODS * ieee_math.log1p(-burst * SIGHT_DETECTION),
            'sight_detected': sight,
            'sight_near': ieee_math.pow(10.0, -2.0 * fusion.rf_margin
                                        / (10.0 * fusion.tag_loss_rate)),
            'sight_spread': 10.0 * fusion.tag_loss_rate
            / (max(rf.shadowing_std, MIN_SHADOWING) * ieee_math.log(10.0))}


def plume_settings(signals: SignalParams) -> dict[str, object]:
    """robust-fusion-v2's pull from the gas model it is told (the belief): where the gas
    follows the roadways (``roadway``, or its ``filaments``: carried by the ventilation, never
    through rock), the strongest
    reading known lies on the roadways downstream of the miner and nearer it than any weaker
    one, so the goals are drawn to it and, once there is one, taken by the nearest cell left:
    the swarm sweeps outward from the plume's strongest place. An open-space plume (Eq. 12)
    passes through pillars, so its strongest reading need not be on the way to the miner: the
    fusion's best pulls, by gain (chosen on suite v2's dev split, docs/time-to-find.md)."""
    if not signals.follows_roadways:
        return {}
    return {'evidence_source': 'gas', 'nearest_on_gas': True}


#: robust-fusion with one of its parts taken out (the ablation rows of docs/robust-fusion.md);
#: v2's silence is robust-fusion itself taken from v2; those named robust-fusion-v2-... are v2
#: with one of its own parts taken out.
ABLATIONS: dict[str, dict[str, dict[str, object]]] = {
    'robust-fusion-no-bounds': {'motion': {'use_bounds': False}},
    'robust-fusion-no-localise': {'motion': {'localise': False}},
    'robust-fusion-no-climb': {'motion': {'climb_area': math.inf}},
    'robust-fusion-no-sink': {'motion': {'sink_radius': 0.0}},
    'robust-fusion-no-evidence': {'motion': {'evidence_weight': 0.0}},
    'robust-fusion-paper-beacons': {'fusion': {'broadcast_always': False}},
    'robust-fusion-no-signals': {'motion': {'use_bounds': False, 'evidence_weight': 0.0,
                                            'climb_area': math.inf}},
    'robust-fusion-v2-nearest': {'motion': {'gain_overhead': 0.0}},
    'robust-fusion-v2-no-plume': {'motion': {'evidence_source': 'fusion',
                                              'nearest_on_gas': False}},
    'robust-fusion-v2-plume-gain': {'motion': {'nearest_on_gas': False}},
    'robust-fusion-v2-restart': {'motion': {'sight_spread': 0.0}},
    'robust-fusion-v2-seen-rays': {'motion': {'free_rays': False}},
}


#: One line on each of the project's own strategies (``swarm strategies``).
DESCRIPTIONS = {
    'fusion-pso': "the paper's: fused fitness, extended PSO, sensor-based APF",
    'gas-only-pso': "the paper's, its fitness the gas alone",
    'rf-only-pso': "the paper's, its fitness the RF tag alone",
    'no-apf': "the paper's without the potential field",
    'random-walk': 'each iteration heads to a random point; APF on',
    'robust-fusion': "the project's: coverage of the known map drawn to the evidence, "
                     'confined by range bounds, on localised odometry',
    'robust-fusion-v2': 'robust-fusion that also takes the silence of the tag as evidence '
                        '(each detection weighed by its law), chooses goals by gain, sweeps '
                        'out from the strongest reading of a roadway plume, and localises '
                        'with the rays that return nothing too',
    'robust-fusion-no-bounds': 'robust-fusion without its range bounds',
    'robust-fusion-no-localise': 'robust-fusion on raw odometry',
    'robust-fusion-no-climb': "robust-fusion that never climbs the gas's slope",
    'robust-fusion-no-sink': 'robust-fusion without its sinks',
    'robust-fusion-no-evidence': 'robust-fusion without the pull of the neighbourhood best',
    'robust-fusion-paper-beacons': "robust-fusion with the paper's beacons (on detection)",
    'robust-fusion-no-signals': 'robust-fusion without any use of the signals: coverage alone',
    'robust-fusion-v2-nearest': "v2 with robust-fusion's goal rule (the nearest cell left) "
                                'everywhere',
    'robust-fusion-v2-no-plume': "v2 without the plume rule: the fusion's best pulls, by gain, "
                                 'whatever the gas model',
    'robust-fusion-v2-plume-gain': 'v2 drawn to the strongest gas reading on roadway gas, but '
                                   'by gain throughout',
    'robust-fusion-v2-restart': 'v2 with a near detection restarting the silence of the cells '
                                'it allows, instead of weighing every detection',
    'robust-fusion-v2-seen-rays': "v2 whose localiser takes only the rays that returned, as "
                                  "robust-fusion's does",
}


def known_strategies() -> list[tuple[str, str, str]]:
    """Every strategy a run can name: (name, the package it comes from, one line), the
    project's own first, then each installed plug-in's (its description once loaded, or why
    it does not load)."""
    out = [(name, 'swarm_sim', DESCRIPTIONS[name]) for name in (*STRATEGIES, *ABLATIONS)]
    for name, info in sorted(plugin_strategies().items()):
        if name in DESCRIPTIONS:
            continue  # the project's own name: a plug-in cannot replace it
        try:
            line = load_strategy(name).description or '(no description)'
        except StrategyError as err:
            line = f'BROKEN: {err}'
        out.append((name, info.package, line))
    return out


@functools.cache
def strategy_names() -> str:
    """The strategies a run can name, for a command's ``--help``: the project's own, then the
    installed plug-ins' (by their entry points: none is loaded; read once a process, not once
    a command's parser)."""
    plugins = sorted(set(plugin_strategies()) - set(DESCRIPTIONS))
    own = ', '.join(STRATEGIES)
    if not plugins:
        return f'{own} (swarm strategies lists every one, with a line on it)'
    return (f'{own}; installed plug-ins: {", ".join(plugins)} (swarm strategies lists every '
            'one, with a line on it)')


def _plugin_changes(name: str) -> Changes:
    """The changes of plug-in strategy ``name``: motion search 'external' with its name,
    and its fusion settings (beacons every sampling period unless it says otherwise)."""
    strategy = load_strategy(name)
    fusion: dict[str, object] = {'broadcast_always': True, **strategy.fusion}
    return [('motion', {'search': 'external', 'plugin': name, 'localise': strategy.localise}),
            ('fusion', fusion)]


def strategy_changes(name: str, signals: SignalParams, fusion: FusionParams,
                     dt: float) -> Changes:
    """The parameters the strategy ``name`` sets, part by part, for a scenario whose signals
    are believed to be ``signals`` (its belief, never its truth), of these fusion parameters
    and time step; a :class:`SimError` for an unknown name (a
    :class:`StrategyError` for a plug-in that does not load)."""
    if name in ABLATIONS:
        base = 'robust-fusion-v2' if name.startswith('robust-fusion-v2-') else 'robust-fusion'
        return [*strategy_changes(base, signals, fusion, dt), *ABLATIONS[name].items()]
    if name not in STRATEGIES:
        if name in plugin_strategies():
            return _plugin_changes(name)
        plugins = sorted(set(plugin_strategies()) - set(DESCRIPTIONS))
        known = ', '.join((*STRATEGIES, *ABLATIONS, *plugins))
        msg = (f'unknown strategy {name!r} (known: {known}; a plug-in strategy needs its '
               'package installed: swarm strategies lists them)')
        raise SimError(msg)
    simple: dict[str, Changes] = {
        'fusion-pso': [],
        'gas-only-pso': [('fusion', {'signals_used': (True, False, False)})],
        'rf-only-pso': [('fusion', {'signals_used': (False, True, False)})],
        'no-apf': [('motion', {'use_apf': False})],
        'random-walk': [('motion', {'search': 'random_walk'})],
    }
    if name in simple:
        return simple[name]
    v2: dict[str, object] = {**sight_settings(signals, fusion, dt), **plume_settings(signals),
                             'gain_overhead': GAIN_OVERHEAD, 'free_rays': True} \
        if name == 'robust-fusion-v2' else {}
    return [('motion', {'search': 'explore', 'localise': True, **v2}),
            ('fusion', {'broadcast_always': True})]
