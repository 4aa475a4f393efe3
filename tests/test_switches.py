"""`Result.switches`: a sequence of `Switch` kept as arrays."""

import numpy as np
import pytest

import flangedyn as fd
from flangedyn import analysis
from flangedyn.presets import PRESETS
from flangedyn.result import Switches


def test_switches_read_as_the_switch_tuples_of_their_arrays():
    r = fd.simulate(PRESETS["fig22"].system(), PRESETS["fig22"].initial(), t_end=0.5)
    sw = r.switches
    assert isinstance(sw, Switches) and len(sw) > 10
    rows = list(sw)
    assert all(isinstance(w, fd.Switch) for w in rows)
    assert [w.t for w in rows] == sw.t.tolist()
    assert [w.to_zone for w in rows] == sw.to_zone.tolist()
    # every switch leaves the zone the previous one entered
    assert [w.from_zone for w in rows[1:]] == [w.to_zone for w in rows[:-1]]
    assert rows[0].from_zone == r.initial_zone
    assert sw[3] == rows[3] and sw[-1] == rows[-1]
    assert list(sw[2:5]) == rows[2:5] and isinstance(sw[2:5], Switches)
    assert sw == rows and sw == Switches.of(rows) and sw != rows[:-1]
    assert Switches.of(sw) is sw
    # a JSON summary lists the same switches
    assert analysis.summary(r, predictability_horizon=False)["switches"] == [w.as_dict() for w in rows]


def test_switches_of_nothing_and_mismatched_arrays():
    empty = Switches.of([])
    assert len(empty) == 0 and list(empty) == [] and empty == []
    with pytest.raises(ValueError, match="one shape"):
        Switches(np.zeros(2), np.zeros(2), np.zeros(3))
