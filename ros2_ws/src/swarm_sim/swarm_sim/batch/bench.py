"""``swarm bench``: how fast the batch engine and the ROS graph run, and how cost grows with N.

Every figure is measured on the machine it runs on and written to ``bench/results.json`` with
that machine's description; a markdown table is printed. Nothing here is a test: no duration
is asserted anywhere.

The scenario grows with the swarm at constant robot density: the paper's Fig. 10 mine section
(30 m x 30 m of 3 m roadways, ``fig10_mine``) tiled into a square of ``ceil(N / 5)`` sections,
five robots per section as in the demo, all 16 rays, the three signals, fusion, PSO and APF at
dt = 0.1 s. The miner is in the middle section with a 1 cm capture radius, so that no run ends
early and every run steps the same count.

Parts (``--quick`` runs a small subset of each, for CI):

* engine: steps per second and real-time factor (steps/s x dt) of :func:`simulate`, N = 10,
  100, 1,000, 10,000, and where the time of a step goes (from a second, timed run of the same
  steps: the timers would slow the first);
* rays: rays per second of the vectorised kernel and of the plain per-ray loop, same poses;
* graph: ``swarm run`` lockstep composed (N = 3, 10, 30, 50) and ``--processes`` (N = 3, 10):
  real-time factor between the first and the last step (from the bag's receive times), CPU
  seconds per simulated second and peak resident memory of the whole process tree; each
  three times (a run's speed varies by +-15 % on a shared 2-core host): the run of the
  median real-time factor is reported, with all three (``rtf_runs``);
* realtime: ``--mode realtime`` N = 10, 30, three times each: the run that missed the most
  dt deadlines is reported;
* recorder: in every composed run, messages published (every ``publish`` call in the process is
  counted) against messages in the bag, per topic;
* sweep: the wall time of many small runs through :func:`run_batch` on every core, as users
  run them: 100 runs of 10 robots x 3,000 steps (the tiled scenario, so that every run steps
  the same count), and ``swarm paper table4`` (40 runs of 3-10 robots on ``fig10_mine``).
"""

from __future__ import annotations

import json
import math
import os
import platform
import random
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from swarm_sim.scenario.scenario import Scenario, scenario_from_mapping
from swarm_sim.world.maps import FIG10_GRID

__all__ = ['Plan', 'format_table', 'machine', 'plan', 'run_benchmarks', 'tiled_mine',
           'tiled_mine_mapping']

ROBOTS_PER_SECTION = 5
SECTION = 30.0  # m, fig10 at 3 m a cell


def tiled_mine_mapping(n: int, steps: int) -> dict[str, Any]:
    """The scenario (as YAML data) of ``n`` robots in ``ceil(n / 5)`` tiled Fig. 10 sections."""
    sections = math.ceil(n / ROBOTS_PER_SECTION)
    cols = math.ceil(math.sqrt(sections))
    rows = math.ceil(sections / cols)
    grid = [line * cols for _ in range(rows) for line in FIG10_GRID]
    width, height = SECTION * cols, SECTION * rows
    target = [(cols // 2) * SECTION + 25.5, (rows - 1 - rows // 2) * SECTION + 22.5]
    return {
        'name': f'tiled_mine_{n}',
        'description': f'{rows} x {cols} Fig. 10 sections, {n} robots (benchmark)',
        'seed': 1,
        'map': {'grid': grid, 'resolution': 3.0, 'origin': [0.0, 0.0]},
        'target': {'position': target, 'capture_radius': 0.01},
        'signals': {'wind_direction': -2.236, 'sample_period': 0.4},
        'robots': {'count': n, 'radius': [0.3], 'v_max': 1.0, 'omega_max': 2.0,
                   'sensor_range': 1.5, 'start_region': [0.5, 0.5, width - 0.5, height - 0.5]},
        'comm_range': 15.0,
        'run': {'dt': 0.1, 'max_steps': steps},
    }


def tiled_mine(n: int, steps: int) -> Scenario:
    """:func:`tiled_mine_mapping` validated."""
    return scenario_from_mapping(tiled_mine_mapping(n, steps), Path(f'tiled_mine_{n}.yaml'))


# --- what to run ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Plan:
    """Sizes and step counts of one benchmark run."""

    engine: tuple[tuple[int, int], ...]  # (N, steps)
    ray_robots: int
    composed: tuple[tuple[int, int], ...]
    processes: tuple[tuple[int, int], ...]
    realtime: tuple[tuple[int, int], ...]
    sweep: tuple[int, int, int]  # (runs, robots, steps)
    table4: bool  # time swarm paper table4
    flood: tuple[int, int]  # (repeats, steps) of each flood comparison (0: none)
    graph_repeats: int = 1  # runs of each graph and realtime configuration


def plan(quick: bool) -> Plan:
    """The full plan, or the quick one (under a minute, for CI)."""
    if quick:
        return Plan(engine=((10, 100), (100, 50)), ray_robots=20, composed=((3, 60),),
                    processes=(), realtime=((3, 30),), sweep=(4, 5, 100), table4=False,
                    flood=(0, 0))
    return Plan(engine=((10, 3000), (100, 1000), (1000, 150), (10000, 40)), ray_robots=100,
                composed=((3, 400), (10, 300), (30, 150), (50, 100)),
                processes=((3, 300), (10, 200)), realtime=((10, 200), (30, 200)),
                sweep=(100, 10, 3000), table4=True, flood=(3, 1500), graph_repeats=3)


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                cpu = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    mem = 0.0
    try:
        kb = next(int(line.split()[1]) for line in Path('/proc/meminfo').read_text().splitlines()
                  if line.startswith('MemTotal'))
        mem = kb / 2**20
    except (OSError, StopIteration):
        pass
    return {'cpu': cpu, 'cores': os.cpu_count(), 'memory_gib': round(mem, 1),
            'python': platform.python_version(), 'numpy': np.__version__,
            'kernel': platform.release(), 'date': time.strftime('%Y-%m-%d %H:%M:%S'),
            'host_ms': host_ms()}


def host_ms(loops: int = 5) -> float:
    """How fast this host runs Python right now: the median wall time (ms) of a fixed loop of
    integer arithmetic (the interpreter work that dominates a graph step), over ``loops`` runs.
    On a shared 2-core host the same loop took from 157 to 264 ms within one hour; a graph
    figure is read beside the ``host_ms`` measured just before it (higher: a busier host)."""
    def once() -> float:
        t, acc = time.perf_counter(), 0
        for i in range(1_000_000):
            acc += i * i % 7
        return (time.perf_counter() - t) * 1e3
    return round(float(np.median([once() for _ in range(loops)])), 1)


# --- engine and rays ---------------------------------------------------------------------------


def bench_engine(n: int, steps: int) -> dict[str, Any]:
    """One engine run of ``steps`` steps with ``n`` robots, timed per phase."""
    from swarm_sim.batch.engine import simulate
    from swarm_sim.world.timing import Phases

    t0 = time.perf_counter()
    s = tiled_mine(n, steps)
    build = time.perf_counter() - t0
    # A process loads each compiled kernel from numba's cache on its first call (a few tenths
    # of a second in all, once): a short run first, long enough to send, hear and elect
    # beacons, so that the rate is the stepping's.
    simulate(tiled_mine(n, 30 if n <= 1000 else 3))
    # The rate: runs as users run them, nothing timed inside; the median of three (this kind
    # of virtual machine varies by 10-20 % from one run to the next with its host's load).
    walls, host = [], host_ms()
    for _ in range(3):
        t0 = time.perf_counter()
        result = simulate(s)
        walls.append(time.perf_counter() - t0)
    wall = sorted(walls)[1]
    # Where a step's time goes: the same run again with its phases timed (the timers cost a
    # little, so the shares come from this run and the rate from the first).
    phases = Phases(enabled=True)
    t0 = time.perf_counter()
    simulate(s, phases=phases)
    timed = time.perf_counter() - t0
    per_step = {k: round(1e3 * v / result.steps, 3) for k, v in phases.seconds.items()}
    per_step['other'] = round(1e3 * timed / result.steps - sum(per_step.values()), 3)
    rate = result.steps / wall
    return {'robots': n, 'steps': result.steps, 'map_m': list(s.grid.bounds[2:]),
            'build_s': round(build, 3), 'wall_s': round(wall, 3),
            'rtf_of_three': sorted(round(result.steps / w * s.run.dt, 3) for w in walls),
            'steps_per_s': round(rate, 2), 'rtf': round(rate * s.run.dt, 3),
            'robot_steps_per_s': round(rate * n), 'ms_per_step': per_step,
            'contacts': result.contacts, 'host_ms': host}


def bench_rays(n: int, repeats: int = 20) -> dict[str, Any]:
    """Rays per second of :func:`cast_rays` and :func:`cast_rays_loop` on the same poses."""
    from swarm_sim.world.rays import cast_rays, cast_rays_loop

    s = tiled_mine(n, 1)
    poses, radii, reach = s.start_poses, s.radii, s.robots.sensor_range
    t0 = time.perf_counter()
    for _ in range(repeats):
        fast = cast_rays(s.grid, poses, radii, reach)
    vec = (time.perf_counter() - t0) / repeats
    t0 = time.perf_counter()
    slow = cast_rays_loop(s.grid, poses, radii, reach)
    loop = time.perf_counter() - t0
    rays = poses.shape[0] * 16
    same = (fast == slow) | (np.isinf(fast) & np.isinf(slow))
    with np.errstate(invalid='ignore'):
        diff = np.where(same, 0.0, np.abs(fast - slow))
    return {'robots': n, 'rays': rays, 'vectorised_rays_per_s': round(rays / vec),
            'loop_rays_per_s': round(rays / loop), 'speedup': round(loop / vec, 1),
            'max_difference_m': float(np.nan_to_num(diff, nan=np.inf).max())}


# --- the ROS graph -------------------------------------------------------------------------------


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
    argv = [sys.executable, '-m', 'swarm_sim.batch.bench', '_graph', str(path), str(run_dir),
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
        from swarm_sim.ros.topics import run_topics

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


def _representative(runs: list[dict[str, Any]], mode: str) -> dict[str, Any]:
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


# --- the roadway fields ------------------------------------------------------------------------


def bench_fields(name: str = 'mine_roadway') -> dict[str, Any]:
    """Setting up a scenario's roadway signal fields: solved from nothing (both caches empty),
    then again from the disk cache (as a new process, or the next run, has them)."""
    import tempfile

    from swarm_sim.scenario.scenario import load_scenario
    from swarm_sim.world import fields

    saved, env = dict(fields._MEMORY), os.environ.get('SWARM_CACHE')
    with tempfile.TemporaryDirectory() as cache:
        os.environ['SWARM_CACHE'] = cache
        try:
            fields._MEMORY.clear()
            s = load_scenario(name)  # warms imports, the map and the kernels
            fields._MEMORY.clear()
            for path in Path(cache).glob('*.npz'):
                path.unlink()
            t0 = time.perf_counter()
            first = fields.signal_fields(s.grid, s.signals)
            solve = time.perf_counter() - t0
            fields._MEMORY.clear()
            t0 = time.perf_counter()
            again = fields.signal_fields(s.grid, s.signals)
            cached = time.perf_counter() - t0
        finally:
            fields._MEMORY.clear()
            fields._MEMORY.update(saved)
            if env is None:
                os.environ.pop('SWARM_CACHE', None)
            else:
                os.environ['SWARM_CACHE'] = env
    assert first is not None and again is not None
    h, w = s.grid.shape
    return {'scenario': name, 'grid': f'{w} x {h} cells of {s.grid.resolution} m',
            'free_cells': first.cells, 'setup_s': round(solve, 4),
            'cached_s': round(cached, 4), 'from': again.cached}


# --- a rogue's flood -----------------------------------------------------------------------------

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


# --- all of it -----------------------------------------------------------------------------------


def bench_sweep(runs: int, n: int, steps: int, work: Path, jobs: int) -> dict[str, Any]:
    """Wall time of ``runs`` runs of ``n`` robots x ``steps`` steps (fusion-pso on the tiled
    scenario, seeds 1..runs) through :func:`run_batch` on ``jobs`` processes."""
    from swarm_sim.batch.batch import Job, run_batch

    path = work / f'sweep_{n}.yaml'
    path.write_text(yaml.safe_dump(tiled_mine_mapping(n, steps), sort_keys=False))
    batch = [Job(str(path), 'fusion-pso', n, seed) for seed in range(1, runs + 1)]
    t0 = time.perf_counter()
    rows = run_batch(batch, jobs, desc='bench sweep')
    wall = time.perf_counter() - t0
    stepped = sum(int(r['steps']) for r in rows)
    return {'runs': runs, 'robots': n, 'steps': steps, 'jobs': jobs, 'wall_s': round(wall, 2),
            'run_steps_per_s': round(stepped / wall)}


def bench_table4(work: Path, jobs: int) -> float:
    """Wall time (s) of ``swarm paper table4`` as shipped (40 runs), on ``jobs`` processes."""
    import argparse
    import contextlib
    import io

    from swarm_sim.paper import table4

    # The command's own parser, so that every option it has gets its default.
    parser = argparse.ArgumentParser()
    table4.add_arguments(parser)
    args = parser.parse_args(['--repeats', '10', '--seed', '1', '--jobs', str(jobs),
                              '--scenario', 'fig10_mine'])
    args.out = str(work / 'table4')
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        table4.run(args)
    return round(time.perf_counter() - t0, 2)


#: The parts of the benchmark, for ``swarm bench --only``.
PARTS = ('engine', 'rays', 'fields', 'graph', 'realtime', 'sweep', 'flood', 'robust')


def run_benchmarks(quick: bool, out: Path, say: Any = print,
                   only: tuple[str, ...] = PARTS) -> dict[str, Any]:
    """Run the plan (the parts in ``only``), write ``out/results.json``; returns the results.
    With some parts only, the other parts' figures already in ``out/results.json`` are kept,
    and ``dates`` says when each part was measured."""
    import shutil

    p = plan(quick)
    work = out / 'work'
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    results: dict[str, Any] = {}
    if set(only) != set(PARTS) and (out / 'results.json').exists():
        results = json.loads((out / 'results.json').read_text())
    now = machine()
    dates = results.get('dates') or dict.fromkeys(
        (k for k in PARTS if k in results or (k == 'graph' and 'graph_composed' in results)),
        results.get('machine', now)['date'])
    results.update({'quick': quick, 'machine': now})
    if 'engine' in only:
        results['engine'] = []
        for n, steps in p.engine:
            say(f'bench: engine, {n} robots, {steps} steps')
            results['engine'].append(bench_engine(n, steps))
    if 'rays' in only:
        say(f'bench: rays, {p.ray_robots} robots')
        results['rays'] = bench_rays(p.ray_robots)
    if 'fields' in only:
        say('bench: roadway fields of mine_roadway')
        results['fields'] = bench_fields()
    every = (('graph_composed', p.composed, False, 'lockstep'),
             ('graph_processes', p.processes, True, 'lockstep'),
             ('realtime', p.realtime, False, 'realtime'))
    parts = [part for part in every
             if ('realtime' if part[3] == 'realtime' else 'graph') in only]
    configs = [(key, n, steps, processes, mode) for key, sizes, processes, mode in parts
               for n, steps in sizes]
    repeated: dict[tuple[str, int], list[dict[str, Any]]] = {}
    # Round by round, every configuration once a round: a slow spell of a shared host then
    # falls on all of them alike, not on the three runs of one.
    for r in range(p.graph_repeats):
        for key, n, steps, processes, mode in configs:
            say(f'bench: graph {mode} {"processes" if processes else "composed"}, {n} '
                f'robots, {steps} steps (round {r + 1} of {p.graph_repeats})')
            repeated.setdefault((key, n), []).append(
                bench_graph(n, steps, work / f'run{r}', processes, mode))
    for key, *_ in parts:
        results[key] = [_representative(repeated[(key, n)], mode)
                        for k, n, _steps, _processes, mode in configs if k == key]
    if 'sweep' in only:
        runs, n, steps = p.sweep
        jobs = os.cpu_count() or 1
        say(f'bench: sweep, {runs} runs of {n} robots x {steps} steps on {jobs} processes')
        sweep = bench_sweep(runs, n, steps, work, jobs)
        if runs == 100 and n == 10 and steps == 3000:
            sweep['runs100_wall_s'] = sweep['wall_s']
        if p.table4:
            say(f'bench: sweep, swarm paper table4 on {jobs} processes')
            sweep['table4_wall_s'] = bench_table4(work, jobs)
        results['sweep'] = sweep
    repeats, steps = p.flood
    if 'flood' in only and repeats:
        results['flood'] = [bench_flood(how, repeats, steps, work, say)
                            for how in ('composed', 'processes')]
    if 'robust' in only:
        from swarm_sim.batch.bench_robust import bench_robust

        results['robust_fusion'] = bench_robust(work / 'robust', quick, say)
    composed = [r for r in results.get('graph_composed', []) if 'messages_per_s' in r]
    if composed and 'graph' in only:
        top = max(composed, key=lambda r: r['messages_per_s'])
        results['recorder'] = {k: top.get(k) for k in
                               ('robots', 'messages_per_s', 'published', 'recorded',
                                'recorder_equal')}
    for part in only:
        dates[part] = now['date']
    results['dates'] = dates
    out.mkdir(parents=True, exist_ok=True)
    (out / 'results.json').write_text(json.dumps(results, indent=2) + '\n')
    shutil.rmtree(work, ignore_errors=True)
    return results


def format_table(r: dict[str, Any]) -> str:
    """The results as markdown."""
    m = r['machine']
    lines = [f"Machine: {m['cpu']}, {m['cores']} cores, {m['memory_gib']} GiB, Python "
             f"{m['python']}, numpy {m['numpy']}; {m['date']}{' (quick)' if r['quick'] else ''}"
             + (f"; host loop {m['host_ms']:g} ms at the start (see host_ms)"
                if 'host_ms' in m else ''),
             *([f"Measured: {', '.join(f'{k} {v}' for k, v in r['dates'].items())}"]
               if len(set(r.get('dates', {}).values())) > 1 else []),
             '', '| engine, N | steps | steps/s | real-time factor (median of 3) | of the 3 '
             '| ms/step: rays | signals | radio | fusion | PSO/APF | kinematics | other |',
             '|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|']
    for e in r.get('engine', []):
        ph = e['ms_per_step']
        three = ', '.join(f'{v:,.1f}' for v in e.get('rtf_of_three', ()))
        lines.append(f"| {e['robots']:,} | {e['steps']} | {e['steps_per_s']:,} | "
                     f"{e['rtf']:g}x | {three} | " + ' | '.join(
                         f'{ph.get(k, 0.0):.2f}' for k in
                         ('rays', 'signals', 'radio', 'fusion', 'pso_apf', 'kinematics',
                          'other')) + ' |')
    ray = r.get('rays')
    lines += ['', f"Rays ({ray['rays']} rays, {ray['robots']} robots): vectorised "
              f"{ray['vectorised_rays_per_s']:,} rays/s, per-ray loop {ray['loop_rays_per_s']:,}"
              f" rays/s ({ray['speedup']}x); largest difference {ray['max_difference_m']:.2g} m"
              if ray else '',
              '', f"Roadway fields ({r['fields']['scenario']}, {r['fields']['grid']}, "
              f"{r['fields']['free_cells']:,} free): set up from nothing in "
              f"{r['fields']['setup_s']:.3f} s, from the cache in {r['fields']['cached_s']:.3f} s"
              if 'fields' in r else '',
              '', '| graph (lockstep) | N | real-time factor (median run) | CPU s per sim s '
              '| peak RSS (MiB) '
              '| messages/s | published = recorded | host loop ms (before each run) |',
              '|---|---:|---:|---:|---:|---:|---|---|']
    for key, label in (('graph_composed', 'composed'), ('graph_processes', 'processes')):
        for g in r.get(key, []):
            if 'error' in g:
                lines.append(f"| {label} | {g['robots']} | failed: {g['error']} | | | | | |")
                continue
            rec = ('yes' if g['recorder_equal'] else 'NO') + \
                f" ({g['published']:,} / {g['recorded']:,})" if 'published' in g else 'n/a'
            runs = g.get('rtf_runs', [])
            spread = f" (of {', '.join(f'{v:g}' for v in runs)})" if len(runs) > 1 else ''
            lines.append(f"| {label} | {g['robots']} | {g['rtf']:g}x{spread} | "
                         f"{g['cpu_s_per_sim_s']:g} | {g['peak_rss_mib']:g} | "
                         f"{g['messages_per_s']:,} | {rec} | "
                         f"{', '.join(f'{v:g}' for v in g.get('host_ms_runs', ())) or '-'} |")
    sw = r.get('sweep')
    if sw is not None:
        lines += ['', f"Sweep ({sw['jobs']} processes): {sw['runs']} runs of {sw['robots']} "
                  f"robots x {sw['steps']:,} steps in {sw['wall_s']:g} s "
                  f"({sw['run_steps_per_s']:,} run-steps/s)" +
                  (f"; swarm paper table4 (40 runs) in {sw['table4_wall_s']:g} s"
                   if 'table4_wall_s' in sw else '')]
    lines += ['', '| realtime, N | steps | steps missing the dt deadline | late ticks '
              '| stale commands |', '|---:|---:|---:|---:|---:|']
    for g in r.get('realtime', []):
        d = g.get('deadline')
        if d is None:
            lines.append(f"| {g['robots']} | failed: {g.get('error', 'no deadline figures')} "
                         '| | | |')
            continue
        lines.append(f"| {g['robots']} | {d['steps']} | {100 * d['missed_fraction']:.1f} % "
                     f"({d['steps_missed']}) | {d['ticks_late']} | {d['stale_commands']} |")
    floods = r.get('flood', [])
    if floods:
        lines += ['', '| flood (signed, 5 robots, lockstep) | runs of each | stepping s: clean '
                  '| beside a CPU burner | beside a rogue flooding 10 s | flood / burner '
                  '| flood beacons | CPU s of the run: clean / burner / flood '
                  '| peak RSS MiB clean / flood | ground truth equal |',
                  '|---|---:|---:|---:|---:|---:|---:|---|---:|---|']
    for f in floods:
        if 'error' in f:
            lines.append(f"| {f['how']} | failed: {f['error']} | | | | | | | | |")
            continue
        m, rss, cpu = f['median_stepping_s'], f['peak_rss_mib'], f['median_cpu_s']
        lines.append(f"| {f['how']} | {f['repeats']} | {m['clean']:g} | {m['burn']:g} | "
                     f"{m['flood']:g} | {f['flood_over_burn']:g} | "
                     f"{int(np.median(f['flood_beacons'])):,} | {cpu['clean']:g} / "
                     f"{cpu['burn']:g} / {cpu['flood']:g} | {rss['clean']:g} / "
                     f"{rss['flood']:g} | {'yes' if f['ground_truth_equal'] else 'NO'} |")
    if 'robust_fusion' in r:
        from swarm_sim.batch.bench_robust import format_robust

        lines += ['', *format_robust(r['robust_fusion'])]
    return '\n'.join(lines)


if __name__ == '__main__' and len(sys.argv) == 9 and sys.argv[1] == '_graph':
    sys.exit(_graph_child(*sys.argv[2:9]))
