"""robust-fusion-v2: the tag's silence as evidence, cell by cell, worked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarm_pso_apf.explore import Climb, Coverage, explore_step, initial_explore, planning_grid
from swarm_pso_apf.motion import MotionParams
from swarm_pso_apf.planner import FreeGrid

# An L of corridors 1 m wide on 1 m cells: x 0-20 m along y 0-1, then up x 19-20 to y = 10.
FREE = np.zeros((10, 20), dtype=bool)
FREE[0, :] = True
FREE[:, 19] = True
GRID = FreeGrid(FREE, (0.0, 0.0), 1.0)
# Evidence 1 nat a silent period, 3 to cover a cell: three silent periods cover what is in sight.
P = MotionParams(explore_cell=1.0, cover_radius=0.5, goal_distance=1.0, sight_range=12.0,
                 sight_evidence=1.0, sight_needed=3.0)


def _listen(periods: int, p: MotionParams = P, bound: float = math.inf,
            at: tuple[float, float] = (2.5, 0.5)) -> tuple[Coverage, np.ndarray, np.ndarray]:
    """A robot standing at ``at`` through ``periods`` sampling steps, its reading (a gas
    reading: it took one) with no detection; at the last, one with the range ``bound``."""
    cov = Coverage.of(GRID, 1.0)
    state = initial_explore(cov, 1, 1)
    grids = [planning_grid(FREE, (0.0, 0.0), 1.0, 0.0)]
    here = np.array([at])
    for k in range(periods):
        own = np.array([bound if k == periods - 1 else math.inf])
        _, state = explore_step(state, grids, cov, here, np.array([0]),
                                np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.int64),
                                np.zeros((0, 2)), here, np.array([False]), p, here, own,
                                np.zeros(0), Climb(4 * k, np.array([0.0]), np.zeros(0)))
    return cov, state.exposure[0], state.covered[0]


def test_silence_covers_what_is_in_sight_within_the_range_and_nothing_round_the_corner() -> None:
    cov, exposure, covered = _listen(3)
    x, y = cov.centres[:, 0], cov.centres[:, 1]
    along = y == 0.5
    # From x = 2.5 along the bottom corridor: the centres within 12 m (x <= 14.5) are in
    # sight; 15.5 and on are beyond the range.
    assert exposure[along & (x <= 14.5)].tolist() == [3.0] * 15
    assert not exposure[along & (x >= 15.5)].any()
    assert covered[along & (x <= 14.5)].all() and not covered[along & (x >= 15.5)].any()
    # From x = 14.5 the vertical corridor (x = 19.5, y >= 1.5) is within the range (its
    # nine centres 5.1-10.3 m away) but round the corner: never in sight.
    cov, exposure, _ = _listen(3, at=(14.5, 0.5))
    up = cov.centres[:, 1] >= 1.5
    assert (np.hypot(cov.centres[up, 0] - 14.5, cov.centres[up, 1] - 0.5) <= 12.0).sum() == 9
    assert not exposure[up].any()
    assert exposure[~up & (np.abs(cov.centres[:, 0] - 14.5) <= 12.0)].all()  # x 2.5 ... 19.5


def test_without_walls_the_silence_covers_the_disc_through_the_rock() -> None:
    from dataclasses import replace

    cov, exposure, _ = _listen(1, replace(P, sight_walls=False), at=(18.5, 0.5))
    x, y = cov.centres[:, 0], cov.centres[:, 1]
    up = x == 19.5
    # Straight-line distance from (18.5, 0.5): the vertical corridor's centres up to y = 9.5
    # are within hypot(1, 9) = 9.06 m, all in the disc.
    assert exposure[up].tolist() == [1.0] * 10
    assert (np.hypot(x - 18.5, y - 0.5)[exposure > 0] <= 12.0).all()


def test_one_view_a_period_whatever_the_number_of_robots_that_saw_it() -> None:
    cov = Coverage.of(GRID, 1.0)
    state = initial_explore(cov, 1, 2)
    grids = [planning_grid(FREE, (0.0, 0.0), 1.0, 0.0)]
    here = np.array([[2.5, 0.5]])
    # Robot 0 reads at step 0; at step 1 it hears robot 1's beacon of step 0 from x = 4.5.
    for step, heard in ((0, np.zeros((0, 2))), (1, np.array([[4.5, 0.5]]))):
        m = len(heard)
        _, state = explore_step(state, grids, cov, here, np.array([0]),
                                np.zeros(m, dtype=np.intp), np.ones(m, dtype=np.int64), heard,
                                here, np.array([False]), P, here,
                                np.array([math.inf]), np.full(m, math.inf),
                                Climb(step, np.array([0.0 if step == 0 else math.nan]),
                                      np.zeros(m)))
    x = cov.centres[:, 0]
    along = cov.centres[:, 1] == 0.5
    # The two views are of one sampling period: a cell both saw counts once; robot 1 (at
    # 4.5) sees as far as 16.5, one cell beyond robot 0's range.
    assert state.exposure[0][along & (x <= 16.5)].tolist() == [1.0] * 17
    assert state.seen_step[0][along & (x <= 16.5)].tolist() == [0] * 17


def test_a_detection_restarts_the_evidence_within_its_bound_and_uncovers_it() -> None:
    cov, exposure, covered = _listen(4, bound=3.0)
    x = cov.centres[:, 0]
    along = cov.centres[:, 1] == 0.5
    # Three silent periods covered x <= 14.5; the fourth heard the miner within 3 m of x = 2.5
    # (slack 1.5: 4.5 m): the cells within it start again from nothing and are uncovered,
    # those beyond keep their 3 nats (the detection's own period gives no silence).
    near = along & (np.abs(x - 2.5) <= 4.5)
    assert not exposure[near].any() and not covered[near].any()
    far = along & (x > 7.0) & (x <= 14.5)
    assert exposure[far].tolist() == [3.0] * int(far.sum()) and covered[far].all()


def test_a_detection_restarts_only_the_distances_its_level_allows() -> None:
    from dataclasses import replace

    # A detection with a 10 m bound, sight_near 0.8, slack 1.5: the miner is between 6.5 m
    # and 11.5 m from x = 2.5. The cells in sight at those distances (x 9.5 ... 13.5) start
    # again; nearer and farther ones keep their 3 nats (the detection's own period adds none).
    cov, exposure, covered = _listen(4, replace(P, sight_near=0.8), bound=10.0)
    x = cov.centres[:, 0]
    along = cov.centres[:, 1] == 0.5
    ring = along & (np.abs(x - 2.5) >= 6.5) & (np.abs(x - 2.5) <= 11.5)
    assert x[ring].tolist() == [9.5, 10.5, 11.5, 12.5, 13.5]
    assert not exposure[ring].any() and not covered[ring].any()
    kept = along & (x <= 14.5) & ~ring
    assert exposure[kept].tolist() == [3.0] * 10 and covered[kept].all()


# Weighing detections by the tag's law: sight_spread 1 / ln 2 makes the deviate z the base-2
# log of d / level_at; sight_near 0.25 puts level_at at half the bound.
W = MotionParams(explore_cell=1.0, cover_radius=0.5, goal_distance=1.0, sight_range=12.0,
                 sight_evidence=1.0, sight_needed=3.0, sight_near=0.25,
                 sight_spread=1.0 / math.log(2.0))


def test_a_detection_is_weighed_by_the_distances_its_level_allows() -> None:
    # Three silent periods give every cell in sight (x <= 14.5) 3 nats. Then a detection with
    # an 8 m bound (slack 1.5: 9.5 m, within the 12 m range): the level says 4 m. A cell d
    # away gains (log2(d / 4))^2 / 2 (at most 3), and all of them lose the least they then
    # have (3 + 0, at 4 m): 0 at 4 m (x = 6.5), 0.5 at 2 m and 8 m, 2 at 1 m, the robot's own
    # cell (0.5 m at least: z = -3) keeps its 3. Those under 3 are uncovered; beyond 9.5 m
    # the cells keep their silence.
    cov, exposure, covered = _listen(4, W, bound=8.0)
    x = cov.centres[:, 0]
    along = cov.centres[:, 1] == 0.5

    def at(xs: float) -> int:
        return int(np.flatnonzero(along & (x == xs))[0])

    for xs, want in ((6.5, 0.0), (4.5, 0.5), (0.5, 0.5), (10.5, 0.5), (3.5, 2.0), (1.5, 2.0),
                     (2.5, 3.0), (12.5, 3.0), (14.5, 3.0)):
        assert exposure[at(xs)] == pytest.approx(want, abs=1e-12), xs
    assert not covered[at(6.5)] and not covered[at(10.5)] and not covered[at(3.5)]
    assert covered[at(2.5)] and covered[at(12.5)]
    # 9 m (x = 11.5): (log2(2.25))^2 / 2.
    assert exposure[at(11.5)] == pytest.approx(0.5 * math.log2(2.25) ** 2)


def test_a_detection_from_beyond_the_range_keeps_the_silence_and_adds_to_it() -> None:
    # A 40 m bound: the level says 20 m, beyond the 12 m range, where the cells have no
    # evidence yet; the likeliest place is out there, so nothing is taken off: the cells in
    # sight keep their 3 nats plus what the level says against them (10 m: 0.5; 5 m: 2).
    cov, exposure, covered = _listen(4, W, bound=40.0)
    x = cov.centres[:, 0]
    along = cov.centres[:, 1] == 0.5
    assert exposure[along & (x == 12.5)].tolist() == pytest.approx([3.5])
    assert exposure[along & (x == 7.5)].tolist() == pytest.approx([5.0])
    assert covered[along & (x <= 14.5)].all()


def test_a_cell_a_robot_went_to_is_no_candidate() -> None:
    # One silent period (1 nat in sight, nothing covered yet), then the detection (8 m bound,
    # level at 4 m). x 5.5-7.5 were covered by a robot that went there (1 nat: not by
    # silence): they are not where the miner can be, so the likeliest cell is at 6 m (x = 8.5,
    # 1 + (log2 1.5)^2 / 2), not at 4 m; that is taken off every cell but those three.
    cov = Coverage.of(GRID, 1.0)
    state = initial_explore(cov, 1, 1)
    grids = [planning_grid(FREE, (0.0, 0.0), 1.0, 0.0)]
    x = cov.centres[:, 0]
    along = cov.centres[:, 1] == 0.5
    passed = along & (x >= 5.5) & (x <= 7.5)
    state.covered[0][passed] = True
    here = np.array([[2.5, 0.5]])
    for k in range(2):
        own = np.array([8.0 if k == 1 else math.inf])
        _, state = explore_step(state, grids, cov, here, np.array([0]),
                                np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.int64),
                                np.zeros((0, 2)), here, np.array([False]), W, here, own,
                                np.zeros(0), Climb(4 * k, np.array([0.0]), np.zeros(0)))
    exposure, covered = state.exposure[0], state.covered[0]
    assert covered[passed].all() and exposure[passed].tolist() == [1.0, 1.0, 1.0]
    least = 1.0 + 0.5 * math.log2(1.5) ** 2
    assert exposure[along & (x == 8.5)].tolist() == pytest.approx([0.0], abs=1e-12)
    assert exposure[along & (x == 4.5)].tolist() == pytest.approx([1.5 - least])
    assert exposure[along & (x == 9.5)].tolist() == pytest.approx(
        [1.0 + 0.5 * math.log2(7 / 4) ** 2 - least])


def test_weighing_needs_a_level_to_weigh_by() -> None:
    from swarm_pso_apf.errors import MotionError

    for near in (0.0, 1.0):
        with pytest.raises(MotionError, match='sight_spread'):
            MotionParams(sight_spread=1.0, sight_near=near)
    with pytest.raises(MotionError, match='sight_spread'):
        MotionParams(sight_spread=-1.0)
