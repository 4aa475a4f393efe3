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
    (dict(n_points=1), "n_points must"), (dict(b=-5.0), "b must be > 0"),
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
    np.testing.assert_array_equal(view.src.data["x"], [0.5, 1.0, 1.5, 2.0])
    s, r2 = proportional_fit(np.asarray(view.src.data["x"]), np.asarray(view.src.data["ft"]))
    assert r2 > 0.99 and "R²" in view.info.object
    view._load_point("indices", [], [2])
    assert st.L == 1.5 and st.result.system.L == 1.5
    # two parameters: a map
    view.study.param.update(p2="theta_dot0", start2=0.5, stop2=2.0, count2=3)
    view.study.run({**st.parameters(), **st.coefficients()}, t_end=0.3, n_points=301)
    view._show(view.study.table)
    assert len(view.map_src.data["v"]) == 12 and view.heat.visible
