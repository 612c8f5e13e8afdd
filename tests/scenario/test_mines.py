"""swarm mine: generated layouts that the scenario loader accepts, the same bytes for the same
seed, and one clear line for bad input."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from swarm_pso_apf.planner import FreeGrid, nearest_field
from swarm_sim.scenario.mines import MineParams, generate, write_mine
from swarm_sim.scenario.scenario import load_scenario

FAMILIES = ('room-and-pillar', 'longwall', 'drift')


@pytest.mark.parametrize('family', FAMILIES)
def test_the_same_seed_gives_the_same_bytes_and_another_seed_another_mine(
        tmp_path: Path, family: str) -> None:
    p = MineParams(200.0, 150.0)
    a = write_mine(family, 3, tmp_path / 'a', p)
    b = write_mine(family, 3, tmp_path / 'b', p)
    c = write_mine(family, 4, tmp_path / 'c', p)
    stem = family.replace('-', '_')
    for name in (f'{stem}_3.pgm', f'{stem}_3.yaml', f'{stem}_3_scenario.yaml', f'{stem}_3.png'):
        assert (tmp_path / 'a' / name).read_bytes() == (tmp_path / 'b' / name).read_bytes()
    assert (tmp_path / 'a' / f'{stem}_3.pgm').read_bytes() != \
        (tmp_path / 'c' / f'{stem}_4.pgm').read_bytes()
    assert a['free_cells'] == b['free_cells']
    assert c['scenario'].name == f'{stem}_4_scenario.yaml'


@pytest.mark.parametrize('family', FAMILIES)
def test_a_generated_mine_is_a_valid_scenario_with_the_miner_far_along_the_roadways(
        tmp_path: Path, family: str) -> None:
    p = MineParams(150.0, 100.0, miner_distance=60.0)
    made = write_mine(family, 7, tmp_path, p, robots=6)
    s = load_scenario(made['scenario'])
    assert s.robots.count == 6 and s.grid.shape == (200, 300)
    free = ~s.grid.occupied
    # Every free cell is reachable from the portal (the west edge), and the miner is at least
    # 60 m from it along the roadways, in free space.
    region = s.source['robots']['start_region']  # x0, y0, x1, y1 at the portal
    road = nearest_field(FreeGrid(free, (0.0, 0.0), 0.5),
                         np.array([[0.25, (region[1] + region[3]) / 2]]))
    assert np.isfinite(road[free]).all()
    r, c = int(s.target.position[1] / 0.5), int(s.target.position[0] / 0.5)
    assert free[r, c] and road[r, c] >= 60.0
    assert made['miner_distance_m'] == pytest.approx(float(road[r, c]))
    # Ventilated, with roadway signals; the robots start in the portal's roadway.
    assert s.signals.ventilation is not None and s.fields is not None
    assert np.all(s.start_poses[:, 0] < 10.0)


def test_roadways_pillars_and_stoppings_follow_the_parameters() -> None:
    open_ = generate('room-and-pillar', 5, MineParams(200.0, 120.0, blocked=0.0))
    stopped = generate('room-and-pillar', 5, MineParams(200.0, 120.0, blocked=0.5))
    # The same draws of widths: stopping crosscuts only takes free cells away.
    assert not (stopped.free & ~open_.free).any() and stopped.free.sum() < open_.free.sum()
    # Without stoppings the portal's roadway crosses the district: a row free from the west
    # edge to beyond three quarters of the width (the last roadway is at most a pillar and a
    # roadway from the east edge).
    w = open_.free.shape[1]
    assert open_.free[:, :int(0.75 * w)].all(axis=1).any()
    assert not open_.free[:, -2:].any()  # a metre of rock at the east edge


def _mine(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(['swarm', 'mine', *args], capture_output=True, text=True)


@pytest.mark.parametrize(('args', 'words'), [
    (('cave', '--seed', '1'), ('FAMILY', 'cave')),
    (('room-and-pillar', '--seed', 'x'), ('--seed', 'integer')),
    (('room-and-pillar', '--seed', '-3'), ('--seed', 'at least 0')),
    (('room-and-pillar', '--seed', '1', '--width', '10'), ('size', '30 m')),
    (('room-and-pillar', '--seed', '1', '--pillar', '20-5'), ('pillar',)),
    (('room-and-pillar', '--seed', '1', '--miner-distance', '5000'), ('no place', '5000')),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, args: tuple[str, ...],
                                          words: tuple[str, ...]) -> None:
    out = _mine(*args, '--out', str(tmp_path / 'out'))
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in out.stderr, out.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_the_command_writes_a_scenario_that_swarm_check_accepts(tmp_path: Path) -> None:
    out = _mine('room-and-pillar', '--seed', '2', '--width', '100', '--height', '60',
                '--out', str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert 'room_and_pillar_2_scenario.yaml' in out.stdout
    check = subprocess.run(['swarm', 'check', str(tmp_path / 'room_and_pillar_2_scenario.yaml')],
                           capture_output=True, text=True)
    assert check.returncode == 0, check.stderr
    assert 'ok: room_and_pillar_2' in check.stdout
