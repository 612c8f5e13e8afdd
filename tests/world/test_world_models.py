"""World models of swarm_sim against hand computations (sections 2 and 3.1, Tables 1-3)."""

from __future__ import annotations

import csv
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from swarm_pso_apf.geometry import SENSOR_ANGLES
from swarm_pso_apf.keyed_random import Stream, normal, uniform
from swarm_sim.errors import SimError
from swarm_sim.scenario.scenario import load_scenario
from swarm_sim.world.areas import sub_area
from swarm_sim.world.maps import FIG10_GRID, OccupancyMap, grid_from_rows, load_map_yaml
from swarm_sim.world.rays import cast_rays, cast_rays_loop
from swarm_sim.world.robots import (
    body_speeds,
    clip_commands,
    disc_hits_wall,
    integrate_unicycle,
    move_robots,
    odometry_update,
    wheel_speeds,
)
from swarm_sim.world.signals import (
    SignalParams,
    emissions,
    gas_expected,
    rf_expected,
    sample_signals,
    sound_expected,
)

# --- maps -----------------------------------------------------------------------------------


def test_map_loader_reads_map_server_yaml_with_origin_and_negate(tmp_path: Path) -> None:
    # 3 rows x 4 cols image, top row first. With negate: 1, p = value / 255.
    pixels = np.array([[0, 255, 128, 200],
                       [10, 170, 250, 60],
                       [255, 0, 100, 166]], dtype=np.uint8)
    Image.fromarray(pixels, mode='L').save(tmp_path / 'm.pgm')
    (tmp_path / 'm.yaml').write_text(
        'image: m.pgm\nresolution: 0.5\norigin: [-2.0, 3.0, 0.0]\nnegate: 1\n'
        'occupied_thresh: 0.65\nfree_thresh: 0.2\n')
    m = load_map_yaml(tmp_path / 'm.yaml')
    # Hand: p = v/255; > 0.65 (v > 165.75) occupied 100; < 0.2 (v < 51) free 0; else -1.
    # Rows flip: map row 0 is the image's bottom row.
    expected_top_first = [[0, 100, -1, 100],
                          [0, 100, 100, -1],
                          [100, 0, -1, 100]]
    assert m.values.tolist() == expected_top_first[::-1]
    assert m.origin == (-2.0, 3.0) and m.resolution == 0.5
    # Cell (row 0, col 0) spans x in [-2, -1.5), y in [3, 3.5): image bottom-left pixel (255).
    assert m.is_blocked(np.array([[-1.75, 3.25]]))[0]
    assert not m.is_blocked(np.array([[-1.25, 3.25]]))[0]  # image (2, 1): 0 -> free
    assert m.is_blocked(np.array([[-2.5, 3.25]]))[0]  # outside the map


def test_map_loader_without_negate_and_trinary(tmp_path: Path) -> None:
    pixels = np.array([[0, 254, 205]], dtype=np.uint8)
    Image.fromarray(pixels, mode='L').save(tmp_path / 'm.png')
    (tmp_path / 'm.yaml').write_text(
        'image: m.png\nresolution: 1\norigin: [0, 0, 0]\nnegate: 0\n'
        'occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n')
    # p = (255 - v) / 255: 1.0 -> 100; 0.0039 -> 0; 0.196 -> -1 (not < free_thresh 0.196).
    assert load_map_yaml(tmp_path / 'm.yaml').values.tolist() == [[100, 0, -1]]


def test_map_loader_names_the_bad_field(tmp_path: Path) -> None:
    (tmp_path / 'm.yaml').write_text(
        'image: nothere.pgm\nresolution: 1\norigin: [0, 0, 0]\nnegate: 0\n'
        'occupied_thresh: 0.65\nfree_thresh: 0.2\n')
    with pytest.raises(SimError, match="field 'image'"):
        load_map_yaml(tmp_path / 'm.yaml')
    (tmp_path / 'not.pgm').write_text('hello')
    (tmp_path / 'm.yaml').write_text(
        'image: not.pgm\nresolution: 1\norigin: [0, 0, 0]\nnegate: 0\n'
        'occupied_thresh: 0.65\nfree_thresh: 0.2\n')
    with pytest.raises(SimError, match='not a readable image'):
        load_map_yaml(tmp_path / 'm.yaml')


def test_fig10_grid_first_row_is_the_top() -> None:
    m = grid_from_rows(FIG10_GRID, resolution=3.0)
    assert m.shape == (10, 10)
    # Picture row 0 = '0001000000': the cell in column 3 at the top is rock.
    assert m.is_blocked(np.array([[3.5 * 3.0, 9.5 * 3.0]]))[0]
    assert not m.is_blocked(np.array([[2.5 * 3.0, 9.5 * 3.0]]))[0]
    # Picture row 8 = '1111001000' (second from the bottom): x in [0, 12) is rock at y in [3, 6).
    assert m.is_blocked(np.array([[1.0, 4.5], [11.0, 4.5]])).all()
    assert not m.is_blocked(np.array([[13.0, 4.5]]))[0]
    assert m.values[-1].tolist() == [0, 0, 0, 100, 0, 0, 0, 0, 0, 0]


# --- robots ---------------------------------------------------------------------------------


def test_unicycle_straight_and_quarter_circle() -> None:
    poses = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    out = integrate_unicycle(poses, np.array([1.0, 1.0]), np.array([0.0, math.pi / 2]), 1.0)
    assert np.allclose(out[0], [1.0, 0.0, 0.0])
    r = 1.0 / (math.pi / 2)  # turning radius v / omega
    assert np.allclose(out[1], [r, r, math.pi / 2])


def test_wheel_speed_mapping_is_one_to_one() -> None:
    wr, wl = wheel_speeds(np.array([1.0]), np.array([2.0]), wheel_radius=0.05, axle_length=0.4)
    assert np.allclose(wr, 28.0) and np.allclose(wl, 12.0)  # (1 +- 2 * 0.2) / 0.05
    v, w = body_speeds(wr, wl, 0.05, 0.4)
    assert np.allclose(v, 1.0) and np.allclose(w, 2.0)


def test_commands_are_clipped_as_eq2() -> None:
    v, w = clip_commands(np.array([-1.0, 0.5, 3.0, np.nan]), np.array([-9.0, 0.1, 9.0, np.inf]),
                         v_max=1.0, omega_max=2.0)
    assert v.tolist() == [0.0, 0.5, 1.0, 0.0]
    assert w.tolist() == [-2.0, 0.1, 2.0, 0.0]


def test_odometry_eq5_by_hand_and_drift_with_noise() -> None:
    est = np.zeros((1, 3))
    out = odometry_update(est, np.array([1.0]), np.array([0.2]), 0.4, np.zeros((1, 2)), 0.0)
    assert np.allclose(out[0], [math.cos(0.1), math.sin(0.1), 0.2])
    # With noise: right wheel +10 %, left -10 % on a straight 1 m: ds = 1, dth = 0.2 / 0.4.
    out = odometry_update(est, np.array([1.0]), np.array([0.0]), 0.4,
                          np.array([[1.0, -1.0]]), 0.1)
    assert np.allclose(out[0], [math.cos(0.25), math.sin(0.25), 0.5])


def test_odometry_error_grows_with_distance() -> None:
    n = 200
    truth = np.zeros((n, 3))
    est = np.zeros((n, 3))
    errors = []
    for k in range(400):
        noise = normal(5, np.arange(n), k, Stream.ODOMETRY, 2)
        est = odometry_update(est, np.full(n, 0.1), np.zeros(n), 0.4, noise, 0.02)
        truth[:, 0] += 0.1
        if k in (39, 399):
            errors.append(float(np.mean(np.hypot(*(est[:, :2] - truth[:, :2]).T))))
    assert errors[0] > 0 and errors[1] > 3 * errors[0]


def _box(rows: int = 10, cols: int = 10, res: float = 1.0) -> OccupancyMap:
    return OccupancyMap(np.zeros((rows, cols), dtype=np.int8), res)


def test_robot_driven_into_a_wall_stops_at_contact_and_never_overlaps() -> None:
    values = np.zeros((10, 10), dtype=np.int8)
    values[:, 7] = 100  # a wall filling x in [7, 8)
    grid = OccupancyMap(values, 1.0)
    poses = np.array([[5.0, 5.5, 0.0]])
    radii = np.array([0.3])
    contacts = 0
    for _ in range(60):
        res = move_robots(grid, poses, radii, np.array([1.0]), np.array([0.0]), 0.1, 0.01)
        poses = res.poses
        contacts += int(res.wall_contact[0])
        assert not disc_hits_wall(grid, poses[:, :2], radii)[0]
    gap = 7.0 - (poses[0, 0] + 0.3)
    assert 0.0 <= gap <= 0.01
    assert contacts > 0


def test_two_robots_head_on_stop_without_overlap() -> None:
    grid = _box(10, 20)
    poses = np.array([[5.0, 5.0, 0.0], [8.0, 5.0, math.pi]])
    radii = np.array([0.3, 0.5])
    touched = False
    for _ in range(40):
        res = move_robots(grid, poses, radii, np.array([1.0, 1.0]), np.zeros(2), 0.1, 0.01)
        poses = res.poses
        touched |= bool(res.robot_contact.any())
        assert math.dist(poses[0, :2], poses[1, :2]) >= 0.8 - 1e-9
    assert touched
    assert math.dist(poses[0, :2], poses[1, :2]) <= 0.8 + 0.03


# --- rays -----------------------------------------------------------------------------------


def test_sensor_angles_are_table1() -> None:
    assert SENSOR_ANGLES[0] == pytest.approx(-7 * math.pi / 8)
    assert SENSOR_ANGLES[7] == pytest.approx(0.0)
    assert SENSOR_ANGLES[15] == pytest.approx(math.pi)
    assert np.allclose(np.diff(SENSOR_ANGLES), math.pi / 8)


def test_rays_beside_a_known_wall_give_known_ranges() -> None:
    values = np.zeros((10, 10), dtype=np.int8)
    values[:, 7] = 100  # wall face at x = 7
    grid = OccupancyMap(values, 1.0)
    pose = np.array([[5.0, 5.5, 0.0]])
    r = cast_rays(grid, pose, np.array([0.3]), max_range=3.0)[0]
    assert r[7] == pytest.approx(2.0)  # straight ahead
    assert r[8] == pytest.approx(2.0 / math.cos(math.pi / 8))  # +pi/8
    assert r[5] == pytest.approx(2.0 / math.cos(math.pi / 4))  # -pi/4
    assert math.isinf(r[10])  # +3pi/8: 5.23 m to the wall, beyond S_R
    assert math.isinf(r[15])  # behind: 5 m to the map's edge
    r6 = cast_rays(grid, pose, np.array([0.3]), max_range=6.0)[0]
    assert r6[15] == pytest.approx(5.0)  # the map's edge is a wall
    assert r6[11] == pytest.approx(4.5)  # +pi/2: to the top edge at y = 10


def test_rays_return_other_robots_discs() -> None:
    grid = _box(10, 10)
    poses = np.array([[2.0, 5.5, 0.0], [3.5, 5.5, 0.0]])
    r = cast_rays(grid, poses, np.array([0.3, 0.5]), max_range=2.0)
    assert r[0, 7] == pytest.approx(1.5 - 0.5)  # robot 0 sees robot 1's disc ahead
    assert r[1, 15] == pytest.approx(1.5 - 0.3)  # robot 1 sees robot 0 behind


def test_compiled_rays_equal_the_per_ray_loop() -> None:
    grid = grid_from_rows(FIG10_GRID, 3.0)
    rng = np.random.default_rng(0)
    n = 25
    poses = np.column_stack([rng.uniform(0, 30, n), rng.uniform(0, 30, n),
                             rng.uniform(-math.pi, math.pi, n)])
    radii = rng.uniform(0.2, 0.6, n)
    fast = cast_rays(grid, poses, radii, 4.0)  # nearby discs only (spatial index)
    slow = cast_rays_loop(grid, poses, radii, 4.0)  # every pair, interpreted
    assert np.array_equal(fast, slow)  # the same arithmetic, bit for bit
    assert np.isfinite(fast).sum() > 50  # the comparison covered real returns
    every = np.argwhere(~np.eye(n, dtype=bool))
    assert np.array_equal(cast_rays(grid, poses, radii, 4.0, others=every), fast)


# --- signals --------------------------------------------------------------------------------


def test_gas_plume_eq12_by_hand() -> None:
    p = SignalParams()
    g = p.gas
    x, y = 100.0, 10.0
    w, h = g.width0 + g.width_rate * x, g.height0 + g.height_rate * x
    sy, sz = w / math.sqrt(2 * math.pi), h / math.sqrt(2 * math.pi)
    hand = g.release_rate / (2 * math.pi * sy * sz) * math.exp(-(y**2) / (2 * sy**2))
    assert gas_expected(np.array([[x, y]]), p)[0] == pytest.approx(hand)
    # Wind along +y: the same point rotated by 90 degrees sees the same concentration.
    p90 = SignalParams(wind_direction=math.pi / 2)
    assert gas_expected(np.array([[-y, x]]), p90)[0] == pytest.approx(hand)
    # Upwind and crosswind at x = 0: nothing.
    assert gas_expected(np.array([[-5.0, 0.0], [0.0, 20.0]]), p).tolist() == [0.0, 0.0]
    # Threshold 0.0016 kg/m^3 at 200 m downwind on the centre line (section 3.1.4).
    assert gas_expected(np.array([[200.0, 0.0]]), p)[0] == pytest.approx(0.0016, rel=1e-4)


def test_rf_path_loss_eq11_by_hand() -> None:
    p = SignalParams()
    # P(d) = P(d0) - 10 alpha lg(d / d0): -90 dBm at 45 m (section 3.1.4), 20 dB more at 4.5 m.
    rssi = rf_expected(np.array([[45.0, 0.0], [0.0, 4.5]]), p)
    assert rssi[0] == pytest.approx(-90.0, abs=1e-3)
    assert rssi[1] == pytest.approx(-70.0, abs=1e-3)
    assert p.rf.detection_range == pytest.approx(45.0, rel=1e-4)


def test_sound_energy_eq10_by_hand() -> None:
    p = SignalParams()
    e = sound_expected(np.array([[30.0, 0.0], [0.0, 15.0]]), p)
    assert e[0] == pytest.approx(p.call.threshold)  # g s / 30^2: the 30 m range of 3.2
    assert e[1] == pytest.approx(4 * p.call.threshold)  # alpha = 2: half the distance, 4x
    assert p.call.detection_range == pytest.approx(30.0)


def test_emissions_are_poisson_per_sampling_period() -> None:
    p = SignalParams()
    rf, call = emissions(3, np.arange(1_000_000), p)  # ~2200 calls: 4 sigma < 9 %
    assert rf.mean() == pytest.approx(1 - math.exp(-0.4 / 7.5), rel=0.02)
    assert call.mean() == pytest.approx(1 - math.exp(-0.4 * 0.00548), rel=0.1)


def test_a_reading_carries_a_burst_only_when_the_source_emitted() -> None:
    p = SignalParams()
    periods = np.arange(5000)
    pts = np.tile([[10.0, 0.0]], (len(periods), 1))
    s = sample_signals(pts, np.zeros(len(periods), dtype=np.int64), periods, 9, p)
    rf_on, call_on = emissions(9, periods, p)
    assert np.array_equal(np.isfinite(s.rf_rssi), rf_on)
    assert np.all(s.sound[call_on] > p.call.threshold)
    assert np.all(s.sound[~call_on] < p.call.threshold)
    assert np.all(s.gas > 0)  # gas is continuous


def test_keyed_randomness_is_the_same_for_one_robot_or_all() -> None:
    all_robots = uniform(11, np.arange(8), 42, Stream.PSO, 2)
    one = uniform(11, 5, 42, Stream.PSO, 2)
    assert np.array_equal(all_robots[5], one[0])
    assert not np.array_equal(uniform(11, 5, 43, Stream.PSO, 2), one)
    u = uniform(1, np.arange(100_000), 0, Stream.RAY_NOISE)[:, 0]
    assert u.min() > 0 and u.max() < 1 and abs(u.mean() - 0.5) < 0.01


def test_walls_crossed_counts_each_wall_on_the_segment_exactly() -> None:
    from swarm_sim.world.signals import walls_crossed

    # 10 x 6 cells of 1 m; walls: column 3 (x 3..4) full height, column 6 (x 6..7) rows 0-2.
    values = np.zeros((6, 10), dtype=np.int8)
    values[:, 3] = 100
    values[0:3, 6] = 100
    grid = OccupancyMap(values, 1.0)
    pts = np.array([[0.5, 1.5],   # -> (9.5, 1.5): through both walls
                    [0.5, 4.5],   # -> (9.5, 4.5): column 6 stops at row 2: one wall
                    [3.5, 1.5],   # starts inside column 3: that wall, then column 6
                    [4.5, 0.5],   # between the walls, to (5.5, 5.5): none
                    [9.5, 1.5]])  # zero length, in a free cell: none
    ends = np.array([[9.5, 1.5], [9.5, 4.5], [9.5, 1.5], [5.5, 5.5], [9.5, 1.5]])
    assert walls_crossed(grid, pts, ends).tolist() == [2.0, 1.0, 2.0, 0.0, 0.0]
    # A diagonal through (6, 3), the corner of the wall cell x 6..7, y 2..3, touches that cell
    # at a point only: no wall.
    assert walls_crossed(grid, np.array([[5.0, 2.0]]), (7.0, 4.0)).tolist() == [0.0]
    # Leaving the map counts as a wall (outside is blocked), and one target for all works.
    assert walls_crossed(grid, np.array([[0.5, 1.5], [4.5, 1.5]]), (12.0, 1.5)).tolist() == \
        [3.0, 2.0]
    # Each point's count is its own, whatever else is in the call.
    for i in range(len(pts)):
        assert walls_crossed(grid, pts[i:i + 1], ends[i:i + 1])[0] == \
            walls_crossed(grid, pts, ends)[i]


def test_occlusion_stops_beacons_through_walls_only() -> None:
    from swarm_sim.sim.world import World
    from swarm_sim.world.outcome import Faults
    from swarm_sim.world.signals import walls_crossed

    s = load_scenario('fig10_mine').with_overrides(robots=3)
    grid = s.grid
    # Free cells 5-14 m apart (comm range 15 m): one pair with a wall between, one without.
    free = grid.cell_centres()[~grid.occupied]
    a = free[len(free) // 2]
    d = np.hypot(*(free - a).T)
    near = free[(d > 5.0) & (d < 14.0)]
    walls = walls_crossed(grid, np.broadcast_to(a, near.shape), near)
    blocked, clear = near[walls > 0][0], near[walls == 0][0]
    for occlusion in (False, True):
        world = World(s, 1, Faults(occlusion=occlusion))
        world.truth[:, :2] = [a, blocked, clear]
        # Robots 1 and 2 each send a beacon (beacons 0 and 1) from where they are.
        world.transmit(np.array([1, 2]))
        pairs = world.observe().heard
        heard_by_0 = {int(b) for r, b in pairs if r == 0}
        assert heard_by_0 == ({1} if occlusion else {0, 1})


def test_the_mixing_hash_is_splitmix64() -> None:
    from swarm_pso_apf.keyed_random import _GOLDEN, _mix

    # The published SplitMix64 outputs (Vigna's splitmix64.c) for seeds 0 and 1234567: the
    # state advances by the golden gamma, the output is the finaliser of the state.
    state = np.array([0, 1234567], dtype=np.uint64)
    expected = [(0xE220A8397B1DCDAF, 6457827717110365317),
                (0x6E789E6AA1B965F4, 3203168211198807973),
                (0x06C45D188009454F, 9817491932198370423)]
    for want in expected:
        state = state + _GOLDEN
        assert [int(_mix(v)) for v in state] == list(want)


# --- sub-areas and Table 2 ------------------------------------------------------------------


def test_measuring_points_of_5_2_fall_one_per_area() -> None:
    s = load_scenario('open_field')
    pts = np.array([(100, 40), (150, 0), (40, 0), (20, 0), (0, 35), (0, 20)], dtype=float)
    assert sub_area(pts, s.signals).tolist() == [1, 2, 3, 4, 5, 6]


def test_table2_command_reproduces_the_paper_codes(tmp_path: Path) -> None:
    out = subprocess.run(['swarm', 'paper', 'table2', '--out', str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    with (tmp_path / 'table2.csv').open() as f:
        got = {int(r['area']): r['received_codes'] for r in csv.DictReader(f)}
    # The paper's Table 2, with Area 3's "Received" misprint (101) corrected to 110.
    assert got == {1: '000', 2: '100', 3: '100 110', 4: '100 101 110 111', 5: '000 010',
                   6: '000 001 010 011'}
    assert (tmp_path / 'table2.md').read_text().count('| yes |') == 6


def test_shipped_scenarios_load() -> None:
    for name in ('fig10_mine', 'open_field', 'mine_roadway'):
        s = load_scenario(name)
        assert not disc_hits_wall(s.grid, s.start_poses[:, :2], s.radii).any()
        assert not s.grid.is_blocked(np.array([s.target.position]))[0]


def test_scenario_error_names_file_and_field(tmp_path: Path) -> None:
    bad = tmp_path / 'bad.yaml'
    bad.write_text('map: {grid: fig10, resolution: 3}\nrobots: {count: 0, start_region: '
                   '[1, 1, 2, 2]}\n')
    with pytest.raises(SimError, match=r'bad\.yaml: robots\.count must be at least 1'):
        load_scenario(bad)
    bad.write_text('map: {grid: fig10, resolution: 3}\nrobots: {v_max: fast, start_region: '
                   '[1, 1, 2, 2]}\n')
    with pytest.raises(SimError, match=r'bad\.yaml: robots\.v_max: must be a number'):
        load_scenario(bad)
