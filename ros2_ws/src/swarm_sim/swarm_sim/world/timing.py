"""Where a step's time goes: wall time summed per named phase, only when asked for."""

from __future__ import annotations

import time
from contextlib import AbstractContextManager, nullcontext
from types import TracebackType

__all__ = ['Phases']

_OFF = nullcontext()


class _Timed(AbstractContextManager[None]):
    """One timed block of a :class:`Phases`."""

    def __init__(self, phases: Phases, name: str) -> None:
        self.phases, self.name = phases, name

    def __enter__(self) -> None:
        self.t0 = time.perf_counter()

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 tb: TracebackType | None) -> None:
        seconds = self.phases.seconds
        seconds[self.name] = seconds.get(self.name, 0.0) + time.perf_counter() - self.t0


class Phases:
    """``with phases('rays'): ...`` adds the block's wall time to ``phases.seconds['rays']``.

    A disabled instance (the default everywhere) hands out one shared do-nothing context: a
    block costs a call, not a generator.
    """

    def __init__(self, enabled: bool = False) -> None:
        self.enabled = enabled
        self.seconds: dict[str, float] = {}

    def __call__(self, name: str) -> AbstractContextManager[None]:
        return _Timed(self, name) if self.enabled else _OFF
