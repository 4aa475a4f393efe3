"""The dashboard's state layer, without a browser."""

import numpy as np
import pytest

import flangedyn as fd
from flangedyn_app.state import CUSTOM, FlangeState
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
    from flangedyn_app.studies import StudiesView, proportional_fit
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
    from flangedyn_app.flange_view import FlangeView
    st = FlangeState(preset="fig26")  # a cubic law in the paper formulation
    assert st.formulation == "paper"
    view = FlangeView(state=st)
    view.use_model = "cubic"
    view.use_fit()
    fit = view.fits["cubic"]
    system = st.result.system
    assert st.formulation == system.formulation == "load-curve"
    # kept to what the fit can tell (five significant digits: no float noise)
    from flangedyn import make_spring
    from flangedyn_app.numbers import significant
    told = {k: significant(v) for k, v in fit.coefficients.items()}
    assert st.model == "cubic" and st.coefficients() == told
    # the simulated spring force is the fitted curve itself, to those digits
    d = np.linspace(-2e-5, 2e-5, 41)
    np.testing.assert_allclose(system.force(d), make_spring("cubic", **told).load(d),
                               rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(system.force(d), fit.predict(d), rtol=1e-3,
                               atol=1e-3 * np.abs(fit.predict(d)).max())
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
    from flangedyn_app.response import SummaryView
    st = FlangeState()
    view = SummaryView(state=st)
    info = {k: v for k, v in st.info.items() if k != "predictability_horizon_s"}
    for horizon, shown in ((None, False), (0.4321, True), (float("inf"), False)):
        st.info = info if horizon is None else {**info, "predictability_horizon_s": horizon}
        view.update(st.result, st.generation)
        assert ("predictable for ~0.43 s; after that only statistically meaningful"
                in view.pane.object) is shown, horizon


def test_the_phase_planes_shade_and_label_the_four_zones():
    from flangedyn_app.response import PLANES, PhaseView, response_source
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


# ---- bounded work (issue 12) ---------------------------------------------------

EXTREME = [0.0, -1.0, 1e-300, -1e-300, 1e-30, 1e30, 1e300, -1e300, float("nan"),
           float("inf"), float("-inf"), 1e15]


@pytest.mark.parametrize("model", ["bilinear", "cubic"])
@pytest.mark.parametrize("name", ["m", "J", "L", "a", "b", "c", "theta_dot0", "u0", "theta0",
                                  "u_dot0", "damping", "t_end", "delta_dot1_0"])
def test_no_value_of_any_control_is_an_internal_error(model, name):
    """Every value a field takes is run or refused with a message naming what to
    change, never an internal error (m = 1e-300, L = 1e300, a = 1e30 were)."""
    for value in EXTREME:
        st = FlangeState(preset=CUSTOM, model=model, spring1_only=name == "delta_dot1_0")
        setattr(st, name, value)
        assert "internal error" not in st.message, (name, value, st.message)
        if st.message_kind == "danger":
            assert st.freshness == "stale" and st.message, (name, value)


def test_the_attack_urls_are_refused_before_any_work(monkeypatch):
    import flangedyn_app.state as state_module

    def no_run(*a, **k):
        raise AssertionError("a refused case was simulated")
    for params, needle in (
            (dict(model="bilinear", a=1e15, b=1e15, t_end=120.0, n_points=200001),
             "n_points must be from 2 to 100000"),
            (dict(model="bilinear", a=1e13, b=1e13, t_end=120.0, n_points=2001),
             "over this limit of 1 s: lower t_end to about"),
            (dict(model="cubic", a=1e15, b=1e12, c=1e12, t_end=120.0, n_points=100000),
             "over this limit of 1 s")):
        st = FlangeState(preset=CUSTOM)
        monkeypatch.setattr(state_module.fd, "simulate", no_run)
        st.param.update(**params)
        monkeypatch.undo()
        assert needle in st.message and st.freshness == "stale", (params, st.message)


def test_coupling_only_from_valid_values():
    st = FlangeState()
    assert st.coupling == pytest.approx(0.4)
    for bad in (-2500.0, 0.0, 1e-300, 1e300, float("nan")):
        st.J = bad
        assert st.coupling is None, bad
    st.J = 2500.0
    assert st.coupling == pytest.approx(0.4)


def test_off_the_loop_only_the_latest_request_is_stored():
    """`submit` solves on the pool and stores through ``deliver``; a result that a
    newer request overtook is dropped, and the state says computing until then."""
    import queue
    back = queue.Queue()
    st = FlangeState()
    st.scheduler = lambda: None  # requests are started by hand below
    g = st.generation
    st.theta_dot0 = 2.0
    assert st.freshness == "computing"
    done = []
    st.submit(back.put, done=done.append)
    st.theta_dot0 = 3.0  # a newer request while the first is solved
    back.get(timeout=30)()
    assert done == [False] and st.generation == g and st.freshness == "computing"
    st.submit(back.put, done=done.append)
    back.get(timeout=30)()
    assert done == [False, True] and st.generation == g + 1 and st.freshness == "fresh"
    assert st.result.initial.theta_dot == 3.0
    # a refused value: at once, no solve, stale
    st.J = -1.0
    st.submit(back.put, done=done.append)
    assert done[-1] is True and st.freshness == "stale" and "J must" in st.message
    assert back.empty()


def test_a_solve_never_runs_on_the_calling_thread():
    import queue
    import threading
    seen = []
    from flangedyn_app import state as state_module
    original = state_module.solve

    def spy(job):
        seen.append(threading.current_thread().name)
        return original(job)
    st = FlangeState()
    st.scheduler = lambda: None
    back = queue.Queue()
    try:
        state_module.solve = spy
        st.theta_dot0 = 2.0
        st.submit(back.put)
        back.get(timeout=30)()
    finally:
        state_module.solve = original
    assert seen and seen[0].startswith("flangedyn-solve")


def test_study_queue_shares_its_workers_in_turn():
    import threading
    import time
    from flangedyn_app.studies import Cancelled, StudyQueue
    q = StudyQueue(2)
    held, peak, places, order = [0], [0], [], []
    lock = threading.Lock()

    def study(name, n, hold):
        with q.workers(n, waiting=lambda p: places.append((name, p))) as got:
            with lock:
                held[0] += got
                peak[0] = max(peak[0], held[0])
                order.append(name)
            time.sleep(hold)
            with lock:
                held[0] -= got
    threads = [threading.Thread(target=study, args=(k, n, 0.3))
               for k, n in (("a", 2), ("b", 1), ("c", 64))]
    for t in threads:
        t.start()
        time.sleep(0.05)
    for t in threads:
        t.join(10)
    assert order == ["a", "b", "c"] and peak[0] <= 2 and q.free == 2
    assert ("b", 1) in places and ("c", 2) in places  # told their place in line
    # a study cancelled while it waits leaves the line
    cancel = threading.Event()
    with q.workers(2):
        cancel.set()
        with pytest.raises(Cancelled):
            with q.workers(1, cancel=cancel):
                pass
    assert q.waiting == [] and q.free == 2


def test_a_study_over_its_budget_is_refused_and_one_runs_per_session():
    from flangedyn_app.studies import StudiesView
    st = FlangeState()
    view = StudiesView(state=st)
    view.study.param.update(p1="a", start1=1e7, stop1=1e13, count1=200, p2="theta_dot0",
                            start2=0.5, stop2=5, count2=200)
    view._start()
    assert "over this limit" in view.info.object and not view._running
    assert view.study.param.workers.bounds[1] <= (__import__("os").cpu_count() or 1)


def _study(view, **fields):
    """Run a small study of ``view`` (workers=1) and wait for it to end."""
    import time
    view.study.param.update(**{"p1": "L", "start1": 0.5, "stop1": 2.0, "count1": 3,
                               "workers": 1, "returns": 20, **fields})
    view._start()
    end = time.monotonic() + 120
    while view._running and time.monotonic() < end:
        time.sleep(0.05)
    assert not view._running


def _broken(message):
    def broken(*a, **k):
        raise RuntimeError(message)
    return broken


def test_a_failed_study_shows_its_error_in_the_place_of_its_figures(monkeypatch, caplog):
    from flangedyn_app import studies
    st = FlangeState()
    view = studies.StudiesView(state=st)
    # no study yet: nothing to download (never an empty file)
    assert view.download.disabled and view.download.label == "Download study (CSV, no study yet)"
    with pytest.raises(studies.DownloadFailed):  # a click all the same: Panel sends nothing
        view.download._clicks += 1
    assert view.download.data is None
    _study(view)
    assert view.study.table is not None and view._plots.objects == [view.plots.layout]
    assert not view.download.disabled and view.download.label == "Download study (CSV)"
    view.download._clicks += 1
    assert view.download.data.startswith("data:text/plain") and view.download._transfers == 1
    # the next study fails: its error in the place of the last one's figures, logged
    monkeypatch.setattr(studies, "sweep", _broken("the pool broke"))
    with caplog.at_level("ERROR", logger="flangedyn.app"):
        _study(view)
    msg = "study failed: RuntimeError: the pool broke"
    assert msg in view.info.object
    (shown,) = view._plots.objects
    assert msg in shown.object and "fd-study-error" in shown.css_classes
    assert any("study failed" in r.getMessage() and r.exc_info for r in caplog.records)
    assert view.study.table is None and view.download.disabled
    assert not view.run_btn.disabled and not view.progress.visible


def test_a_study_whose_figures_or_diagram_fail_says_which(monkeypatch, caplog):
    from flangedyn_app import bifurcation, studies
    view = studies.StudiesView(state=FlangeState())
    # the diagram fails alone: the study is drawn, and says why it has no diagram
    monkeypatch.setattr(studies, "sections", _broken("no returns"))
    with caplog.at_level("ERROR", logger="flangedyn.app"):
        _study(view)
    assert "No bifurcation diagram: it failed: RuntimeError: no returns" in view.info.object
    assert view.study.returns_data is None and "3 runs, 0 not ok" in view.info.object
    assert "curves" in view.plots.views and "bifurcation" not in view.plots.views
    assert view._plots.objects == [view.plots.layout] and not view.download.disabled
    assert any("bifurcation" in r.getMessage() and r.exc_info for r in caplog.records)
    # the figures cannot be drawn: the error in their place (not the last ones)
    monkeypatch.undo()
    monkeypatch.setattr(bifurcation.StudyPlots, "show", _broken("cannot draw"))
    _study(view)
    (shown,) = view._plots.objects
    assert "figures could not be drawn: RuntimeError: cannot draw" in shown.object
    assert "cannot draw" in view.info.object
    # (the table itself is there: it downloads)
    assert view.study.table is not None and not view.download.disabled


def test_uploads_over_the_limit_are_dropped_and_never_kept():
    from types import SimpleNamespace

    from flangedyn_app.mends.upload import Upload
    from flangedyn.limits import MAX_BYTES
    got, refused = [], []
    up = Upload(on_upload=lambda n, d: got.append((n, d)), on_refused=refused.append)

    def send(name, chunk, total, data):
        up._process_event(SimpleNamespace(event_name="upload_event", data=dict(
            name=name, chunk=chunk, total_chunks=total, data=data, type="text/csv")))
    big = b"x" * 1_000_000
    for i in range(1, MAX_BYTES // len(big) + 3):
        send("big.csv", i, 100, big)
    assert refused and got == [] and up._file_buffer == {}
    send("late.csv", 5, 5, b"t,u\n")  # a chunk of no upload begun: ignored
    assert got == []
    send("ok.csv", 1, 2, b"t,u\n")
    send("ok.csv", 2, 2, b"0,1\n")
    assert got == [("ok.csv", "t,u\n0,1\n")] and up.value == {}  # text/*: decoded


@pytest.mark.parametrize("data, needle", [
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)) * 4, "not a CSV text file"),
    (b"t,u\n\"" + b"x" * 200_000, "not a CSV file"),
    (b"t,u\n" + b"1,2\n" * 2_100_000, "larger than 8 MB"),
    ("t,u\n" + "1,2\n" * 10 + "x," + "y" * 5000 + "\n", "line 12: expected two numbers"),
])
def test_a_bad_measured_file_is_one_short_message(data, needle):
    from flangedyn_app.measured import MeasuredOverlay
    from bokeh.plotting import figure
    from bokeh.models import Range1d
    view = MeasuredOverlay(figure=figure(), x_range=Range1d())
    view._uploaded("bad.csv", data)
    assert needle in view.info.object and len(view.info.object) < 500, view.info.object
    assert view.measured is None


def test_a_bad_load_curve_is_one_message():
    from flangedyn_app.flange_view import FlangeView
    view = FlangeView(state=FlangeState())
    view._uploaded("bad.csv", b"\x00\x01binary\x00")
    assert "upload: the file is not a CSV text file" in view.info.object
    view._uploaded("ok.csv", "displacement_m,load_N\n" + "".join(
        f"{d:.3g},{3e8 * d:.6g}\n" for d in (-2e-5, -1e-5, 1e-5, 2e-5, 3e-5)))
    assert "uploaded ok.csv: 5 points" in view.info.object


def test_flange_inputs_read_as_a_datasheet_and_reach_the_model_in_si():
    from flangedyn.flange import Flange
    from flangedyn_app.flange_view import FlangeView
    d = Flange()
    view = FlangeView(state=FlangeState())
    e, a, w, f = (view.inputs[k] for k in ("E_FL", "A_B", "W_f", "F_B0"))
    assert e.name.endswith("[GPa]") and e.value == d.E_FL / 1e9
    assert a.name.endswith("[mm²]") and a.value == round(d.A_B * 1e6, 9)
    assert w.name.endswith("[mm]") and f.name.endswith("[kN]")
    assert view.flange_values() == {k: getattr(d, k) for k in view.inputs}
    before = view.curve_src.data["x"].copy()
    w.value = 2 * w.value  # a wider segment is stiffer: less displacement at F_max
    assert view.flange_values()["W_f"] == 2 * d.W_f
    assert abs(view.curve_src.data["x"]).max() < abs(before).max()


def test_compare_is_refused_over_the_budget_and_draws_only_the_latest():
    from flangedyn_app.compare import CompareView
    st = FlangeState()
    view = CompareView(state=st)
    view.active = True
    assert "fd-compare-table" in view.info.object
    st.param.update(model="linear", a=1.0, t_end=5e4, n_points=2001)
    assert st.freshness == "fresh"  # the linear case itself is cheap...
    assert "cannot compare" in view.info.object and "over this limit" in view.info.object


def test_the_summary_says_it_in_plain_words_and_folds_the_solver_away():
    """Zones, frequencies, amplitudes and the energy check first, in words and units a
    class reads; the solver, its segments and the drift formula in the Details."""
    from flangedyn_app.response import SummaryView
    st = FlangeState(preset="fig22")
    view = SummaryView(state=st)
    view.update(st.result, st.generation)
    assert view.details.object == ""  # folded: not sent with each result
    view.details_shown = True          # unfolded: the last result's details
    lead, details = view.pane.object, view.details.object
    drift = st.info["energy_drift"]
    assert 0 < drift < 1e-9
    mant, exp = f"{drift:.0e}".split("e")
    assert f"conserved to {mant}e{int(exp)}".replace("-", "\u2212") in lead, lead
    for word in ("Zones visited", "Frequencies", "Largest amplitudes", " mm", " mrad", " Hz"):
        assert word in lead, word
    for jargon in (st.result.solver, st.result.message, "E_scale", "max|E−E0|"):
        assert jargon not in lead, jargon
        assert jargon in details, jargon


def test_the_initial_displacement_and_rotation_fields_are_in_mm_and_mrad():
    """The fields show u0 in mm and θ0 in mrad, as the plots do; the state (and the
    URL) stays SI, with no float noise either way; an emptied field keeps its value."""
    from flangedyn_app.dashboard import FlangeApp
    st = FlangeState(preset="fig22")
    app = FlangeApp(state=st)
    fields = {w.css_classes[0]: w for w in app.init_card.objects if hasattr(w, "value")}
    u0, th0 = fields["fd-u0"], fields["fd-theta0"]
    assert (u0.name, th0.name) == ("u0 [mm]", "θ0 [mrad]")
    u0.value = 1.5
    assert st.u0 == 0.0015
    th0.value = 3.1
    assert st.theta0 == 0.0031
    st.u0 = 0.0020000000000000004   # what a computation may give
    assert u0.value == 2.0
    before = st.u0
    u0.value = None
    assert st.u0 == before and u0.value == 2.0 and "u0 field was emptied" in st.message
