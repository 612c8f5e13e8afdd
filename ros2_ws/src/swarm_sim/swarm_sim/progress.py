"""Progress bars for long commands: tqdm on a terminal, quiet otherwise (CI, pipes)."""

from __future__ import annotations

import sys
from typing import Any

from tqdm import tqdm

__all__ = ['progress']


def progress(**kwargs: Any) -> tqdm[Any]:
    """A tqdm bar on stderr, disabled when stderr is not a terminal."""
    kwargs.setdefault('disable', not sys.stderr.isatty())
    kwargs.setdefault('dynamic_ncols', True)
    kwargs.setdefault('leave', False)
    return tqdm(file=sys.stderr, **kwargs)
