"""No model path computes with a function whose last bits depend on the CPU: the transcendental
functions of numpy, math and cmath (numpy's loops are picked by CPU, the C library's have FMA
variants), a ``**`` of anything but constants (the C library's pow), and BLAS or LAPACK
(``@``, ``np.dot``, ``np.linalg``, ``scipy.linalg``, ``scipy.sparse.linalg``: their kernels are
picked by CPU). The project's own functions (swarm_fusion.ieee_math, ieee_arrays) and
swarm_sim.world.linear_solve stand in for them.

The scan reads every module of the four packages' sources; the exceptions, outside any model
path, are listed in ``OUTSIDE`` with the reason."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'

#: Modules whose numbers are for people, not for a run: they may use numpy's functions.
OUTSIDE = {
    'swarm_sim/swarm_sim/analysis/plots.py': 'plotting: the arrows of a flow field',
    'swarm_sim/swarm_sim/ros/world_markers.py': 'RViz markers: the ring drawn round the miner',
    'swarm_sim/swarm_sim/bench': 'benchmark timings and their statistics',
    'swarm_sim/swarm_sim/world/filament_grid.py': "a filament plume's statistics on the grid "
                                                  '(swarm field, its validation): not a reading',
}

TRANSCENDENTAL = {
    'exp', 'exp2', 'expm1', 'log', 'log2', 'log10', 'log1p', 'logaddexp', 'logaddexp2', 'pow',
    'power', 'float_power', 'sin', 'cos', 'tan', 'arcsin', 'arccos', 'arctan', 'arctan2', 'asin',
    'acos', 'atan', 'atan2', 'sinh', 'cosh', 'tanh', 'arcsinh', 'arccosh', 'arctanh', 'asinh',
    'acosh', 'atanh', 'hypot', 'cbrt', 'erf', 'erfc', 'gamma', 'lgamma', 'sinc', 'i0', 'dist',
}
BLAS = {'dot', 'vdot', 'inner', 'matmul', 'tensordot', 'einsum', 'linalg'}
MATH_MODULES = {'math', 'cmath', 'np', 'numpy'}


def _sources() -> list[Path]:
    files = []
    for path in sorted(SRC.glob('swarm_*/swarm_*/**/*.py')):
        rel = path.relative_to(SRC).as_posix()
        if not any(rel == o or rel.startswith(o + '/') for o in OUTSIDE):
            files.append(path)
    return files


def _is_constant(node: ast.expr) -> bool:
    if isinstance(node, ast.UnaryOp):
        return _is_constant(node.operand)
    return isinstance(node, ast.Constant)


def findings(source: str, name: str) -> list[str]:
    """Each CPU-dependent computation in ``source``, as 'name:line: what'."""
    found = []
    for node in ast.walk(ast.parse(source, name)):
        what = None
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and node.value.id in MATH_MODULES:
            if node.attr in TRANSCENDENTAL:
                what = f'{node.value.id}.{node.attr}'
            elif node.value.id in ('np', 'numpy') and node.attr in BLAS:
                what = f'{node.value.id}.{node.attr} (BLAS)'
        elif isinstance(node, ast.ImportFrom) and node.module is not None:
            if node.module in MATH_MODULES:
                bad = [a.name for a in node.names if a.name in TRANSCENDENTAL | BLAS]
                what = f'from {node.module} import {", ".join(bad)}' if bad else None
            elif node.module.startswith(('numpy.linalg', 'scipy.linalg', 'scipy.sparse.linalg')):
                what = f'from {node.module} import ... (BLAS, LAPACK)'
        elif isinstance(node, ast.Import):
            bad = [a.name for a in node.names
                   if a.name.startswith(('numpy.linalg', 'scipy.linalg', 'scipy.sparse.linalg'))]
            what = f'import {", ".join(bad)} (BLAS, LAPACK)' if bad else None
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow) \
                and not (_is_constant(node.left) and _is_constant(node.right)):
            what = f'{ast.unparse(node)} (pow)'
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            what = f'{ast.unparse(node)} (BLAS)'
        if what is not None:
            found.append(f'{name}:{node.lineno}: {what}')
    return found


def test_no_model_path_calls_a_cpu_dependent_function() -> None:
    files = _sources()
    assert len(files) > 100  # the scan sees the sources, not an empty folder
    found = [f for path in files
             for f in findings(path.read_text(), path.relative_to(SRC).as_posix())]
    assert found == []


@pytest.mark.parametrize(('line', 'what'), [
    ('y = np.exp(x)', 'np.exp'),
    ('y = numpy.arctan2(a, b)', 'numpy.arctan2'),
    ('y = math.hypot(a, b)', 'math.hypot'),
    ('from math import sin, floor', 'from math import sin'),
    ('y = x ** 0.5', 'x ** 0.5 (pow)'),
    ('y = a @ b', 'a @ b (BLAS)'),
    ('y = np.linalg.solve(a, b)', 'np.linalg (BLAS)'),
    ('from scipy.sparse.linalg import spsolve', 'from scipy.sparse.linalg import ... (BLAS'),
])
def test_the_scan_finds_each_kind(line: str, what: str) -> None:
    found = findings(line, 'model.py')
    assert len(found) == 1
    assert found[0].startswith(f'model.py:1: {what}')


def test_the_scan_lets_exact_operations_pass() -> None:
    clean = ('y = math.sqrt(x) + math.floor(x) + np.sqrt(a) + math.copysign(1.0, x)\n'
             'z = 2.0 ** -53 + 2 ** 32\n'
             'w = np.maximum(a, b) * np.abs(c)\n')
    assert findings(clean, 'model.py') == []


def test_the_exceptions_exist() -> None:
    for rel in OUTSIDE:
        assert (SRC / rel).exists(), rel
