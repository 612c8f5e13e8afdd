"""Building frozen parameter dataclasses from YAML mappings, with errors that name the field.

One generic builder serves every section of a scenario: each key must be a field of the
dataclass, each value of the field's type (float, int, bool, str, tuples of those, or a nested
dataclass), and the dataclass's own ``__post_init__`` checks the ranges. Every failure raises
:class:`SimError` with ``<file>: <section.field>: <what is wrong>``.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any, TypeVar

from swarm_fusion.errors import SwarmError

from swarm_sim.errors import SimError

__all__ = ['apply_changes', 'from_mapping']

T = TypeVar('T')


def _fail(where: str, what: str) -> typing.NoReturn:
    raise SimError(f'{where}: {what}')


def _convert(value: Any, kind: Any, where: str) -> Any:
    origin = typing.get_origin(kind)
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            _fail(where, f'must be a number, got {value!r}')
        if not math.isfinite(float(value)):
            _fail(where, f'must be finite, got {value!r}')
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            _fail(where, f'must be an integer, got {value!r}')
        return value
    if kind is bool:
        if not isinstance(value, bool):
            _fail(where, f'must be true or false, got {value!r}')
        return value
    if kind is str:
        if not isinstance(value, str):
            _fail(where, f'must be a string, got {value!r}')
        return value
    if origin is tuple:
        args = typing.get_args(kind)
        if not isinstance(value, list | tuple):
            _fail(where, f'must be a list, got {value!r}')
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f'{where}[{i}]') for i, v in enumerate(value))
        if len(value) != len(args):
            _fail(where, f'must be a list of {len(args)} values, got {value!r}')
        pairs = enumerate(zip(value, args, strict=True))
        return tuple(_convert(v, a, f'{where}[{i}]') for i, (v, a) in pairs)
    if origin in (typing.Union, types.UnionType):
        args = tuple(a for a in typing.get_args(kind) if a is not type(None))
        if value is None and len(args) < len(typing.get_args(kind)):
            return None
        first: SimError | None = None
        for a in args:
            try:
                return _convert(value, a, where)
            except SimError as err:
                first = first or err
        assert first is not None
        raise first  # the first alternative's complaint (e.g. 'must be a number')
    if dataclasses.is_dataclass(kind) and isinstance(kind, type):
        return from_mapping(kind, value, where)
    _fail(where, f'unsupported field type {kind!r}')


def from_mapping(cls: type[T], data: Any, where: str, **fixed: Any) -> T:
    """An instance of dataclass ``cls`` from a YAML mapping; ``fixed`` fields are not read.

    Missing keys take the dataclass defaults; unknown keys and wrong types raise SimError
    naming ``where`` and the key; errors raised by the dataclass's checks are prefixed with it.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        _fail(where, f'must be a mapping, got {data!r}')
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    readable = set(fields) - set(fixed)
    for key in data:
        if key not in readable:
            _fail(f'{where}.{key}', f'unknown key (expected one of {", ".join(sorted(readable))})')
    kwargs: dict[str, Any] = dict(fixed)
    for key, value in data.items():
        kwargs[key] = _convert(value, hints[key], f'{where}.{key}')
    try:
        return cls(**kwargs)
    except SimError:
        raise
    except SwarmError as err:
        # The checks of swarm_fusion / swarm_pso_apf raise their package errors, whose messages
        # name the field in full (e.g. 'fusion.a must be in (0, 1]').
        raise SimError(str(err)) from err


def apply_changes(data: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of a scenario mapping with ``changes`` applied: ``{'robots.count': 3}`` sets
    a value (making the sections on the way), a value of None removes the key."""
    import copy

    out = copy.deepcopy(data)
    for dotted, value in changes.items():
        node = out
        *parents, last = dotted.split('.')
        for key in parents:
            node = node.setdefault(key, {})
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
    return out
