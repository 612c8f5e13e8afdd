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
"""

from __future__ import annotations

import dataclasses

from swarm_sim.errors import SimError
from swarm_sim.scenario.scenario import Scenario

__all__ = ['STRATEGIES', 'apply_strategy']

STRATEGIES = ('fusion-pso', 'gas-only-pso', 'rf-only-pso', 'no-apf', 'random-walk',
              'robust-fusion')


def apply_strategy(s: Scenario, name: str) -> Scenario:
    """The scenario with the strategy's parameters (and its name in ``strategy``)."""
    if name not in STRATEGIES:
        msg = f'unknown strategy {name!r} (known: {", ".join(STRATEGIES)})'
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
