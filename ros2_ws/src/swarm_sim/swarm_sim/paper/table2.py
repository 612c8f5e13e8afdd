"""Table 2 by simulation: which joint events (A_GAS, A_RF, A_CALL) each sub-area receives.

Sample points are put inside each of the paper's Areas 1-6 (well clear of the thresholds, so
that sensor noise cannot move them across a boundary); the source emits all three signals
(gas continuously, RF bursts and calls as Poisson processes), and every point samples period
after period until each combination of RF and call emissions has occurred often enough. The
readings go through the fusion's sensing events (swarm_fusion), and the codes seen per area are
written out beside the paper's.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from swarm_fusion import ieee_arrays
from swarm_fusion.fusion import code_string, fuse

from swarm_sim.progress import progress
from swarm_sim.scenario.scenario import Scenario, load_scenario
from swarm_sim.world.areas import POSSIBLE_CODES, sub_area
from swarm_sim.world.signals import (
    emissions,
    gas_expected,
    rf_expected,
    sample_signals,
    sound_expected,
)

NAME = 'table2'
HELP = 'joint event codes received in each sub-area (Table 2), by simulation'

AREA_TEXT = {
    1: 'blind: no signal',
    2: 'gas only (beyond RF range)',
    3: 'gas and RF, beyond call range',
    4: 'gas, RF and call',
    5: 'RF only, beyond call range',
    6: 'RF and call, no gas',
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``swarm paper table2``."""
    parser.add_argument('--scenario', default='open_field',
                        help='scenario whose signal models are used (default: open_field)')
    parser.add_argument('--seed', type=int, default=1, help='random seed (default: 1)')
    parser.add_argument('--points', type=int, default=4,
                        help='sample points per area (default: 4)')
    parser.add_argument('--min-occurrences', type=int, default=5,
                        help='sample until every RF/call emission combination occurred this '
                        'often (default: 5)')


def sample_points(s: Scenario, per_area: int) -> dict[int, NDArray[np.float64]]:
    """Up to ``per_area`` points in each area, each well clear of every threshold."""
    sig = s.signals
    radii = np.geomspace(2.0, 400.0, 160)
    angles = np.linspace(-math.pi, math.pi, 144, endpoint=False) + sig.wind_direction
    rr, aa = np.meshgrid(radii, angles)
    ring = np.stack([rr * ieee_arrays.cos(aa), rr * ieee_arrays.sin(aa)], -1)
    pts = np.asarray(sig.target) + ring.reshape(-1, 2)
    gas = gas_expected(pts, sig)
    rf = rf_expected(pts, sig)
    call = sound_expected(pts, sig)
    # A point is clear when noise cannot make it report a code its area cannot receive: a
    # signal that should not reach it stays far below threshold, and gas where it reaches is
    # far above (RF and call may be missed: each area also lists the code without them).
    g, r, c = sig.gas, sig.rf, sig.call
    clear = (
        ((gas == 0) | (gas < g.threshold * (1 - 5 * g.noise_ratio))
         | (gas > g.threshold * (1 + 6.5 * g.noise_ratio)))
        & ((rf < r.threshold - 5 * r.shadowing_std) | (rf > r.threshold + 0.5))
        & ((call < c.threshold - 8 * c.noise_std) | (call > 1.1 * c.threshold))
    )
    area = sub_area(pts, sig)
    out: dict[int, NDArray[np.float64]] = {}
    for a in range(1, 7):
        cand = pts[clear & (area == a)]
        if len(cand):
            idx = np.linspace(0, len(cand) - 1, min(per_area, len(cand))).round().astype(int)
            out[a] = cand[idx]
    return out


def observe(s: Scenario, points: dict[int, NDArray[np.float64]], seed: int,
            min_occurrences: int) -> tuple[dict[int, set[str]], int]:
    """Codes received per area, and the number of sampling periods it took."""
    areas = sorted(points)
    all_pts = np.concatenate([points[a] for a in areas])
    owner = np.concatenate([np.full(len(points[a]), a) for a in areas])
    robots = np.arange(len(all_pts), dtype=np.int64)
    seen: dict[int, set[str]] = {a: set() for a in areas}
    combos = np.zeros(4, dtype=np.int64)
    chunk = 20_000
    start = 0
    limit = 2_000_000
    with progress(total=None, desc='table2: sampling periods', unit='period') as bar:
        while combos.min() < min_occurrences and start < limit:
            periods = np.arange(start, start + chunk, dtype=np.int64)
            rf_on, call_on = emissions(seed, periods, s.signals)
            combos += np.bincount(rf_on.astype(int) * 2 + call_on.astype(int), minlength=4)
            pp = np.repeat(periods, len(all_pts))
            sample = sample_signals(np.tile(all_pts, (chunk, 1)), np.tile(robots, chunk), pp,
                                    seed, s.signals)
            readings = np.stack([sample.gas, sample.rf_rssi, sample.sound], axis=-1)
            codes, _, _ = fuse(readings, s.fusion)
            codes = codes.reshape(chunk, len(all_pts))
            for a in areas:
                for c in np.unique(codes[:, owner == a]):
                    seen[a].add(code_string(int(c)))
            start += chunk
            bar.update(chunk)
    return seen, start


def run(args: argparse.Namespace) -> int:
    """Write DIR/table2.csv and DIR/table2.md."""
    s = load_scenario(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    points = sample_points(s, args.points)
    seen, periods = observe(s, points, args.seed, args.min_occurrences)
    with (out / 'table2.csv').open('w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(['area', 'received_codes'])
        for a in range(1, 7):
            writer.writerow([a, ' '.join(sorted(seen.get(a, set())))])
    rf_range, call_range = s.signals.rf.detection_range, s.signals.call.detection_range
    lines = [
        '# Table 2 by simulation: joint event codes (A_GAS, A_RF, A_CALL) per sub-area',
        '',
        f'Scenario `{s.name}`, seed {args.seed}: {periods} sampling periods of '
        f'{s.signals.sample_period} s at {sum(len(p) for p in points.values())} points '
        f'(RF range {rf_range:.1f} m, call range {call_range:.1f} m, gas threshold '
        f'{s.signals.gas.threshold} kg/m^3). The source emits all three signals ("111").',
        '',
        '| area | signals | points | received (simulated) | paper | match |',
        '|---|---|---|---|---|---|',
    ]
    all_match = True
    for a in range(1, 7):
        got = ' '.join(sorted(seen.get(a, set())))
        paper = ' '.join(POSSIBLE_CODES[a])
        ok = got == paper
        all_match &= ok
        lines.append(f'| {a} | {AREA_TEXT[a]} | {len(points.get(a, []))} | {got or "-"} | '
                     f'{paper} | {"yes" if ok else "NO"} |')
    lines += ['', 'The paper prints 100, 101 for Area 3 in its "Received" column; its own '
              '"Possible Event" column and the geometry (gas and RF reach, the call does not) '
              'give 100, 110, which is what is simulated here.', '']
    (out / 'table2.md').write_text('\n'.join(lines))
    print('\n'.join(lines[4:-3]))
    print(f'wrote {out / "table2.csv"} and {out / "table2.md"}')
    return 0 if all_match else 1
