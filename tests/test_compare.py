"""Every law on one body and impact (the Compare view's computation)."""

import numpy as np
import pytest

import flangedyn as fd
from flangedyn.compare import compare_laws, difference_from_linear


def test_compare_runs_each_law_and_distinct_formulation():
    init = fd.State(theta_dot=1.0)
    cases = compare_laws(1000.0, 2500.0, 1.0, init, t_end=0.5, n_points=501)
    labels = [c.label for c in cases]
    assert labels == ["linear", "bilinear", "quadratic (paper)", "quadratic (load-curve)",
                      "cubic (paper)", "cubic (load-curve)"]
    # each case is the library's own run of that law
    for c in cases:
        spring = fd.make_spring(c.model)
        f = "paper" if c.formulation == "-" else c.formulation
        r = fd.simulate(fd.System(1000.0, 2500.0, 1.0, spring, f), init, t_end=0.5, n_points=501)
        np.testing.assert_array_equal(c.result.theta, r.theta)
    # the two formulations of a polynomial law differ
    q = {c.label: c.result for c in cases}
    assert np.max(np.abs(q["cubic (paper)"].u - q["cubic (load-curve)"].u)) > 0


def test_difference_from_linear_is_zero_for_linear_only():
    cases = compare_laws(1000.0, 2500.0, 1.0, fd.State(theta_dot=1.0), t_end=0.5,
                         n_points=501, coefficients={"bilinear": {"a": 1e7, "b": 3e7}})
    d = difference_from_linear(cases)
    assert np.all(d["linear"]["u"] == 0) and np.all(d["linear"]["theta"] == 0)
    assert np.max(np.abs(d["bilinear"]["theta"])) > 1e-4
    bil = next(c for c in cases if c.model == "bilinear")
    assert bil.result.system.spring.a == 1e7


def test_compare_refuses_bad_input():
    with pytest.raises(ValueError, match="J must be"):
        compare_laws(1.0, 0.0, 1.0, fd.State(theta_dot=1.0), t_end=0.1, n_points=11)
