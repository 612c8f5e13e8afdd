"""A plug-in strategy that steers by every raw reading it is given (registered by the dist-info
beside this file when this folder is on sys.path): the graph's run of it is the engine's only
when both give it the same belief, readings and beacons, bit for bit."""

from __future__ import annotations

from typing import Any

import numpy as np
from swarm_pso_apf.strategy import Strategy, StrategyInputs, StrategySetup


class RawFollow(Strategy):
    """Heads upwind by its own anemometer (else east), pulled by what it heard: the mean of
    the heard winds and the RSSI and sound, its own and its beacons', each a small offset."""

    description = 'heads upwind, nudged by every raw reading (a test of the inputs)'
    needs_map = False

    def start(self, setup: StrategySetup) -> Any:
        assert 'target' not in setup.belief  # a strategy never knows where the miner is
        return {'scale': 1.0 + abs(float(setup.belief['rf']['power_d0'])) / 1000.0,
                'heading': np.tile([1.0, 0.0], (len(setup.ids), 1))}

    def step(self, state: Any, inputs: StrategyInputs) -> Any:
        heading = state['heading']
        for i in range(len(inputs.pose)):
            w = inputs.wind[i]
            if np.isfinite(w).all() and np.hypot(w[0], w[1]) > 1e-9:
                heading[i] = -w / np.hypot(w[0], w[1])
            mine = inputs.heard_by == i
            for values in (inputs.heard_wind[mine],):
                good = values[np.isfinite(values).all(axis=1)]
                if len(good):
                    heading[i] += 0.1 * good.mean(axis=0)
            for v in (inputs.rssi[i], inputs.sound[i], *inputs.heard_rssi[mine],
                      *inputs.heard_sound[mine]):
                if np.isfinite(v):
                    heading[i, 1] += 1e-3 * np.tanh(v)
            heading[i] /= max(np.hypot(heading[i, 0], heading[i, 1]), 1e-9)
        return inputs.pose[:, :2] + 2.0 * state['scale'] * heading
