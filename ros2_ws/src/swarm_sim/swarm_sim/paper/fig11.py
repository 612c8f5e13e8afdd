"""Fig. 11: the fusion at the six measuring points of section 5.3 for all eight source codes.

Target at (0, 0), wind along +x (the ``open_field`` scenario's signal models). For each source
code the source emits only the signals of that code; each point's reading is the noise-free
expectation of every emitted signal (0, or -inf dBm, for the others), fused as in section 3.2.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from swarm_fusion import ieee_arrays
from swarm_fusion.fusion import BIT, CALL, GAS, RF, code_string, fuse

from swarm_sim.scenario.scenario import load_scenario
from swarm_sim.world.signals import SignalParams, gas_expected, rf_expected, sound_expected

NAME = 'fig11'
HELP = 'fusion at the six measuring points for the eight source codes (Fig. 11)'

#: Section 5.3's measuring points, in order (points 1-6).
POINTS: NDArray[np.float64] = np.array(
    [(100.0, 40.0), (150.0, 0.0), (40.0, 0.0), (20.0, 0.0), (0.0, 35.0), (0.0, 20.0)])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``swarm paper fig11``."""
    parser.add_argument('--scenario', default='open_field',
                        help='scenario whose signal and fusion models are used '
                        '(default: open_field, the Fig. 11 set-up)')


def expected_readings(points: NDArray[np.float64], source_code: int, p: SignalParams
                      ) -> NDArray[np.float64]:
    """(N, 3) noise-free readings when the source emits the signals of ``source_code``."""
    gas = gas_expected(points, p) if source_code & BIT[GAS] else np.zeros(len(points))
    rf = rf_expected(points, p) if source_code & BIT[RF] else np.full(len(points), -math.inf)
    call = sound_expected(points, p) if source_code & BIT[CALL] else np.zeros(len(points))
    return np.stack([gas, rf, call], axis=-1)


def fusion_table(scenario: str = 'open_field') -> list[dict[str, float | int | str]]:
    """The 48 rows of fig11.csv."""
    s = load_scenario(scenario)
    p = s.signals
    distance = ieee_arrays.hypot(*(POINTS - np.asarray(p.target)).T)
    rows: list[dict[str, float | int | str]] = []
    for code in range(8):
        _, _, f = fuse(expected_readings(POINTS, code, p), s.fusion)
        for i, (x, y) in enumerate(POINTS):
            rows.append({'point': i + 1, 'x': x, 'y': y,
                         'distance_m': round(float(distance[i]), 3),
                         'source_code': code_string(code), 'fusion': float(f[i])})
    return rows


def _plot(rows: list[dict[str, float | int | str]], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(14, 6.5), sharey=True)
    top = max(float(r['fusion']) for r in rows) * 1.15 or 1.0
    colours = plt.cm.viridis(np.linspace(0.1, 0.9, 6))
    for code in range(8):
        ax = axes[code // 4, code % 4]
        mine = [r for r in rows if r['source_code'] == code_string(code)]
        values = [float(r['fusion']) for r in mine]
        bars = ax.bar(range(1, 7), values, color=colours)
        for b, v in zip(bars, values, strict=True):
            if v > 0:
                ax.text(b.get_x() + b.get_width() / 2, v + top * 0.01, f'{v:.3f}',
                        ha='center', va='bottom', fontsize=7)
        ax.set_title(f'Source="{code_string(code)}"')
        ax.set_xticks(range(1, 7))
        ax.set_xticklabels([f'{r["point"]}\n{float(r["distance_m"]):.0f} m' for r in mine],
                           fontsize=7)
        ax.set_ylim(0, top)
        if code % 4 == 0:
            ax.set_ylabel('fusion')
    fig.suptitle('Fusion at the six measuring points (point number, distance to the target) '
                 'for each source code (GAS, RF, CALL)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    """Write DIR/fig11.csv and DIR/fig11.png."""
    rows = fusion_table(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with (out / 'fig11.csv').open('w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    _plot(rows, out / 'fig11.png')
    print('source  ' + '  '.join(f'p{i}' + ' ' * 5 for i in range(1, 7)))
    for code in range(8):
        vals = [float(r['fusion']) for r in rows if r['source_code'] == code_string(code)]
        print(f'{code_string(code)}     ' + '  '.join(f'{v:7.4f}' for v in vals))
    print(f'wrote {out / "fig11.csv"} and {out / "fig11.png"}')
    return 0
