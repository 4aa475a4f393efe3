import numpy as np
import pytest

import flangedyn as fd
from flangedyn.springs import FORMULATIONS

DELTAS = np.linspace(-0.01, 0.01, 41)


@pytest.mark.parametrize("model", list(fd.SPRING_MODELS))
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_force_is_derivative_of_potential(model, formulation):
    s = fd.make_spring(model)
    h = 1e-7
    num = (s.potential(DELTAS + h, formulation) - s.potential(DELTAS - h, formulation)) / (2 * h)
    f = s.force(DELTAS, formulation)
    # away from the bilinear kink the central difference is exact to O(h²)
    mask = np.abs(DELTAS) > 2 * h
    np.testing.assert_allclose(num[mask], f[mask], rtol=1e-6, atol=1e-3)
    assert s.potential(0.0, formulation) == 0.0


@pytest.mark.parametrize("model", list(fd.SPRING_MODELS))
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_tangent_is_derivative_of_force(model, formulation):
    s = fd.make_spring(model)
    h = 1e-7
    num = (s.force(DELTAS + h, formulation) - s.force(DELTAS - h, formulation)) / (2 * h)
    mask = np.abs(DELTAS) > 2 * h
    np.testing.assert_allclose(num[mask], s.tangent(DELTAS, formulation)[mask], rtol=1e-6)


def test_paper_formulation_forces_are_the_articles():
    q = fd.Quadratic(a=2.0, b=5.0)
    d = 0.3
    assert q.force(d, "paper") == pytest.approx(3 * 2.0 * d**2 + 5.0 * d)
    assert q.force(d, "load-curve") == pytest.approx(2.0 * d**2 + 5.0 * d)
    assert q.stiffness(d) == pytest.approx(2 * 2.0 * d + 5.0)
    c = fd.Cubic(a=2.0, b=3.0, c=7.0)
    assert c.force(d, "paper") == pytest.approx(6 * 2.0 * d**3 + 3 * 3.0 * d**2 + 7.0 * d)
    assert c.force(d, "load-curve") == pytest.approx(2.0 * d**3 + 3.0 * d**2 + 7.0 * d)
    assert c.stiffness(d) == pytest.approx(3 * 2.0 * d**2 + 2 * 3.0 * d + 7.0)
    # paper: V = ½ k(δ) δ²
    assert c.potential(d, "paper") == pytest.approx(0.5 * c.stiffness(d) * d**2)


@pytest.mark.parametrize("model", ["linear", "bilinear"])
def test_formulations_coincide_for_piecewise_linear(model):
    s = fd.make_spring(model)
    np.testing.assert_array_equal(s.force(DELTAS, "paper"), s.force(DELTAS, "load-curve"))


def test_bilinear_branches():
    s = fd.Bilinear(a=2.0, b=5.0)
    assert s.force(0.1) == pytest.approx(0.2)
    assert s.force(-0.1) == pytest.approx(-0.5)


@pytest.mark.parametrize("model, coeffs, name", [
    ("linear", {"a": 0.0}, "a"), ("linear", {"a": -1.0}, "a"),
    ("bilinear", {"b": -1.0}, "b"), ("bilinear", {"a": 0.0}, "a"),
    ("quadratic", {"b": 0.0}, "b"), ("cubic", {"c": -2.0}, "c"),
    ("quadratic", {"a": float("nan")}, "a"), ("cubic", {"b": float("inf")}, "b"),
    ("linear", {"a": "x"}, "a"),
])
def test_invalid_coefficients_are_refused_by_name(model, coeffs, name):
    with pytest.raises(ValueError, match=rf"^{name} must"):
        fd.make_spring(model, **coeffs)


def test_unknown_model_and_coefficient():
    with pytest.raises(ValueError, match="model must be one of"):
        fd.make_spring("quartic")
    with pytest.raises(ValueError, match="takes coefficients"):
        fd.make_spring("linear", c=3.0)


def test_escape_limits_quadratic_beyond_barrier():
    q = fd.Quadratic()
    lo, hi = q.escape_limits("paper")
    barrier = -q.b / (3 * q.a)
    assert lo == pytest.approx(3 * barrier) and hi == np.inf
    assert q.barriers("load-curve") == [pytest.approx(-q.b / q.a)]
    # the article's cubic has no real barrier: no escape
    assert fd.Cubic().escape_limits() == (-np.inf, np.inf)
