"""Where a step's time goes: wall time summed per named phase, only when asked for."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ['Phases']


class Phases:
    """``with phases('rays'): ...`` adds the block's wall time to ``phases.seconds['rays']``.

    A disabled instance (the default everywhere) costs one attribute test per block.
    """

    def __init__(self, enabled: bool = False) -> None:
        self.enabled = enabled
        self.seconds: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        if not self.enabled:
            yield
            return
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0
