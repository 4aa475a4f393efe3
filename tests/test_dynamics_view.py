"""The Dynamics, Article and Studies views' builders: the data each HoloViews object is
given is the library's own output (no browser; tests/ui/test_dynamics_tab.py has the
page)."""

from __future__ import annotations

import asyncio
import time

import numpy as np
import pytest

import flangedyn as fd
from flangedyn.analysis import spectrum
from flangedyn.dynamics import (backbone, lyapunov, poincare, predictability_horizon,
                                regular_bound)
from flangedyn.params import build
from flangedyn.presets import PRESETS
from flangedyn.sweep import Vary, sweep

import holoviews as hv

from flangedyn import bifurcation as lib_bif
from flangedyn import sweep as lib_sweep
from flangedyn_app import bifurcation as bif
from flangedyn_app import dynamics_view as dv
from flangedyn_app.state import FlangeState


@pytest.fixture(scope="module")
def case():
    p = PRESETS["fig22"]
    return p.system(), p.initial()


@pytest.fixture(scope="module")
def mods():
    return dv.holoviews()


def test_the_section_view_holds_the_sections_points_and_return_numbers(case, mods):
    system, initial = case
    sec = poincare(system, initial, 5.0)
    el = dv.section_view(sec, **mods)
    assert isinstance(el, hv.Points) and len(el) == sec.n_returns
    np.testing.assert_array_equal(el.dimension_values("delta1"), sec.delta1)
    np.testing.assert_array_equal(el.dimension_values("delta_dot1"), sec.delta_dot1)
    np.testing.assert_array_equal(el.dimension_values("n_return"), np.arange(1, sec.n_returns + 1))
    np.testing.assert_array_equal(el.dimension_values("t"), sec.times)
    assert el.kdims[0].label == "δ1 [mm]"


def test_a_dense_section_is_rasterized_by_datashader(case, mods, monkeypatch):
    system, initial = case
    sec = poincare(system, initial, 5.0)
    monkeypatch.setattr(dv, "RASTER_MIN", 50)
    img = dv.section_view(sec, **mods)
    assert isinstance(img, hv.Image)
    # every return falls in one pixel: the mean return number over the pixels that
    # hold returns is within the returns' range
    v = img.dimension_values(2)
    v = v[np.isfinite(v)]
    assert v.size and 1 <= v.min() and v.max() <= sec.n_returns


def test_the_lyapunov_view_holds_the_running_estimate_its_bound_and_the_horizon(case, mods):
    system, initial = case
    lyap = lyapunov(system, initial, 5.0)
    ov = dv.lyapunov_view(lyap, 2.5, hv=mods["hv"])
    run, bound, horizon = ov.values()
    np.testing.assert_array_equal(run.dimension_values("t"), lyap.t)
    np.testing.assert_array_equal(run.dimension_values("lambda"), lyap.running)
    np.testing.assert_allclose(bound.dimension_values("lambda"),
                               [regular_bound(lyap.frequency_hz, t) for t in lyap.t])
    assert list(horizon.dimension_values(0)) == [2.5]
    # no horizon: no line
    assert "VLines" not in [type(e).__name__ for e in dv.lyapunov_view(lyap, None).values()]


def test_the_backbone_view_holds_the_backbone(case, mods):
    system, initial = case
    bb = backbone(system, initial, [0.5, 1.0, 2.0])
    ov = dv.backbone_view(bb, 123.0, hv=mods["hv"])
    curves = [e for e in ov.values() if isinstance(e, hv.Curve)]
    for el, f in zip(curves, (bb.f_u_hz, bb.f_theta_hz)):
        np.testing.assert_array_equal(el.dimension_values("energy_J"), bb.energy_J)
        np.testing.assert_array_equal(el.dimension_values("f_hz"), f)
        np.testing.assert_array_equal(el.dimension_values("theta_dot0"), bb.theta_dot0)
    assert list(ov.values()[-1].dimension_values(0)) == [123.0]


def test_the_spectrum_view_holds_the_spectrum_and_the_zones_natural_frequencies(case, mods):
    system, initial = case
    spec = spectrum(fd.simulate(system, initial, t_end=1.0, n_points=2001))
    ov = dv.spectrum_view(spec, system.L, hv=mods["hv"])
    u, th = [e for e in ov.values() if isinstance(e, hv.Curve)]
    np.testing.assert_array_equal(u.dimension_values("f_hz"), spec.frequency_hz)
    np.testing.assert_array_equal(u.dimension_values("amplitude"), spec.u_m)
    np.testing.assert_array_equal(th.dimension_values("amplitude"), system.L * spec.theta_rad)
    lines = {e.label: sorted(e.dimension_values(0)) for e in ov.values()
             if isinstance(e, hv.VLines)}
    assert lines == {f"zone {z}": sorted(fs) for z, fs in spec.natural_frequencies_hz.items()}


@pytest.mark.parametrize("kind", dv.VIEWS)
def test_every_view_exports_as_png_and_svg_without_a_browser(case, kind):
    system, initial = case
    data = {"section": poincare(system, initial, 3.0),
            "lyapunov": (lyapunov(system, initial, 3.0), None),
            "backbone": (backbone(system, initial, [0.5, 1.0]), None),
            "spectrum": (spectrum(fd.simulate(system, initial, t_end=0.5, n_points=1001)),
                         system.L)}[kind]
    assert dv.export(kind, data, "png")[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in dv.export(kind, data, "svg")[:2000]
    with pytest.raises(ValueError, match="png or svg"):
        dv.export(kind, data, "jpg")


def _wait(cond, seconds=60.0):
    end = time.monotonic() + seconds
    while not cond() and time.monotonic() < end:
        time.sleep(0.05)
    assert cond()


def test_the_tab_computes_only_while_shown_and_refuses_over_the_page_budget():
    st = FlangeState(preset="fig22")
    view = dv.DynamicsView(state=st)
    # not shown: no run started (a run starts only in `refresh`, at once: its token
    # counted, its progress bar shown), none after a new result either
    st.theta_dot0 = 1.1 * st.theta_dot0
    assert view._token == 0 and not view.progress.visible
    assert all(v is None for v in view.data.values())
    view.active = True
    assert view._token == 1 and view.progress.visible
    _wait(lambda: not view.progress.visible)
    sec = view.data["section"]
    np.testing.assert_array_equal(sec.delta1, poincare(*st.build(), 20.0).delta1)
    lyap, horizon, cls = view.data["lyapunov"]
    assert horizon == predictability_horizon(*st.build(), 20.0)
    assert cls.kind == "quasi-periodic" and "quasi-periodic" in view.notes["lyapunov"].object
    # a click on the backbone loads the nearest impact
    bb = view.data["backbone"][0]
    view.tap.event(x=float(bb.energy_J[10]) * 1.01, y=30.0)
    assert st.theta_dot0 == pytest.approx(bb.theta_dot0[10], rel=1e-11)
    # far too long for the page: refused before it starts, with the knob named
    view.t_section = 50_000.0
    _wait(lambda: not view.progress.visible and "not computed" in view.notes["section"].object)
    assert "limit of 2 s" in view.notes["section"].object
    assert view.data["section"] is None


def test_the_article_view_shows_the_librarys_claims_and_loads_a_preset(monkeypatch):
    from flangedyn_app import article_view as av
    from flangedyn import reproduce
    fake = [{"id": "x<1>", "figure": "Fig. 17", "article_says": "a & b", "computed": {},
             "verdict": "holds-partly", "why": "because", "preset": "fig17",
             "presets": ["fig17"], "group": "g"},
            {"id": "y", "figure": "Fig. 22", "article_says": "c", "computed": {},
             "verdict": "does-not-hold", "why": "d", "preset": "fig22", "presets": ["fig22"],
             "group": "g"}]
    monkeypatch.setattr(reproduce, "claims", lambda quick=False: fake)
    st = FlangeState(preset="fig22")
    shown = []
    view = av.ArticleView(state=st, on_load=lambda: shown.append(True))
    _wait(lambda: view.claims is not None)
    html = view.rows.object
    assert view.claims == fake and html.count("class='fd-claim'") == 2
    assert "x&lt;1&gt;" in html and "a &amp; b" in html and "holds partly" in html
    assert "case fig17" in html and "case fig22" in html
    assert "Of the two claims, one holds partly, and one does not hold." == view.status.object
    # the cases the claims name, in their order, to load one of
    assert list(view.case.options.values()) == ["fig17", "fig22"]
    assert not view.load_btn.disabled
    view.case.value = "fig17"
    view.load_btn.clicks += 1
    assert st.preset == "fig17" and st.model == "quadratic" and shown == [True]


# ---- the bifurcation diagram and the linked study views ------------------------

def test_section_returns_are_the_poincare_sections_first_returns():
    base = PRESETS["fig22"].parameters()
    out = lib_bif.section_returns({**base, "L": 2.0}, 300)
    system, state = build({**base, "L": 2.0})
    ref = poincare(system, state, out["t_end"])
    assert out["delta1"].size == 300 and out["status"] == "ok"
    # in pieces, each from the last one's end state: the same returns to round-off
    np.testing.assert_allclose(out["t"], ref.times[:300], rtol=1e-10)
    np.testing.assert_allclose(out["delta1"], ref.delta1[:300], rtol=1e-7, atol=1e-12)


def test_sections_on_workers_equal_serial_and_fill_the_diagrams_table():
    base = PRESETS["fig22"].parameters()
    values = [0.5, 1.0, 1.5]
    cases = [{**base, "L": v} for v in values]
    serial = lib_bif.sections(cases, 40, workers=1)
    pooled = lib_bif.sections(cases, 40, workers=2)
    for a, b in zip(serial, pooled):
        np.testing.assert_array_equal(a["delta1"], b["delta1"])
    table = lib_bif.returns_table(np.array(values), serial)
    np.testing.assert_array_equal(table["run"], np.repeat([0, 1, 2], 40))
    np.testing.assert_array_equal(table["x"], np.repeat(values, 40))
    np.testing.assert_array_equal(table["delta1"], np.concatenate([s["delta1"] for s in serial]))
    np.testing.assert_array_equal(table["k"], np.tile(np.arange(1, 41), 3))


def test_a_diagram_over_its_budget_is_refused_before_it_starts():
    base = PRESETS["fig22"].parameters()
    with pytest.raises(ValueError, match="over the diagram's"):
        lib_bif.check_sections([base] * 3000, 500)
    with pytest.raises(ValueError, match="limit of"):
        lib_bif.check_sections([{**base, "theta_dot0": 1.0, "b": 2.9e10}] * 200, 5000)
    assert lib_bif.check_sections([base] * 10, 100) < lib_bif.BUDGET_SECONDS


def test_swept_ratios_set_the_parameter_and_load_back():
    base = {**PRESETS["fig22"].parameters(), **fd.make_spring("bilinear").coefficients}
    (v,) = lib_sweep.expand(["b/a"], [[1.0, 2.0]], base)
    assert v.name == "b" and v.values == (base["a"], 2 * base["a"])
    (w,) = lib_sweep.expand(["mL²/J"], [[1.0]], base)
    assert w.name == "J" and w.values[0] == pytest.approx(base["m"] * base["L"] ** 2)
    with pytest.raises(ValueError, match="cannot be varied together"):
        lib_sweep.expand(["mL²/J", "L"], [[1.0], [1.0]], base)
    with pytest.raises(ValueError, match="bilinear"):
        lib_sweep.expand(["b/a"], [[2.0]], {**base, "model": "cubic"})
    table = sweep(base, [v], t_end=0.2, n_points=201, workers=1)
    table = lib_sweep.relabel(table, ["b/a"], [[1.0, 2.0]])
    assert table.varied == ("b/a",) and [r["b/a"] for r in table.rows] == [1.0, 2.0]
    assert lib_sweep.case(table, 1) == {"b": 2 * base["a"]}


def test_study_plots_draw_the_sweep_table_and_the_returns_linked_on_the_run():
    base = PRESETS["fig22"].parameters()
    values = (0.5, 1.0, 2.0)
    table = sweep(base, [Vary("L", values)], t_end=0.5, n_points=501, workers=1)
    returns = lib_bif.returns_table(np.array(values), lib_bif.sections(
        [{**base, "L": v} for v in values], 20, workers=1))
    loaded = []
    plots = bif.StudyPlots(load=loaded.append)
    els = plots.elements(table, "axial_ratio", False, "axial ratio", returns)
    assert set(els) == {"curves", "metric", "bifurcation"}
    fu, ft = els["curves"].values()
    np.testing.assert_array_equal(fu.dimension_values("x"), values)
    np.testing.assert_array_equal(fu.dimension_values("f_u_hz"), table.column("f_u_hz"))
    np.testing.assert_array_equal(ft.dimension_values("f_theta_hz"), table.column("f_theta_hz"))
    np.testing.assert_array_equal(els["metric"].dimension_values("v"),
                                  table.column("axial_ratio"))
    # the diagram is rasterized from the returns' points
    assert isinstance(els["bifurcation"], hv.DynamicMap)
    pts = plots.points  # what the raster is made of
    np.testing.assert_array_equal(pts.dimension_values("delta1"), returns["delta1"])
    np.testing.assert_array_equal(pts.dimension_values("run"), returns["run"])
    for el in (fu, ft, els["metric"]):
        np.testing.assert_array_equal(el.dimension_values("run"), [0, 1, 2])
    plots.show(table, "axial_ratio", False, "axial ratio", returns)
    assert list(plots.views) == ["curves", "metric", "bifurcation"]
    # a click anywhere loads the nearest run
    plots.taps["bifurcation"].event(x=1.9, y=0.0)
    assert loaded == [2]
    # two parameters: the map's cells
    table2 = sweep(base, [Vary("L", (0.5, 1.0)), Vary("theta_dot0", (0.5, 1.0, 2.0))],
                   t_end=0.3, n_points=301, workers=1)
    els2 = plots.elements(table2, "zones_visited", True, "zones", None)
    assert set(els2) == {"map", "curves"}
    rect = els2["map"]
    np.testing.assert_array_equal(rect.dimension_values("v"), table2.column("zones_visited"))
    np.testing.assert_allclose((rect.dimension_values("x0") + rect.dimension_values("x1")) / 2,
                               table2.column("L"))
    assert bif.nearest_run(plots.cols, 1.0, 2.0, "map") == 5


def test_a_large_map_is_one_image_of_the_table_and_still_loads_a_cell(monkeypatch):
    from flangedyn.sweep import SweepTable
    monkeypatch.setattr(bif, "LINK_MAX", 10)
    Ls, ws = np.linspace(0.5, 2.0, 4), np.linspace(0.5, 3.0, 6)
    rows = [{"L": L, "theta_dot0": w, "f_u_hz": 1.0, "f_theta_hz": L * w, "axial_ratio": 0.1,
             "switches": 3, "energy_drift": 0.0, "status": "ok",
             "zones_visited": "II-IV" if w < 1 else "II-I-IV"} for L in Ls for w in ws]
    table = SweepTable(("L", "theta_dot0"), rows)
    loaded = []
    plots = bif.StudyPlots(load=loaded.append)
    img = plots.elements(table, "f_theta_hz", False, "f", None)["map"]
    assert isinstance(img, hv.Image) and "map" in plots.unlinked
    for L in Ls:  # each cell holds its run's value, the right way up
        for w in ws:
            assert img[L, w] == pytest.approx(L * w)
    cat = plots.elements(table, "zones_visited", True, "zones", None)
    assert set(cat) == {"map"}  # no frequency curves of so many runs
    # the sequences' codes, shortest first: "II-IV" below θ̇0 = 1
    assert [cat["map"][0.5, w] for w in ws] == [0, 1, 1, 1, 1, 1]
    plots.show(table, "zones_visited", True, "zones", None)
    plots.taps["map"].event(x=1.0, y=2.0)
    assert loaded == [1 * 6 + 3]  # L = 1.0, θ̇0 = 2.0


# ---- failures: each shown where it happened, none an empty file --------------------

def _run(view, seconds=120.0):
    """Show the tab and wait for its run to end."""
    view.active = True
    _wait(lambda: not view.progress.visible, seconds)


def _logged(caplog, needle):
    """The log records with ``needle`` in their message and a traceback."""
    return [r for r in caplog.records if needle in r.getMessage() and r.exc_info]


NO_MATPLOTLIB = r"""
import json, sys, time
sys.modules["matplotlib"] = None  # import matplotlib fails, so holoviews.plotting.mpl does
from flangedyn_app import dynamics_view as dv
from flangedyn_app.state import FlangeState
view = dv.DynamicsView(state=FlangeState(preset="fig22"), t_section=2.0)
view.active = True
end = time.monotonic() + 120
while view.progress.visible and time.monotonic() < end:
    time.sleep(0.05)
out = {"data": {k: v is not None for k, v in view.data.items()}, "panes": sorted(view.panes),
       "notes": {k: n.object for k, n in view.notes.items()}, "status": view.status.object,
       "disabled": view.download.disabled}
try:
    import asyncio
    asyncio.run(view._export())
except Exception as e:
    out["export"] = [type(e).__name__, str(e)]
out["export_note"] = view.export_note.object
try:  # the button's click, as Panel handles an async callback
    view.download._sync_data(asyncio.run(view.download.callback()))
except Exception as e:
    out["click"] = type(e).__name__
out["sent"] = view.download.data
out["after"] = [view.download.disabled, view.download.label]
import holoviews as hv
out["backend"] = hv.Store.current_backend
print(json.dumps(out))
"""


def test_without_matplotlib_the_views_are_drawn_and_an_export_says_what_to_install():
    import json
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-c", NO_MATPLOTLIB], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    # the live views (bokeh) need no matplotlib
    assert out["data"] == dict.fromkeys(dv.VIEWS, True), out
    assert out["panes"] == sorted(dv.VIEWS) and out["status"] == ""
    assert "returns over 2 s" in out["notes"]["section"]
    assert out["disabled"] is False and out["backend"] == "bokeh"
    # the export says what to install, in the page; Panel sends nothing
    assert out["export"] == ["DownloadFailed", dv.NEEDS_MATPLOTLIB]
    assert dv.NEEDS_MATPLOTLIB in out["export_note"]
    assert out["click"] == "DownloadFailed" and out["sent"] is None
    # no use trying again: the button says why it is disabled
    assert out["after"] == [True, "Download view (needs matplotlib)"]


def test_a_failing_view_says_so_in_its_place_and_the_others_are_computed(monkeypatch,
                                                                         caplog):
    def broken(*a, **k):
        raise RuntimeError("no exponent today")
    monkeypatch.setattr(dv, "lyapunov", broken)
    view = dv.DynamicsView(state=FlangeState(preset="fig22"), t_section=2.0)
    with caplog.at_level("ERROR", logger="flangedyn.app"):
        _run(view)
    note = view.notes["lyapunov"].object
    assert "lyapunov failed" in note and "RuntimeError: no exponent today" in note
    assert view.data["lyapunov"] is None
    for k in ("spectrum", "section", "backbone"):  # computed all the same, after it too
        assert view.data[k] is not None and "failed" not in view.notes[k].object, k
    assert "impacts" in view.notes["backbone"].object
    assert view.status.object == ""  # the tab itself did not fail
    assert _logged(caplog, "lyapunov")  # with its traceback
    # its download is disabled, saying why; another view's is enabled
    view.w_kind.value = "lyapunov"
    assert view.download.disabled and view.download.label == "Download view (failed)"
    view.w_kind.value = "backbone"
    assert not view.download.disabled and view.download.label == "Download view"


@pytest.mark.parametrize("where", ["holoviews", "live_section"])
def test_a_failure_before_the_views_stays_in_the_status_line(where, monkeypatch, caplog):
    """The plotting library cannot be imported, or the views cannot be made: the error
    is in the tab's status line after the run has ended (not cleared by `_finish`)."""
    def broken(*a, **k):
        raise ModuleNotFoundError("No module named 'datashader'")
    monkeypatch.setattr(dv, where, broken)
    view = dv.DynamicsView(state=FlangeState(preset="fig22"), t_section=2.0)
    with caplog.at_level("ERROR", logger="flangedyn.app"):
        _run(view)
    assert not view.progress.visible
    status = view.status.object
    assert "Dynamics failed" in status, status
    assert "ModuleNotFoundError: No module named 'datashader'" in status
    assert view.panes == {} and view.pipes == {}
    assert _logged(caplog, "dynamics")
    # shown again, the tab tries again (and, the library back, draws)
    monkeypatch.undo()
    view.active = False
    _run(view)
    assert sorted(view.panes) == sorted(dv.VIEWS) and view.status.object == ""


def click(download):
    """A click on ``download`` as Panel handles its async callback (drawn off the
    event loop): awaited, and its file, if any, handed to the widget."""
    download._sync_data(asyncio.run(download.callback()))


def test_a_download_is_the_file_or_a_message_never_an_empty_file(case, monkeypatch, caplog):
    system, initial = case
    view = dv.DynamicsView(state=FlangeState(preset="fig22"))
    # nothing computed: the button is disabled, saying why, and sends nothing
    assert view.download.disabled
    assert view.download.label == "Download view (not computed yet)"
    with pytest.raises(dv.DownloadFailed, match="nothing to download"):
        asyncio.run(view._export())
    assert "nothing to download" in view.export_note.object
    with pytest.raises(dv.DownloadFailed):  # a click all the same, as Panel handles it
        click(view.download)
    assert view.download.data is None and view.download._transfers == 0
    # the spectrum computed: its download is enabled
    spec = spectrum(fd.simulate(system, initial, t_end=0.5, n_points=1001))
    view._apply(view._token, "spectrum", (spec, system.L), 0.0)
    view.w_kind.value = "spectrum"
    assert not view.download.disabled and view.download.label == "Download view"
    assert view.export_note.object == ""  # a new choice: the last message goes
    # an export that fails: its error in the page, the traceback in the log, no file
    real = dv.export

    def broken(*a, **k):
        raise RuntimeError("the renderer broke")
    monkeypatch.setattr(dv, "export", broken)
    with caplog.at_level("ERROR", logger="flangedyn.app"):
        with pytest.raises(dv.DownloadFailed):
            click(view.download)
    assert "spectrum export failed: RuntimeError: the renderer broke" in \
        view.export_note.object
    assert view.download.data is None and _logged(caplog, "export")
    # one that works: the file, and the message gone
    monkeypatch.setattr(dv, "export", real)
    click(view.download)
    assert view.download.data.startswith("data:image/png;base64,")
    assert view.download._transfers == 1 and view.export_note.object == ""


def test_the_lyapunov_note_states_the_exponent_once():
    """A classification by the exponent states it; the note does not say it again
    (a periodic one does not: the note gives it)."""
    from types import SimpleNamespace

    from flangedyn_app.dynamics_view import DynamicsView

    lyap = SimpleNamespace(lambda_per_s=0.01697, spread_per_s=0.051, t_reached=20.0,
                           regular_bound_per_s=0.42, message="")
    # (the reason as flangedyn.dynamics.classification.classify words it)
    by_exponent = SimpleNamespace(kind="quasi-periodic", reason=(
        "437 distinct points of 437 returns; largest Lyapunov exponent 0.017 1/s (spread "
        "0.051) against 0.42 1/s for a regular motion over 20 s: zero exponent"))
    note = DynamicsView._note("lyapunov", (lyap, None, by_exponent))
    assert note.count("1/s for a regular motion") == 1, note
    assert "predictability horizon: none" in note
    periodic = SimpleNamespace(kind="periodic", reason="40 returns fall on 2 distinct points")
    note = DynamicsView._note("lyapunov", (lyap, 3.0, periodic))
    assert "λ = 0.01697 1/s" in note and "predictability horizon: 3 s" in note, note
