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


# ---------------------------------------------------------------------------
# The largest Lyapunov exponent

from flangedyn.dynamics import lyapunov, lyapunov_cost, regular_bound  # noqa: E402
from flangedyn.presets import PRESETS  # noqa: E402


def test_chaotic_bilinear_has_a_clearly_positive_exponent():
    s = stiff_bilinear()
    lyap = lyapunov(s, IMPACT, 10.0)
    assert lyap.status == "ok" and lyap.saturated == 0
    lam = lyap.lambda_per_s
    assert lam > 10.0 and lyap.spread_per_s < 0.5 * lam
    assert lam > 10 * lyap.regular_bound_per_s
    # the exponent and the horizon are two views of the same growth: a 1e-9
    # perturbation reaches 10 % after about ln(1e8)/λ
    h = predictability_horizon(s, IMPACT, 2.0, n_points=8001)
    assert 0.4 < h * lam / math.log(1e8) < 2.5
    # another generic direction, the same exponent (within its spread)
    other = lyapunov(s, IMPACT, 10.0, direction=(0.3, 0.7, -0.5, 0.2))
    assert abs(other.lambda_per_s - lam) < 0.25 * lam


@pytest.mark.parametrize("name", ["fig13", "fig26"])
def test_uncoupled_presets_have_a_zero_exponent(name):
    p = PRESETS[name]
    lyap = lyapunov(p.system(), p.initial(), 100.0)
    assert lyap.status == "ok"
    assert abs(lyap.lambda_per_s) < 0.05 and lyap.lambda_per_s < lyap.regular_bound_per_s
    # a linear (phase-drift) separation: the total growth over 100 s is modest
    assert lyap.lambda_per_s * lyap.t_reached < math.log(1e3)


def test_linear_springs_have_a_zero_exponent():
    s = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("linear"))
    lyap = lyapunov(s, fd.State(0.001, 0.0, 0.0, 1.0), 50.0)
    assert abs(lyap.lambda_per_s) < 0.02


def test_renormalisation_keeps_the_perturbation_linear():
    s = stiff_bilinear()
    lyap = lyapunov(s, IMPACT, 5.0)
    assert lyap.t[-1] == pytest.approx(5.0)
    np.testing.assert_allclose(np.cumsum(lyap.tau_s), lyap.t)
    # each accepted segment grew by less than 1e5 (the linear regime)
    grow = np.diff(np.concatenate(([0.0], lyap.running * lyap.t)))
    assert np.all(grow < math.log(1e5))
    fixed = lyapunov(s, IMPACT, 5.0, tau=0.05)
    np.testing.assert_allclose(fixed.tau_s[:-1], 0.05)
    assert abs(fixed.lambda_per_s - lyap.lambda_per_s) < 0.25 * lyap.lambda_per_s


def test_escape_stops_the_exponent():
    s = PRESETS["fig13"].system()
    lyap = lyapunov(s, fd.State(theta_dot=200.0), 1.0)
    assert lyap.status == "escaped" and "escaped" in lyap.message


def test_regular_bound():
    assert regular_bound(10.0, 100.0) == pytest.approx(math.log1p(2 * math.pi * 1000) / 100)
    assert regular_bound(10.0, 0.0) == math.inf


@pytest.mark.parametrize("kw, needle", [
    ({"tau": 1e-9}, "tau"),
    ({"max_segments": 1}, "max_segments"),
    ({"rel_perturbation": 1.0}, "rel_perturbation"),
    ({"direction": (0, 0, 0, 0)}, "direction"),
])
def test_lyapunov_bad_arguments(kw, needle):
    with pytest.raises(ValueError, match=needle):
        lyapunov(stiff_bilinear(), IMPACT, 1.0, **kw)


def test_lyapunov_at_rest_is_refused():
    with pytest.raises(ValueError, match="rest"):
        lyapunov(stiff_bilinear(), fd.State(), 1.0)


def test_lyapunov_cost_bounds_the_segments():
    s = stiff_bilinear()
    c = lyapunov_cost(s, IMPACT, 100.0)
    one = fd.estimate_cost(s, 100.0, 2, IMPACT)
    assert c.seconds > 2 * one.seconds and c.switches == 2 * one.switches


def test_lyapunov_cli_json():
    import json

    from helpers import run_cli
    proc = run_cli("lyapunov", "--preset", "fig22", "--b", str(19_045e3 * 1000), "--t-end", "5",
                   "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    for key in ("lambda_per_s", "spread", "predictability_horizon_s", "regular_bound_per_s",
                "segments", "status", "parameters"):
        assert key in info
    assert info["lambda_per_s"] > 10 and 0 < info["predictability_horizon_s"] < 2
    assert info["parameters"]["b"] == 19_045e3 * 1000
    bad = run_cli("lyapunov", "--preset", "fig22", "--t-end", "nan")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
