import math

import numpy as np
import pytest
from scipy.optimize import brentq

import flangedyn as fd
from flangedyn.analysis import dominant_frequency
from flangedyn.presets import PRESETS
from helpers import ALL_MODELS, article_system, relative_error_vs_reference


# ---- closed forms ---------------------------------------------------------
def test_linear_closed_form_matches_eqs_26_29():
    s = article_system("linear", J=2500.0)
    r = fd.simulate(s, u0=1e-3, theta0=-2e-3, u_dot0=0.2, theta_dot0=1.0, t_end=0.5,
                    n_points=501)
    a = s.spring.a
    w1, w2 = math.sqrt(2 * a / s.m), math.sqrt(2 * a * s.L**2 / s.J)
    t = r.t
    np.testing.assert_allclose(r.u, 1e-3 * np.cos(w1 * t) + 0.2 / w1 * np.sin(w1 * t),
                               rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.theta, -2e-3 * np.cos(w2 * t) + 1.0 / w2 * np.sin(w2 * t),
                               rtol=0, atol=1e-15)
    assert r.solver == "closed-form"


def test_linear_transverse_impact_keeps_u_zero():
    r = fd.simulate(PRESETS["fig12"].system(), theta_dot0=1.0)
    assert np.all(r.u == 0.0) and np.all(r.u_dot == 0.0)
    assert np.abs(r.theta).max() > 1e-3
    assert r.zones_visited == [2, 4]  # a pure rotation only visits II and IV


def test_all_three_solvers_agree_on_linear_springs():
    s = article_system("linear", J=1800.0)
    kw = dict(u0=2e-4, theta_dot0=0.7, u_dot0=-0.1, t_end=0.3, n_points=301)
    exact = fd.simulate(s, **kw)
    modal = fd.simulate(s, method="exact-modal", **kw)
    dop = fd.simulate(s, method="dop853", **kw)
    scale = np.abs(exact.delta1).max()
    assert np.abs(modal.delta1 - exact.delta1).max() < 1e-13 * scale
    assert np.abs(dop.delta1 - exact.delta1).max() < 1e-10 * scale
    # switch instants of the closed form equal those found on the dense output
    ts = np.array([sw.t for sw in exact.switches])
    td = np.array([sw.t for sw in dop.switches])
    assert ts.size == td.size > 5
    assert np.abs(ts - td).max() < 1e-9


# ---- accuracy against an independent integration -----------------------------
#: how far each law's solution may be from scipy's DOP853 at rtol 1e-13 (relative):
#: the bound is the reference's own accuracy. A bilinear motion of 87 zone switches
#: is integrated by scipy in 87 pieces, and on fig22 the reference moves by 4e-12 to
#: 2e-10 as its rtol goes from 5e-14 to 3e-12 (and by CPU: 1e-11 held on one machine,
#: 4.5e-11 on an AMD EPYC). The exact solutions are checked to round-off elsewhere:
#: the linear against its closed form (1e-15), the bilinear switch instants as
#: roots (below) and both laws' energy (1e-13 here, against 1e-10 for an integration).
REFERENCE_BOUND = {"linear": 1e-11, "bilinear": 3e-10, "quadratic": 1e-9, "cubic": 1e-9}
@pytest.mark.parametrize("model, J", ALL_MODELS)
@pytest.mark.parametrize("formulation", fd.FORMULATIONS)
def test_accuracy_against_independent_reference(model, J, formulation):
    s = article_system(model, J=J, formulation=formulation)
    r = fd.simulate(s, theta_dot0=1.0, t_end=1.0, n_points=2001)
    err, _ = relative_error_vs_reference(r)
    assert r.ok and err <= REFERENCE_BOUND[model], err
    # the exact solutions keep the energy to round-off, an integration does not
    assert r.energy_drift <= (1e-13 if model in ("linear", "bilinear") else 1e-10)


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_is_accurate_and_conserves_energy(name):
    p = PRESETS[name]
    r = fd.simulate(p.system(), p.initial(), t_end=1.0, n_points=2001)
    err, _ = relative_error_vs_reference(r)
    drift = 1e-13 if p.model in ("linear", "bilinear") else 1e-10
    assert r.ok and err <= REFERENCE_BOUND[p.model] and r.energy_drift <= drift, (
        err, r.energy_drift)


def test_bilinear_switch_instants_match_event_location():
    s = PRESETS["fig22"].system()
    r = fd.simulate(s, theta_dot0=1.0, t_end=0.5)
    err, events = relative_error_vs_reference(r)
    ours = np.array([sw.t for sw in r.switches])
    ref = np.array([e for e in events if e > 0][: ours.size])  # t = 0 is the start
    assert ours.size >= 20 and ref.size == ours.size
    period = 1 / max(max(f) for f in fd.analysis.natural_frequencies_hz(s).values())
    # the reference's own event location limits this comparison (rtol 1e-13)
    assert np.abs(ours - ref).max() < 1e-9 * period


def test_bilinear_switch_instants_are_roots_to_round_off():
    """At each reported switch instant the switching spring is at zero: its
    deformation divided by its speed (the time error) is below 1e-12 of a period."""
    s = PRESETS["fig22"].system()
    r = fd.simulate(s, theta_dot0=1.0, t_end=0.3, n_points=3)
    period = 1 / max(max(f) for f in fd.analysis.natural_frequencies_hz(s).values())
    assert len(r.switches) > 20
    for sw in r.switches:
        end = fd.simulate(s, theta_dot0=1.0, t_end=sw.t, n_points=2)
        i = -1
        time_error = min(abs(end.delta1[i]) / abs(end.delta_dot1[i]),
                         abs(end.delta2[i]) / abs(end.delta_dot2[i]))
        assert time_error <= 1e-12 * period, (sw, time_error / period)


def test_bilinear_starting_at_origin_and_on_boundary():
    s = PRESETS["fig22"].system()
    # the impact starts at the origin, on both boundaries at once
    r = fd.simulate(s, theta_dot0=1.0, t_end=0.2)
    assert r.initial_zone == 2 and r.zone[0] == 2
    # start on δ1 = 0 with δ2 > 0, moving into compression
    d2 = 0.004
    u0, th0 = s.from_delta(0.0, d2)
    r2 = fd.simulate(s, u0=u0, theta0=th0, u_dot0=-0.1, theta_dot0=-0.1 / s.L, t_end=0.2)
    assert r2.initial_zone == 4
    err, _ = relative_error_vs_reference(r2)
    assert err < 1e-11


def test_grazing_spring_finds_both_close_roots():
    """δ1 dips 1e-9 m below zero for ~1e-4 s: both crossings are found."""
    m, J, L, a = 1.0, 0.5, 1.0, 1.0   # G11 = 3, G12 = −1: δ2 > 0 pushes δ1 up
    s = fd.System(m, J, L, fd.make_spring("linear", a=a))
    eps, dip = 1e-6, 1e-9
    # δ1 = ε, δ2 = 1, δ̇1 = −v, δ̇2 = 0; δ̈1(0) ≈ −(3ε − 1) a
    acc = -(3 * eps - 1.0) * a
    v = math.sqrt(2 * acc * (eps + dip))
    u0, th0 = s.from_delta(eps, 1.0)
    ud0, thd0 = s.from_delta(-v, 0.0)
    r = fd.simulate(s, u0=u0, theta0=th0, u_dot0=ud0, theta_dot0=thd0, t_end=0.01,
                    n_points=11, method="exact-modal")
    # exact δ1(t) from the closed form of the linear system
    w1, w2 = math.sqrt(2 * a / m), math.sqrt(2 * a * L * L / J)

    def d1(t):
        return (u0 * math.cos(w1 * t) + ud0 / w1 * math.sin(w1 * t)
                + L * (th0 * math.cos(w2 * t) + thd0 / w2 * math.sin(w2 * t)))
    tm = v / acc  # near the minimum
    r1 = brentq(d1, 0.0, tm, xtol=1e-16)
    r2 = brentq(d1, tm, 2 * tm, xtol=1e-16)
    assert r2 - r1 < 1e-4
    assert [(sw.from_zone, sw.to_zone) for sw in r.switches] == [(1, 4), (4, 1)]
    # a graze is ill-conditioned: round-off in δ (~1e-16 m on a state of 1 m)
    # over the crossing speed sqrt(2·δ̈·dip) is the best any method can do
    tol = 1e-14 / math.sqrt(2 * acc * dip)
    assert r.switches[0].t == pytest.approx(r1, abs=tol)
    assert r.switches[1].t == pytest.approx(r2, abs=tol)


def test_touching_zero_without_crossing_is_not_a_switch():
    m, J, L, a = 1.0, 0.5, 1.0, 1.0
    s = fd.System(m, J, L, fd.make_spring("linear", a=a))
    eps = 1e-6
    acc = -(3 * eps - 1.0) * a
    v = math.sqrt(2 * acc * (eps - 1e-9))  # minimum 1e-9 above zero
    u0, th0 = s.from_delta(eps, 1.0)
    ud0, thd0 = s.from_delta(-v, 0.0)
    r = fd.simulate(s, u0=u0, theta0=th0, u_dot0=ud0, theta_dot0=thd0, t_end=0.01,
                    n_points=11, method="exact-modal")
    assert r.switches == []


# ---- energy, convergence ------------------------------------------------------
@pytest.mark.parametrize("model, J", ALL_MODELS)
@pytest.mark.parametrize("formulation", fd.FORMULATIONS)
def test_energy_conservation(model, J, formulation):
    s = article_system(model, J=J, formulation=formulation)
    r = fd.simulate(s, theta_dot0=3.0, u_dot0=0.5, t_end=1.0)
    assert r.ok and r.energy_drift <= 1e-10
    # the two formulations really are different laws for the polynomial springs
    if model in ("quadratic", "cubic"):
        other = "load-curve" if formulation == "paper" else "paper"
        r2 = fd.simulate(article_system(model, J=J, formulation=other), theta_dot0=3.0,
                         u_dot0=0.5, t_end=1.0)
        assert np.abs(r2.delta1 - r.delta1).max() > 1e-3 * np.abs(r.delta1).max()


def test_integrator_convergence_order_is_eight():
    s = article_system("cubic", J=2500.0)
    kw = dict(theta_dot0=2.0, t_end=0.1, n_points=11)
    ref = fd.simulate(s, rtol=1e-14, **kw)
    w = math.sqrt(s.spring.c * sum(abs(g) for g in s.inverse_mass_delta))
    period = 2 * math.pi / w
    errs = []
    for n in (8, 16):
        h = kw["t_end"] / round(kw["t_end"] / (period / n))
        r = fd.simulate(s, method="dop853", fixed_step=h, **kw)
        errs.append(np.abs(r.delta1 - ref.delta1).max())
    order = math.log2(errs[0] / errs[1])
    assert 7.0 < order < 9.5, (errs, order)


def test_default_tolerance_is_tight_and_rtol_is_honoured():
    s = article_system("quadratic", J=2500.0)
    loose = fd.simulate(s, theta_dot0=1.0, rtol=1e-6)
    tight = fd.simulate(s, theta_dot0=1.0)
    e_loose, _ = relative_error_vs_reference(loose)
    e_tight, _ = relative_error_vs_reference(tight)
    assert e_tight < 1e-9 < e_loose
    assert loose.stats["steps"] < tight.stats["steps"]


# ---- the article's qualitative findings ----------------------------------------
@pytest.mark.parametrize("model", list(fd.SPRING_MODELS))
def test_uncoupled_only_spring_1_keeps_delta2_zero_coupled_does_not(model):
    unc = fd.simulate(article_system(model, J=1000.0), delta_dot0=(1.0, 0.0))
    assert np.all(unc.delta2 == 0.0) and np.all(unc.delta_dot2 == 0.0)
    assert np.abs(unc.delta1).max() > 1e-3
    cpl = fd.simulate(article_system(model, J=2500.0), delta_dot0=(1.0, 0.0))
    assert np.abs(cpl.delta2).max() > 0.1 * np.abs(cpl.delta1).max()


def test_bilinear_transverse_frequency_grows_with_L_axial_barely_moves():
    Ls = np.array([0.4, 0.5, 0.9, 1.0, 2.0, 4.0])
    fu, fth = [], []
    for L in Ls:
        r = fd.simulate(article_system("bilinear", J=2500.0, L=L), theta_dot0=1.0,
                        t_end=2.0, n_points=8001)
        fu.append(dominant_frequency(r.t, r.u).frequency_hz)
        fth.append(dominant_frequency(r.t, r.theta).frequency_hz)
    ratio = np.array(fth) / Ls
    assert ratio.max() / ratio.min() - 1 < 0.05, ratio
    assert max(fth) / min(fth) > 5
    # The axial peak stays near the axial natural frequency, except where the
    # rectified rotation (u is pushed twice per rotation cycle) at 2·f_θ
    # outweighs it: at L = 0.5 the equations give u's peak at 2·f_θ.
    fu, fth = np.array(fu), np.array(fth)
    harmonic = np.abs(fu / (2 * fth) - 1) < 0.02
    assert list(Ls[harmonic]) == [0.5], (fu, fth)
    axial = fu[~harmonic]
    assert axial.max() / axial.min() - 1 < 0.1, fu


def test_polynomial_springs_drive_axial_motion_under_transverse_impact():
    # model.md §8: under m ü = −(f(δ1) + f(δ2)) an asymmetric law drives u
    for name in ("fig13", "fig17", "fig26", "fig30"):
        r = fd.simulate(PRESETS[name].system(), theta_dot0=1.0)
        assert np.abs(r.u).max() > 1e-3 * np.abs(r.delta1).max(), name
        # stiffer in tension: the mass drifts toward compression
        assert r.u.mean() < 0


# ---- escape and failures ----------------------------------------------------------
@pytest.mark.parametrize("formulation", fd.FORMULATIONS)
def test_quadratic_escape_is_reported_with_partial_motion(formulation):
    s = article_system("quadratic", J=1000.0, formulation=formulation)
    r = fd.simulate(s, theta_dot0=200.0, t_end=1.0)
    assert r.status == "escaped" and "barrier" in r.message
    assert 0 < r.t_stop < 1.0
    assert r.t.size < 2001 and r.t[-1] <= r.t_stop
    assert np.all(np.isfinite(r.delta1)) and np.all(np.isfinite(r.energy))
    lo, _ = s.spring.escape_limits(formulation)
    assert min(r.delta1.min(), r.delta2.min()) > lo * 1.5


def test_escape_just_below_barrier_stays_bounded():
    s = article_system("quadratic", J=1000.0)
    r = fd.simulate(s, theta_dot0=5.0)
    assert r.ok and r.energy_drift < 1e-10


@pytest.mark.parametrize("kw, msg", [
    (dict(t_end=0.0), "t_end must"), (dict(t_end=float("nan")), "t_end must"),
    (dict(n_points=1), "n_points must"), (dict(n_points=2.5), "n_points must"),
    (dict(theta_dot0=float("inf")), "theta_dot0 must be finite"),
    (dict(u0="x"), "u0 must be a number"), (dict(rtol=0.0), "rtol must"),
    (dict(delta_dot0=(1.0, float("nan"))), "delta_dot2_0 must be finite"),
    (dict(method="rk4"), "method must be one of"),
])
def test_invalid_simulate_arguments(kw, msg):
    with pytest.raises(ValueError, match=msg):
        fd.simulate(article_system("cubic"), **kw)


def test_method_must_fit_the_law():
    with pytest.raises(ValueError, match="exact-modal"):
        fd.simulate(article_system("cubic"), method="exact-modal")
    with pytest.raises(ValueError, match="dop853"):
        fd.simulate(article_system("bilinear"), method="dop853")


def test_system_at_rest_stays_at_rest():
    for model in fd.SPRING_MODELS:
        r = fd.simulate(article_system(model), t_end=0.1, n_points=5)
        assert r.ok and np.all(r.delta1 == 0) and r.switches == []


def test_spring_starting_at_rest_on_the_boundary_has_no_spurious_switch():
    """Impact with δ̇2 = 0: spring 2 leaves zero as ~t³, at round-off level at
    first. No switch may be invented there, nor a later crossing missed."""
    s = fd.System(6729.2, 9315.5, 0.05, fd.make_spring("bilinear", a=6729.2, b=1000.0),
                  "load-curve")
    r = fd.simulate(s, u_dot0=-0.5, theta_dot0=-10.0, t_end=20.0, n_points=2001)
    assert r.delta_dot2[0] == 0.0 or abs(r.delta_dot2[0]) < 1e-15
    assert all(sw.t > 1e-3 for sw in r.switches)
    assert r.energy_drift < 1e-13
    err, _ = relative_error_vs_reference(r)
    assert err < 1e-10


@pytest.mark.parametrize("name", ["fig22", "fig29", "fig30"])
def test_output_at_given_instants_is_the_same_motion(name):
    """``t_eval``: any increasing instants give the run's own states there (the
    solvers neither step to nor depend on the output instants)."""
    from flangedyn.presets import get_preset
    p = get_preset(name)
    s, st = p.system(), p.initial()
    even = fd.simulate(s, st, t_end=0.5, n_points=501)
    picked = fd.simulate(s, st, t_end=0.5, t_eval=even.t[7::13])
    assert len(picked.switches) == len(even.switches)
    for a, b in ((even.theta[7::13], picked.theta), (even.delta1[7::13], picked.delta1)):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9 * np.abs(a).max())
    shuffled = np.random.default_rng(1).uniform(0, 0.5, 50)
    with pytest.raises(ValueError, match="increasing"):
        fd.simulate(s, st, t_eval=shuffled)
    with pytest.raises(ValueError, match="end by t_end"):
        fd.simulate(s, st, t_end=0.1, t_eval=[0.05, 0.2])
    assert fd.simulate(s, st, t_eval=[0.0, 0.25]).t_requested == 0.25
