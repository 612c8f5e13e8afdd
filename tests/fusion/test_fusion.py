"""swarm_fusion: entropy, weights, events, fusion, election (section 3.2, Algorithm 1), Fig. 11."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from swarm_fusion.fusion import (
    Election,
    FusionParams,
    beacon_problem,
    elect_neighbourhood_best,
    entropies,
    event_code,
    fuse,
    hear,
    initial_memory,
    is_blind,
    normalise,
    poisson_entropy,
    range_bound,
    sense,
    weights,
)
from swarm_sim.paper.fig11 import fusion_table


def test_entropy_eq14_gives_table3_values() -> None:
    # Eq. 14 by hand, lambda_RF = 1/7.5 /s, dt = 0.4 s: x = 0.053333.., e^-x = 0.948064..,
    # ln x = -2.931194..: H = 0.053333 + (-0.051936)(-2.931194) = 0.205568.
    assert poisson_entropy(1 / 7.5, 0.4) == pytest.approx(0.205568, abs=2e-6)
    # x = 0.002192, e^-x - 1 = -0.0021896, ln x = -6.12295: H = 0.002192 + 0.013407 = 0.015599.
    assert poisson_entropy(0.00548, 0.4) == pytest.approx(0.015599, abs=2e-6)
    assert entropies(FusionParams())[0] == 0.0  # gas is decisive (3.2.3)


def test_weights_eq16_by_hand() -> None:
    w = weights(FusionParams())
    # a H / sum H: 0.205568 / 0.221167 = 0.929471 and 0.070529; b kappa: 0, 0.001, 0.001;
    # c / (tau sum 1/tau): 1/tau = 0.005, 0.5, 0.0666667 (sum 0.5716667) -> 0.0087464,
    # 0.8746356, 0.1166181.
    assert w == pytest.approx([0.0087464, 1.8051066, 0.1881471], rel=2e-5)
    assert FusionParams().max_fusion == pytest.approx(1.0 + 0.002 + 1.0)


def test_events_and_normalisation() -> None:
    p = FusionParams()
    readings = np.array([[0.0032, -80.0, 1e-3], [0.001, -math.inf, 4e-3], [np.nan, -95.0, 0.0]])
    detected, v = normalise(readings, p)
    assert detected.tolist() == [[True, True, False], [False, False, True],
                                 [False, False, False]]
    # Nm = 1 - threshold / reading (linear units): 1 - 0.0016/0.0032; 1 - 10^(-10/10); 1 - 1/4.
    assert v[0].tolist() == pytest.approx([0.5, 0.9, 0.0])
    assert v[1].tolist() == pytest.approx([0.0, 0.0, 0.75])
    assert event_code(detected).tolist() == [0b110, 0b001, 0b000]
    code, _, f = fuse(readings, p)
    assert f[0] == pytest.approx(0.5 * weights(p)[0] + 0.9 * weights(p)[1])
    assert f[2] == 0.0 and code[2] == 0


def test_normalisation_is_monotone_and_inside_0_1() -> None:
    p = FusionParams()
    gas = np.linspace(0.0017, 10.0, 500)
    r = np.stack([gas, np.linspace(-89.9, 0.0, 500), np.linspace(0.0011, 50.0, 500)], axis=-1)
    _, v = normalise(r, p)
    assert np.all((v > 0) & (v < 1))
    assert np.all(np.diff(v, axis=0) > 0)


def test_silence_on_000_and_broadcast_otherwise() -> None:
    p = FusionParams()
    mem = initial_memory(np.zeros((2, 2)))
    readings = np.array([[0.0, -math.inf, 0.0], [0.01, -math.inf, 0.0]])
    mem2, broadcast = sense(mem, readings, np.array([[1.0, 1.0], [2.0, 2.0]]),
                            np.array([True, True]), p)
    assert broadcast.tolist() == [False, True]
    assert mem2.personal_best.tolist() == [[0.0, 0.0], [2.0, 2.0]]  # only robot 1 improved
    assert mem2.personal_best_fusion[1] > 0
    assert is_blind(mem2.personal_best_fusion, mem2.neighbourhood.robot_id).tolist() == [True,
                                                                                        False]


def test_personal_best_moves_only_on_a_strictly_better_fusion() -> None:
    p = FusionParams()
    mem = initial_memory(np.zeros((1, 2)))
    mem, _ = sense(mem, np.array([[0.01, -80.0, 0.0]]), np.array([[1.0, 0.0]]),
                   np.array([True]), p)
    mem, _ = sense(mem, np.array([[0.01, -80.0, 0.0]]), np.array([[9.0, 0.0]]),
                   np.array([True]), p)  # equal fusion elsewhere: keep the older best
    assert mem.personal_best.tolist() == [[1.0, 0.0]]
    mem, _ = sense(mem, np.array([[0.01, -70.0, 0.0]]), np.array([[5.0, 0.0]]),
                   np.array([True]), p)
    assert mem.personal_best.tolist() == [[5.0, 0.0]]


def test_neighbourhood_best_is_the_argmax_with_deterministic_ties() -> None:
    current = Election(np.zeros((3, 2)), np.array([0.0, 0.5, 0.7]), np.array([-1, 4, 2]))
    pos = np.array([[[1, 1], [2, 2], [3, 3]], [[4, 4], [5, 5], [6, 6]],
                    [[7, 7], [8, 8], [9, 9]]], dtype=float)
    fit = np.array([[0.2, 0.9, -np.inf], [0.6, 0.6, 0.1], [0.7, 0.3, 0.2]])
    ids = np.array([[5, 3, 8], [9, 1, 2], [6, 7, 8]])
    nb = elect_neighbourhood_best(current, pos, fit, ids)
    assert nb.robot_id.tolist() == [3, 1, 2]  # argmax; tie -> lowest id; tie with old -> old
    assert nb.position.tolist() == [[2, 2], [5, 5], [0, 0]]
    assert nb.fusion.tolist() == [0.9, 0.6, 0.7]


def test_hear_includes_the_own_personal_best() -> None:
    p = FusionParams()
    mem = initial_memory(np.zeros((1, 2)))
    mem, _ = sense(mem, np.array([[0.01, -60.0, 0.0]]), np.array([[3.0, 4.0]]),
                   np.array([True]), p)
    mem = hear(mem, np.array([7]), np.array([[[9.0, 9.0]]]), np.array([[0.001]]),
               np.array([[2]]))
    assert mem.neighbourhood.robot_id.tolist() == [7]
    assert mem.neighbourhood.position.tolist() == [[3.0, 4.0]]


def test_beacon_plausibility_checks() -> None:
    p = FusionParams()
    ok = {'robot_id': 2, 'frame_id': 'map', 'x': 1.0, 'y': 1.0, 'fusion_value': 0.5,
          'best_x': 1.0, 'best_y': 1.0, 'best_fusion': 0.6, 'p': p, 'expected_frame': 'map'}
    assert beacon_problem(**ok) is None
    assert beacon_problem(**{**ok, 'x': math.nan}) == 'non-finite value'
    assert beacon_problem(**{**ok, 'frame_id': 'odom'}) == 'unknown frame'
    assert beacon_problem(**{**ok, 'best_fusion': 2.5}) == 'fusion out of range'
    assert beacon_problem(**{**ok, 'fusion_value': -0.1}) == 'fusion out of range'
    assert beacon_problem(**ok, known_ids=frozenset({1, 3})) == 'unknown robot id'
    assert beacon_problem(**ok, bounds=(2.0, 0.0, 5.0, 5.0)) == 'position outside the map'
    assert beacon_problem(**ok, last=(1.0, 30.0, 0.0), time=1.0, max_speed=1.0) == \
        'position jump faster than v_max'
    assert beacon_problem(**ok, last=(1.0, 1.5, 0.0), time=1.0, max_speed=1.0) is None


def _by_code(rows: list[dict]) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for r in rows:
        out.setdefault(str(r['source_code']), []).append(r)
    return out


def test_fig11_nearer_point_never_has_lower_fusion_for_the_same_signals() -> None:
    # Which signals reach each point at all (Areas 1-6 of points 1-6): a point's received set.
    reach = {1: set(), 2: {'gas'}, 3: {'gas', 'rf'}, 4: {'gas', 'rf', 'call'}, 5: {'rf'},
             6: {'rf', 'call'}}
    names = ('gas', 'rf', 'call')
    for code, rows in _by_code(fusion_table()).items():
        emitted = {n for n, bit in zip(names, code, strict=True) if bit == '1'}
        for a in rows:
            for b in rows:
                got_a, got_b = reach[a['point']] & emitted, reach[b['point']] & emitted
                if a['distance_m'] < b['distance_m'] and got_b and got_a == got_b:
                    assert a['fusion'] >= b['fusion'], (code, a, b)


def test_fig11_points_4_and_6_equal_without_gas_and_differ_with_it() -> None:
    by = _by_code(fusion_table())
    for code in ('001', '010', '011'):
        f = {r['point']: r['fusion'] for r in by[code]}
        assert f[4] == pytest.approx(f[6]) and f[4] > 0
    for code in ('101', '110', '111'):
        f = {r['point']: r['fusion'] for r in by[code]}
        assert f[4] > f[6]


def test_fig11_command_writes_48_rows_and_a_picture(tmp_path: Path) -> None:
    out = subprocess.run(['swarm', 'paper', 'fig11', '--out', str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    lines = (tmp_path / 'fig11.csv').read_text().splitlines()
    assert lines[0] == 'point,x,y,distance_m,source_code,fusion'
    assert len(lines) == 49
    assert (tmp_path / 'fig11.png').stat().st_size > 10_000


def test_range_bounds_by_hand_and_never_below_the_true_distance() -> None:
    p = FusionParams()
    # RF -70 dBm: 10^((-56.9357 + 70 + 8) / 20) = 10^1.053215 = 11.304 m. A call of 0.01:
    # sqrt(0.9 / (0.01 - 1.5e-4)) = 9.559 m. Both: the tighter. Nothing detected (RF below
    # the -90 dBm threshold, call below 1e-3, or no burst): no bound.
    r = np.array([[0.0, -70.0, 0.0], [0.0, -math.inf, 0.01], [0.0, -70.0, 0.01],
                  [0.0, -95.0, 5e-4], [0.01, -math.inf, 0.0]])
    b = range_bound(r, p)
    assert b[:3] == pytest.approx([11.304, 9.559, 9.559], abs=1e-3)
    assert np.isinf(b[3:]).all()
    # At the true distance 20 m with no shadowing the tag reads -56.9357 - 20 log10(20) =
    # -82.956 dBm, and the bound is 20 x 10^(8 / 20) = 50.24 m; a wall's loss only widens it.
    at_20 = -56.9357 - 20 * math.log10(20.0)
    b = range_bound(np.array([[0.0, at_20, 0.0], [0.0, at_20 - 6.0, 0.0]]), p)
    assert b[0] == pytest.approx(50.238, abs=1e-3)
    assert b[1] > b[0] > 20.0
    # sense keeps this step's bound where the reading is fresh, +inf elsewhere.
    mem, _ = sense(initial_memory(np.zeros((2, 2))), np.array([[0.0, -70.0, 0.0]] * 2),
                   np.zeros((2, 2)), np.array([True, False]), p)
    assert mem.bound[0] == pytest.approx(11.304, abs=1e-3) and np.isinf(mem.bound[1])
