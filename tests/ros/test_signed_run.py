"""A run with a fleet key: every robot's beacons signed and relayed, the run the same as
unsigned, the key nowhere in the run folder; bad key files are one line."""

from __future__ import annotations

import json
import os
from pathlib import Path

from graph_helpers import swarm


def test_a_signed_run_is_the_unsigned_run_and_keeps_the_key_out(tmp_path: Path) -> None:
    key = tmp_path / 'fleet.key'
    assert swarm('keygen', str(key)).returncode == 0
    common = ['run', 'fig10_mine', '--robots', '3', '--seed', '4', '--max-steps', '300',
              '--no-plot']
    signed = swarm(*common, '--key', str(key), '--record', str(tmp_path / 'signed'))
    assert signed.returncode == 0, signed.stderr
    plain = swarm(*common, '--record', str(tmp_path / 'plain'))
    assert plain.returncode == 0, plain.stderr
    assert (tmp_path / 'signed' / 'ground_truth.csv').read_bytes() == \
        (tmp_path / 'plain' / 'ground_truth.csv').read_bytes()
    s = json.loads((tmp_path / 'signed' / 'summary.json').read_text())
    assert s['signing'].startswith('HMAC-SHA256, key id ')
    assert s['beacons_rejected_by_radio'] == {} and s['beacons_delivered'] > 0
    assert json.loads((tmp_path / 'plain' / 'summary.json').read_text())['signing'] \
        .startswith('off')
    secret = key.read_text().strip().encode()
    for path in (tmp_path / 'signed').rglob('*'):
        if path.is_file():
            assert secret not in path.read_bytes(), path
    assert str(key.resolve()) in (tmp_path / 'signed' / 'params.yaml').read_text()


def test_bad_key_files_are_one_line(tmp_path: Path) -> None:
    loose = tmp_path / 'loose.key'
    loose.write_text('ab' * 32 + '\n')
    os.chmod(loose, 0o644)
    short = tmp_path / 'short.key'
    short.write_text('ab' * 8 + '\n')
    os.chmod(short, 0o600)
    never = ['--record', str(tmp_path / 'never')]
    # Every problem with swarm run; swarm world and swarm robot check the key the same way.
    for command, key, problem in (
            (['run', 'fig10_mine', *never], tmp_path / 'missing.key', 'no such key file'),
            (['run', 'fig10_mine', *never], loose, 'readable by others'),
            (['run', 'fig10_mine', *never], short, 'a key is 32 bytes'),
            (['world', 'fig10_mine', *never], loose, 'readable by others'),
            (['robot', 'fig10_mine', '--id', '0'], short, 'a key is 32 bytes')):
        out = swarm(*command, '--key', str(key))
        assert out.returncode == 2, (command, out.stderr)
        assert out.stderr.count('\n') == 1 and problem in out.stderr, out.stderr
    assert not (tmp_path / 'never').exists()
    assert swarm('keygen', str(loose)).returncode == 2  # never overwritten
