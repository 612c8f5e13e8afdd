"""Path planning on the known map, on a maze small enough to solve by hand."""

from __future__ import annotations

import numpy as np
import pytest
from swarm_pso_apf.planner import FreeGrid, distance_field, waypoint

# A U of corridors, 1 m cells, rows from the bottom: the only way from the bottom-left cell to
# the top-left one is right along row 0, up column 4, and left along row 2.
MAZE = ['00000',  # row 2 (top)
        '11110',  # row 1
        '00000']  # row 0 (bottom)


def _grid() -> FreeGrid:
    free = np.array([[ch == '0' for ch in row] for row in MAZE[::-1]])
    return FreeGrid(free, (0.0, 0.0), 1.0)


def test_the_distance_field_follows_the_corridors() -> None:
    g = _grid()
    field = distance_field(g, np.array([0.5, 2.5]))
    # 4 m along row 0, 2 m up column 4, 4 m back along row 2: no diagonal cuts the walls.
    assert field[0, 0] == pytest.approx(10.0)
    assert field[0, 4] == pytest.approx(6.0) and field[2, 4] == pytest.approx(4.0)
    assert np.isinf(field[1, :4]).all()  # the wall
    # A diagonal where both cells beside it are free is a shortcut of sqrt(2).
    open_grid = FreeGrid(np.ones((3, 3), dtype=bool), (0.0, 0.0), 1.0)
    assert distance_field(open_grid, np.array([2.5, 2.5]))[0, 0] == pytest.approx(2 * 2**0.5)


def test_the_waypoint_goes_down_the_path_within_sight_and_lookahead() -> None:
    g = _grid()
    goal = np.array([0.5, 2.5])
    field = distance_field(g, goal)
    # From the start: along row 0 as far as 3 m.
    assert waypoint(g, field, np.array([0.5, 0.5]), goal, 3.0).tolist() == [3.5, 0.5]
    # At the corner: up column 4 (not through the wall towards the lower cells beyond it).
    assert waypoint(g, field, np.array([4.5, 0.5]), goal, 3.0).tolist() == [4.5, 2.5]
    # In sight of the goal and near it: the goal itself.
    assert waypoint(g, field, np.array([2.5, 2.5]), goal, 3.0).tolist() == [0.5, 2.5]


def test_an_unreachable_goal_gives_the_goal_itself() -> None:
    free = np.array([[True, False, True]])
    g = FreeGrid(free, (0.0, 0.0), 1.0)
    field = distance_field(g, np.array([2.5, 0.5]))
    assert np.isinf(field[0, 0])
    assert waypoint(g, field, np.array([0.5, 0.5]), np.array([2.5, 0.5]), 3.0).tolist() == [
        2.5, 0.5]


def test_the_nearest_of_several_points_along_the_free_cells() -> None:
    from swarm_pso_apf.planner import nearest_field

    # A 1 x 6 corridor of 1 m cells with the third cell blocked: points in cells 0 and 5.
    free = np.array([[True, True, False, True, True, True]])
    grid = FreeGrid(free, (0.0, 0.0), 1.0)
    field = nearest_field(grid, np.array([[0.5, 0.5], [5.2, 0.5]]))
    # Cells 0, 1 reach point 0's cell (0, 1 m); 3, 4, 5 point 1's (2, 1, 0 m); the wall: inf.
    assert field[0].tolist() == [0.0, 1.0, np.inf, 2.0, 1.0, 0.0]
    assert np.isinf(nearest_field(grid, np.zeros((0, 2)))).all()
