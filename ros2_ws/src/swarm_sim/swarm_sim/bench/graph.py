"""The benchmark's parts on the ROS graph: ``swarm run`` composed and ``--processes``, realtime
deadlines, the recorder's count, and a rogue's flood; each run in a child process whose
whole process tree is sampled for CPU and memory.
"""

from __future__ import annotations

import json
import math
import os
import random
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from swarm_sim.bench.machine import host_ms
from swarm_sim.bench.scenarios import tiled_mine_mapping

__all__ = ['FLOOD_CASES', 'bench_flood', 'bench_graph', 'representative']


class _TreeSampler(threading.Thread):
    """Samples CPU time and resident memory of a process and all its descendants."""

    def __init__(self, pid: int, every: float = 0.2) -> None:
        super().__init__(daemon=True)
        self.pid, self.every = pid, every
        self.samples: list[tuple[int, float, float]] = []  # (time ns, cpu s, rss MiB)
        self.stopped = threading.Event()
        self.tick = os.sysconf('SC_CLK_TCK')
        self.page_mib = os.sysconf('SC_PAGE_SIZE') / 2**20

    def _tree(self) -> list[int]:
        parent: dict[int, int] = {}
        for entry in os.scandir('/proc'):
            if entry.name.isdigit():
                try:
                    stat = Path(entry.path, 'stat').read_text()
                except OSError:
                    continue
                parent[int(entry.name)] = int(stat.rsplit(')', 1)[1].split()[1])
        tree, frontier = [self.pid], [self.pid]
        while frontier:
            frontier = [p for p, pp in parent.items() if pp in frontier]
            tree += frontier
        return tree

    def run(self) -> None:
        while not self.stopped.is_set():
            cpu = rss = 0.0
            for pid in self._tree():
                try:
                    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
                    cpu += (int(fields[11]) + int(fields[12])) / self.tick
                    rss += int(fields[21]) * self.page_mib
                except (OSError, IndexError, ValueError):
                    continue
            self.samples.append((time.time_ns(), cpu, rss))
            self.stopped.wait(self.every)

def _bag_times(bag: Path) -> tuple[list[int], dict[str, int]]:
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        clock = [c for c in reader.connections if c.topic == '/clock']
        times = [t for _, t, _ in reader.messages(connections=clock)]
        counts: dict[str, int] = {}
        for c in reader.connections:
            counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
    return times, counts

def _sampled(argv: list[str], env: dict[str, str]) -> tuple[subprocess.Popen[bytes], bytes,
                                                          _TreeSampler]:
    """Run ``argv`` to its end with its process tree's CPU and memory sampled; returns the
    finished process, its stderr and the sampler."""
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    sampler = _TreeSampler(proc.pid)
    sampler.start()
    _, err = proc.communicate()
    sampler.stopped.set()
    sampler.join()
    return proc, err, sampler

def bench_graph(n: int, steps: int, work: Path, processes: bool = False,
                mode: str = 'lockstep', scenario: str | None = None,
                strategy: str = 'fusion-pso') -> dict[str, Any]:
    """One ``swarm run`` in its own domain, measured from outside: of the tiled mine, or of a
    shipped ``scenario`` with ``n`` robots for ``steps`` steps, with ``strategy``."""
    label = f'{mode}-{"processes" if processes else "composed"}-{n}'
    run_dir = work / label
    work.mkdir(parents=True, exist_ok=True)
    if scenario is None:
        path = work / f'tiled_mine_{n}_{steps}.yaml'
        path.write_text(yaml.safe_dump(tiled_mine_mapping(n, steps), sort_keys=False))
    else:
        from swarm_sim.scenario.scenario import find_scenario

        path = find_scenario(scenario)
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.SystemRandom().randint(101, 200)),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    argv = [sys.executable, '-m', 'swarm_sim.bench.graph', '_graph', str(path), str(run_dir),
            mode, 'processes' if processes else 'composed', strategy, str(n), str(steps)]
    host = host_ms()
    t0 = time.perf_counter()
    proc, err, sampler = _sampled(argv, env)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        lines = err.decode(errors='replace').strip().splitlines()
        return {'robots': n, 'error': lines[-1] if lines else f'exit {proc.returncode}'}
    summary = json.loads((run_dir / 'summary.json').read_text())
    times, counts = _bag_times(run_dir / 'bag')
    dt = 0.1
    sim = (len(times) - 1) * dt
    span = (times[-1] - times[0]) / 1e9 if len(times) > 1 else math.nan
    t, cpu, rss = (np.array(v, dtype=float) for v in zip(*sampler.samples, strict=True))
    cpu_span = float(np.interp(times[-1], t, cpu) - np.interp(times[0], t, cpu))
    out: dict[str, Any] = {
        'robots': n, 'steps': summary.get('steps'), 'wall_s': round(wall, 2),
        'stepping_s': round(span, 3), 'rtf': round(sim / span, 3),
        'cpu_s_per_sim_s': round(cpu_span / sim, 3), 'peak_rss_mib': round(float(rss.max()), 1),
        'bag_messages': sum(counts.values()),
        'messages_per_s': round(sum(counts.values()) / span, 1), 'host_ms': host,
    }
    if 'deadline' in summary:
        out['deadline'] = summary['deadline']
    published_file = run_dir / 'published.json'
    if published_file.exists() and not processes:
        from swarm_sim.topics import run_topics

        recorded_topics = run_topics(n)
        published = {k: v for k, v in json.loads(published_file.read_text()).items()
                     if k in recorded_topics}
        missing = {k: (v, counts.get(k, 0)) for k, v in published.items()
                   if counts.get(k, 0) != v}
        out['published'] = sum(published.values())
        out['recorded'] = sum(counts.get(k, 0) for k in published)
        out['recorder_equal'] = not missing and set(counts) <= set(published)
        if missing:
            out['recorder_differences'] = dict(list(missing.items())[:5])
    return out

def representative(runs: list[dict[str, Any]], mode: str) -> dict[str, Any]:
    """One entry for repeated runs of one graph configuration: the run of the median
    real-time factor (lockstep) or the one that missed the most deadlines (realtime), with
    every run's factor; the recorder counts as equal only if it was in every run."""
    done = [r for r in runs if 'rtf' in r]
    if not done:
        return runs[0]
    if mode == 'realtime':
        pick = max(done, key=lambda r: r.get('deadline', {}).get('steps_missed', 0))
    else:
        pick = sorted(done, key=lambda r: r['rtf'])[(len(done) - 1) // 2]
    out = dict(pick, rtf_runs=[r.get('rtf') for r in runs],
               host_ms_runs=[r.get('host_ms') for r in runs])
    if 'recorder_equal' in pick:
        out['recorder_equal'] = all(r.get('recorder_equal') is True for r in runs)
    return out

def _graph_child(scenario: str, run_dir: str, mode: str, how: str, strategy: str,
                 robots: str, steps: str) -> int:
    """The measured process: ``swarm run`` with every ``publish`` call counted per topic."""
    from rclpy.publisher import Publisher

    from swarm_sim.ros.launcher import RunOptions, run
    from swarm_sim.scenario.scenario import load_scenario

    calls: dict[Publisher, int] = {}  # by publisher: its topic's name costs a call into rclpy
    plain = Publisher.publish

    def counted(self: Publisher, msg: Any) -> None:
        plain(self, msg)
        calls[self] = calls.get(self, 0) + 1

    Publisher.publish = counted  # type: ignore[method-assign]
    names: dict[Publisher, str] = {}
    plain_init = Publisher.__init__

    def named(self: Publisher, *args: Any, **kwargs: Any) -> None:
        plain_init(self, *args, **kwargs)
        names[self] = self.topic_name  # asked while the publisher is alive

    Publisher.__init__ = named  # type: ignore[method-assign]
    from swarm_sim.scenario.scenario import apply_strategy

    s = apply_strategy(load_scenario(scenario), strategy).with_overrides(
        robots=int(robots), max_steps=int(steps))
    run(s, RunOptions(mode=mode, processes=how == 'processes', record=Path(run_dir),
                      quiet=True))
    published: dict[str, int] = {}
    for pub, count in calls.items():
        published[names[pub]] = published.get(names[pub], 0) + count
    Path(run_dir, 'published.json').write_text(json.dumps(published, indent=1))
    return 0

FLOOD_CASES = ('clean', 'burn', 'flood')

def _children_cpu() -> float:
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime

def _flood_run(how: str, case: str, steps: int, work: Path, key: Path,
               other: Path) -> dict[str, Any]:
    """One signed lockstep run of fig10_mine (5 robots, seed 4) in its own domain: alone
    (``clean``), beside a process that burns CPU for 10 s from step 30 (``burn``), or beside a
    rogue that spoofs robot 1, replays genuine beacons and floods /swarm/neighbourhood for 10 s
    from step 30 (``flood``)."""
    from swarm_sim.scenario.scenario import load_scenario

    run_dir = work / f'flood-{how}-{case}-{time.time_ns()}'
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.SystemRandom().randint(101, 200)),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    rogue = None
    if case != 'clean':
        x, y = load_scenario('fig10_mine').with_overrides(robots=5, seed=4).start_poses[1][:2]
        rogue = subprocess.Popen(
            [sys.executable, '-m', 'swarm_sim.ros.rogue', '--victim', '1', '--x', str(x),
             '--y', str(y), '--other-key', str(other), '--flood-at', '30', '--flood-seconds',
             '10', *(['--burn'] if case == 'burn' else [])],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        assert rogue.stdout is not None
        if rogue.stdout.readline().strip() != 'rogue: ready':
            rogue.kill()
            return {'case': case, 'error': 'the rogue did not start'}
    argv = ['swarm', 'run', 'fig10_mine', '--robots', '5', '--seed', '4', '--max-steps',
            str(steps), '--no-plot', '--key', str(key), '--record', str(run_dir),
            *(['--processes'] if how == 'processes' else [])]
    # CPU seconds from the kernel's accounting of waited-for children (the run's processes,
    # then the rogue's), which a sampler of live processes would miss the last moments of.
    cpu0 = _children_cpu()
    proc, err, sampler = _sampled(argv, env)
    cpu_run = _children_cpu() - cpu0
    sent: dict[str, Any] = {}
    if rogue is not None:
        try:
            text = rogue.communicate(timeout=60)[0]
        except subprocess.TimeoutExpired:
            rogue.kill()
            text = rogue.communicate()[0]
        lines = text.strip().splitlines()
        sent = json.loads(lines[-1]) if lines else {}
    cpu_rogue = _children_cpu() - cpu0 - cpu_run
    if proc.returncode != 0:
        lines = err.decode(errors='replace').strip().splitlines()
        return {'case': case, 'error': lines[-1] if lines else f'exit {proc.returncode}'}
    summary = json.loads((run_dir / 'summary.json').read_text())
    return {'case': case, 'stepping_s': summary['wall_time_s'],
            'cpu_s': round(cpu_run, 2), 'rogue_cpu_s': round(cpu_rogue, 2),
            'peak_rss_mib': round(max((r for _, _, r in sampler.samples), default=math.nan), 1),
            'flood_beacons': int(sent.get('flood', 0)),
            'rejected_by_radio': sum(summary.get('beacons_rejected_by_radio', {}).values()),
            'ground_truth': (run_dir / 'ground_truth.csv').read_bytes()}

def bench_flood(how: str, repeats: int, steps: int, work: Path,
                say: Any = print) -> dict[str, Any]:
    """What a rogue's 10 s flood costs a signed lockstep run (composed or ``--processes``),
    against what a process burning CPU for the same 10 s costs it: ``repeats`` of each case,
    interleaved (clean, burn, flood, clean, ...) so that a drift of the machine's speed falls
    on all three alike; medians of the stepping time."""
    from swarm_fusion.signing import write_key

    key, other = work / f'fleet-{how}.key', work / f'rogue-{how}.key'
    for k in (key, other):
        if not k.exists():
            write_key(k)
    runs: dict[str, list[dict[str, Any]]] = {c: [] for c in FLOOD_CASES}
    for r in range(repeats):
        for case in FLOOD_CASES:
            say(f'bench: flood, {how}, {case} ({r + 1} of {repeats})')
            runs[case].append(_flood_run(how, case, steps, work, key, other))
    failed = [x for c in FLOOD_CASES for x in runs[c] if 'error' in x]
    if failed:
        return {'how': how, 'error': f"{failed[0]['case']}: {failed[0]['error']}"}
    clean_truth = runs['clean'][0]['ground_truth']

    def median(case: str, k: str) -> float:
        return round(float(np.median([x[k] for x in runs[case]])), 2)

    out: dict[str, Any] = {
        'how': how, 'robots': 5, 'steps': steps, 'repeats': repeats,
        'stepping_s': {c: [x['stepping_s'] for x in runs[c]] for c in FLOOD_CASES},
        'median_stepping_s': {c: median(c, 'stepping_s') for c in FLOOD_CASES},
        'median_cpu_s': {c: median(c, 'cpu_s') for c in FLOOD_CASES},
        'median_rogue_cpu_s': {c: median(c, 'rogue_cpu_s') for c in FLOOD_CASES[1:]},
        'peak_rss_mib': {c: max(x['peak_rss_mib'] for x in runs[c]) for c in FLOOD_CASES},
        'flood_beacons': [x['flood_beacons'] for x in runs['flood']],
        'rejected_by_radio': [x['rejected_by_radio'] for x in runs['flood']],
        'ground_truth_equal': all(x['ground_truth'] == clean_truth
                                  for c in FLOOD_CASES for x in runs[c]),
    }
    m = out['median_stepping_s']
    out['burn_over_clean'] = round(m['burn'] / m['clean'], 3)
    out['flood_over_clean'] = round(m['flood'] / m['clean'], 3)
    out['flood_over_burn'] = round(m['flood'] / m['burn'], 3)
    return out


if __name__ == '__main__' and len(sys.argv) == 9 and sys.argv[1] == '_graph':
    sys.exit(_graph_child(*sys.argv[2:9]))
