"""Predictability horizon (flangedyn.dynamics): chaos for a large stiffness ratio."""

import math

import numpy as np
import pytest

import flangedyn as fd
from flangedyn.dynamics import (DEFAULT_REL_PERTURBATION, GENERIC_DIRECTION,
                                predictability_horizon, separation)

IMPACT = fd.State(0.0, 0.0, 0.0, 1.0)


def stiff_bilinear(J=2500.0, ratio=1000.0):
    """Compression ``ratio`` times stiffer than tension (m = 1000, L = 1)."""
    return fd.System(m=1000.0, J=J, L=1.0,
                     spring=fd.make_spring("bilinear", a=19_045e3, b=19_045e3 * ratio))


def test_chaotic_bilinear_has_a_short_horizon():
    s = stiff_bilinear()
    h = predictability_horizon(s, IMPACT, 1.0)
    assert h is not None and 0.05 < h < 0.8
    sep = separation(s, IMPACT, 1.0)
    # the separation starts at the size of the perturbation and grows by many decades
    assert sep.distance[0] <= 2 * DEFAULT_REL_PERTURBATION
    assert np.max(sep.distance) > 0.1
    assert sep.first_time_above(0.1) == pytest.approx(h)
    # exponential growth: a perturbation 1000 times smaller buys only a bounded extra
    # time (ln(1000)/λ), not 1000 times more
    h_small = predictability_horizon(s, IMPACT, 2.0, rel_perturbation=1e-12, n_points=4001)
    assert h_small is not None and h < h_small < h + 0.8


def test_horizon_is_located_between_output_instants():
    s = stiff_bilinear()
    coarse = predictability_horizon(s, IMPACT, 1.0, n_points=1001)
    fine = predictability_horizon(s, IMPACT, 1.0, n_points=8001)
    assert coarse == pytest.approx(fine, abs=2e-3)


def test_linear_springs_stay_predictable():
    s = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("linear"))
    sep = separation(s, IMPACT, 5.0, n_points=10001)
    assert sep.first_time_above(0.1) is None
    assert predictability_horizon(s, IMPACT, 5.0, n_points=10001) is None
    assert np.max(sep.distance) < 100 * DEFAULT_REL_PERTURBATION


def test_uncoupled_bilinear_is_two_oscillators_and_stays_predictable():
    # mL² = J: each spring is its own bilinear oscillator, whose period does not
    # depend on the amplitude: a perturbation never grows, same stiffness ratio
    s = stiff_bilinear(J=1000.0)
    assert s.is_uncoupled
    sep = separation(s, IMPACT, 5.0, n_points=10001)
    assert sep.first_time_above(0.1) is None
    assert np.max(sep.distance) < 1e3 * DEFAULT_REL_PERTURBATION


def test_perturbing_only_the_impact_does_not_separate():
    """A bilinear law is positively homogeneous: scaling θ̇0 scales the whole motion,
    so a perturbation of θ̇0 alone stays of its own size while a generic one of the
    same size grows to the amplitude. Hence the generic direction."""
    s = stiff_bilinear()
    t_end = 0.6
    generic = separation(s, IMPACT, t_end, n_points=1201)
    along = separation(s, IMPACT, t_end, n_points=1201, direction=(0, 0, 0, 1))
    assert along.perturbation.u == along.perturbation.u_dot == along.perturbation.theta == 0
    assert generic.first_time_above(0.1) is not None
    assert along.first_time_above(0.1) is None
    # the motion rescaled by λ = 1 + Δθ̇0/θ̇0: the distance is (λ − 1) |δ(t)| / amplitude
    # (≤ λ − 1) plus round-off (generic, ~1e-16, growing like a generic perturbation)
    scale = along.perturbation.theta_dot / IMPACT.theta_dot
    early = along.t <= 0.3
    assert np.max(along.distance[early]) <= 1.01 * scale
    assert np.max(generic.distance[early]) > 100 * DEFAULT_REL_PERTURBATION
    assert np.max(along.distance) < 1e3 * DEFAULT_REL_PERTURBATION
    assert np.max(generic.distance) > 1e5 * np.max(along.distance)
    # every component of the generic perturbation is non-zero
    p = generic.perturbation
    assert all(v != 0 for v in (p.u, p.theta, p.u_dot, p.theta_dot))


def test_reference_is_reused_and_must_match():
    s = stiff_bilinear()
    ref = fd.simulate(s, IMPACT, t_end=1.0, n_points=2001)
    sep = separation(s, IMPACT, 1.0, reference=ref)
    assert sep.reference is ref
    assert sep.first_time_above(0.1) == pytest.approx(predictability_horizon(s, IMPACT, 1.0))
    with pytest.raises(ValueError, match="output grid"):
        separation(s, IMPACT, 1.0, n_points=1001, reference=ref)
    with pytest.raises(ValueError, match="same initial state"):
        separation(s, fd.State(theta_dot=2.0), 1.0, reference=ref)


def test_escape_in_one_run_only_counts_as_separated():
    # a quadratic law started just below its escape threshold: the perturbed run's
    # fate must not be hidden by comparing only the common prefix
    from flangedyn.presets import PRESETS
    s = PRESETS["fig13"].system()
    ref = fd.simulate(s, theta_dot0=200.0)
    assert ref.status == "escaped"
    sep = separation(s, ref.initial, 1.0, reference=ref)
    assert sep.distance.size == max(ref.t.size, sep.perturbed.t.size)
    if sep.perturbed.t.size != ref.t.size:
        assert math.isinf(sep.distance[-1])


def test_rest_has_no_separation():
    s = stiff_bilinear()
    sep = separation(s, fd.State(), 0.1, n_points=101)
    assert np.all(sep.distance == 0) and sep.first_time_above(0.1) is None


@pytest.mark.parametrize("kw, needle", [
    ({"rel_perturbation": 0.0}, "rel_perturbation"),
    ({"rel_perturbation": "x"}, "rel_perturbation"),
    ({"threshold": 1e-12}, "threshold"),
    ({"threshold": math.nan}, "threshold"),
    ({"direction": (0, 0, 0, 0)}, "direction"),
    ({"direction": (1, 2)}, "direction"),
])
def test_bad_arguments_name_themselves(kw, needle):
    with pytest.raises(ValueError, match=needle):
        predictability_horizon(stiff_bilinear(), IMPACT, 0.1, n_points=11, **kw)


def test_generic_direction_is_generic():
    n = np.asarray(GENERIC_DIRECTION)
    assert n.shape == (4,) and np.all(n != 0)
    assert len({abs(v) for v in n}) == 4
