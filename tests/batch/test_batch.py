"""The headless batch engine: it is the lockstep graph's run, in parallel or not; strategies;
`swarm analyze` gets the run's metrics back from the bag alone."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from graph_helpers import swarm
from swarm_sim.batch.engine import simulate
from swarm_sim.scenario.scenario import apply_strategy, load_scenario
from swarm_sim.scenario.strategies import STRATEGIES


def test_batch_engine_and_recorded_graph_give_the_same_run(tmp_path: Path) -> None:
    common = ['fig10_mine', '--robots', '3', '--seed', '4', '--max-steps', '400', '--no-plot']
    out = swarm('run', *common, '--record', str(tmp_path / 'graph'))
    assert out.returncode == 0, out.stderr
    out = swarm('run', *common, '--engine', '--record', str(tmp_path / 'engine'))
    assert out.returncode == 0, out.stderr
    assert 'engine (no ROS)' in out.stdout
    graph = (tmp_path / 'graph' / 'ground_truth.csv').read_bytes()
    assert graph == (tmp_path / 'engine' / 'ground_truth.csv').read_bytes()
    assert len(graph.splitlines()) > 3 * 300  # the comparison covers at least 300 steps
    batch = json.loads((tmp_path / 'engine' / 'summary.json').read_text())
    summary = json.loads((tmp_path / 'graph' / 'summary.json').read_text())
    same = ('found', 'finder', 'steps', 'total_distance_m', 'contacts', 'first_detection_step',
            'beacons_sent', 'beacons_delivered', 'robots_lost', 'strategy', 'seed', 'robots',
            'generations')
    assert {k: summary[k] for k in same} == {k: batch[k] for k in same}
    assert (summary['driver'], batch['driver']) == ('composed', 'engine')
    assert not (tmp_path / 'engine' / 'bag').exists()

    # swarm analyze, from the bag alone, gives the engine run's metrics.
    out = swarm('analyze', str(tmp_path / 'graph' / 'bag'), '--json')
    assert out.returncode == 0, out.stderr
    m = json.loads(out.stdout)
    assert m['found'] == batch['found'] and m['steps'] == batch['steps']
    assert m['total_distance_m'] == pytest.approx(batch['total_distance_m'], abs=1e-3)
    assert m['contacts'] == batch['contacts']
    assert m['first_detection_step'] == batch['first_detection_step']
    assert m['beacons_delivered'] == batch['beacons_delivered']
    # The robots also answer the last published step, which the engine does not step.
    assert batch['beacons_sent'] <= m['beacons_sent'] <= batch['beacons_sent'] + 3
    assert m['robots_lost'] == batch['robots_lost'] == []
    assert m['beacons_rejected'] == 0  # honest beacons all pass the plausibility checks
    assert m['min_wall_clearance_m'] > 0


def test_batch_jobs_1_and_2_write_identical_runs(tmp_path: Path) -> None:
    args = ['batch', 'open_field', '--robots', '2,3', '--repeats', '2', '--strategy',
            'fusion-pso,gas-only-pso']
    for jobs in ('1', '2'):
        out = swarm(*args, '--jobs', jobs, '--out', str(tmp_path / jobs))
        assert out.returncode == 0, out.stderr
    one = (tmp_path / '1' / 'runs.csv').read_text()
    assert one == (tmp_path / '2' / 'runs.csv').read_text()
    lines = one.splitlines()
    assert lines[0] == ('scenario,strategy,seed,robots,found,finder,steps,sim_time_s,'
                        'total_distance_m,contacts,wall_contacts,robot_contacts,'
                        'first_detection_step,beacons_sent,beacons_delivered,robots_lost,'
                        'generations,oracle_steps,efficiency,world,tag_power_dbm,'
                        'path_loss_exponent,shadowing_db,burst_interval_s,release_kg_s,'
                        'diffusivity_m2_s,call_energy')
    assert len(lines) == 1 + 2 * 2 * 2
    summary = (tmp_path / '1' / 'summary.csv').read_text().splitlines()
    assert summary[0] == ('strategy,robots,runs,success_rate,mean_steps,median_steps,'
                          'median_efficiency,p90_efficiency,mean_generations,'
                          'mean_total_distance_m')
    assert len(summary) == 1 + 4
    assert (tmp_path / '1' / 'fig14.png').stat().st_size > 10_000


NEAR_OPEN = """
name: near_open
map:
  grid: ['0000000000', '0000000000', '0000000000', '0000000000', '0000000000', '0000000000']
  resolution: 5.0
  origin: [-25.0, -15.0]
target: {position: [0.0, 0.0], capture_radius: 2.0}
signals: {wind_direction: 0.0}
robots: {count: 3, radius: [0.3], sensor_range: 2.0, start_region: [2.5, -1.5, 4.5, 1.5]}
comm_range: 20.0
run: {max_steps: 3000}
"""


@pytest.mark.parametrize('strategy', STRATEGIES)
def test_each_strategy_finds_the_target_in_the_open(tmp_path: Path, strategy: str) -> None:
    # An open field with three robots starting 2.5-4.5 m downwind of the miner. (On the
    # shipped open_field, 4-7 m away, no-apf jams: its robots push against each other at the
    # best position found; docs/robust-fusion.md reports that comparison.)
    path = tmp_path / 'near_open.yaml'
    path.write_text(NEAR_OPEN)
    r = simulate(apply_strategy(load_scenario(path), strategy), 1)
    assert r.found, (strategy, r.steps)
    assert r.steps > 0


def test_each_ablation_is_robust_fusion_with_one_part_taken_out() -> None:
    import math

    from swarm_sim.scenario.scenario import apply_strategy
    from swarm_sim.scenario.strategies import ABLATIONS

    base = load_scenario('fig10_mine')
    full = apply_strategy(base, 'robust-fusion')
    assert (full.motion.search, full.motion.localise, full.motion.use_bounds,
            full.fusion.broadcast_always) == ('explore', True, True, True)
    off = {name: apply_strategy(base, name) for name in ABLATIONS
           if not name.startswith('robust-fusion-v2-')}
    assert not off['robust-fusion-no-bounds'].motion.use_bounds
    assert not off['robust-fusion-no-localise'].motion.localise
    assert math.isinf(off['robust-fusion-no-climb'].motion.climb_area)
    assert full.motion.sink_radius > 0 and off['robust-fusion-no-sink'].motion.sink_radius == 0
    assert off['robust-fusion-no-evidence'].motion.evidence_weight == 0.0
    assert not off['robust-fusion-paper-beacons'].fusion.broadcast_always
    for name, s in off.items():  # everything else as robust-fusion's
        assert s.strategy == name and s.motion.search == 'explore'
        changed = {k for k in ('use_bounds', 'localise', 'climb_area', 'evidence_weight',
                               'sink_radius') if getattr(s.motion, k) != getattr(full.motion, k)}
        changed |= {'broadcast_always'} if s.fusion != full.fusion else set()
        if name == 'robust-fusion-no-signals':  # every use of the signals, coverage alone
            assert changed == {'use_bounds', 'evidence_weight', 'climb_area'}, changed
        else:
            assert len(changed) == 1, (name, changed)


def test_robust_fusion_v2_takes_its_sight_from_the_scenarios_rf_model() -> None:
    import dataclasses
    import math

    v1 = apply_strategy(load_scenario('mine_roadway'), 'robust-fusion')
    v2 = apply_strategy(load_scenario('mine_roadway'), 'robust-fusion-v2')
    m = v2.motion
    # By hand, the tag's defaults: RSSI -56.9357 dBm at 1 m, exponent 2, threshold -90 dBm,
    # 2 dB of shadowing: two deviations above the threshold at 10^((33.0643 - 4) / 20) m.
    assert m.sight_range == pytest.approx(28.3932, abs=1e-4)
    assert m.sight_walls  # mine_roadway's RF loses 40 dB a wall: a line of sight
    assert not apply_strategy(load_scenario('fig10_mine'), 'robust-fusion-v2').motion.sight_walls
    # A burst in a 0.4 s period: 1 - exp(-0.4 / 7.5) = 0.051936; heard 97.72 % of the time;
    # a view every 4 periods (16 steps of 0.1 s) worth 4 x -ln(1 - 0.050752) = 0.20835 nats.
    assert m.sight_every == 16
    assert m.sight_evidence == pytest.approx(0.20835, abs=1e-5)
    # The near end of a detection's distances: the bound less twice the 8 dB margin.
    assert m.sight_near == pytest.approx(10 ** (-16 / 20))
    # A detection is weighed by the shadowing's deviate per unit of ln distance:
    # 10 x 2 / (2 dB x ln 10) = 4.3429.
    assert m.sight_spread == pytest.approx(4.3429, abs=1e-4)
    # Its goal rule: by gain per metre (robust-fusion: the nearest cell left, overhead 0);
    # robust-fusion-v2-nearest is v2 with robust-fusion's rule and nothing else changed.
    assert m.gain_overhead > 0 and v1.motion.gain_overhead == 0.0
    nearest = apply_strategy(load_scenario('mine_roadway'), 'robust-fusion-v2-nearest')
    assert nearest.motion == dataclasses.replace(m, gain_overhead=0.0)
    assert nearest.fusion == v2.fusion
    # The plume rule: mine_roadway's gas follows the roadways, so the strongest reading pulls
    # and, once known, the nearest cell left is the goal; fig10_mine's open plume: neither.
    assert (m.evidence_source, m.nearest_on_gas) == ('gas', True)
    fig10 = apply_strategy(load_scenario('fig10_mine'), 'robust-fusion-v2').motion
    assert (fig10.evidence_source, fig10.nearest_on_gas) == ('fusion', False)
    for name, changed in (('robust-fusion-v2-no-plume', {'evidence_source': 'fusion',
                                                         'nearest_on_gas': False}),
                          ('robust-fusion-v2-plume-gain', {'nearest_on_gas': False}),
                          ('robust-fusion-v2-restart', {'sight_spread': 0.0}),
                          ('robust-fusion-v2-seen-rays', {'free_rays': False})):
        ablation = apply_strategy(load_scenario('mine_roadway'), name)
        assert ablation.motion == dataclasses.replace(m, **changed), name
        assert ablation.fusion == v2.fusion
    # Its localiser takes the rays that return nothing too: no wall within the sensor range
    # (the localiser node's free_range); robust-fusion's does not.
    from swarm_sim.scenario.scenario import robot_node_parameters
    assert m.free_rays and not v1.motion.free_rays
    assert robot_node_parameters(v2, 0)['localiser']['free_range'] == m.sensor_range
    assert robot_node_parameters(v1, 0)['localiser']['free_range'] == 0.0
    # Nothing else differs from robust-fusion.
    own = {f.name for f in dataclasses.fields(m)
           if f.name.startswith('sight_') or f.name in ('gain_overhead', 'evidence_source',
                                                        'nearest_on_gas', 'free_rays')}
    assert dataclasses.replace(m, **{k: getattr(v1.motion, k) for k in own}) == v1.motion
    assert v2.fusion == v1.fusion and math.isclose(m.sight_detected, m.sight_range)


def test_fig14_compares_generations_with_the_papers_time(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    # The paper's Table 4 "time" is in iterative generations: beside it, the left panel must
    # show our generations, not our control steps (3,000 steps against 278 generations).
    from matplotlib.figure import Figure
    from swarm_sim.batch.batch import plot_fig14

    saved: list[Figure] = []
    monkeypatch.setattr(Figure, 'savefig', lambda fig, *a, **k: saved.append(fig))
    summary = [{'strategy': 'fusion-pso', 'robots': n, 'mean_steps': 3000.0 - n,
                'mean_generations': 80.0 - n, 'mean_total_distance_m': 600.0 + n}
               for n in (3, 5)]
    plot_fig14(summary, tmp_path / 'a.png', 'with the paper', {3: (278.0, 1930.0),
                                                               5: (232.0, 2410.0)})
    plot_fig14(summary, tmp_path / 'b.png', 'alone')
    with_paper, alone = saved
    assert list(with_paper.axes[0].lines[0].get_ydata()) == [77.0, 75.0]
    assert list(with_paper.axes[0].lines[1].get_ydata()) == [278.0, 232.0]
    assert 'generations' in with_paper.axes[0].get_ylabel()
    assert list(alone.axes[0].lines[0].get_ydata()) == [2997.0, 2995.0]
    assert 'steps' in alone.axes[0].get_ylabel()
