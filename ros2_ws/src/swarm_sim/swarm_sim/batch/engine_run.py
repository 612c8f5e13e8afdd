"""``swarm run --engine``: one run through the batch engine into a run folder."""

from __future__ import annotations

import json
import sys
from typing import Any

from swarm_pso_apf.strategy import StrategyError

from swarm_sim.analysis.ground_truth import FILE as GROUND_TRUTH
from swarm_sim.analysis.ground_truth import GroundTruthLog, write_ground_truth
from swarm_sim.batch.engine import simulate
from swarm_sim.progress import progress
from swarm_sim.ros.launcher import RunOptions, prepare_run
from swarm_sim.ros.run_folder import unfinished
from swarm_sim.scenario.scenario import Scenario
from swarm_sim.sim.world import World

__all__ = ['run_engine']


def run_engine(s: Scenario, opts: RunOptions) -> dict[str, Any]:
    """``swarm run --engine``: the run through the batch engine (no ROS), into the run folder
    a graph run would have (``summary.json``, ``ground_truth.csv``, ``params.yaml``,
    ``trajectories.png``; no bag); returns the summary. Ctrl-C keeps what ran so far."""
    run_dir, opts, _ = prepare_run(s, opts)
    if not opts.quiet:
        print(f'swarm run: {s.name}, {s.robots.count} robots, seed {s.seed}, lockstep, '
              f'engine (no ROS), writing to {run_dir}', flush=True)
    log = GroundTruthLog()
    last: list[World] = []
    interrupted = False
    failure: StrategyError | None = None
    with progress(total=s.run.max_steps, desc='steps', unit='step',
                  disable=opts.quiet or not sys.stderr.isatty()) as bar:
        def on_step(world: World) -> None:
            log(world)
            last[:] = [world]
            bar.update(world.step - bar.n)

        try:
            result = simulate(s, s.seed, opts.faults, on_step=on_step)
        except KeyboardInterrupt:  # what ran so far is kept
            if not last:  # interrupted before the first step: nothing to keep
                raise
            interrupted = True
            result = last[0].result()
        except StrategyError as err:  # a plug-in strategy failed: what ran so far is kept
            if not last:
                raise
            failure, interrupted = err, True
            result = last[0].result()
    write_ground_truth(run_dir / GROUND_TRUTH, log.rows)
    summary = {**result.as_dict(), 'mode': 'lockstep', 'driver': 'engine',
               'interrupted': interrupted}
    if interrupted:
        unfinished(summary, None if failure is None else str(failure))
    (run_dir / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    if opts.plot:  # a run cut short is drawn as far as it went, as the graph's is
        from swarm_sim.analysis.plots import plot_trajectories, run_title

        plot_trajectories(run_dir / 'trajectories.png', s.grid, log.trajectories(),
                          s.target.position, run_title(
                              s.name, result.found, result.steps, result.sim_time_s,
                              result.total_distance_m, result.contacts), result.finder)
    if failure is not None:
        raise failure
    return summary
