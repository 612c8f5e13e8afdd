"""The run's manifest: what is needed to reproduce a run, stored in its bag."""

from __future__ import annotations

import json
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

__all__ = ['manifest']

_PACKAGES = ('swarm_sim', 'swarm_fusion', 'swarm_pso_apf', 'numpy', 'rosbags', 'mcap')


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return 'unknown'


def _git_commit() -> str:
    here = Path(__file__).resolve()
    root = os.environ.get('SWARM_ROOT') or next(
        (str(p) for p in here.parents if (p / '.git').exists()), str(here.parent))
    try:
        out = subprocess.run(['git', '-C', root, 'rev-parse', 'HEAD'], capture_output=True,
                             text=True, timeout=5, check=False)
        commit = out.stdout.strip()
        dirty = subprocess.run(['git', '-C', root, 'status', '--porcelain'],
                               capture_output=True, text=True, timeout=5, check=False)
        return commit + ('-dirty' if dirty.stdout.strip() else '') if commit else 'unknown'
    except (OSError, subprocess.SubprocessError):
        return 'unknown'


def manifest(scenario_path: Path, seed: int, mode: str, robots: int, max_steps: int,
             faults: dict[str, Any], strategy: str = 'fusion-pso', world: str = 'nominal'
             ) -> str:
    """The manifest as JSON text: the scenario file's text and what was laid over it (the
    strategy, robot count, seed, step limit, faults, the kind of world), enough to rebuild
    every node's parameters (``swarm rerun``)."""
    try:
        text = scenario_path.read_text()
    except OSError:
        text = ''
    return json.dumps({
        'scenario_file': str(scenario_path), 'scenario': text, 'strategy': strategy,
        'seed': seed, 'mode': mode, 'world': world,
        'robots': robots, 'max_steps': max_steps, 'faults': faults,
        'versions': {p: _version(p.replace('_', '-')) if p.startswith('swarm') else _version(p)
                     for p in _PACKAGES},
        'git_commit': _git_commit(), 'python': platform.python_version(),
        'ros_distro': 'jazzy',
    }, indent=1)
