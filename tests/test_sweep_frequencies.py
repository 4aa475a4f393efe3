"""The sweep's f_u_hz / f_theta_hz columns come from a sampling that resolves the
motion (`flangedyn.analysis.dominant_frequency` knows the run behind a Result's own
arrays), not from an output too coarse for it."""

import math

import pytest

from flangedyn.presets import PRESETS
from flangedyn.sweep import Vary, sweep

# fig22's dominant frequencies (the independent check of the library, from a run
# sampled far finer than the motion); a bilinear law is positively homogeneous, so
# they are the same for every impact θ̇0
FIG22_F_U, FIG22_F_THETA = 33.96, 21.83


def test_sweep_frequency_columns_of_long_coarse_runs_are_the_motions():
    base = PRESETS["fig22"].parameters()
    # 100 s at the sweep's default 2001 instants: 20 a second for a 34 Hz motion
    table = sweep(base, [Vary("theta_dot0", (0.5, 2.0))], t_end=100.0, workers=0)
    for row in table.rows:
        assert row["status"] == "ok"
        assert row["f_u_hz"] == pytest.approx(FIG22_F_U, abs=0.01)        # 1/T = 0.01 Hz
        assert row["f_theta_hz"] == pytest.approx(FIG22_F_THETA, abs=0.01)


def test_sweep_frequency_columns_are_empty_rather_than_wrong_beyond_the_cap():
    base = PRESETS["fig22"].parameters()
    # 400 s would need 20 × 38.4 × 400 instants to resolve: over the cap
    table = sweep(base, [Vary("theta_dot0", (1.0,))], t_end=400.0, workers=0)
    (row,) = table.rows
    assert row["status"] == "ok"
    assert math.isnan(row["f_u_hz"]) and math.isnan(row["f_theta_hz"])
    from flangedyn.analysis import MAX_FREQUENCY_POINTS
    assert 20 * 38.4 * 400 > MAX_FREQUENCY_POINTS
