"""Plug-in strategies that fail on purpose, registered by the dist-info beside this file when
this folder is on sys.path: each behaves until step 5, then raises, returns another shape, NaN,
or reads an input that does not exist."""

from __future__ import annotations

from typing import Any

import numpy as np
from swarm_pso_apf.strategy import Strategy, StrategyInputs, StrategySetup

FAIL_AT = 5


class _Steady(Strategy):
    description = 'stays where it starts'
    needs_map = False

    def start(self, setup: StrategySetup) -> Any:
        return {'home': setup.pose[:, :2].copy()}

    def step(self, state: Any, inputs: StrategyInputs) -> Any:
        return state['home'] + 0.5


class Raises(_Steady):
    def step(self, state: Any, inputs: StrategyInputs) -> Any:
        if inputs.step >= FAIL_AT:
            raise RuntimeError('the plug-in broke')
        return super().step(state, inputs)


class WrongShape(_Steady):
    def step(self, state: Any, inputs: StrategyInputs) -> Any:
        goals = super().step(state, inputs)
        return goals if inputs.step < FAIL_AT else goals[:, :1]


class NotFinite(_Steady):
    def step(self, state: Any, inputs: StrategyInputs) -> Any:
        goals = super().step(state, inputs)
        if inputs.step >= FAIL_AT:
            goals[0, 0] = np.nan
        return goals


class ReadsMissing(_Steady):
    def step(self, state: Any, inputs: StrategyInputs) -> Any:
        if inputs.step >= FAIL_AT:
            return inputs.no_such_field  # type: ignore[attr-defined]
        return super().step(state, inputs)


class NotAStrategy:
    pass
