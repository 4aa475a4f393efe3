import math

import numpy as np
import pytest

import flangedyn as fd
from helpers import article_system


@pytest.mark.parametrize("kw, msg", [
    (dict(m=0.0), r"^m must be finite and > 0 kg, got 0.0"),
    (dict(m=-1.0), r"^m must be finite and > 0 kg"),
    (dict(J=0.0), r"^J must be finite and > 0 kg·m², got 0.0"),
    (dict(J=-3.0), r"^J must .* got -3.0"),
    (dict(L=float("nan")), r"^L must be finite and > 0 m, got nan"),
    (dict(L=float("inf")), r"^L must"),
    (dict(m="heavy"), r"^m must be a number in kg"),
])
def test_invalid_system_names_parameter_unit_and_value(kw, msg):
    args = dict(m=1000.0, J=2500.0, L=1.0)
    args.update(kw)
    with pytest.raises(ValueError, match=msg):
        fd.System(args["m"], args["J"], args["L"], fd.make_spring("linear"))


def test_invalid_formulation():
    with pytest.raises(ValueError, match="formulation must be one of"):
        fd.System(1.0, 1.0, 1.0, fd.make_spring("linear"), "exact")


def test_mass_matrices_and_coupling():
    s = article_system("linear", J=2500.0, L=2.0)
    A = np.array([[1, s.L], [1, -s.L]])
    # M_δ = A⁻ᵀ M A⁻¹
    Ai = np.linalg.inv(A)
    np.testing.assert_allclose(s.mass_matrix_delta, Ai.T @ s.mass_matrix @ Ai)
    G = np.linalg.inv(s.mass_matrix_delta)
    np.testing.assert_allclose(s.inverse_mass_delta, [G[0, 0], G[0, 1]])
    assert s.coupling == pytest.approx(1000 * 4 / 2500)
    assert not s.is_uncoupled
    u = article_system("linear", J=1000.0)
    assert u.is_uncoupled and u.mass_matrix_delta[0, 1] == 0


def test_coordinate_maps_round_trip():
    s = article_system("linear", L=0.7)
    d1, d2 = s.to_delta(0.3, -0.2)
    assert (d1, d2) == pytest.approx((0.3 - 0.14, 0.3 + 0.14))
    assert s.from_delta(d1, d2) == pytest.approx((0.3, -0.2))


@pytest.mark.parametrize("d1, d2, v1, v2, zone", [
    (1, 1, 0, 0, 1), (1, -1, 0, 0, 2), (-1, -1, 0, 0, 3), (-1, 1, 0, 0, 4),
    # on a boundary: the zone the motion enters (sign of δ̇)
    (0, 0, 1, -1, 2), (0, 0, -1, 1, 4), (0, 0, -1, -1, 3), (0, 1, -1, 0, 4),
])
def test_zones(d1, d2, v1, v2, zone):
    s = article_system("bilinear")
    assert s.zone(d1, d2, v1, v2) == zone


def test_zone_on_boundary_at_rest_uses_acceleration():
    # δ1 = 0, δ̇1 = 0 but δ2 > 0 pulls spring 1 through the coupling term
    s = article_system("bilinear", J=2500.0)  # G12 = 1/m − L²/J > 0
    g11, g12 = s.inverse_mass_delta
    a1 = -g12 * s.force(0.01)
    assert a1 < 0
    assert s.zone(0.0, 0.01, 0.0, 0.0) == 4


def test_energy_is_kinetic_plus_potential():
    s = article_system("cubic", J=2500.0)
    u, th, ud, thd = 0.001, 0.002, 0.3, -0.4
    d1, d2 = s.to_delta(u, th)
    v1, v2 = s.to_delta(ud, thd)
    expected = 0.5 * s.m * ud**2 + 0.5 * s.J * thd**2 + s.potential(d1) + s.potential(d2)
    assert s.energy(d1, d2, v1, v2) == pytest.approx(expected, rel=1e-14)
    assert math.isfinite(expected)
