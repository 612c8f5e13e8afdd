"""The paper's signal sub-areas 1-6 (section 3.1.4, Fig. 8, Table 2).

A point's area follows from which noise-free signals reach it above threshold:

=====  ===  ==  ====  ==========================================
area   gas  RF  call  joint events possible there (Table 2)
=====  ===  ==  ====  ==========================================
1      no   no  no    000 (blind area: spiral search)
2      yes  no  no    100
3      yes  yes no    100 110
4      yes  yes yes   100 101 110 111
5      no   yes no    000 010
6      no   yes yes   000 001 010 011
=====  ===  ==  ====  ==========================================

The call's range (about 30 m) lies inside the RF range (about 45 m); a point the call reaches
but RF does not is outside the paper's scheme and raises.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from swarm_sim.errors import SimError
from swarm_sim.world.signals import SignalParams, gas_expected, rf_expected, sound_expected

__all__ = ['POSSIBLE_CODES', 'sub_area']

#: Table 2's possible joint events per area (GAS, RF, CALL as 3-bit strings); Area 3 with the
#: misprint corrected (110, not 101: the paper's own "Possible Event" column).
POSSIBLE_CODES: dict[int, tuple[str, ...]] = {
    1: ('000',),
    2: ('100',),
    3: ('100', '110'),
    4: ('100', '101', '110', '111'),
    5: ('000', '010'),
    6: ('000', '001', '010', '011'),
}


def sub_area(points: NDArray[np.float64], p: SignalParams,
             walls: NDArray[np.float64] | None = None) -> NDArray[np.int64]:
    """The sub-area (1-6) of each point (N, 2), from the noise-free signals and thresholds."""
    gas = gas_expected(points, p) >= p.gas.threshold
    rf = rf_expected(points, p, walls) >= p.rf.threshold
    call = sound_expected(points, p, walls) >= p.call.threshold
    if np.any(call & ~rf):
        msg = ('a point hears the call but not the RF tag: the call range must lie inside '
               'the RF range (section 3.2)')
        raise SimError(msg)
    area = np.where(gas, np.where(call, 4, np.where(rf, 3, 2)),
                    np.where(call, 6, np.where(rf, 5, 1)))
    return np.asarray(area, dtype=np.int64)
