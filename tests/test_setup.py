"""scripts/setup is idempotent: a second run with nothing changed rebuilds nothing."""

from __future__ import annotations

import subprocess
from pathlib import Path


def _install_mtimes(root: Path) -> dict[str, float]:
    install = root / 'ros2_ws' / 'install'
    return {str(p): p.stat().st_mtime for p in install.rglob('*') if p.is_file()}


def test_setup_twice_rebuilds_nothing(root: Path) -> None:
    first = subprocess.run([str(root / 'scripts' / 'setup')], capture_output=True, text=True,
                           check=True)
    before = _install_mtimes(root)
    second = subprocess.run([str(root / 'scripts' / 'setup')], capture_output=True, text=True,
                            check=True)
    assert 'nothing rebuilt' in second.stdout, second.stdout
    assert 'python environment .venv is up to date' in second.stdout
    assert 'installing' not in second.stdout and 'building' not in second.stdout
    assert _install_mtimes(root) == before
    assert first.returncode == 0


def test_env_gives_the_messages_and_both_prefixes(root: Path) -> None:
    out = subprocess.run(
        ['bash', '-c', f'. {root}/scripts/env && python -c "from swarm_msgs.msg import Beacon, '
         'FusionState; print(Beacon.EVENT_GAS)" && echo "$AMENT_PREFIX_PATH"'],
        capture_output=True, text=True, check=True)
    lines = out.stdout.split()
    assert lines[0] == '4'
    prefixes = lines[1].split(':')
    assert str(root / '.venv') in prefixes
    assert str(root / 'ros2_ws' / 'install' / 'swarm_msgs') in prefixes


def test_swarm_help_lists_the_subcommands(root: Path) -> None:
    out = subprocess.run(['bash', '-c', f'. {root}/scripts/env && swarm --help'],
                         capture_output=True, text=True, check=True)
    assert 'paper' in out.stdout
