"""The end of ``swarm run``: whatever moment the run ended at (its last step, Ctrl-C during the
start-up, a killed recorder), the run folder holds the same things: a bag that opens (with no
step, when none was taken), ``summary.json`` saying how far the run got, and the ground truth
of every step recorded (:func:`finish_run`)."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from swarm_fusion.typestore import swarm_typestore

from swarm_sim.analysis.ground_truth import FILE as GROUND_TRUTH
from swarm_sim.analysis.ground_truth import ground_truth_of_bag, write_ground_truth
from swarm_sim.ros.run_folder import RunOptions, unfinished
from swarm_sim.scenario.scenario import Scenario
from swarm_sim.topics import run_topics

__all__ = ['bag_opens', 'complete_bag', 'finish_run', 'interrupted_run', 'signals_held']


def bag_opens(bag: Path) -> bool:
    """Whether ``bag`` is a rosbag2 directory that rosbags opens."""
    if not (bag / 'metadata.yaml').exists():
        return False
    try:
        with AnyReader([bag], default_typestore=swarm_typestore()):
            return True
    except Exception:  # any reason it does not open: it is no bag to hand on
        return False


def complete_bag(bag: Path, robots: int) -> str | None:
    """Make ``bag`` a bag that opens: None when it is one already. A recording that was never
    finished (no ``metadata.yaml``: the recorder stopped before it closed the bag) is kept
    beside it as ``<bag>.partial``; where no bag is, or a partial one was, an empty bag with
    the run's topics is written (no message in it). Returns what was done, in a sentence."""
    if bag_opens(bag):
        return None
    what = 'no bag was recorded (the recorder was not up yet): the bag is empty'
    if bag.exists():
        partial = bag.with_name(bag.name + '.partial')
        k = 1
        while partial.exists():
            partial, k = bag.with_name(f'{bag.name}.partial{k}'), k + 1
        bag.rename(partial)
        what = (f'the recorder did not finish the bag: what it wrote is in {partial.name}, '
                'and the bag is empty')
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    store = swarm_typestore()
    for topic, kind in run_topics(robots).items():
        writer.add_connection(topic, kind, typestore=store)
    writer.close()
    return what


@contextlib.contextmanager
def signals_held() -> Iterator[list[int]]:
    """Ctrl-C and SIGTERM held off while the block runs (the run folder is being finished: a
    second signal must not leave it half written); yields the signals that came."""
    came: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield came
        return

    def hold(signum: int, frame: Any) -> None:
        came.append(signum)

    old = {sig: signal.signal(sig, hold) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield came
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def finish_run(s: Scenario, opts: RunOptions, run_dir: Path, interrupted: bool,
               driver: str, failure: str | None = None) -> dict[str, Any]:
    """The run folder made whole after the graph stopped, with signals held: the bag
    (:func:`complete_bag`), the ground truth of every step in it, ``summary.json`` (the
    world's, or when the world wrote none, how far the bag says the run got; ``failure``: why
    a plug-in strategy stopped it), and with ``opts.plot`` the trajectories of a run that took
    a step. Returns the summary."""
    with signals_held():
        bag = run_dir / 'bag'
        repaired = complete_bag(bag, s.robots.count)
        rows = ground_truth_of_bag(bag, s.run.dt)
        write_ground_truth(run_dir / GROUND_TRUTH, rows)
        summary_path = run_dir / 'summary.json'
        if summary_path.exists():
            summary: dict[str, Any] = json.loads(summary_path.read_text())
        else:
            steps = max((r[0] for r in rows), default=0)
            summary = {'scenario': s.name, 'seed': s.seed, 'robots': s.robots.count,
                       'started': bool(rows), 'steps': int(steps),
                       'summary_missing': 'the world wrote no summary (it was stopped '
                                          'before it was up, or killed)'}
        summary['driver'] = driver
        summary['interrupted'] = interrupted
        if interrupted:
            unfinished(summary, failure)
        summary['bag'] = str(bag)
        if repaired is not None:
            summary['bag_repaired'] = repaired
        summary['domain_id'] = int(os.environ['ROS_DOMAIN_ID'])
        summary_path.write_text(json.dumps(summary, indent=2) + '\n')
        if opts.plot and rows:
            from swarm_sim.analysis.plots import plot_bag

            plot_bag(bag, run_dir / 'trajectories.png')
    return summary


def interrupted_run(run_dir: Path, scenario: str, robots: int) -> dict[str, Any]:
    """The run folder of a run interrupted before it was set up (its scenario still loading):
    an empty bag and ``summary.json`` saying that no step was taken. Returns the summary."""
    with signals_held():
        run_dir.mkdir(parents=True, exist_ok=True)
        bag = run_dir / 'bag'
        complete_bag(bag, robots)
        summary = {'scenario': scenario, 'robots': robots, 'started': False, 'steps': 0,
                   'interrupted': True, 'bag': str(bag),
                   'summary_missing': 'interrupted before the run was set up'}
        (run_dir / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    return summary
