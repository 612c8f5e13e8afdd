"""Checks of the graph's start and of Ctrl-C, run as a user would, many times over
(``scripts/check-starts``): the measured counts go to ``<out>/starts.json`` and a table is
printed. Nothing here is a test (each takes minutes); ``tests/ros/test_start_inputs.py`` and
``tests/ros/test_interrupt.py`` are their quick counterparts.

* ``start``: ``--processes`` runs of 10 robots started back to back, a few steps each: how many
  lost a robot at the start (a robot never matched before step 0 is marked lost after the
  start timeout).
* ``interrupt``: Ctrl-C at random moments (0.5 s to 20 s after the start) of composed and
  ``--processes`` runs: whether each exited 130, left a bag that opens and a ``summary.json``,
  printed only files that exist, and left no process behind.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from swarm_sim.bench.machine import machine
from swarm_sim.ros.run_end import bag_opens

__all__ = ['interrupt_check', 'main', 'say', 'start_check']


def _left(marker: str) -> list[str]:
    """Live processes whose command line mentions ``marker``."""
    out = subprocess.run(['pgrep', '-af', marker], capture_output=True, text=True, check=False)
    return [line for line in out.stdout.splitlines() if 'pgrep' not in line]


def start_check(work: Path, runs: int = 20, robots: int = 10, steps: int = 20,
                say: Any = print) -> dict[str, Any]:
    """``runs`` ``--processes`` runs of ``robots`` robots, ``steps`` steps each, back to
    back: the robots each lost at the start (none expected)."""
    out: list[dict[str, Any]] = []
    for k in range(runs):
        run_dir = work / f'start{k}'
        t0 = time.monotonic()
        done = subprocess.run(
            ['swarm', 'run', 'fig10_mine', '--robots', str(robots), '--max-steps', str(steps),
             '--processes', '--record', str(run_dir), '--no-plot', '--seed', str(k + 1)],
            capture_output=True, text=True, timeout=600, check=False)
        summary = json.loads((run_dir / 'summary.json').read_text()) \
            if (run_dir / 'summary.json').exists() else {}
        lost = summary.get('robots_lost', None)
        out.append({'run': k, 'returncode': done.returncode, 'steps': summary.get('steps'),
                    'robots_lost': lost, 'wall_s': round(time.monotonic() - t0, 2)})
        say(f'start {k + 1}/{runs}: exit {done.returncode}, steps {summary.get("steps")}, '
            f'lost {lost}')
    bad = [r for r in out if r['returncode'] != 0 or r['robots_lost'] != []]
    return {'runs': runs, 'robots': robots, 'steps': steps, 'lost_a_robot': len(bad),
            'each': out}


def _interrupt_once(run_dir: Path, processes: bool, after: float) -> dict[str, Any]:
    # A run that cannot end by itself within the 20 s: the paper's strategy on mine_roadway
    # never finds the miner in its 6,000 steps (docs/reproductions.md), which take longer.
    argv = ['swarm', 'run', 'mine_roadway', '--strategy', 'fusion-pso', '--record', str(run_dir),
            '--no-plot']
    if processes:
        argv.append('--processes')
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(after)
    proc.send_signal(signal.SIGINT)
    try:
        text, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        text, err = proc.communicate()
    named = [line.split()[1] for line in text.splitlines() if line.startswith('bag:')]
    summary = json.loads((run_dir / 'summary.json').read_text()) \
        if (run_dir / 'summary.json').exists() else None
    time.sleep(0.5)  # what a child does after its parent: none may be left
    return {'processes': processes, 'after_s': round(after, 2), 'returncode': proc.returncode,
            'traceback': 'Traceback' in err, 'bag_opens': bag_opens(run_dir / 'bag'),
            'summary': summary is not None,
            'steps': None if summary is None else summary.get('steps'),
            'printed_files_exist': all(Path(p).exists() for p in named),
            'processes_left': len(_left(str(run_dir)))}


def interrupt_check(work: Path, moments: int = 20, seed: int = 1,
                    say: Any = print) -> dict[str, Any]:
    """Ctrl-C ``moments`` times at random moments from 0.5 s to 20 s after the start, of
    composed and of ``--processes`` runs each."""
    rng = random.Random(seed)
    out: list[dict[str, Any]] = []
    for processes in (False, True):
        for k in range(moments):
            after = rng.uniform(0.5, 20.0)
            r = _interrupt_once(work / f'int{int(processes)}-{k}', processes, after)
            out.append(r)
            say(f"interrupt {'processes' if processes else 'composed'} {k + 1}/{moments} at "
                f"{after:.1f} s: exit {r['returncode']}, bag opens {r['bag_opens']}, steps "
                f"{r['steps']}, left {r['processes_left']}")
    whole = [r for r in out if r['returncode'] == 130 and not r['traceback'] and r['bag_opens']
             and r['summary'] and r['printed_files_exist'] and not r['processes_left']]
    return {'moments': moments, 'seed': seed, 'runs': len(out), 'whole': len(whole),
            'each': out}


def say(text: str) -> None:
    """Progress, on stderr."""
    print(text, file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    """``scripts/check-starts``: both checks, their counts in ``<out>/starts.json``."""
    p = argparse.ArgumentParser(prog='check-starts', description=__doc__.split('\n\n')[0])
    p.add_argument('--runs', type=int, default=20, help='start checks (default 20)')
    p.add_argument('--moments', type=int, default=20,
                   help='Ctrl-C moments per driver (default 20)')
    p.add_argument('--out', type=Path, default=Path('bench'), help='folder of starts.json')
    args = p.parse_args(argv)
    os.environ.pop('ROS_DOMAIN_ID', None)  # each run picks a private domain of its own
    with tempfile.TemporaryDirectory(prefix='swarm-starts-') as tmp:
        work = Path(tmp)
        result = {'machine': machine(), 'start': start_check(work, args.runs, say=say),
                  'interrupt': interrupt_check(work, args.moments, say=say)}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / 'starts.json').write_text(json.dumps(result, indent=2) + '\n')
    s, i = result['start'], result['interrupt']
    print(f"start: {s['runs']} --processes runs of {s['robots']} robots: "
          f"{s['lost_a_robot']} lost a robot at the start")
    print(f"interrupt: {i['runs']} runs (composed and --processes, Ctrl-C at 0.5-20 s): "
          f"{i['whole']} left a whole run folder, exit 130, no process")
    print(f'wrote {args.out / "starts.json"}')
    return 0 if s['lost_a_robot'] == 0 and i['whole'] == i['runs'] else 1


if __name__ == '__main__':
    sys.exit(main())
