"""The sensors and emitters of a mine (swarm_sim.world.mine_signals), each against a hand
computation: the gas sensor's first-order response, the shadowing correlated along a robot's
path, the Rician fading's law, the call bouts' shares, the anemometer in the robot's frame; and
the world's readings with them (the wind in columns 3 and 4; NaN without an anemometer)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarm_sim.scenario.scenario import apply_strategy, load_scenario
from swarm_sim.sim.world import World
from swarm_sim.world.mine_signals import (
    bout_schedule,
    fading_kernel,
    sensor_kernel,
    shadow_kernel,
    wind_kernel,
)
from swarm_sim.world.signal_params import CallParams, SignalParams

T = 0.4  # the sampling period (s)


def test_the_gas_sensor_rises_and_recovers_at_its_time_constants() -> None:
    rise, decay = 1.0 - math.exp(-T / 2.96), 1.0 - math.exp(-T / 15.71)
    state = np.zeros(2)
    on = np.array([1.0, 1.0])
    for _ in range(10):  # 4 s of a step to 1 (kg/m^3)
        sensor_kernel(state, on, rise, decay)
    assert state == pytest.approx(1.0 - math.exp(-4.0 / 2.96), rel=1e-12)
    top = state.copy()
    for _ in range(25):  # 10 s of clean air
        sensor_kernel(state, np.zeros(2), rise, decay)
    assert state == pytest.approx(top * math.exp(-10.0 / 15.71), rel=1e-12)


def test_a_robot_standing_in_a_fade_stays_in_it_and_one_that_moves_leaves_it() -> None:
    shadow, last = np.zeros(2), np.zeros((2, 2))
    shadow_kernel(shadow, last, np.zeros((2, 2)), np.array([1.5, -0.5]), 4.0, 5.0, False)
    assert shadow.tolist() == [6.0, -2.0]  # the first draw: std x the normal
    # robot 0 stands, robot 1 moves 5 m (one decorrelation distance): by hand.
    shadow_kernel(shadow, last, np.array([[0.0, 0.0], [3.0, 4.0]]), np.array([2.0, 1.0]), 4.0,
                  5.0, True)
    rho = math.exp(-1.0)
    assert shadow[0] == 6.0
    assert shadow[1] == pytest.approx(rho * -2.0 + 4.0 * math.sqrt(1 - rho * rho) * 1.0)
    assert last.tolist() == [[0.0, 0.0], [3.0, 4.0]]


def test_the_correlated_shadowing_keeps_its_variance() -> None:
    rng = np.random.default_rng(1)
    n = 20000
    shadow, last = np.zeros(n), np.zeros((n, 2))
    points = np.zeros((n, 2))
    shadow_kernel(shadow, last, points, rng.standard_normal(n), 6.0, 5.0, False)
    for _ in range(20):  # 1 m a period in x
        points[:, 0] += 1.0
        shadow_kernel(shadow, last, points, rng.standard_normal(n), 6.0, 5.0, True)
    assert shadow.std() == pytest.approx(6.0, rel=0.03)


def test_the_rician_fading_has_mean_power_one_and_rayleigh_at_k_zero() -> None:
    rng = np.random.default_rng(2)
    draws = rng.standard_normal((200000, 2))
    for k in (0.0, 4.0, 20.0):
        gain = 10.0 ** (fading_kernel(k, draws) / 10.0)
        assert gain.mean() == pytest.approx(1.0, abs=0.01)
    rayleigh = 10.0 ** (fading_kernel(0.0, draws) / 10.0)
    assert np.median(rayleigh) == pytest.approx(math.log(2.0), rel=0.02)  # exponential law
    assert np.std(fading_kernel(20.0, draws)) < np.std(fading_kernel(4.0, draws))


def test_the_call_bouts_take_their_share_of_the_time() -> None:
    call = CallParams(bouts=True, bout_length=60.0, rest_length=240.0)
    p = SignalParams(call=call)
    seeds = np.arange(1, 201, dtype=np.int64).view(np.uint64)
    on = bout_schedule(seeds, 3000, p)  # 200 runs of 20 minutes
    assert on.mean() == pytest.approx(60.0 / 300.0, abs=0.02)
    starts = np.sum(on[:, 1:] & ~on[:, :-1])
    assert on[:, 1:].sum() / starts * T == pytest.approx(60.0, rel=0.1)  # a bout's mean length
    assert np.array_equal(on, bout_schedule(seeds, 3000, p))  # keyed: the same again
    assert call.mean_intensity == pytest.approx(call.bout_intensity * 0.2)


def test_the_anemometer_reads_the_air_in_the_robots_frame() -> None:
    truth = np.array([[0.0, 0.0, math.pi / 2], [0.0, 0.0, 0.0], [0.0, 0.0, math.pi]])
    none = np.zeros((0, 0))
    seed = np.zeros(1, dtype=np.uint64)
    robots = np.arange(3, dtype=np.int64).view(np.uint64)
    key = np.zeros(1, dtype=np.uint64)
    # Air 1 m/s towards +x: a robot facing +y has it from its right (-y of its frame).
    wind = wind_kernel(truth, none, none, (0.0, 0.0, 1.0), (1.0, 0.0), seed, robots, key, 0.0,
                       0.1)
    assert wind[0] == pytest.approx([0.0, -1.0], abs=1e-15)
    assert wind[1].tolist() == [1.0, 0.0]
    assert wind[2] == pytest.approx([-1.0, 0.0], abs=1e-15)
    still = wind_kernel(truth, none, none, (0.0, 0.0, 1.0), (0.05, 0.0), seed, robots, key, 0.5,
                        0.1)
    assert still.tolist() == [[0.0, 0.0]] * 3  # below the stall speed: nothing, not noise


def test_the_world_reads_the_wind_only_with_an_anemometer() -> None:
    plain = World(apply_strategy(load_scenario('mine_roadway'), 'fusion-pso'), 1)
    readings, _ = plain.readings()
    assert readings is not None and readings.shape == (5, 5)
    assert np.isnan(readings[:, 3:]).all()
    mine = World(apply_strategy(load_scenario('mine_roadway_filaments'), 'fusion-pso'), 1)
    readings, _ = mine.readings()
    assert readings is not None and np.isfinite(readings[:, 3:]).all()
    # At the portal the intake's air blows east, about 1 m/s (the roadway's mean): in the
    # robots' frames, turned by their headings.
    heading = mine.truth[:, 2]
    east = readings[:, 3] * np.cos(heading) - readings[:, 4] * np.sin(heading)
    assert np.all(east > 0.3)
