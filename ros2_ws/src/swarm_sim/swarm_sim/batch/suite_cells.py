"""The cells of suite v3: each scenario of a split with its signals as written (``steady``:
suite v2's) or as a mine gives them (``mine``), crossed with the world, nominal or not as
believed (``--world``, :mod:`swarm_sim.scenario.mismatch`)."""

from __future__ import annotations

from typing import Any

from swarm_sim.scenario.config import apply_changes

__all__ = ['MINE_SIGNALS', 'SUITE_SIGNALS', 'with_signals']

#: The suite's kinds of signals.
SUITE_SIGNALS = ('steady', 'mine')

#: ``mine``: the mine's models, each as ``mine_roadway_filaments`` has it (docs/signals.md):
#: the gas sensor's first-order response, shadowing correlated along a robot's path (5 m) with
#: Rician fading (K = 4), calls in bouts, an anemometer on every robot; and where the gas
#: follows the roadways' ventilation, the gas as filaments in it (:data:`FILAMENTS`).
MINE_SIGNALS: dict[str, Any] = {
    'signals.gas.sensor.dynamics': True,
    'signals.rf.correlation_distance': 5.0,
    'signals.rf.fading': 'rician',
    'signals.rf.rician_k': 4.0,
    'signals.call.bouts': True,
    'signals.anemometer.enabled': True,
}
FILAMENTS = {'signals.gas.model': 'filaments'}


def with_signals(data: dict[str, Any], signals: str) -> dict[str, Any]:
    """A scenario mapping with the suite's ``signals`` (``steady``: as it is)."""
    if signals == 'steady':
        return data
    if signals != 'mine':
        msg = f'no suite signals {signals!r} (known: {", ".join(SUITE_SIGNALS)})'
        raise ValueError(msg)
    section = data.get('signals') or {}
    gas = section.get('gas') or {}
    roadway = bool(section.get('ventilation')) and gas.get('model', 'roadway') != 'plume'
    return apply_changes(data, {**MINE_SIGNALS, **(FILAMENTS if roadway else {})})
