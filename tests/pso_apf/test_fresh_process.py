"""The compiled kernels in a process of their own, as a node or a user's script starts them."""

from __future__ import annotations

import subprocess
import sys


def test_a_kernel_that_calls_a_parallel_twin_runs_first_thing_in_a_process() -> None:
    # keyed_random.normal of a few robots takes the serial branch of a kernel that calls
    # parallel twins; loaded from the cache before numba's threading layer was, it called a
    # null function (a segmentation fault) until compiled.py loaded the layer on import.
    code = ('import numpy as np\n'
            'from swarm_pso_apf.keyed_random import normal\n'
            'print(normal(1, np.arange(3), 7, 5, 2).shape)\n')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == '(3, 2)'
