"""surge-cast on hand-made cases: a surge upwind that turns with the wind, casts of growing
width on alternate sides once the plume is lost, a cast kept inside the walls, a surge
blocked by a wall turning into a cast, and no surge along roadways without an anemometer."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gsl_baselines.surge_cast import (
    CAST,
    CAST_GROWTH,
    CAST_LEGS,
    CAST_WIDTH,
    EXPLORE,
    SURGE,
    SURGE_STEP,
    SURGE_TIME,
    SurgeCast,
)
from swarm_pso_apf.strategy import StrategyInputs, StrategyMap, StrategySetup

#: A mine's believed signals: gas along ventilated roadways, detected above 0.002 kg/m^3.
ROADWAY = {'gas': {'model': 'roadway', 'threshold': 0.002},
           'ventilation': {'intakes': ['west']}, 'anemometer': {'stall_speed': 0.1},
           'wind_direction': 0.0}


def _open(size: int = 40) -> StrategyMap:
    """An open floor ``size`` m square, walls round it, cells of 0.5 m; origin (0, 0)."""
    free = np.zeros((2 * size, 2 * size), dtype=bool)
    free[2:-2, 2:-2] = True
    return StrategyMap(free, (0.0, 0.0), 0.5)


def _setup(m: StrategyMap, x: float, y: float, belief: dict[str, object]) -> StrategySetup:
    return StrategySetup(
        ids=np.zeros(1, dtype=np.int64), pose=np.array([(x, y, 0.0)]), map=m, swarm_size=1,
        seed=np.ones(1, dtype=np.int64), dt=0.1, v_max=np.ones(1), radius=np.full(1, 0.3),
        sensor_range=2.0, belief=belief)


def _inputs(step: int, x: float, y: float, gas: float = math.nan,
            wind: tuple[float, float] = (math.nan, math.nan)) -> StrategyInputs:
    p = np.array([(x, y, 0.0)])
    z = np.zeros(0, dtype=np.int64)
    return StrategyInputs(
        step=step, pose=p, ranges=np.full((1, 16), np.inf), personal_best=p[:, :2].copy(),
        neighbourhood_best=p[:, :2].copy(), evidence=np.zeros(1, bool),
        position=p[:, :2].copy(), bound=np.full(1, np.inf), gas=np.array([gas]),
        heard_by=z, heard_id=z, heard_position=np.zeros((0, 2)), heard_bound=np.zeros(0),
        heard_gas=np.zeros(0), wind=np.array([wind]))


def test_a_detection_surges_upwind_and_turns_with_the_wind() -> None:
    s = SurgeCast()
    st = s.start(_setup(_open(), 20.0, 20.0, ROADWAY))
    # the air moves east at 1 m/s: upwind is west, SURGE_STEP ahead of the robot
    goal = s.step(st, _inputs(0, 20.0, 20.0, gas=0.003, wind=(1.0, 0.0)))
    assert st.mode[0] == SURGE
    np.testing.assert_allclose(goal[0], [20.0 - SURGE_STEP, 20.0])
    # between readings (NaN) it keeps surging the same way
    goal = s.step(st, _inputs(1, 19.9, 20.0))
    np.testing.assert_allclose(goal[0], [19.9 - SURGE_STEP, 20.0])
    # the air now moves north at 0.6 m/s: upwind is south
    goal = s.step(st, _inputs(4, 19.5, 20.0, gas=0.004, wind=(0.0, 0.6)))
    np.testing.assert_allclose(goal[0], [19.5, 20.0 - SURGE_STEP])


def test_a_lost_plume_is_cast_for_wider_on_alternate_sides() -> None:
    s = SurgeCast()
    st = s.start(_setup(_open(), 20.0, 20.0, ROADWAY))
    s.step(st, _inputs(0, 20.0, 20.0, gas=0.003, wind=(1.0, 0.0)))  # upwind: west
    k = int(SURGE_TIME / 0.1) + 1  # no detection for longer than SURGE_TIME: cast
    goal = s.step(st, _inputs(k, 18.0, 20.0, gas=0.001, wind=(1.0, 0.0)))
    assert st.mode[0] == CAST
    # crosswind of west: the first leg to the left of upwind (facing west: south), then north
    # and south again, each CAST_GROWTH times wider, from where the cast began
    widths = [CAST_WIDTH * CAST_GROWTH ** j for j in range(4)]
    expected = [(18.0, 20.0 - widths[0]), (18.0, 20.0 + widths[1]), (18.0, 20.0 - widths[2]),
                (18.0, 20.0 + widths[3])]
    for j, (x, y) in enumerate(expected):
        np.testing.assert_allclose(goal[0], [x, y], atol=0.25 + 1e-9)  # quarter-metre march
        goal = s.step(st, _inputs(k + 1 + j, x, y))  # the robot reached the leg's end
    assert st.mode[0] == CAST and st.leg[0] == 4


def test_a_cast_ends_at_the_walls_and_gives_up_after_its_legs() -> None:
    free = np.zeros((12, 80), dtype=bool)
    free[2:10, 2:78] = True  # a roadway 4 m wide along x: free for 1 <= y < 5
    s = SurgeCast()
    st = s.start(_setup(StrategyMap(free, (0.0, 0.0), 0.5), 20.0, 3.0, ROADWAY))
    s.step(st, _inputs(0, 20.0, 3.0, gas=0.003, wind=(1.0, 0.0)))
    k = int(SURGE_TIME / 0.1) + 1
    goal = s.step(st, _inputs(k, 20.0, 3.0, gas=0.0, wind=(1.0, 0.0)))
    for j in range(1, CAST_LEGS + 1):
        assert st.mode[0] == CAST and 1.0 <= goal[0, 1] < 5.0  # never beyond the walls
        goal = s.step(st, _inputs(k + j, *goal[0]))
    assert st.mode[0] == EXPLORE  # all its legs cast without a detection: explores again


def test_a_surge_that_makes_no_way_casts() -> None:
    s = SurgeCast()
    st = s.start(_setup(_open(), 20.0, 20.0, ROADWAY))
    for k in range(0, 49, 4):  # detecting all along, but held where it is (a wall ahead)
        s.step(st, _inputs(k, 20.0, 20.0, gas=0.003, wind=(1.0, 0.0)))
    assert st.mode[0] == SURGE  # 4.8 s: its way is checked every 5 s
    s.step(st, _inputs(52, 20.05, 20.0, gas=0.003, wind=(1.0, 0.0)))
    assert st.mode[0] == CAST  # 5 cm in 5.2 s: blocked


@pytest.mark.parametrize(('belief', 'surges'), [(ROADWAY, False),
                                                ({**ROADWAY, 'gas': {'model': 'plume',
                                                                     'threshold': 0.002},
                                                  'wind_direction': math.pi / 2}, True)])
def test_without_an_anemometer_only_the_open_plume_has_an_upwind(
        belief: dict[str, object], surges: bool) -> None:
    s = SurgeCast()
    st = s.start(_setup(_open(), 20.0, 20.0, belief))
    goal = s.step(st, _inputs(0, 20.0, 20.0, gas=0.003))  # no anemometer: wind NaN
    assert bool(st.mode[0] == SURGE) is surges
    if surges:  # the believed wind blows north: upwind is south
        np.testing.assert_allclose(goal[0], [20.0, 20.0 - SURGE_STEP], atol=1e-12)
