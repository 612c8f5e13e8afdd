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

And ``robust-fusion-no-bounds``, ``-no-localise``, ``-no-climb`` (never up the gas's slope),
``-no-evidence`` (no pull towards the neighbourhood best) and ``-paper-beacons`` (beacons only
on a detection, as the paper's): one part of robust-fusion taken out each, to measure what it
contributes.
"""

from __future__ import annotations

import dataclasses
import math

from swarm_sim.errors import SimError
from swarm_sim.scenario.scenario import Scenario

__all__ = ['ABLATIONS', 'STRATEGIES', 'apply_strategy']

STRATEGIES = ('fusion-pso', 'gas-only-pso', 'rf-only-pso', 'no-apf', 'random-walk',
              'robust-fusion')
#: robust-fusion with one of its parts taken out (the README's ablation rows).
ABLATIONS: dict[str, dict[str, dict[str, object]]] = {
    'robust-fusion-no-bounds': {'motion': {'use_bounds': False}},
    'robust-fusion-no-localise': {'motion': {'localise': False}},
    'robust-fusion-no-climb': {'motion': {'climb_area': math.inf}},
    'robust-fusion-no-sink': {'motion': {'sink_radius': 0.0}},
    'robust-fusion-no-evidence': {'motion': {'evidence_weight': 0.0}},
    'robust-fusion-paper-beacons': {'fusion': {'broadcast_always': False}},
}


def apply_strategy(s: Scenario, name: str) -> Scenario:
    """The scenario with the strategy's parameters (and its name in ``strategy``)."""
    if name in ABLATIONS:
        s = apply_strategy(s, 'robust-fusion')
        for part, values in ABLATIONS[name].items():
            s = dataclasses.replace(s, **{part: dataclasses.replace(getattr(s, part), **values)})
        return dataclasses.replace(s, strategy=name)
    if name not in STRATEGIES:
        known = ', '.join((*STRATEGIES, *ABLATIONS))
        msg = f'unknown strategy {name!r} (known: {known})'
        raise SimError(msg)
    if name == 'gas-only-pso':
        s = dataclasses.replace(s, fusion=dataclasses.replace(
            s.fusion, signals_used=(True, False, False)))
    elif name == 'rf-only-pso':
        s = dataclasses.replace(s, fusion=dataclasses.replace(
            s.fusion, signals_used=(False, True, False)))
    elif name == 'no-apf':
        s = dataclasses.replace(s, motion=dataclasses.replace(s.motion, use_apf=False))
    elif name == 'random-walk':
        s = dataclasses.replace(s, motion=dataclasses.replace(s.motion, search='random_walk'))
    elif name == 'robust-fusion':
        s = dataclasses.replace(
            s, motion=dataclasses.replace(s.motion, search='explore', localise=True),
            fusion=dataclasses.replace(s.fusion, broadcast_always=True))
    return dataclasses.replace(s, strategy=name)
