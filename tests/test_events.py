"""Zone bookkeeping: switches, simultaneous crossings, dips inside a step, escape.

The switch list is checked against the springs' own signs, sampled finely, and
against an independent event location (scipy's solve_ivp), never against numbers
typed in.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import flangedyn as fd
from flangedyn.presets import PRESETS
from flangedyn.solvers.common import simultaneous_tolerance

from helpers import article_system


def zones_from_switches(r, t):
    """The zone at each instant ``t`` implied by the switch list alone (a switch at
    t_s is in force from t_s on: its instant is the first point past the root); past
    an escape, by the switches computed after it."""
    every = list(r.switches) + list(r.switches_after_escape)
    ts = np.array([sw.t for sw in every])
    after = np.array([r.initial_zone] + [sw.to_zone for sw in every])
    return after[np.searchsorted(ts, t, side="right")]


def sign_zones(d1, d2):
    return np.where(d1 >= 0, np.where(d2 >= 0, 1, 2), np.where(d2 >= 0, 4, 3))


def assert_switches_consistent(r):
    # every switch changes the zone, and starts from the zone the last one ended in
    zone = r.initial_zone
    for sw in list(r.switches) + list(r.switches_after_escape):
        assert sw.from_zone == zone and sw.to_zone != zone, (sw, zone)
        zone = sw.to_zone
    # the zone the switches imply is the zone reported at every output instant
    implied = zones_from_switches(r, r.t)
    assert np.array_equal(implied, r.zone), np.flatnonzero(implied != r.zone)[:5]


# ---- 1. simultaneous crossings ----------------------------------------------------
@pytest.mark.parametrize("name", ["fig13", "fig26"])
def test_symmetric_presets_visit_what_the_equations_give(name):
    p = PRESETS[name]
    r = fd.simulate(p.system(), p.initial())
    assert r.zones_visited == [2, 3, 4]
    assert_switches_consistent(r)
    # zone I, had it been visited, would have been for a round-off instant:
    # no two switches are closer than the stated tolerance
    ts = np.diff([sw.t for sw in r.switches])
    assert ts.min() > simultaneous_tolerance(1e-3, 1e-12)


@pytest.mark.parametrize("model", list(fd.SPRING_MODELS))
@pytest.mark.parametrize("formulation", fd.FORMULATIONS)
def test_motion_without_rotation_stays_in_zones_one_and_three(model, formulation):
    s = article_system(model, formulation=formulation)
    r = fd.simulate(s, u0=0.002, t_end=1.0)
    assert np.all(r.theta == 0)
    assert set(r.zones_visited) <= {1, 3}, r.zones_visited
    assert set(np.unique(r.zone)) <= {1, 3}
    # one switch per sign change of u (= δ1 = δ2), every switch I <-> III
    crossings = np.count_nonzero(np.diff(np.signbit(r.u)))
    assert len(r.switches) == crossings > 10
    assert {(sw.from_zone, sw.to_zone) for sw in r.switches} <= {(1, 3), (3, 1)}
    assert_switches_consistent(r)


# ---- 2. a dip through zero inside one step ----------------------------------------
DIP = dict(state=fd.State(0.0006125024723113108, -0.00013827451124202007,
                          0.6224677830285384, 0.8676698432199139), t_end=0.008)


def test_a_short_dip_inside_one_step_is_two_switches():
    s = fd.System(1000.0, 500.0, 1.0, fd.make_spring("cubic"))
    r = fd.simulate(s, DIP["state"], t_end=DIP["t_end"], n_points=8001)
    assert np.count_nonzero(r.zone == 2) > 0
    assert r.zones_visited == [1, 2]
    assert [(sw.from_zone, sw.to_zone) for sw in r.switches] == [(1, 2), (2, 1)]
    assert_switches_consistent(r)
    # the instants against scipy's event location on an independent integration
    events = _scipy_crossings(s, DIP["state"], DIP["t_end"], spring=2)
    assert len(events) == 2
    np.testing.assert_allclose([sw.t for sw in r.switches], events, rtol=0, atol=1e-10)


def _scipy_crossings(s, state, t_end, spring, level=0.0):
    p1, p2, p3 = s.spring.force_poly(s.formulation)
    L = s.L

    def f(d):
        return d * (p1 + d * (p2 + d * p3))

    def rhs(t, y):
        d1, d2 = y[0] + L * y[1], y[0] - L * y[1]
        return [y[2], y[3], -(f(d1) + f(d2)) / s.m, -L * (f(d1) - f(d2)) / s.J]

    def event(t, y):
        return (y[0] + L * y[1] if spring == 1 else y[0] - L * y[1]) - level

    y0 = [state.u, state.theta, state.u_dot, state.theta_dot]
    sol = solve_ivp(rhs, (0, t_end), y0, method="DOP853", rtol=1e-13, atol=1e-18,
                    events=event, max_step=t_end / 2000)
    return sol.t_events[0]


# ---- property: switches are the sign changes, at any sampling ----------------------
stiff = st.floats(min_value=1e3, max_value=1e9, allow_nan=False)


@st.composite
def polynomial_cases(draw):
    model = draw(st.sampled_from(["quadratic", "cubic"]))
    cls = fd.SPRING_MODELS[model]
    coeffs = {name: draw(stiff) if name in cls.stiff_coefficients
              else draw(st.floats(-1e9, 1e9, allow_nan=False))
              for name in cls.coefficient_info}
    s = fd.System(draw(st.floats(1e-2, 1e4)), draw(st.floats(1e-2, 1e4)),
                  draw(st.floats(0.05, 5.0)), fd.make_spring(model, **coeffs),
                  draw(st.sampled_from(fd.FORMULATIONS)))
    # at rest, or 1 µm/s … 5 m/s either way (simulate refuses energies that underflow)
    speed = st.one_of(st.just(0.0), st.floats(1e-6, 5.0), st.floats(-5.0, -1e-6))
    k0 = float(s.spring.tangent(0.0, s.formulation))
    g = sum(abs(x) for x in s.inverse_mass_delta)
    period = 2 * math.pi / math.sqrt(k0 * g)
    # an impact, or a purely axial motion (both springs cross at the same instants)
    axial = draw(st.booleans())
    state = fd.State(0.0, 0.0, draw(speed), 0.0 if axial else draw(speed))
    return s, state, draw(st.floats(1, 15)) * period


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(case=polynomial_cases())
def test_switches_are_the_sign_changes_sampled_twenty_times_finer(case):
    s, state, t_end = case
    n = 201
    r = fd.simulate(s, state, t_end=t_end, n_points=n)
    fine = fd.simulate(s, state, t_end=t_end, n_points=20 * (n - 1) + 1)
    # the output grid does not change the integration: the same switches
    assert r.switches == fine.switches and r.status == fine.status
    for res in (r, fine):
        # the reported zone is the springs' signs (on a boundary: the one entered)
        clear = (res.delta1 != 0) & (res.delta2 != 0)
        assert np.array_equal(res.zone[clear], sign_zones(res.delta1, res.delta2)[clear])
        assert_switches_consistent(res)
    # every sign change between fine samples is a switch of that spring there,
    # and every switch is a sign change (counted per spring, per interval)
    ts = np.array([sw.t for sw in fine.switches])
    for d, zones in ((fine.delta1, (1, 2)), (fine.delta2, (1, 4))):
        flips = []
        for sw in fine.switches:
            flips.append((sw.from_zone in zones) != (sw.to_zone in zones))
        flips = np.array(flips, dtype=bool)
        idx = np.searchsorted(fine.t, ts[flips], side="right") - 1 if ts.size else []
        per_interval = np.bincount(np.asarray(idx, dtype=int), minlength=fine.t.size)
        # the side of each sample; on a boundary (an impact's t = 0) the side
        # entered, which the reported zone holds
        side = np.where(d != 0, d > 0, np.isin(fine.zone, zones))
        changed = np.diff(side)
        assert np.array_equal(per_interval[:-1] % 2 == 1, changed)


# ---- 3. escape: the instant the barrier is passed ---------------------------------
def test_escape_is_reported_at_the_barrier_passage():
    p = PRESETS["fig17"]
    s = p.system()
    r = fd.simulate(s, theta_dot0=25.0, t_end=1.0)
    assert r.status == "escaped"
    lo, _ = s.spring.escape_barriers(s.formulation)
    t_bar = r.stats["t_escape"]
    # the first passage of either spring over δ* located independently
    first = min(np.concatenate([_scipy_crossings(s, r.initial, r.t_stop, i, lo)
                                for i in (1, 2)]))
    assert t_bar == pytest.approx(first, abs=1e-10)
    assert f"{t_bar:.6g}" in r.message and t_bar < r.t_stop


def test_a_run_that_passed_the_barrier_is_never_ok():
    s = PRESETS["fig17"].system()
    lo, _ = s.spring.escape_barriers(s.formulation)
    r = fd.simulate(s, theta_dot0=19.0, t_end=0.11)
    passed = min(r.delta1.min(), r.delta2.min()) < lo
    assert passed and r.status == "escaped"
    assert 0 < r.stats["t_escape"] < 0.11
    # just below the escape energy: ok, and no escape time
    r = fd.simulate(s, theta_dot0=5.0, t_end=1.0)
    assert r.ok and "t_escape" not in r.stats
    assert min(r.delta1.min(), r.delta2.min()) > lo


def _scipy_zones_until_escape(s, state, t_end, n=20001):
    """Independently (scipy's DOP853, rtol 1e-13): the instant either spring first
    passes its barrier δ*, and the zones, in order of first visit, from the springs'
    signs sampled ``n`` times up to that instant and from it to ``t_end``."""
    lo, _ = s.spring.escape_barriers(s.formulation)
    t_bar = min(np.concatenate([_scipy_crossings(s, state, t_end, i, lo) for i in (1, 2)]))
    p1, p2, p3 = s.spring.force_poly(s.formulation)
    L = s.L

    def f(d):
        return d * (p1 + d * (p2 + d * p3))

    def rhs(t, y):
        d1, d2 = y[0] + L * y[1], y[0] - L * y[1]
        return [y[2], y[3], -(f(d1) + f(d2)) / s.m, -L * (f(d1) - f(d2)) / s.J]

    sol = solve_ivp(rhs, (0, t_end), [state.u, state.theta, state.u_dot, state.theta_dot],
                    method="DOP853", rtol=1e-13, atol=1e-18, dense_output=True)

    def zones(t):
        y = sol.sol(t)
        z = sign_zones(y[0] + L * y[1], y[0] - L * y[1])
        return list(dict.fromkeys(z[1:].tolist()))   # t = 0 is on a boundary: skip it

    return t_bar, zones(np.linspace(0, t_bar, n)), zones(np.linspace(t_bar, t_end, n))


def test_zones_and_switches_stop_at_the_escape():
    # fig13 (quadratic, uncoupled) hit at 50 rad/s: spring 2 passes its barrier in
    # zone II, and the motion, running away, then enters zone III
    p = PRESETS["fig13"]
    s = p.system()
    r = fd.simulate(s, theta_dot0=50.0, t_end=1.0)
    assert r.status == "escaped" and r.t_escape == r.stats["t_escape"]
    t_bar, before, after = _scipy_zones_until_escape(s, r.initial, r.t_stop)
    assert r.t_escape == pytest.approx(t_bar, abs=1e-10)
    assert 3 in after and 3 not in before      # zone III only after the escape
    assert r.zones_visited == before == [2]
    assert all(sw.t <= r.t_escape for sw in r.switches)
    assert len(r.switches_after_escape) >= 1
    assert all(sw.t > r.t_escape for sw in r.switches_after_escape)
    # the motion past the escape stays in the arrays, marked
    i = r.escape_index
    assert np.array_equal(r.past_escape, r.t > r.t_escape) and r.past_escape.any()
    assert r.t[i - 1] <= r.t_escape < r.t[i]
    assert 3 in r.zone[r.past_escape] and 3 not in r.zone[~r.past_escape]
    assert_switches_consistent(r)
    # the summary (the CLI's --json, the page) lists the same
    from flangedyn.analysis import summary
    info = summary(r, predictability_horizon=False)
    assert info["zones_visited"] == ["II"] and info["switches"] == []


def test_escape_on_the_command_line_lists_only_the_zones_before_it():
    import json

    from helpers import run_cli
    out = run_cli("simulate", "--preset", "fig13", "--theta-dot0", "50", "--json")
    info = json.loads(out.stdout)
    assert info["status"] == "escaped" and info["t_escape"] is not None
    assert info["zones_visited"] == ["II"]
    assert all(sw["t"] <= info["t_escape"] for sw in info["switches"])


def test_a_run_without_escape_has_nothing_past_it():
    r = fd.simulate(PRESETS["fig13"].system(), theta_dot0=1.0, t_end=0.2)
    assert r.t_escape is None and r.escape_index is None
    assert not r.past_escape.any() and r.past_escape.shape == r.t.shape
    assert len(r.switches_after_escape) == 0
