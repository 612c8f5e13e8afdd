"""The repulsion evaluates only the sensors with an increment: every bit, the sign of a zero
force too, must be that of the plain sum of all 16 terms (Eq. 19), made here in Python with the
same sine and cosine."""

from __future__ import annotations

import math

import numpy as np
from swarm_fusion.ieee_math import cos, sin
from swarm_pso_apf.apf import repulsion_one
from swarm_pso_apf.geometry import SENSOR_ANGLES


def _plain(ranges: np.ndarray, heading: float, sensor_range: float, gain: float
           ) -> tuple[float, float]:
    fx = fy = 0.0
    for j, r in enumerate(ranges.tolist()):
        inc = sensor_range - min(max(r, 0.0), sensor_range) if math.isfinite(r) else 0.0
        angle = heading + float(SENSOR_ANGLES[j])
        c, s = (cos(angle), sin(angle)) if math.isfinite(angle) else (math.nan,) * 2
        ax, ay = inc * -c, inc * -s
        fx, fy = (ax, ay) if j == 0 else (fx + ax, fy + ay)
    return gain * fx, gain * fy


def _bits(x: float) -> bytes:
    """The value's bits; any NaN as one (its sign bit is the C library's business)."""
    return b'nan' if math.isnan(x) else np.float64(x).tobytes()


def test_repulsion_equals_the_sum_of_every_term_bit_for_bit() -> None:
    rng = np.random.default_rng(17)
    headings = [0.0, -0.0, math.pi / 2, -math.pi / 2, math.pi, -math.pi, 3 * math.pi / 8,
                math.nan, math.inf, 1e17, *rng.uniform(-math.pi, math.pi, 3000).tolist()]
    zeros = 0
    for k, heading in enumerate(headings):
        kind = k % 4
        ranges = np.full(16, np.inf)
        if kind == 1:  # a few returns, some beyond the range or negative
            pick = rng.choice(16, rng.integers(1, 4), replace=False)
            ranges[pick] = rng.uniform(-0.2, 2.0, len(pick))
        elif kind == 2:  # returns exactly at the range (increment 0) and NaN
            ranges[rng.choice(16, 3, replace=False)] = 1.5
            ranges[rng.integers(16)] = np.nan
        elif kind == 3:  # two returns that cancel: opposite sensors, the same reading
            j = int(rng.integers(8))
            ranges[j] = ranges[j + 8] = 0.7
        for gain in (1.0, 0.5, -2.0):
            got = repulsion_one(ranges, heading, 1.5, gain)
            want = _plain(ranges, heading, 1.5, gain)
            assert [_bits(v) for v in got] == [_bits(v) for v in want], (heading, ranges, gain)
            zeros += got[0] == 0.0
    assert zeros > 1000  # the zero forces, whose sign is the point, were tested
