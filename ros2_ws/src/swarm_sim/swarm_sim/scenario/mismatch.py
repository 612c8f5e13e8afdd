"""Worlds that are not as believed (``--world mismatch``): each run's truth drawn around the
belief, keyed by the run's seed (docs/scenarios.md, "Belief and truth").

A strategy is set up from the belief only (:attr:`Scenario.belief`, what a rescuer is told:
the tag's datasheet, a guessed path loss, a release rate); the world samples the truth. With
``--world mismatch`` the truth's tag power, path-loss exponent, shadowing, burst interval, gas
release, diffusivity and call energy are drawn from :data:`RANGES` around the belief's (each
uniform, the ratios uniform on a log scale), one draw each, keyed by (seed, the source,
:data:`~swarm_pso_apf.keyed_random.Stream.MISMATCH`); everything else of the truth is the
scenario's signals.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import replace
from typing import Any

from swarm_fusion import ieee_math
from swarm_pso_apf.keyed_random import SOURCE, Stream, uniform

from swarm_sim.world.signal_params import SignalParams

__all__ = ['RANGES', 'WORLDS', 'belief_of', 'belief_parameter', 'mismatched', 'truth_values']

#: The kinds of world a run can be in.
WORLDS = ('nominal', 'mismatch')

#: What ``--world mismatch`` draws, and from where: (name, how, low, high). ``offset``: the
#: belief's value plus a uniform draw in [low, high]; ``absolute``: a uniform draw in [low,
#: high] whatever the belief; ``ratio``: the belief's value times low (high / low)^u.
RANGES: tuple[tuple[str, str, float, float], ...] = (
    ('tag_power_dbm', 'offset', -8.0, 8.0),  # P(d0), the tag's RSSI at 1 m
    ('path_loss_exponent', 'absolute', 1.8, 2.8),  # alpha of Eq. 11
    ('shadowing_db', 'absolute', 2.0, 8.0),  # the shadowing's std
    ('burst_interval_s', 'absolute', 5.0, 20.0),  # the tag's mean time between bursts
    ('release_kg_s', 'ratio', 0.3, 3.0),  # the miner's gas release
    ('diffusivity_m2_s', 'ratio', 0.5, 3.0),  # the roadway gas's turbulent diffusivity
    ('call_energy', 'ratio', 0.1, 1.0),  # g s of Eq. 10
)


def truth_values(p: SignalParams) -> dict[str, float]:
    """The values of :data:`RANGES` in the signals ``p`` (the truth of a run, as its summary
    and runs.csv give them)."""
    return {'tag_power_dbm': p.rf.power_d0, 'path_loss_exponent': p.rf.loss_rate,
            'shadowing_db': p.rf.shadowing_std, 'burst_interval_s': 1.0 / p.rf.intensity,
            'release_kg_s': p.gas.release_rate, 'diffusivity_m2_s': p.gas.diffusivity,
            'call_energy': p.call.source_energy}


def _drawn(belief: dict[str, float], seed: int) -> dict[str, float]:
    u = uniform(seed, SOURCE, 0, Stream.MISMATCH, len(RANGES))[0]
    out: dict[str, Any] = {}
    for (name, how, low, high), x in zip(RANGES, u, strict=True):
        if how == 'offset':
            out[name] = belief[name] + low + (high - low) * float(x)
        elif how == 'absolute':
            out[name] = low + (high - low) * float(x)
        else:
            out[name] = belief[name] * low * ieee_math.pow(high / low, float(x))
    return out


def mismatched(signals: SignalParams, belief: SignalParams, seed: int) -> SignalParams:
    """The truth of run ``seed`` in a world not as believed: ``signals`` with the values of
    :data:`RANGES` drawn around the ``belief``'s."""
    v = _drawn(truth_values(belief), seed)
    rf = replace(signals.rf, power_d0=v['tag_power_dbm'], loss_rate=v['path_loss_exponent'],
                 shadowing_std=v['shadowing_db'], intensity=1.0 / v['burst_interval_s'])
    gas = replace(signals.gas, release_rate=v['release_kg_s'],
                  diffusivity=v['diffusivity_m2_s'])
    call = replace(signals.call, source_energy=v['call_energy'])
    return replace(signals, rf=rf, gas=gas, call=call)


def belief_parameter(signals: SignalParams) -> str:
    """The controller node's ``belief`` parameter for a plug-in strategy: the JSON of
    :func:`belief_of`."""
    return json.dumps({k: v for k, v in dataclasses.asdict(signals).items() if k != 'target'})


def belief_of(signals: SignalParams) -> dict[str, Any]:
    """What a plug-in strategy is told of the signals (``StrategySetup.belief``): the
    scenario's believed ``signals`` section with every field filled in, as plain values (the
    JSON the controller node's ``belief`` parameter carries, read back: the same object in the
    engine and the graph), without ``target``: where the miner is, no rescuer knows."""
    return dict(json.loads(belief_parameter(signals)))
