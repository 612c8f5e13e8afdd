"""``swarm check``, ``swarm analyze`` and ``swarm bench``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from swarm_sim.cli.options import Command, add_scenario, at_least, scenario_of
from swarm_sim.errors import SwarmError

__all__ = ['COMMANDS']


def _check_arguments(p: argparse.ArgumentParser) -> None:
    add_scenario(p)
    p.add_argument('--robots', type=at_least(1), help='check with this robot count')
    p.set_defaults(strategy='fusion-pso')


def _check(args: argparse.Namespace) -> int:
    s = scenario_of(args)
    x0, y0, x1, y1 = s.grid.bounds
    print(f'{s.path}: ok: {s.name}, map {x1 - x0:g} m x {y1 - y0:g} m '
          f'({s.grid.shape[1]} x {s.grid.shape[0]} cells of {s.grid.resolution:g} m), '
          f'{s.robots.count} robots, target {list(s.target.position)}, '
          f'RF range {s.signals.rf.detection_range:.1f} m, call range '
          f'{s.signals.call.detection_range:.1f} m, {s.run.max_steps} steps of {s.run.dt:g} s')
    print(_fields_line(s))
    return 0


def _field_arguments(p: argparse.ArgumentParser) -> None:
    add_scenario(p)
    p.add_argument('--out', type=Path, required=True, metavar='DIR', help='output folder')
    p.set_defaults(strategy='fusion-pso')


def _field(args: argparse.Namespace) -> int:
    import numpy as np

    from swarm_sim.analysis.plots import plot_fields
    from swarm_sim.world.fields import expected_fields

    s = scenario_of(args)
    sig = s.signals
    arrays = expected_fields(s.grid, sig, s.fields)
    args.out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out / 'fields.npz', **arrays)
    title = (f'{s.name}: gas {sig.gas.model}, call {sig.call.model}, RF wall loss '
             f'{sig.rf.wall_loss:g} dB per wall' + (
                 f'; ventilation {sig.ventilation.air_speed:g} m/s mean, '
                 f'{s.fields.flow_rate:.1f} m^3/s' if s.fields is not None
                 and sig.ventilation is not None else ''))
    plot_fields(args.out / 'fields.png', s.grid, arrays, s.target.position, title,
                (sig.gas.threshold, sig.rf.threshold, sig.call.threshold))
    print(_fields_line(s))
    print(f'wrote {args.out}/fields.npz (gas, call, rf, flow_x, flow_y; {s.grid.shape[0]} x '
          f'{s.grid.shape[1]}, row 0 at the map origin) and {args.out}/fields.png')
    if sig.gas.model == 'filaments':
        _filament_pictures(s, args.out, arrays['gas'])
    return 0


#: How long ``swarm field`` runs a filament plume for its intermittency (s), the first minute
#: of it filmed, and the probes' distances along the roadways from the miner (m).
PLUME_SECONDS, FILM_SECONDS, PROBES = 600.0, 60.0, (10.0, 25.0, 50.0)


def _filament_pictures(s: Any, out: Path, steady: Any) -> None:
    """filaments.gif and intermittency.png of a filament scenario (and their numbers in
    plume.npz)."""
    import numpy as np

    from swarm_sim.analysis.plume_plots import plot_intermittency, plume_film
    from swarm_sim.progress import progress
    from swarm_sim.sim.plume import plume_run, probes_downstream

    sig = s.signals
    probes = probes_downstream(s, PROBES, steady)
    every = 2
    frames = round(FILM_SECONDS / sig.sample_period / every)
    with progress(total=1, desc=f'plume ({PLUME_SECONDS:g} s of filaments)', unit='run') as bar:
        run = plume_run(s, PLUME_SECONDS, probes, frames=frames, frame_every=every)
        bar.update(1)
    np.savez_compressed(out / 'plume.npz', mean=run.mean, above=run.above, peak=run.peak,
                        probes=run.probes, at_probes=run.at_probes, sensed=run.sensed)
    shares = (run.at_probes > sig.gas.threshold).mean(axis=0)
    title = (f'{s.name}: gas filaments ({sig.gas.filaments.rate:g} a second) in the ventilation,'
             f' {PLUME_SECONDS:g} s')
    plot_intermittency(out / 'intermittency.png', s.grid, run, steady, s.target.position,
                       title)
    plume_film(out / 'filaments.gif', s.grid, run, s.target.position, PROBES,
               f'{s.name}: a minute of the gas filaments', every)
    print('filaments: share of periods above the threshold ' + ', '.join(
        f'{d:g} m downstream {100 * v:.0f} %' for d, v in zip(PROBES, shares, strict=True)) +
        f' ({PLUME_SECONDS:g} s; {int(run.counts.mean()):,} filaments on average)')
    print(f'wrote {out}/filaments.gif (a minute of the plume, the gas sensor at three probes), '
          f'{out}/intermittency.png and {out}/plume.npz')


def _fields_line(s: Any) -> str:
    f = s.fields
    sig = s.signals
    if f is None:
        return f'signals: gas {sig.gas.model} (Eq. 12), call {sig.call.model} (Eq. 10), open space'
    how = f'solved in {f.solve_s:.2f} s' if f.cached == 'solved' else f'from the {f.cached} cache'
    return (f'signals: gas {sig.gas.model}, call {sig.call.model}: fields over {f.cells:,} free '
            f'cells {how}; ventilation {f.flow_rate:.2f} m^3/s')


def _analyze_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('bag', type=Path, metavar='BAG', help='the rosbag2 directory')
    p.add_argument('--json', action='store_true', help='print the metrics as JSON')
    p.add_argument('--plot', type=Path, metavar='DIR',
                   help='write trajectories.png and fusion.png into DIR')
    p.add_argument('--animate', type=Path, metavar='FILE.gif', help='render the run')


def plain(value: Any) -> str:
    """A metric as a person reads it: yes/no, 'none', lists and per-robot maps without
    Python's brackets and quotes (``--json`` keeps the structure)."""
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if value is None:
        return 'none'
    if isinstance(value, dict):
        return ', '.join(f'{k}: {plain(v)}' for k, v in value.items()) or 'none'
    if isinstance(value, (list, tuple)):
        return ', '.join(plain(v) for v in value) or 'none'
    return str(value)


def _analyze(args: argparse.Namespace) -> int:
    from swarm_sim.analysis.bag import metrics, read_bag
    from swarm_sim.analysis.plots import animate, plot_bag, plot_fusion

    run = read_bag(args.bag, fusion=True)
    m = metrics(run)
    if args.json:
        print(json.dumps(m, indent=2))
    else:
        for key, value in m.items():
            if key != 'topics':
                print(f'{key + ":":34} {plain(value)}')
        if m['contacts']:
            print(f'CONTACTS: {m["wall_contacts"]} with walls, {m["robot_contacts"]} between '
                  'robots')
    if args.plot:
        args.plot.mkdir(parents=True, exist_ok=True)
        plot_bag(args.bag, args.plot / 'trajectories.png')
        plot_fusion(run, args.plot / 'fusion.png')
    if args.animate:
        animate(run, args.animate)
    return 0


def _bench_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('--quick', action='store_true', help='a small subset (under a minute)')
    p.add_argument('--out', type=Path, metavar='DIR',
                   help='output folder (default bench, or bench/quick with --quick)')
    p.add_argument('--only', type=_parts, metavar='PARTS', default=None,
                   help='comma-separated parts to run (engine, rays, fields, graph, realtime, '
                   "sweep, flood); the others' figures in the output's results.json are kept")
    p.add_argument('--table', type=Path, metavar='JSON', default=None,
                   help='print the markdown table of an existing results.json and exit '
                   '(runs nothing)')


def _parts(text: str) -> tuple[str, ...]:
    from swarm_sim.bench.run import PARTS

    parts = tuple(p.strip() for p in text.split(',') if p.strip())
    bad = [p for p in parts if p not in PARTS]
    if bad or not parts:
        msg = f"unknown part {bad[0]!r} (one of {', '.join(PARTS)})" if bad else 'no part given'
        raise argparse.ArgumentTypeError(msg)
    return parts


def _bench(args: argparse.Namespace) -> int:
    from swarm_sim.bench.run import PARTS, run_benchmarks
    from swarm_sim.bench.table import format_table

    if args.table is not None:
        try:
            saved = json.loads(args.table.read_text())
        except (OSError, ValueError) as exc:
            raise SwarmError(f'cannot read {args.table}: {exc}') from None
        if not isinstance(saved, dict) or 'machine' not in saved:
            raise SwarmError(f'{args.table} is not a results.json of swarm bench')
        print(format_table(saved))
        return 0
    if args.out is None:
        args.out = Path('bench/quick') if args.quick else Path('bench')
    results = run_benchmarks(args.quick, args.out,
                             say=lambda text: print(text, file=sys.stderr, flush=True),
                             only=args.only or PARTS)
    print(format_table(results))
    print(f'wrote {args.out}/results.json')
    failed = [g for key in ('graph_composed', 'graph_processes', 'realtime', 'flood')
              for g in results.get(key, []) if 'error' in g]
    return 1 if failed else 0


def _keygen_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('file', type=Path, metavar='FILE', help='the key file to create (never '
                   'overwritten)')


def _keygen(args: argparse.Namespace) -> int:
    from swarm_fusion.signing import key_id, write_key

    key = write_key(args.file)
    print(f'wrote {args.file} (permissions 0600, key id {key_id(key):08x}); give it to every '
          'process of the fleet with --key, and keep it off bags, logs and repositories')
    return 0


def _range(text: str) -> tuple[float, float]:
    """LO-HI (m), or one number for both."""
    parts = text.split('-') if '-' in text.strip('-') else [text, text]
    try:
        lo, hi = (float(v) for v in parts)
    except ValueError:
        msg = f'expected LO-HI in metres (e.g. 4-5), got {text!r}'
        raise argparse.ArgumentTypeError(msg) from None
    return lo, hi


def _mine_arguments(p: argparse.ArgumentParser) -> None:
    from swarm_sim.scenario.mines import FAMILIES, MineParams

    d = MineParams()
    p.add_argument('family', choices=sorted(FAMILIES), metavar='FAMILY',
                   help=f'the kind of mine: {", ".join(sorted(FAMILIES))}')
    p.add_argument('--seed', type=at_least(0), required=True,
                   help="the layout's seed (the same seed, the same bytes)")
    p.add_argument('--out', type=Path, required=True, metavar='DIR', help='output folder')
    p.add_argument('--width', type=float, default=d.width, help=f'm (default {d.width:g})')
    p.add_argument('--height', type=float, default=d.height, help=f'm (default {d.height:g})')
    p.add_argument('--road', type=_range, default=d.road, metavar='LO-HI',
                   help=f'roadway widths (m, default {d.road[0]:g}-{d.road[1]:g})')
    p.add_argument('--pillar', type=_range, default=d.pillar, metavar='LO-HI',
                   help=f'pillar sides (m, default {d.pillar[0]:g}-{d.pillar[1]:g})')
    p.add_argument('--blocked', type=float, default=d.blocked,
                   help=f'share of crosscuts stopped (default {d.blocked:g})')
    p.add_argument('--miner-distance', type=float, default=d.miner_distance,
                   help='least distance of the miner from the portal along the roadways (m, '
                        f'default {d.miner_distance:g})')
    p.add_argument('--signals', choices=('roadway', 'open'), default='roadway',
                   help="roadway signal models with ventilation (default), or the paper's "
                        'open-space models')
    p.add_argument('--gas', choices=('roadway', 'filaments'), default='roadway',
                   help='with roadway signals: the steady gas field (default), or the gas as '
                        'filaments in the ventilation (docs/signals.md)')
    p.add_argument('--robots', type=at_least(1), default=5, help='robots (default 5)')
    p.add_argument('--max-steps', type=at_least(1), default=6000,
                   help='step limit of the scenario (default 6000)')


def _mine(args: argparse.Namespace) -> int:
    from swarm_sim.scenario.mines import MineParams, write_mine

    p = MineParams(args.width, args.height, args.road, args.pillar, args.blocked,
                   args.miner_distance)
    if args.gas == 'filaments' and args.signals != 'roadway':
        from swarm_sim.errors import SimError
        msg = '--gas filaments needs --signals roadway (the filaments ride the ventilation)'
        raise SimError(msg)
    made = write_mine(args.family, args.seed, args.out, p, args.signals, args.robots,
                      args.max_steps, gas=args.gas)
    h, w = made['cells']
    print(f'wrote {made["scenario"]}, {made["map"]} and {made["preview"]}: {w} x {h} cells of '
          '0.5 m, '
          f'{made["free_cells"]:,} free; miner at ({made["miner"][0]:.1f}, '
          f'{made["miner"][1]:.1f}), {made["miner_distance_m"]:.1f} m along the roadways from '
          'the portal')
    return 0


def _strategies_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('--json', action='store_true', help='one JSON object per strategy instead of '
                   'the table')


def _strategies(args: argparse.Namespace) -> int:
    from swarm_sim.scenario.strategies import known_strategies

    rows = known_strategies()
    if args.json:
        for name, package, line in rows:
            print(json.dumps({'name': name, 'package': package, 'description': line}))
        return 0
    wide = max(len(name) for name, _, _ in rows)
    pack = max(len(package) for _, package, _ in rows)
    for name, package, line in rows:
        print(f'{name:<{wide}}  {package:<{pack}}  {line}')
    return 0


COMMANDS = (
    Command('check', 'validate a scenario (and its map) without running it',
            'Load and validate a scenario: exit 0 and a short description when it is valid, '
            'one line naming the file and the field and exit 2 when not.',
            _check_arguments, _check),
    Command('field', 'what the robots will sense: the signal fields over the map',
            'Compute the noise-free gas, call and RF fields of a scenario on its grid, and the '
            'airflow of its ventilation; write DIR/fields.npz (arrays gas, call, rf, flow_x, '
            'flow_y shaped like the grid, row 0 at the map origin) and DIR/fields.png.',
            _field_arguments, _field),
    Command('analyze', 'metrics and plots of a run from its bag alone',
            'Read a recorded run (rosbag2 directory) and report what happened.',
            _analyze_arguments, _analyze),
    Command('keygen', 'write a new fleet key for signed beacons',
            'Write a new random 32-byte key (64 hexadecimal digits) to FILE, readable by its '
            'owner only (0600). Give the same file to every swarm run, world and robot of the '
            'fleet with --key: their beacons are then signed (HMAC-SHA256) and unsigned, '
            'forged, wrong-key and replayed beacons are rejected.',
            _keygen_arguments, _keygen),
    Command('mine', 'generate a mine layout and its scenario from a seed',
            'Write a map_server map (YAML + PGM), a scenario YAML and a picture (PNG) of a '
            'generated mine (families: room-and-pillar, longwall, drift): the '
            'robots at the west portal, the miner at a random place at least --miner-distance '
            'along the roadways from it, ventilated from the portal to a return far from it. '
            'The same family, parameters and seed give the same bytes.',
            _mine_arguments, _mine),
    Command('bench', 'benchmark the batch engine and the ROS graph',
            'Measure the batch engine (N = 10 ... 10,000), the ray kernel, the lockstep graph '
            '(composed and --processes), realtime deadlines and the recorder; write '
            'OUT/results.json and print a markdown table. No figure is asserted.',
            _bench_arguments, _bench),
    Command('strategies', 'list every strategy a run can name, with its package',
            "The project's own strategies and those that installed packages register in the "
            'entry-point group swarm_search.strategies (docs/strategies.md): name, package, '
            'one line of description (a plug-in that does not load says why).',
            _strategies_arguments, _strategies),
)
