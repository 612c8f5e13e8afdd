"""frontier and frontier-gas on hand-made maps: the 1 m grid of a known map, the frontier
chosen, the coordination between robots, the gas-following mode, a second sweep."""

from __future__ import annotations

import numpy as np
import pytest
from frontier_strategy.frontier import VIEW_RADIUS, Frontier, FrontierGas, grid_of
from swarm_pso_apf.strategy import StrategyInputs, StrategyMap, StrategySetup


def _corridor(length: int = 30) -> StrategyMap:
    """A straight roadway 3 m wide and ``length`` m long along x, walls around it, in cells of
    0.5 m; origin (0, 0): free for 1 <= x < length + 1, 1 <= y < 4."""
    free = np.zeros((10, 2 * (length + 2)), dtype=bool)
    free[2:8, 2:2 * (length + 1)] = True
    return StrategyMap(free, (0.0, 0.0), 0.5)


def _setup(m: StrategyMap, poses: list[tuple[float, float]]) -> StrategySetup:
    n = len(poses)
    return StrategySetup(
        ids=np.arange(n, dtype=np.int64), pose=np.array([(x, y, 0.0) for x, y in poses]),
        map=m, swarm_size=n, seed=np.ones(n, dtype=np.int64), dt=0.1, v_max=np.ones(n),
        radius=np.full(n, 0.3), sensor_range=2.0)


def _inputs(step: int, poses: list[tuple[float, float]], heard: list[tuple[int, int]] = (),
            gas: list[float] | None = None) -> StrategyInputs:
    """Robots at ``poses``; ``heard`` (receiver, sender) pairs, each sender's beacon from
    where it is."""
    n, m = len(poses), len(heard)
    p = np.array([(x, y, 0.0) for x, y in poses])
    return StrategyInputs(
        step=step, pose=p, ranges=np.full((n, 16), np.inf), personal_best=p[:, :2].copy(),
        neighbourhood_best=p[:, :2].copy(), evidence=np.zeros(n, bool),
        position=p[:, :2].copy(), bound=np.full(n, np.inf),
        gas=np.array(gas if gas is not None else [np.nan] * n),
        heard_by=np.array([r for r, _ in heard], dtype=np.int64),
        heard_id=np.array([s for _, s in heard], dtype=np.int64),
        heard_position=p[[s for _, s in heard], :2].reshape(m, 2),
        heard_bound=np.full(m, np.inf), heard_gas=np.full(m, np.nan))


def test_the_grid_is_free_where_every_map_cell_it_overlaps_is() -> None:
    # A 3 m map cell holds 3 x 3 grid cells; a 0.5 m one a quarter of one.
    m = StrategyMap(np.array([[True, False], [True, True]]), (10.0, 20.0), 3.0)
    g = grid_of(m)
    assert g.shape == (6, 6)
    free = g.free.reshape(6, 6)
    assert free[:3, :3].all() and not free[:3, 3:].any() and free[3:, :].all()
    assert tuple(g.centres[0]) == (10.5, 20.5)  # row 0, column 0: the origin's corner
    c = _corridor()
    gc = grid_of(c)
    # free x in [1, 31), y in [1, 4): grid rows 1..3, columns 1..30
    assert gc.free.reshape(gc.shape).sum() == 3 * 30
    # 4-neighbour edges only between free cells, each 1 m
    assert gc.graph.data.min() == gc.graph.data.max() == 1.0


def test_a_robot_at_one_end_of_a_roadway_heads_along_it_and_sweeps_it() -> None:
    m, f = _corridor(), Frontier()
    st = f.start(_setup(m, [(2.0, 2.5)]))
    goal = f.step(st, _inputs(0, [(2.0, 2.5)]))
    assert goal[0, 0] > 2.0 and 1.0 < goal[0, 1] < 4.0  # onward, inside the roadway
    assert st.seen[0].sum() > 0 and st.goals_chosen[0] == 1
    # Driving where it is told at 1 m/s, it has seen the whole roadway once it is within
    # VIEW_RADIUS of the far end, 26 m on, in about 260 steps; then (no miner found) it
    # forgets and sweeps again from the start: its next goal is back west.
    x = 2.0
    for k in range(1, 400):
        goal = float(f.step(st, _inputs(k, [(x, 2.5)]))[0, 0])
        if goal < x - 1.0:
            break
        x = min(goal, x + 0.1)
    assert 30.0 - VIEW_RADIUS <= x < 30.0 and 250 <= k <= 290, (x, k)


def test_two_robots_that_hear_each_other_take_different_ways() -> None:
    # A roadway with the robots in its middle: one goes each way.
    m, f = _corridor(40), Frontier()
    poses = [(20.0, 2.5), (21.0, 2.5)]
    st = f.start(_setup(m, poses))
    goals = f.step(st, _inputs(0, poses, heard=[(0, 1), (1, 0)]))
    assert (goals[0, 0] - 20.0) * (goals[1, 0] - 21.0) < 0, goals
    # deaf to each other, both take the nearer frontier: east (robot 0 stands in the cell
    # [20, 21): the east frontier is 3 cells away, the west one 4)
    st = f.start(_setup(m, poses))
    goals = f.step(st, _inputs(0, poses))
    assert goals[0, 0] > 20.0 and goals[1, 0] > 21.0


def test_each_robot_s_goal_depends_on_its_own_rows_only() -> None:
    # The same robot alone and beside another that it does not hear: the same goal, bit for bit.
    m, f = _corridor(40), FrontierGas()
    alone = f.start(_setup(m, [(20.0, 2.5)]))
    pair = f.start(_setup(m, [(20.0, 2.5), (5.0, 2.5)]))
    for k in range(30):
        a = f.step(alone, _inputs(k, [(20.0 + 0.1 * k, 2.5)], gas=[0.2]))
        b = f.step(pair, _inputs(k, [(20.0 + 0.1 * k, 2.5), (5.0, 2.5)], gas=[0.2, 0.9]))
        assert a[0].tobytes() == b[0].tobytes()


@pytest.mark.parametrize(('gas_at', 'side'), [(35.0, 1.0), (5.0, -1.0)])
def test_frontier_gas_explores_towards_the_strongest_reading(gas_at: float, side: float) -> None:
    m, f = _corridor(40), FrontierGas()
    poses = [(20.0, 2.5), (gas_at, 2.5)]
    st = f.start(_setup(m, poses))
    # robot 0 hears robot 1's beacon with a strong gas reading from gas_at
    inputs = _inputs(0, poses, heard=[(0, 1)], gas=[0.01, np.nan])
    inputs.heard_gas[0] = 5.0
    goal = f.step(st, inputs)
    assert (goal[0, 0] - 20.0) * side > 0, goal
    assert st.gas[0] == 5.0 and tuple(st.gas_at[0]) == (gas_at, 2.5)


def test_everything_seen_without_the_miner_found_starts_a_second_sweep() -> None:
    m, f = _corridor(6), Frontier()
    st = f.start(_setup(m, [(4.0, 2.5)]))
    st.seen[0][:] = True
    goal = f.step(st, _inputs(0, [(4.0, 2.5)]))
    assert st.goals_chosen[0] == 1 and not st.seen[0].all()
    assert np.isfinite(goal).all()
