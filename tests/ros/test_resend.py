"""A genuine beacon lost on the way to the radio (what a flood that outruns the world's reader
does: DDS drops the oldest samples of a full reader) or delivered twice changes nothing in a
lockstep run: the robot sends it again until the world steps, and the radio takes one copy.
The world's beacon handler is patched in a composed run to lose or double beacons."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from graph_helpers import our_processes, swarm

PATCHED_RUN = """
import json, sys
from swarm_fusion.ros.beacons import parse_beacon
from swarm_sim.cli import main
from swarm_sim.ros import world_node

how, argv = sys.argv[1], sys.argv[2:]
plain = world_node.WorldNode._on_raw_beacon
lost, seen = [], set()

def patched(self, raw):
    if how == 'twice':
        plain(self, raw)
        plain(self, raw)
        return
    b = parse_beacon(raw)
    if b is not None and (b.robot_id + b.step) % 16 == 0 and (b.robot_id, b.step) not in seen:
        seen.add((b.robot_id, b.step))  # the first copy never reaches the radio
        lost.append([b.robot_id, b.step])
        return
    plain(self, raw)

world_node.WorldNode._on_raw_beacon = patched
code = main(argv)
print(json.dumps({'lost': lost}))
sys.exit(code)
"""

COMMON = ['run', 'fig10_mine', '--robots', '5', '--seed', '4', '--max-steps', '200',
          '--no-plot']


@pytest.mark.parametrize(('how', 'signed'), [('lose', True), ('twice', False)])
def test_a_lost_or_doubled_beacon_changes_nothing(tmp_path: Path, how: str, signed: bool) -> None:
    key = tmp_path / 'fleet.key'
    assert swarm('keygen', str(key)).returncode == 0
    signing = ['--key', str(key)] if signed else []
    engine = swarm(*COMMON, '--engine', '--record', str(tmp_path / 'engine'))
    assert engine.returncode == 0, engine.stderr
    script = tmp_path / 'patched_run.py'
    script.write_text(PATCHED_RUN)
    out = subprocess.run([sys.executable, str(script), how, *COMMON, *signing, '--record',
                          str(tmp_path / 'run')], capture_output=True, text=True, timeout=300,
                         env=dict(os.environ))
    assert out.returncode == 0, out.stderr
    lost = json.loads(out.stdout.strip().splitlines()[-1])['lost']
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    # The graph's run is the engine's, step for step: no robot was marked lost waiting for a
    # beacon, none was heard twice.
    assert (tmp_path / 'run' / 'ground_truth.csv').read_bytes() == \
        (tmp_path / 'engine' / 'ground_truth.csv').read_bytes()
    assert summary['steps'] == 200, summary
    if how == 'lose':
        assert len(lost) >= 5, lost  # one beacon in 16 or so, each sent again after 0.5 s
        assert summary['beacons_rejected_by_radio'] == {}, summary
    else:
        assert not lost and summary['beacons_duplicate'] > 100, summary
    assert not our_processes(str(tmp_path))
