"""What the energy figures claim (Result.energy_drift, energy_drift_over_e0,
energy_scale; README and the summary): checked where the claims could be false."""

import numpy as np
import pytest

import flangedyn as fd
from flangedyn.analysis import summary
from flangedyn.presets import PRESETS


def literal(r):
    return float(np.max(np.abs(r.energy - r.energy0)) / abs(r.energy0))


def escape_threshold(system, lo=0.1, hi=500.0, iters=40):
    """Largest impact θ̇0 [rad/s] (to 2^-40 of the bracket) whose run stays "ok"."""
    assert fd.simulate(system, theta_dot0=lo).ok
    assert not fd.simulate(system, theta_dot0=hi).ok
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if fd.simulate(system, theta_dot0=mid).ok:
            lo = mid
        else:
            hi = mid
    return lo


@pytest.mark.parametrize("name", ["fig13", "fig17"])
@pytest.mark.parametrize("formulation", ["paper", "load-curve"])
def test_near_a_quadratic_barrier_the_scaled_drift_is_up_to_5x_smaller(name, formulation):
    p = PRESETS[name]
    s = fd.System(p.m, p.J, p.L, fd.make_spring(p.model, **p.coefficients), formulation)
    crit = escape_threshold(s)
    ratios = []
    for frac in (0.3, 0.9, 0.999, 1.0):
        r = fd.simulate(s, theta_dot0=crit * frac)
        assert r.ok
        ratio = r.energy_scale / abs(r.energy0)
        ratios.append(ratio)
        # the documented relations, exactly
        assert r.energy_drift_over_e0 == pytest.approx(literal(r), rel=1e-12)
        assert r.energy_drift == pytest.approx(literal(r) / ratio, rel=1e-12)
        assert r.energy_drift <= r.energy_drift_over_e0
        # the documented bound for a quadratic law that has not passed its barrier
        assert ratio >= 1 - 1e-12, ratio
        assert ratio <= 5 * (1 + 1e-9), ratio
        # the summary's headline figure is the literal one, the scale beside it
        info = summary(r, predictability_horizon=False)
        assert info["energy_drift_over_E0"] == pytest.approx(literal(r), rel=1e-12)
        assert info["energy_scale_J"] == r.energy_scale
        assert info["energy_drift_over_scale"] == r.energy_drift
    # near the barrier the two figures differ by far more than "a few per cent":
    # the claim the README used to make is false there
    assert ratios[0] < ratios[1] < ratios[2] <= ratios[3]
    assert ratios[-1] > 4.0


def test_linear_and_bilinear_figures_agree():
    for name in ("fig12", "fig22"):
        for theta_dot0 in (0.5, 3.0):
            r = fd.simulate(PRESETS[name].system(), theta_dot0=theta_dot0)
            assert r.energy_scale == pytest.approx(r.energy0, rel=1e-12)
            assert r.energy_drift == pytest.approx(r.energy_drift_over_e0, rel=1e-12)


@pytest.mark.parametrize("formulation, bound", [("paper", 1.69), ("load-curve", 1.53)])
def test_article_cubic_scale_is_within_its_documented_bound(formulation, bound):
    c = fd.Cubic()
    d = np.linspace(-3, 3, 600_001)
    d = d[d != 0]
    terms_over_v = np.max(c.potential_scale(d, formulation) / c.potential(d, formulation))
    assert terms_over_v == pytest.approx(bound, abs=0.005)
    s = fd.System(1000.0, 2500.0, 1.0, c, formulation)
    for theta_dot0 in (0.5, 5.0, 50.0, 500.0):
        r = fd.simulate(s, theta_dot0=theta_dot0)
        assert r.ok
        scale = r.energy_scale / r.energy0
        assert scale >= 1 - 1e-12, scale
        assert scale <= terms_over_v * (1 + 1e-9), (scale, terms_over_v)
