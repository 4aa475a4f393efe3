"""Viscous dampers in parallel with the springs: exact where the springs allow."""

import math

import numpy as np
import pytest

import flangedyn as fd
from flangedyn.measured import estimate_damping_ratio, parse_measured_csv
from flangedyn.presets import PRESETS
from flangedyn.reference import reference_solution

BASE = PRESETS["fig22"].system()


def damped(spring, c, formulation="paper"):
    return fd.System(BASE.m, BASE.J, BASE.L, spring, formulation, damping=c)


def test_damped_linear_equals_its_closed_form():
    a, c = 2.0e7, 3000.0
    s = damped(fd.make_spring("linear", a=a), c)
    r = fd.simulate(s, u_dot0=0.3, theta_dot0=1.0, t_end=1.0, n_points=2001)
    assert r.solver == "closed-form"
    t = r.t
    # written out here, independently: x'' + 2σx' + w²x = 0, underdamped, x(0) = 0
    for x, v0, w2, sig in ((r.u, 0.3, 2 * a / s.m, c / s.m),
                           (r.theta, 1.0, 2 * a * s.L**2 / s.J, c * s.L**2 / s.J)):
        wd = math.sqrt(w2 - sig**2)
        exact = v0 / wd * np.exp(-sig * t) * np.sin(wd * t)
        assert np.max(np.abs(x - exact)) <= 1e-13 * np.max(np.abs(exact))


@pytest.mark.parametrize("model", ["linear", "bilinear", "quadratic", "cubic"])
@pytest.mark.parametrize("c", [500.0, 20000.0])
def test_damped_runs_agree_with_an_independent_integration(model, c):
    s = damped(fd.make_spring(model), c, "load-curve" if model == "cubic" else "paper")
    r = fd.simulate(s, theta_dot0=1.0, t_end=1.0, n_points=2001)
    assert r.ok, r.message
    y, _ = reference_solution(s, fd.State(theta_dot=1.0), r.t)
    scale = max(np.abs(r.delta1).max(), np.abs(r.delta2).max())
    d1 = y[0] + s.L * y[1]
    d2 = y[0] - s.L * y[1]
    err = max(np.abs(r.delta1 - d1).max(), np.abs(r.delta2 - d2).max()) / scale
    # exact solvers: the reference's own error; DOP853: both at rtol ~1e-12
    assert err < (1e-10 if model in ("linear", "bilinear") else 1e-9), err


def test_exact_damped_bilinear_switches_are_roots():
    s = damped(fd.make_spring("bilinear"), 5000.0)
    r = fd.simulate(s, theta_dot0=1.0, t_end=0.5, n_points=11)
    assert r.solver == "exact-modal" and "damped" in r.message and len(r.switches) > 10
    for sw in r.switches[:20]:
        probe = fd.simulate(s, theta_dot0=1.0, t_end=sw.t, n_points=2)
        # at a switch instant one spring is at zero, to round-off of its amplitude
        d = min(abs(probe.delta1[-1]), abs(probe.delta2[-1]))
        assert d <= 1e-11 * max(np.abs(r.delta1).max(), 1e-3)


@pytest.mark.parametrize("model", ["bilinear", "cubic"])
def test_energy_decays_monotonically_and_the_loss_is_the_damper_work(model):
    s = damped(fd.make_spring(model), 4000.0)
    r = fd.simulate(s, theta_dot0=1.0, t_end=1.0, n_points=20001)
    E = r.energy
    assert np.all(np.diff(E) <= 1e-12 * E[0])
    assert E[-1] < 0.5 * E[0]
    lost = E[0] - E
    W = r.damper_work
    assert np.max(np.abs(lost - W)) <= 1e-7 * E[0]
    assert r.energy_balance_error <= 1e-7 and math.isnan(r.energy_drift)


def test_zero_damping_is_the_undamped_model_exactly():
    r0 = fd.simulate(BASE, theta_dot0=1.0, t_end=0.5, n_points=501)
    r1 = fd.simulate(damped(BASE.spring, 0.0), theta_dot0=1.0, t_end=0.5, n_points=501)
    np.testing.assert_array_equal(r0.theta, r1.theta)
    assert r1.energy_drift < 1e-13


def test_damping_ratio_round_trip_through_the_decay_estimate():
    s0 = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("linear", a=2.0e7))
    c = s0.damping_for_ratio(0.02)
    s = fd.System(1000.0, 2500.0, 1.0, s0.spring, damping=c)
    r = fd.simulate(s, theta_dot0=1.0, t_end=2.0, n_points=20001)
    est = estimate_damping_ratio(r.t, r.theta)
    assert est["zeta"] == pytest.approx(0.02, rel=1e-3)
    assert est["f_d_hz"] == pytest.approx(math.sqrt(2 * 2e7 / 2500 * (1 - 0.02**2)) / (2 * math.pi),
                                          rel=1e-4)
    # an undamped record has no decay
    r0 = fd.simulate(s0, theta_dot0=1.0, t_end=2.0, n_points=20001)
    assert abs(estimate_damping_ratio(r0.t, r0.theta)["zeta"]) < 1e-6


@pytest.mark.parametrize("bad", [-1.0, math.nan, "x"])
def test_bad_damping_is_refused(bad):
    with pytest.raises(ValueError, match="damping"):
        fd.System(1.0, 1.0, 1.0, damping=bad)


@pytest.mark.parametrize("text,msg", [
    ("t,v\n", "header must be"),
    ("t,u\n0,1\n", "at least 8"),
    ("t,u\n" + "".join(f"{i},{i}\n" for i in range(8)) + "3,1\n", "increase"),
    ("t,u\n" + "".join(f"{i},{i}\n" for i in range(8)) + "9,abc\n", "line 10"),
])
def test_bad_measured_csv_gets_its_message(text, msg):
    with pytest.raises(ValueError, match=msg):
        parse_measured_csv(text)


def test_cli_damping_ratio_sets_the_damper(capsys):
    import json

    from flangedyn import cli
    assert cli.main(["simulate", "--preset", "fig22", "--damping-ratio", "0.02", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    s = PRESETS["fig22"].system()
    assert info["damping_Ns_per_m"] == pytest.approx(s.damping_for_ratio(0.02), rel=1e-15)
    assert "damped" in info["message"] and info["energy_drift"] is None
    assert info["energy_balance_error"] < 1e-4
    with pytest.raises(SystemExit) as e:
        cli.main(["simulate", "--damping", "1", "--damping-ratio", "0.1"])
    assert e.value.code == 2
    assert "give --damping or --damping-ratio, not both" in capsys.readouterr().err
