"""Reading the project's YAML files (maps, scenarios, parameters) with one-line errors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from swarm_sim.errors import SimError

__all__ = ['read_yaml_mapping']


def read_yaml_mapping(path: Path, what: str) -> dict[str, Any]:
    """The YAML mapping in ``path``; SimError naming the file when it cannot be had."""
    try:
        text = path.read_text()
    except OSError as err:
        msg = f'{path}: cannot read {what} file ({err.strerror})'
        raise SimError(msg) from err
    except UnicodeDecodeError as err:
        msg = f'{path}: not a text file ({err.reason})'
        raise SimError(msg) from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        first = ' '.join(str(err).split())
        msg = f'{path}: invalid YAML ({first})'
        raise SimError(msg) from err
    if not isinstance(data, dict):
        msg = f'{path}: a {what} file must be a YAML mapping'
        raise SimError(msg)
    return data
