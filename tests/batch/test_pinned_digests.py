"""The ground truth of eleven runs, pinned by digest: the paper's strategy, robust-fusion on the
paper's mine and on a generated one (whose layout, ventilation and gas field are solved here),
robust-fusion-v2 without its plume rule on the same generated one (the silence, goals by
gain), v2 with a near detection restarting the silence on a longer run of it (the plume rule
drawing the goals to the gas), v2 whose localiser takes only the rays that return on the same
run (the detections weighed by the tag's law: its digest is v2's before the free rays came, so
that ablation is exactly that v2), v2 itself on the same run (the free rays too),
the roadway signal models, faults (beacon loss, sensor dropout, a robot that dies), the open
field. Every model computes with the project's own elementary functions and linear solver
(docs/reproducibility.md), so these bits are the same on every IEEE-754 machine: a digest that
changes means the models changed, on purpose (then re-pin, and re-make the published numbers)
or not.

The digest is sha256 over every step's true poses (x, y, yaw of each robot, float64) as the
engine steps them; the graph gives the same ground truth (tests/ros/test_engine_equals_graph.py).
``python tests/batch/test_pinned_digests.py`` prints the current digests in the form of PINS.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np
import pytest
from swarm_sim.batch.engine import simulate
from swarm_sim.scenario.mines import MineParams, write_mine
from swarm_sim.scenario.scenario import Scenario, apply_strategy, load_scenario
from swarm_sim.sim.world import World
from swarm_sim.world.outcome import Faults

#: (scenario, strategy, seed, steps, faults) -> (found, steps run, the digest's first 16 hex).
CASES: dict[str, tuple[str, str, int, int, Faults | None]] = {
    'paper-strategy': ('fig10_mine', 'fusion-pso', 1, 400, None),
    'robust-fusion': ('fig10_mine', 'robust-fusion', 1, 400, None),
    'roadway-signals': ('mine_roadway', 'robust-fusion', 2, 300, None),
    'faults': ('mine_roadway', 'fusion-pso', 3, 300,
               Faults(beacon_loss=0.2, sensor_dropout=0.1, kill=(1,), kill_at_step=60)),
    'open-field': ('open_field', 'gas-only-pso', 4, 300, None),
    'random-walk': ('mine_panel', 'random-walk', 5, 300, None),
    'generated-mine': ('room-and-pillar:3', 'robust-fusion', 6, 300, None),
    'goals-by-gain': ('room-and-pillar:3', 'robust-fusion-v2-no-plume', 6, 600, None),
    'plume-rule': ('room-and-pillar:3', 'robust-fusion-v2-restart', 6, 1500, None),
    'weighed-detections': ('room-and-pillar:3', 'robust-fusion-v2-seen-rays', 6, 1500, None),
    'free-rays': ('room-and-pillar:3', 'robust-fusion-v2', 6, 1500, None),
}
PINS: dict[str, tuple[bool, int, str]] = {
    'paper-strategy': (False, 400, '0aec824bbf2b7a76'),
    'robust-fusion': (False, 400, 'b286c1910fae6c1c'),
    'roadway-signals': (False, 300, '591c07d32312d4ff'),
    'faults': (False, 300, '3d377738752ea847'),
    'open-field': (True, 133, '1d7d1323ab904b87'),
    'random-walk': (False, 300, '52919ede02b8089e'),
    'generated-mine': (False, 300, '8a98d32be7905083'),
    'goals-by-gain': (False, 600, 'e33b9722546cefa7'),
    'plume-rule': (False, 1500, '4cb26dd76cacf632'),
    'weighed-detections': (True, 1123, '769cc99342fac4b0'),
    'free-rays': (True, 1461, 'd21d123f20d13403'),
}


def _scenario(name: str, folder: Path) -> Scenario:
    if ':' in name:  # a generated mine, family:seed, at its defaults
        family, seed = name.split(':')
        write_mine(family, int(seed), folder, MineParams())
        return load_scenario(next(folder.glob('*_scenario.yaml')))
    return load_scenario(name)


def digest(case: str, folder: Path) -> tuple[bool, int, str]:
    name, strategy, seed, steps, faults = CASES[case]
    s = apply_strategy(_scenario(name, folder).with_overrides(max_steps=steps, seed=seed),
                       strategy)
    h = hashlib.sha256()

    def on_step(world: World) -> None:
        h.update(np.ascontiguousarray(world.truth, dtype=np.float64).tobytes())

    result = simulate(s, seed, faults=faults, on_step=on_step)
    return bool(result.found), int(result.steps), h.hexdigest()[:16]


@pytest.mark.parametrize('case', sorted(CASES))
def test_the_ground_truth_is_pinned(case: str, tmp_path: Path,
                                    monkeypatch: pytest.MonkeyPatch) -> None:
    # Roadway fields solved here (or in this process), never read from an older disk cache.
    monkeypatch.setenv('SWARM_CACHE', str(tmp_path / 'fields'))
    assert digest(case, tmp_path) == PINS[case]


if __name__ == '__main__':
    import tempfile
    for case in CASES:
        with tempfile.TemporaryDirectory() as tmp:
            print(f'    {case!r}: {digest(case, Path(tmp))!r},', flush=True)
    sys.exit(0)
