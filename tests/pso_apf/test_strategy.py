"""The plug-in interface (swarm_pso_apf.strategy): entry points found, bad ones named in one
line, goals checked for shape and finiteness."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from swarm_pso_apf import strategy as api
from swarm_pso_apf.strategy import StrategyError, checked_goals

BAD = Path(__file__).resolve().parents[1] / 'plugins'


@pytest.fixture
def bad_plugins(monkeypatch: pytest.MonkeyPatch) -> None:
    """tests/plugins on sys.path: its dist-info registers the bad-* strategies."""
    monkeypatch.syspath_prepend(str(BAD))
    monkeypatch.setattr(api, '_LOADED', {})
    yield
    sys.modules.pop('bad_strategies', None)


def test_goals_of_another_shape_or_not_finite_are_refused_naming_strategy_and_step() -> None:
    ok = checked_goals('s', 3, [[1.0, 2.0], [3.0, 4.0]], 2)
    assert ok.shape == (2, 2) and ok.dtype == np.float64 and ok.flags.c_contiguous
    with pytest.raises(StrategyError, match=r"strategy 's' failed at step 7: returned shape "
                                            r'\(2, 1\), not \(2, 2\)'):
        checked_goals('s', 7, np.zeros((2, 1)), 2)
    with pytest.raises(StrategyError, match='step 9: returned a non-finite position'):
        checked_goals('s', 9, [[0.0, np.inf]], 1)
    with pytest.raises(StrategyError, match='step 1: returned str'):
        checked_goals('s', 1, 'north', 1)


def test_the_installed_example_is_found_with_its_package() -> None:
    found = api.plugin_strategies()
    assert found['frontier'].package == 'swarm-frontier-strategy'
    assert found['frontier-gas'].target == 'frontier_strategy.frontier:FrontierGas'
    assert isinstance(api.load_strategy('frontier'), api.Strategy)


def test_unknown_and_broken_plugins_are_one_line_each(bad_plugins: None) -> None:
    with pytest.raises(StrategyError, match="no plug-in strategy 'nope' is installed"):
        api.load_strategy('nope')
    with pytest.raises(StrategyError, match=r"'bad-import' \(bad-strategies, "
                                            r'no_such_module_here:Whatever\) does not load: '
                                            'ModuleNotFoundError'):
        api.load_strategy('bad-import')
    with pytest.raises(StrategyError, match=r"'bad-class'.* is no swarm_pso_apf\.strategy"):
        api.load_strategy('bad-class')


def test_a_step_that_raises_is_one_line_naming_the_strategy_and_the_step(
        bad_plugins: None) -> None:
    s = api.load_strategy('bad-raises')
    inputs = _inputs(step=5)
    with pytest.raises(StrategyError) as err:
        api.run_step('bad-raises', s, {'home': np.zeros((1, 2))}, inputs)
    assert str(err.value) == ("strategy 'bad-raises' failed at step 5: RuntimeError: the "
                              'plug-in broke')
    assert '\n' not in str(err.value)
    before = api.run_step('bad-raises', s, {'home': np.zeros((1, 2))}, _inputs(step=4))
    assert before.tolist() == [[0.5, 0.5]]


def _inputs(step: int) -> api.StrategyInputs:
    one, none = np.zeros((1, 2)), np.zeros(0)
    return api.StrategyInputs(
        step=step, pose=np.zeros((1, 3)), ranges=np.full((1, 16), np.inf), personal_best=one,
        neighbourhood_best=one, evidence=np.zeros(1, bool), position=one,
        bound=np.full(1, np.inf), gas=np.full(1, np.nan), heard_by=none.astype(np.int64),
        heard_id=none.astype(np.int64), heard_position=np.zeros((0, 2)), heard_bound=none,
        heard_gas=none)
