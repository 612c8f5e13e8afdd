"""The machine a benchmark runs on, and how loaded it is (:func:`host_ms`).
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ['host_ms', 'machine']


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
