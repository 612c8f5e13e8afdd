"""``swarm bench``'s filaments part: the engine with the signals as a mine gives them (gas
filaments, the gas sensor's response, correlated shadowing and fading, call bouts,
anemometers), on ``mine_roadway_filaments`` and on a district of real size, and the
filaments' memory.

* engine: 5 robots on ``mine_roadway_filaments``, seed 1, 3,000 steps or to the find, for the
  paper's strategy and robust-fusion v1 and v2: the median of three runs each (the plume's
  start, drawn from the steady field and grown for its spin-up, is in every run's time); and
  the paper's and v2 on the steady signals of ``mine_roadway`` (the same map), for what the
  mine's models cost, measured in the same run.
* district: ``swarm mine room-and-pillar --seed 1 --gas filaments`` at 800 m x 500 m, 50
  robots, robust-fusion, in a fresh process with empty caches: the fields from nothing (the
  flow, the steady field and the gas's age the plume starts from), robust-fusion's planning
  grids and wall field, the world's set-up (the plume's start), the real-time factor of
  ``steps`` steps, the filaments alive, the memory their state holds (the cap's), and the
  process's peak resident memory.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ['bench_filaments', 'format_filaments']

STRATEGIES = ('fusion-pso', 'robust-fusion', 'robust-fusion-v2')
#: Rows of the same strategies on the steady signals of mine_roadway, for what the mine's
#: models cost (measured in the same run).
STEADY = ('fusion-pso', 'robust-fusion-v2')


def _district(work: Path, quick: bool) -> dict[str, Any]:
    from swarm_sim.bench.robust import DISTRICT, district
    from swarm_sim.scenario.mines import MineParams, write_mine

    width, height, pillar = (120.0, 80.0, (8.0, 16.0)) if quick else DISTRICT
    robots, steps = (10, 100) if quick else (50, 1000)
    made = write_mine('room-and-pillar', 1, work / 'district', MineParams(
        width, height, pillar=pillar, miner_distance=45.0), robots=robots, gas='filaments')
    return district(Path(made['scenario']), steps, work)


def bench_filaments(work: Path, quick: bool, say: Any = print) -> dict[str, Any]:
    """Every filaments measure (``quick``: a small one of each, for CI)."""
    from swarm_sim.bench.robust import bench_engine_rf

    work.mkdir(parents=True, exist_ok=True)
    rows = []
    for strategy in STRATEGIES[:1] if quick else STRATEGIES:
        say(f'bench: filaments, {strategy}, 5 robots on mine_roadway_filaments')
        rows.append(bench_engine_rf(1 if quick else 3, 'mine_roadway_filaments', strategy,
                                    300 if quick else 3000))
    for strategy in () if quick else STEADY:
        say(f'bench: filaments, {strategy} on the steady signals of mine_roadway, to compare')
        rows.append(bench_engine_rf(3, 'mine_roadway', strategy, 3000))
    say('bench: filaments, robust-fusion on a generated district (fields from nothing)')
    return {'engine': rows, 'district': _district(work, quick)}


def format_filaments(r: dict[str, Any]) -> list[str]:
    """The filaments part as markdown lines."""
    lines = ['| filaments: scenario | strategy | robots | steps | real-time factor (median of '
             '3) | of the 3 |', '|---|---|---:|---:|---:|---|']
    lines += [f"| {e['scenario']} | {e['strategy']} | {e['robots']} | {e['steps']:,} | "
              f"{e['rtf']:g}x | {', '.join(f'{v:g}' for v in e['rtf_runs'])} |"
              for e in r.get('engine', [])]
    d = r.get('district') or {}
    if 'error' in d:
        lines.append(f"filaments district: failed: {d['error']}")
    elif d:
        lines += ['', f"filaments, {d['robots']} robots ({d['strategy']}) on {d['scenario']} "
                  f"({d['grid']}, {d['free_cells']:,} free): fields from nothing "
                  f"{d['fields_s']:g} s, planning and wall field {d.get('map_s', 0):g} s, the "
                  f"plume's start {d['world_s']:g} s; {d['steps']:,} "
                  f"steps at {d['rtf']:g}x real time ({d['ms_per_step']:g} ms a step); "
                  f"{d['filaments']:,} filaments alive (cap {d['cap']:,}: "
                  f"{d['state_mib']:g} MiB of state); peak RSS {d['peak_rss_gib']:g} GiB"]
    return lines
