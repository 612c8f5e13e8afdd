"""With signing on, a rogue that spoofs a real robot's id, replays genuine beacons and floods
/swarm/neighbourhood for 10 s changes nothing: the same ground truth as the clean run, and no
process's memory grows past 1.5 times the clean run's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from graph_helpers import our_processes, swarm

STEPS = '1000'


class PeakRss(threading.Thread):
    """Peak resident memory (MiB) of every process below ``pid``, by its name in the run."""

    def __init__(self, pid: int) -> None:
        super().__init__(daemon=True)
        self.pid, self.peaks, self.stopped = pid, {}, threading.Event()

    def _tree(self) -> list[int]:
        out, todo = [], [self.pid]
        while todo:
            p = todo.pop()
            out.append(p)
            try:
                for t in os.listdir(f'/proc/{p}/task'):
                    with open(f'/proc/{p}/task/{t}/children') as f:
                        todo += [int(c) for c in f.read().split()]
            except OSError:
                pass
        return out

    @staticmethod
    def _process_name(pid: int, root: int) -> str | None:
        try:
            with open(f'/proc/{pid}/cmdline') as f:
                argv = f.read().split('\0')
        except OSError:
            return None
        if pid == root:
            return 'launcher'
        if Path(argv[0]).name.startswith('python') and len(argv) > 1:
            argv = argv[1:]  # a script: name it by the script
        ns = [a for a in argv if a.startswith('__ns:=')]
        return Path(argv[0]).name + (f' {ns[0][6:]}' if ns else '') if argv[0] else None

    def run(self) -> None:
        while not self.stopped.is_set():
            for p in self._tree():
                name = self._process_name(p, self.pid)
                try:
                    with open(f'/proc/{p}/status') as f:
                        rss = next(int(line.split()[1]) for line in f if
                                   line.startswith('VmRSS:')) / 1024
                except (OSError, StopIteration):
                    continue
                if name is not None:
                    self.peaks[name] = max(self.peaks.get(name, 0.0), rss)
            time.sleep(0.1)


def _run(argv: list[str]) -> tuple[subprocess.CompletedProcess[str], dict[str, float]]:
    proc = subprocess.Popen(['swarm', *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=dict(os.environ))
    sampler = PeakRss(proc.pid)
    sampler.start()
    out, err = proc.communicate(timeout=600)
    sampler.stopped.set()
    sampler.join()
    return subprocess.CompletedProcess(argv, proc.returncode, out, err), sampler.peaks


def _genuine(bag: Path, key: Path) -> list[tuple[int, int]]:
    """(sender, step) of every /swarm/neighbourhood beacon in ``bag`` signed with ``key``, once
    each (a replay of a genuine beacon is recorded too, as the network carried it)."""
    from rosbags.rosbag2 import Reader
    from swarm_fusion.ros.beacons import BeaconSigner, parse_beacon
    from swarm_fusion.signing import load_key

    signer = BeaconSigner(load_key(key))
    out = set()
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic == '/swarm/neighbourhood']
        for _, _, raw in r.messages(connections=conns):
            b = parse_beacon(bytes(raw))
            if b is not None and signer.raw_rejection(b) in (None, 'replayed'):
                out.add((b.robot_id, b.step))
    return sorted(out)


@pytest.mark.parametrize('how', ['composed', 'processes'])
def test_a_rogue_changes_nothing_when_beacons_are_signed(tmp_path: Path, how: str) -> None:
    from swarm_sim.scenario.scenario import load_scenario

    key, other = tmp_path / 'fleet.key', tmp_path / 'rogue.key'
    for k in (key, other):
        assert swarm('keygen', str(k)).returncode == 0
    common = ['run', 'fig10_mine', '--robots', '5', '--seed', '4', '--max-steps', STEPS,
              '--no-plot', '--key', str(key), *(['--processes'] if how == 'processes' else [])]
    clean, clean_rss = _run([*common, '--record', str(tmp_path / 'clean')])
    assert clean.returncode == 0, clean.stderr
    # Robot 1's start: a spoof from there is plausible in every way but its signature.
    x, y = load_scenario('fig10_mine').with_overrides(robots=5, seed=4).start_poses[1][:2]
    rogue = subprocess.Popen([sys.executable, '-m', 'swarm_sim.ros.rogue', '--victim', '1',
                              '--x', str(x), '--y', str(y), '--other-key', str(other),
                              '--flood-at', '30', '--flood-seconds', '10'],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=dict(os.environ))
    try:
        assert rogue.stdout is not None and rogue.stdout.readline().strip() == 'rogue: ready'
        attacked, attacked_rss = _run([*common, '--record', str(tmp_path / 'attacked')])
        sent = json.loads(rogue.communicate(timeout=60)[0].strip().splitlines()[-1])
    finally:
        if rogue.poll() is None:
            rogue.kill()
    assert attacked.returncode == 0, attacked.stderr
    genuine = _genuine(tmp_path / 'clean' / 'bag', key)
    # A flood: 10 s of it, more beacons than the whole run's own (how many more depends on
    # how fast this machine publishes while the run takes the other core).
    assert sent['flood_s'] >= 9.9 and sent['flood'] > len(genuine), (sent, len(genuine))
    # It spoofs and replays on every step it sees, during its flood window too (step 30 on,
    # 10 s of wall time, which can be all the rest of a 1,000-step run since the graph got
    # faster): on every step before the flood at least.
    assert sent['spoofed'] >= 30 - sent['first_step'] and sent['replayed'] > 30, sent
    # (d) the same run, byte for byte
    assert (tmp_path / 'attacked' / 'ground_truth.csv').read_bytes() == \
        (tmp_path / 'clean' / 'ground_truth.csv').read_bytes()
    summary = json.loads((tmp_path / 'attacked' / 'summary.json').read_text())
    radio = summary['beacons_rejected_by_radio']
    assert radio.get('unsigned', 0) > 0 and radio.get('wrong key', 0) > 0, radio
    # A replay of a beacon its sender has since superseded is rejected as replayed (one of
    # the sender's newest is a duplicate the radio already took; whether the rogue replayed a
    # stale one depends on which beacons it heard before its flood swamped its own reader).
    if sent['stale']:
        assert radio.get('replayed', 0) > 0, (radio, sent)
    # The recorder lost none of the run's own beacons: every genuine one of the clean run is
    # in the attacked run's bag too (besides what the rogue sent).
    assert _genuine(tmp_path / 'attacked' / 'bag', key) == genuine
    # (e) no process grew past 1.5 times its clean peak
    walls = [json.loads((tmp_path / r / 'summary.json').read_text())['wall_time_s']
             for r in ('clean', 'attacked')]
    print(f'{how}: stepping {walls[0]} s clean, {walls[1]} s attacked; peak RSS MiB clean '
          f'{clean_rss} attacked {attacked_rss}; rogue sent {sent}; radio rejected {radio}')
    for name, peak in clean_rss.items():
        # (A process seen below 10 MiB is no node but the `swarm` wrapper's shell caught on its
        # way to exec: its size is where it was caught, not what it grew to.)
        if name in attacked_rss and peak >= 10.0:
            assert attacked_rss[name] <= 1.5 * peak, (name, peak, attacked_rss[name])
    assert not our_processes(str(tmp_path))
