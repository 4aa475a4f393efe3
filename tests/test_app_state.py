"""The dashboard's state layer, without a browser."""

import numpy as np
import pytest

import flangedyn as fd
from app.state import CUSTOM, FlangeState
from flangedyn.presets import PRESETS


def test_parameter_change_produces_the_new_result():
    st = FlangeState()
    g = st.generation
    st.theta_dot0 = 2.0
    assert st.generation == g + 1
    expected = fd.simulate(PRESETS["fig22"].system(), theta_dot0=2.0)
    np.testing.assert_array_equal(st.result.delta1, expected.delta1)
    assert st.preset == CUSTOM
    st.L = 2.0
    assert st.result.system.L == 2.0


@pytest.mark.parametrize("name", list(PRESETS))
def test_preset_sets_every_control(name):
    st = FlangeState(preset=CUSTOM, model="linear", J=123.0, L=3.0, m=77.0, u0=0.1)
    st.preset = name
    p = PRESETS[name]
    assert st.preset == name and st.matches_preset()
    assert (st.model, st.m, st.J, st.L, st.u0, st.theta0) == (p.model, p.m, p.J, p.L, 0.0, 0.0)
    for k, v in p.coefficients.items():
        assert getattr(st, k) == v
    assert st.spring1_only == (p.delta_dot0 is not None)
    expected = fd.simulate(p.system(), p.initial(), t_end=p.t_end)
    np.testing.assert_array_equal(st.result.delta1, expected.delta1)


def test_model_change_loads_the_articles_coefficients():
    st = FlangeState()
    st.model = "cubic"
    assert (st.a, st.b, st.c) == (fd.Cubic().a, fd.Cubic().b, fd.Cubic().c)
    assert st.result.system.spring == fd.Cubic()


@pytest.mark.parametrize("change, needle", [
    (dict(J=0.0), "J must be finite and > 0 kg·m²"), (dict(m=-1.0), "m must"),
    (dict(L=float("nan")), "L must"), (dict(t_end=0.0), "t_end must"),
    (dict(n_points=1), "n_points must"), (dict(b=-5.0), "b must be from 1 to 1e+13 N/m"),
])
def test_error_path_keeps_the_last_good_result(change, needle):
    st = FlangeState()
    good, g = st.result, st.generation
    st.param.update(**change)
    assert needle in st.message and st.message_kind == "danger"
    assert st.result is good and st.generation == g
    st.param.update(J=2500.0, m=1000.0, L=1.0, t_end=1.0, n_points=2001, b=29_130e3)
    assert st.message == "" and st.generation > g


def test_escape_keeps_the_partial_motion_labelled():
    st = FlangeState(preset="fig13")
    st.theta_dot0 = 300.0
    assert st.result.status == "escaped" and st.message_kind == "warning"
    assert "escaped" in st.message and st.result.t.size < 2001


def test_uncouple_and_spring1_only():
    st = FlangeState()
    st.make_uncoupled()
    assert st.J == st.m * st.L**2 and st.result.system.is_uncoupled
    st.spring1_only = True
    assert np.all(st.result.delta2 == 0)


def test_summary_json_is_strict_json():
    import json
    st = FlangeState(preset="fig12")
    d = json.loads(st.summary_json())
    assert d["dominant_frequency_hz"]["u"] is None and d["parameters"]["model"] == "linear"


def test_study_view_runs_a_sweep_of_the_current_case_and_loads_a_point():
    from app.studies import StudiesView, proportional_fit
    st = FlangeState()
    view = StudiesView(state=st)
    view.study.param.update(p1="L", start1=0.5, stop1=2.0, count1=4, workers=1)
    view._start()
    import time
    for _ in range(300):
        if view.study.table is not None and not view.run_btn.disabled:
            break
        time.sleep(0.05)
    table = view.study.table
    assert [r["status"] for r in table.rows] == ["ok"] * 4
    cols = view.plots.cols  # what the HoloViews views were given
    np.testing.assert_array_equal(cols["x"], [0.5, 1.0, 1.5, 2.0])
    s, r2 = proportional_fit(cols["x"], cols["f_theta_hz"])
    assert r2 > 0.99 and "R²" in view.info.object
    view._load_run(2)
    assert st.L == 1.5 and st.result.system.L == 1.5
    # two parameters: a map
    view.study.param.update(p2="theta_dot0", start2=0.5, stop2=2.0, count2=3)
    view.study.run({**st.parameters(), **st.coefficients()}, t_end=0.3, n_points=301)
    view._show(view.study.table)
    assert len(view.plots.cols["v"]) == 12 and "map" in view.plots.views


def test_simulating_a_fit_simulates_the_fitted_load_curve():
    """A fit is of F(δ): the simulation uses f = F(δ) (load-curve), whatever the
    formulation was, and the page says so."""
    from app.flange_view import FlangeView
    st = FlangeState(preset="fig26")  # a cubic law in the paper formulation
    assert st.formulation == "paper"
    view = FlangeView(state=st)
    view.use_model = "cubic"
    view.use_fit()
    fit = view.fits["cubic"]
    system = st.result.system
    assert st.formulation == system.formulation == "load-curve"
    assert st.model == "cubic" and st.coefficients() == fit.coefficients
    # the simulated spring force is the fitted curve itself
    d = np.linspace(-2e-5, 2e-5, 41)
    np.testing.assert_allclose(system.force(d), fit.predict(d), rtol=1e-12, atol=1e-9)
    assert "load-curve" in view.use_note.object and "simulating the cubic fit" in \
        view.use_note.object.lower()


def test_model_acceleration_is_the_derivative_of_the_velocity():
    from flangedyn.measured import model_acceleration
    for damping in (0.0, 3000.0):
        s = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("cubic"), damping=damping)
        r = fd.simulate(s, theta_dot0=1.0, t_end=0.2, n_points=20001)
        for q, v in (("u_ddot", r.u_dot), ("theta_ddot", r.theta_dot)):
            a = model_acceleration(r, q)
            fd_ = np.gradient(v, r.t)
            scale = np.abs(a).max()
            assert np.abs(a - fd_)[1:-1].max() < 1e-4 * scale, (damping, q)
    with pytest.raises(ValueError, match="u_ddot or theta_ddot"):
        model_acceleration(r, "u")


def test_summary_shows_the_predictability_horizon_only_when_reported():
    from app.response import SummaryView
    st = FlangeState()
    view = SummaryView(state=st)
    info = {k: v for k, v in st.info.items() if k != "predictability_horizon_s"}
    for horizon, shown in ((None, False), (0.4321, True), (float("inf"), False)):
        st.info = info if horizon is None else {**info, "predictability_horizon_s": horizon}
        view.update(st.result, st.generation)
        assert ("predictable for ~0.43 s; after that only statistically meaningful"
                in view.pane.object) is shown, horizon


def test_the_phase_planes_shade_and_label_the_four_zones():
    from app.response import PLANES, PhaseView, response_source
    st = FlangeState()
    res = st.result
    src = response_source()
    for key, (xs, ys) in (("u-theta", (res.theta, res.u)), ("delta", (res.delta1, res.delta2))):
        view = PhaseView(state=st, source=src, **PLANES[key])
        view.update(res, 1)
        assert view.labels.data["text"] == ["I", "II", "III", "IV"]
        # each label lies in its zone: the signs of (δ1, δ2) there are the zone's
        for (x, y), z in zip(zip(view.labels.data["x"], view.labels.data["y"]), (1, 2, 3, 4)):
            if key == "u-theta":
                d1, d2 = res.system.to_delta(y, x)
            else:
                d1, d2 = x, y
            assert res.system.zone(d1, d2) == z, (key, z)
        assert len(view.zones.data["xs"]) == 4
        assert view.x_follow.range.start < xs.min() and view.x_follow.range.end > xs.max()
    uth = PhaseView(state=st, source=src, **PLANES["u-theta"])
    uth.update(res, 1)
    assert [b.gradient for b in uth.lines] == [-res.system.L, res.system.L]
