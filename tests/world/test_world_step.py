"""The world owns the whole step: the radio (a beacon is heard once, one step later, by those in
range), the faults (when a killed robot stops), and the outcome."""

from __future__ import annotations

import numpy as np
import pytest
from swarm_sim.errors import SimError
from swarm_sim.scenario.scenario import load_scenario
from swarm_sim.sim.world import World
from swarm_sim.world.outcome import Faults


def _world(faults: Faults | None = None) -> World:
    # open_field: three robots 4-7 m apart at most, comm range 30 m: everyone hears everyone.
    return World(load_scenario('open_field'), 1, faults or Faults())


def test_a_beacon_is_heard_once_at_the_next_step_by_everyone_but_its_sender() -> None:
    w = _world()
    first = w.observe()
    assert first.heard.shape == (0, 2) and first.inbox is None
    w.transmit(np.array([2, 0]), ['from 2', 'from 0'])
    w.advance(np.zeros(3), np.zeros(3))
    obs = w.observe()
    assert obs.inbox == ['from 2', 'from 0']
    assert obs.sender.tolist() == [2, 0]
    # (receiver, beacon) sorted by receiver then beacon; nobody hears its own.
    assert obs.heard.tolist() == [[0, 0], [1, 0], [1, 1], [2, 1]]
    w.advance(np.zeros(3), np.zeros(3))  # nothing transmitted at this step
    assert w.observe().heard.shape == (0, 2)  # delivered once only
    r = w.result()
    assert (r.beacons_sent, r.beacons_delivered, r.first_detection_step) == (2, 4, 0)


def test_a_robot_killed_at_step_k_takes_part_up_to_k_minus_1_only() -> None:
    w = _world(Faults(kill=(1,), kill_at_step=3))
    start = w.truth.copy()
    for _ in range(3):
        assert w.alive[1]
        w.observe()
        w.advance(np.full(3, 0.5), np.zeros(3))
    assert w.step == 3 and not w.alive[1]
    moved = w.truth[1].copy()
    assert not np.array_equal(moved, start[1])  # it drove while alive
    w.transmit(np.array([0, 1]), ['from 0', 'from 1'])  # a dead robot's beacon reaches nobody
    w.advance(np.full(3, 0.5), np.zeros(3))
    assert np.array_equal(w.truth[1], moved)  # and it does not move any more
    heard = w.observe().heard
    assert heard.tolist() == [[2, 0]]  # robot 1 hears nothing either
    assert w.result().robots_lost == (1,) and w.result().beacons_sent == 1


def test_killed_at_step_0_never_takes_part() -> None:
    w = _world(Faults(kill=(0, 2), kill_at_step=0))
    assert w.alive.tolist() == [False, True, False]
    assert not w.done  # robot 1 goes on


def test_faults_are_checked_where_they_are_built() -> None:
    with pytest.raises(SimError, match=r'beacon_loss must be in \[0, 1\], got 2.5'):
        Faults(beacon_loss=2.5)
    with pytest.raises(SimError, match='kill_at_step must be >= 0'):
        Faults(kill=(1,), kill_at_step=-1)
    with pytest.raises(SimError, match=r'kill: no robot 7 in a swarm of 3 \(ids 0..2\)'):
        _world(Faults(kill=(7,)))
