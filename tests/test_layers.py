"""The import layers of docs/architecture.md (pyproject.toml's import-linter contracts): they
hold on the sources, and a lower layer that imports a higher one breaks them."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('swarm_fusion', 'swarm_pso_apf', 'swarm_sim')


def _copy(tmp: Path) -> Path:
    """The three packages' sources and the contracts, copied under ``tmp``."""
    for name in PACKAGES:
        shutil.copytree(ROOT / 'ros2_ws' / 'src' / name / name, tmp / name,
                        ignore=shutil.ignore_patterns('__pycache__'))
    shutil.copy(ROOT / 'pyproject.toml', tmp / 'pyproject.toml')
    return tmp


def _lint(tree: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, 'PYTHONPATH': str(tree)}
    return subprocess.run(['lint-imports', '--config', str(tree / 'pyproject.toml'),
                           '--no-cache'], cwd=tree, env=env, capture_output=True, text=True,
                          timeout=300, check=False)


def test_the_layers_hold_on_the_sources(tmp_path: Path) -> None:
    out = _lint(_copy(tmp_path))
    assert out.returncode == 0, out.stdout + out.stderr
    assert 'Contracts: 6 kept, 0 broken.' in out.stdout


def test_a_model_that_imports_the_engine_breaks_the_layers(tmp_path: Path) -> None:
    tree = _copy(tmp_path)
    maps = tree / 'swarm_sim' / 'world' / 'maps.py'
    maps.write_text(maps.read_text() + '\n\ndef _engine() -> object:\n'
                    '    from swarm_sim.batch import engine\n    return engine\n')
    out = _lint(tree)
    assert out.returncode != 0
    assert 'swarm_sim.world is not allowed to import swarm_sim.batch' in out.stdout
    assert 'swarm_sim.world.maps -> swarm_sim.batch.engine' in out.stdout


def test_a_pure_model_that_imports_rclpy_breaks_the_layers(tmp_path: Path) -> None:
    tree = _copy(tmp_path)
    fitness = tree / 'swarm_fusion' / 'fitness.py'
    fitness.write_text(fitness.read_text() + '\n\ndef _node() -> object:\n'
                       '    import rclpy\n    return rclpy\n')
    out = _lint(tree)
    assert out.returncode != 0
    assert 'swarm_fusion.fitness -> rclpy' in out.stdout
