"""robust-fusion's exploration and localisation for every robot of the batch engine, on the
scenario's map as the controller nodes have it (from /map): what :mod:`swarm_sim.batch.engine`
calls, part by part or in its compiled step.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from swarm_pso_apf.explore import (
    EXPLORE_FIELDS,
    N_SETTINGS,
    Coverage,
    ExploreMap,
    explore_settings,
    initial_explore,
    shared_map,
)
from swarm_pso_apf.localise import WallField
from swarm_pso_apf.planner import FreeGrid

from swarm_sim.scenario.scenario import Scenario

__all__ = ['NOT_EXPLORING', 'Explorer', 'localiser_only']


class Explorer:
    """The robust-fusion strategy's exploration (:mod:`swarm_pso_apf.explore`) for all robots,
    on the scenario's map as the controller nodes have it (from /map)."""

    def __init__(self, s: Scenario, odometry: NDArray[np.float64],
                 radius: NDArray[np.float64]) -> None:
        free = ~s.grid.occupied
        self.grids, self.coverage, self.map = shared_map(free, s.grid.origin, s.grid.resolution,
                                                         radius, s.motion.explore_cell)
        self.state = initial_explore(self.coverage, len(radius), s.robots.count,
                                     self.grids[0].free.size)
        self.motion = s.motion
        self.walls = WallField.shared(free, s.grid.origin, s.grid.resolution) \
            if s.motion.localise else None
        self.pose, self.odometry = odometry.copy(), odometry.copy()

    def kernel_args(self) -> tuple[object, ...]:
        """The exploration's map, state (its own arrays, updated in place by the kernel) and
        parameters, and the localiser's, as :func:`lockstep_kernel` takes them."""
        walls = self.walls or _NO_WALLS
        return (*self.map.kernel_args(), *(getattr(self.state, name) for name in EXPLORE_FIELDS),
                explore_settings(self.motion), self.pose, self.odometry, walls.sdf, walls.frame,
                self.walls is not None)

    @property
    def generations(self) -> NDArray[np.int64]:
        """(N,) goals chosen so far: the strategy's iterations."""
        return self.state.goals_chosen


_NO_WALLS = WallField(np.zeros((2, 2)), (0.0, 0.0), 1.0)

def _stand_in() -> tuple[object, ...]:
    """:meth:`Explorer.kernel_args` of nobody, of the same types (one compilation of
    :func:`lockstep_kernel` serves both)."""
    grid = FreeGrid(np.ones((1, 1), dtype=bool), (0.0, 0.0), 1.0)
    coverage = Coverage.of(grid, 1.0)
    m, state = ExploreMap.of([grid], coverage), initial_explore(coverage, 0, 0, 1)
    return (*m.kernel_args(), *(getattr(state, name) for name in EXPLORE_FIELDS),
            np.zeros(N_SETTINGS), np.zeros((0, 3)), np.zeros((0, 3)), _NO_WALLS.sdf,
            _NO_WALLS.frame, False)

NOT_EXPLORING = _stand_in()


def localiser_only(s: Scenario, odometry: NDArray[np.float64]) -> tuple[object, ...]:
    """:meth:`Explorer.kernel_args` of no exploration but the localiser's (a plug-in strategy
    that localises): the robots' poses corrected against the scenario's map from
    ``odometry`` (N, 3) on."""
    walls = WallField.shared(~s.grid.occupied, s.grid.origin, s.grid.resolution)
    return (*NOT_EXPLORING[:-5], odometry.copy(), odometry.copy(), walls.sdf, walls.frame, True)
