"""Poincaré sections and the classification (flangedyn.dynamics.poincare, classify)."""

import io
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flangedyn as fd
from helpers import run_cli
from flangedyn.dynamics import (DISTINCT_RTOL, SECTIONS, classify, lyapunov, needs_lyapunov,
                                poincare, poincare_cost)
from flangedyn.dynamics.sections import _count_distinct
from flangedyn.presets import PRESETS
from flangedyn.system import ZONE_SPRINGS

IMPACT = fd.State(0.0, 0.0, 0.0, 1.0)


def preset(name):
    p = PRESETS[name]
    return p.system(), p.initial()


def stiff_bilinear(ratio=1000.0, J=2500.0):
    return fd.System(1000.0, J, 1.0, fd.make_spring("bilinear", a=19_045e3, b=19_045e3 * ratio))


def opening_switches(result, spring):
    """Instants at which spring 0/1 passes from compression to tension, read off the
    switch list with the zone table (independently of flangedyn.dynamics)."""
    return np.array([w.t for w in result.switches
                     if not ZONE_SPRINGS[w.from_zone][spring] and ZONE_SPRINGS[w.to_zone][spring]])


@pytest.mark.parametrize("section, spring", [("delta2", 1), ("delta1", 0)])
def test_bilinear_points_are_the_exact_switch_states(section, spring):
    s, st = preset("fig22")
    sec = poincare(s, st, 5.0, section)
    ref = fd.simulate(s, st, t_end=5.0, n_points=2)
    switches = opening_switches(ref, spring)
    assert sec.n_returns == switches.size > 100
    # the crossings are the solver's switch instants (to an ulp or two of t)
    np.testing.assert_allclose(sec.times, switches, rtol=0, atol=1e-13)
    # the state there is the exact one: a run that ends exactly at the switch instant
    amp = max(sec.scales[0], np.abs(ref.delta1).max())
    for i in (0, 1, 17, sec.n_returns // 2, sec.n_returns - 1):
        r = fd.simulate(s, st, t_end=switches[i], n_points=2)
        end = np.array([r.u[-1], r.theta[-1], r.u_dot[-1], r.theta_dot[-1]])
        got = sec.states[i]
        assert np.max(np.abs(got[[0, 1]] - end[[0, 1]])) <= 1e-12 * amp
        assert np.max(np.abs(got[[2, 3]] - end[[2, 3]])) <= 1e-12 * sec.scales[1]
    d = sec.delta2 if section == "delta2" else sec.delta1
    v = sec.delta_dot2 if section == "delta2" else sec.delta_dot1
    assert np.max(np.abs(d)) <= 1e-15 * amp and np.all(v > 0)
    # the points are the other spring's (δ, δ̇)
    other = "delta1" if section == "delta2" else "delta2"
    np.testing.assert_array_equal(sec.points[:, 0], getattr(sec, other))
    assert sec.coordinates == SECTIONS[section][1]


def test_linear_points_lie_on_the_closed_form_zero():
    # linear springs: u ≡ 0 after an impact, θ = θ̇0/ω sin ωt crosses zero at k π/ω
    s, st = preset("fig12")
    sec = poincare(s, st, 2.0, "delta2")
    w = np.sqrt(2 * s.spring.a * s.L**2 / s.J)
    k = np.arange(1, sec.n_returns + 1)
    np.testing.assert_allclose(sec.times, (2 * k - 1) * np.pi / w, rtol=1e-13)
    assert np.max(np.abs(sec.delta2)) < 1e-18
    assert sec.n_distinct() == 1


@pytest.mark.parametrize("name", ["fig22", "fig12"])
def test_exact_theta_section(name):
    s, st = preset(name)
    t_end = 2.0
    sec = poincare(s, st, t_end, "theta")
    fine = fd.simulate(s, st, t_end=t_end, n_points=200_001)
    up = np.flatnonzero((fine.theta[:-1] < 0) & (fine.theta[1:] >= 0))
    assert sec.n_returns == up.size > 10
    assert np.all((fine.t[up] <= sec.times) & (sec.times <= fine.t[up + 1]))
    st_ = sec.states
    assert np.max(np.abs(st_[:, 1])) < 1e-15 and np.all(st_[:, 3] > 0)
    for i in (0, sec.n_returns - 1):
        r = fd.simulate(s, st, t_end=sec.times[i], n_points=2)
        assert abs(r.theta[-1]) < 1e-14
        np.testing.assert_allclose([r.u[-1], r.u_dot[-1], r.theta_dot[-1]],
                                   st_[i, [0, 2, 3]], rtol=0, atol=1e-13)


def scipy_events(system, initial, t_end, section):
    """Upward crossings by scipy's solve_ivp(DOP853) event location (the baseline)."""
    s, L = system, system.L
    c = {"delta2": (1.0, -L), "delta1": (1.0, L), "theta": (0.0, 1.0)}[section]

    def rhs(t, y):
        f1, f2 = s.force(y[0] + L * y[1]), s.force(y[0] - L * y[1])
        return [y[2], y[3], -(f1 + f2) / s.m, -L * (f1 - f2) / s.J]

    def event(t, y):
        return c[0] * y[0] + c[1] * y[1]

    event.direction = 1
    amp = 0.01
    sol = solve_ivp(rhs, (0.0, t_end), [initial.u, initial.theta, initial.u_dot,
                                        initial.theta_dot], method="DOP853", rtol=1e-13,
                    atol=[1e-13 * amp, 1e-13 * amp / L, 1e-13, 1e-13 / L], events=event)
    te, ye = sol.t_events[0], sol.y_events[0]
    return te[te > 0], ye[te > 0]


@pytest.mark.parametrize("name, section", [("fig17", "delta2"), ("fig30", "delta1"),
                                           ("fig17", "theta"), ("fig26", "theta")])
def test_polynomial_crossings_match_scipy_events(name, section):
    s, st = preset(name)
    sec = poincare(s, st, 3.0, section)
    te, ye = scipy_events(s, st, 3.0, section)
    assert sec.n_returns == te.size > 50
    assert np.max(np.abs(sec.times - te)) < 1e-11      # seconds
    x_amp, v_amp = sec.scales[0], sec.scales[1]
    err = np.abs(sec.states - ye)
    L = s.L
    assert np.max(err[:, 0]) < 1e-9 * x_amp and np.max(err[:, 1]) < 1e-9 * x_amp / L
    assert np.max(err[:, 2]) < 1e-9 * v_amp and np.max(err[:, 3]) < 1e-9 * v_amp / L
    # on the section to round-off
    c = np.array(SECTIONS[section][0])
    g = np.column_stack([sec.delta1, sec.delta2]) @ c
    assert np.max(np.abs(g)) < 1e-14 * x_amp


def test_count_distinct_tolerance():
    base = np.array([[0.1, 0.2], [0.5, -0.3]])
    near = base + 0.4 * DISTINCT_RTOL
    far = base + 3 * DISTINCT_RTOL
    assert _count_distinct(np.vstack([base, near]), DISTINCT_RTOL) == 2
    assert _count_distinct(np.vstack([base, far]), DISTINCT_RTOL) == 4
    assert _count_distinct(np.vstack([base, near, far]), DISTINCT_RTOL) == 4
    assert _count_distinct(np.empty((0, 2)), DISTINCT_RTOL) == 0


def test_uncoupled_is_periodic():
    for name in ("fig13", "fig26"):
        s, st = preset(name)
        sec = poincare(s, st, 20.0)
        assert sec.n_returns > 500 and sec.n_distinct() == 1
        assert not needs_lyapunov(sec)
        assert classify(sec).kind == "periodic"


def test_article_bilinear_is_quasi_periodic():
    # fig22: thousands of distinct returns, but a zero Lyapunov exponent
    s, st = preset("fig22")
    sec = poincare(s, st, 100.0)
    assert sec.n_returns > 2000 and sec.n_distinct() == sec.n_returns
    assert needs_lyapunov(sec)
    assert classify(sec).kind == "undetermined"          # the points alone do not decide
    lyap = lyapunov(s, st, 100.0)
    got = classify(sec, lyap)
    assert got.kind == "quasi-periodic", got.reason


def test_stiff_bilinear_is_chaotic():
    s = stiff_bilinear()
    sec = poincare(s, IMPACT, 10.0)
    assert sec.n_distinct() == sec.n_returns > 100
    got = classify(sec, lyapunov(s, IMPACT, 10.0))
    assert got.kind == "chaotic", got.reason


def test_too_few_returns_or_escape_is_undetermined():
    s, st = preset("fig16")            # uncoupled, only spring 1 moving: δ2 ≡ 0
    sec = poincare(s, st, 2.0, "delta2")
    assert sec.n_returns == 0
    assert classify(sec).kind == "undetermined"
    sec1 = poincare(s, st, 2.0, "delta1")
    assert sec1.n_returns > 30 and classify(sec1).kind == "periodic"
    esc = poincare(PRESETS["fig13"].system(), fd.State(theta_dot=200.0), 1.0)
    assert esc.result.status == "escaped" and classify(esc).kind == "undetermined"


def test_damped_motion_is_not_classified():
    s = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("bilinear"), damping=2000.0)
    sec = poincare(s, IMPACT, 2.0)
    assert sec.n_returns > 16 and "damped" in classify(sec).reason


def test_csv_has_the_full_state():
    s, st = preset("fig22")
    sec = poincare(s, st, 1.0)
    buf = io.StringIO()
    sec.to_csv(buf)
    text = buf.getvalue().splitlines()
    assert text[0] == "t,u,theta,u_dot,theta_dot,delta1,delta2,delta_dot1,delta_dot2"
    data = np.loadtxt(text[1:], delimiter=",")
    np.testing.assert_array_equal(data[:, 0], sec.times)
    np.testing.assert_array_equal(data[:, 1:5], sec.states)
    np.testing.assert_array_equal(data[:, 7], sec.delta_dot1)


@pytest.mark.parametrize("kw, needle", [({"section": "u"}, "section"),
                                        ({"t_end": 0.0}, "t_end"),
                                        ({"t_end": "x"}, "t_end")])
def test_bad_arguments(kw, needle):
    s, st = preset("fig22")
    args = {"t_end": 1.0, **kw}
    with pytest.raises(ValueError, match=needle):
        poincare(s, st, **args)


def test_theta_section_refuses_what_it_cannot_sample():
    with pytest.raises(ValueError, match="lower t_end"):
        poincare(stiff_bilinear(), IMPACT, 5e4, "theta")
    assert poincare_cost(stiff_bilinear(), IMPACT, 10.0).seconds > 0




def test_cli_json(tmp_path):
    out = tmp_path / "p.csv"
    proc = run_cli("poincare", "--preset", "fig22", "--t-end", "20", "--json", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    for key in ("points", "times", "section", "n_distinct", "classification",
                "classification_reason", "lambda_per_s", "n_returns", "parameters"):
        assert key in info
    s, st = preset("fig22")
    sec = poincare(s, st, 20.0)
    assert info["section"] == "delta2" and info["points"] == sec.points.tolist()
    assert info["times"] == sec.times.tolist() and info["n_distinct"] == sec.n_distinct()
    assert info["classification"] == "quasi-periodic"
    assert out.read_text().count("\n") == sec.n_returns + 1
    proc = run_cli("poincare", "--preset", "fig13", "--t-end", "5", "--section", "theta",
                   "--json")
    info = json.loads(proc.stdout)
    assert info["classification"] == "periodic" and info["lambda_per_s"] is None


@pytest.mark.parametrize("args, needle", [
    (("--section", "u"), "--section"),
    (("--t-end", "-2"), "t_end"),
    (("--t-end", "1e5"), "--max-seconds"),
    (("--theta-dot0", "1e9"), "θ̇0"),
])
def test_cli_bad_input_is_one_line(args, needle):
    proc = run_cli("poincare", "--preset", "fig22", *args)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and needle in proc.stderr
    assert "Traceback" not in proc.stderr
