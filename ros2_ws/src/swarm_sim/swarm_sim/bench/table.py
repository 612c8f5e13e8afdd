"""The markdown table of a benchmark's results (``swarm bench``, ``swarm bench --table``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ['format_table']


def _machines(r: dict[str, Any]) -> list[str]:
    """Which parts were measured on which CPU, when they were not all on one."""
    cpus: dict[str, list[str]] = {}
    for part, cpu in (r.get('cpus') or {}).items():
        cpus.setdefault(cpu, []).append(part)
    if len(cpus) < 2:
        return []
    return [f"On: {'; '.join(f'{cpu}: {chr(44).join(parts)}' for cpu, parts in cpus.items())}"
            ' (ratios only within one CPU)']


def _engine_lines(r: dict[str, Any]) -> list[str]:
    """The machine and the engine's table."""
    m = r['machine']
    lines = [f"Machine: {m['cpu']}, {m['cores']} cores, {m['memory_gib']} GiB, Python "
             f"{m['python']}, numpy {m['numpy']}; {m['date']}{' (quick)' if r['quick'] else ''}"
             + (f"; host loop {m['host_ms']:g} ms at the start (see host_ms)"
                if 'host_ms' in m else ''),
             *([f"Measured: {', '.join(f'{k} {v}' for k, v in r['dates'].items())}"]
               if len(set(r.get('dates', {}).values())) > 1 else []),
             *_machines(r),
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
    return lines


def _graph_lines(r: dict[str, Any]) -> list[str]:
    """The rays, the fields and the graph's table."""
    lines: list[str] = []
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
    return lines


def _other_lines(r: dict[str, Any]) -> list[str]:
    """The sweep, realtime, flood and robust-fusion tables."""
    lines: list[str] = []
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
        from swarm_sim.bench.robust import format_robust

        lines += ['', *format_robust(r['robust_fusion'])]
    if 'filaments' in r:
        from swarm_sim.bench.filaments import format_filaments

        lines += ['', *format_filaments(r['filaments'])]
    return lines


def format_table(r: dict[str, Any]) -> str:
    """The results as markdown."""
    return '\n'.join([*_engine_lines(r), *_graph_lines(r), *_other_lines(r)])
