"""The Dynamics and Article tabs and the Studies tab's linked views, in a real browser
(every test offline: conftest's `offline` fixture fails a test whose page asks any
other host for anything)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from playwright.sync_api import expect

from flangedyn import reproduce
from flangedyn.analysis import spectrum
from flangedyn.dynamics import backbone, lyapunov, poincare
from flangedyn.presets import PRESETS
from flangedyn.simulate import simulate
from flangedyn.system import State
from conftest import (figure_data, let_the_server_take_the_values, open_app, open_tab,
                      settled, until)

pytestmark = pytest.mark.ui

DYN = ("fd-dyn-section", "fd-dyn-lyapunov", "fd-dyn-backbone", "fd-dyn-spectrum")

#: a figure's frame on the page: where its data coordinates are (from Bokeh's views)
JS_FRAME = """(name) => {
  const views = [];
  const walk = (v) => { views.push(v); for (const c of (v.child_views || [])) walk(c); };
  for (const v of Object.values(Bokeh.index)) walk(v);
  const pv = views.find((v) => v.model && v.model.name === name && v.frame);
  if (!pv) return null;
  const c = pv.canvas_view.el.getBoundingClientRect();
  const f = pv.frame.bbox;
  return {left: c.left + f.left, top: c.top + f.top, width: f.width, height: f.height,
          x: [pv.model.x_range.start, pv.model.x_range.end],
          y: [pv.model.y_range.start, pv.model.y_range.end]};
}"""


def frame(page, name, timeout: float = 15.0):
    """Figure ``name`` scrolled into view, and its frame there once it stays put
    (conftest's `settled`: a drag on a layout still moving lands elsewhere)."""
    page.evaluate("""(name) => { const f = window.Bokeh.documents[0].get_model_by_name(name);
        for (const v of Object.values(Bokeh.index)) {
          const stack = [v];
          while (stack.length) { const w = stack.pop();
            if (w.model === f) { w.el.scrollIntoView({block: "center"}); return; }
            stack.push(...(w.child_views || [])); } } }""", name)
    return settled(page, lambda: page.evaluate(JS_FRAME, name), f"figure {name}", timeout)


def to_screen(g, x, y):
    """Page pixel of data point (x, y) in frame ``g``."""
    px = g["left"] + (x - g["x"][0]) / (g["x"][1] - g["x"][0]) * g["width"]
    py = g["top"] + (g["y"][1] - y) / (g["y"][1] - g["y"][0]) * g["height"]
    return px, py


def wait_figures(page, names, timeout=90000):
    page.wait_for_function(
        "(names) => names.every((n) => window.Bokeh.documents[0].get_model_by_name(n))",
        arg=list(names), timeout=timeout)


def column(page, fig, name):
    """The first renderer's column ``name`` of figure ``fig`` (None if no renderer has it)."""
    for r in figure_data(page, fig) or []:
        if name in r["data"] and len(r["data"][name]):
            return np.asarray(r["data"][name], dtype=float)
    return None


def open_dynamics(page, server, query="?preset=fig22"):
    open_app(page, server["url"], query)
    open_tab(page, "Dynamics")
    wait_figures(page, DYN)
    # the last of the four (the backbone) has arrived: its note is written with it
    expect(page.locator(".fd-dyn-backbone-note")).to_contain_text("impacts", timeout=60000)
    expect(page.locator(".fd-dyn-progress").first).to_be_hidden(timeout=60000)


def test_dynamics_tab_renders_downloads_loads_and_refuses(page, server, console_errors):
    """fig22's four views, each the library's; a view as PNG and SVG; a click on
    the backbone loads that impact; a duration over the page's budget is refused
    with a message and nothing to download for it."""
    open_dynamics(page, server)
    p = PRESETS["fig22"]
    system, initial = p.system(), p.initial()
    # the section: the library's returns over the tab's 20 s, in order
    sec = poincare(system, initial, 20.0)
    np.testing.assert_allclose(column(page, "fd-dyn-section", "delta1"), sec.delta1,
                               rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(column(page, "fd-dyn-section", "n_return"),
                                  np.arange(1, sec.n_returns + 1))
    # the exponent's running estimate
    lyap = lyapunov(system, initial, 20.0)
    np.testing.assert_allclose(column(page, "fd-dyn-lyapunov", "lambda"), lyap.running,
                               rtol=1e-9)
    expect(page.locator(".fd-dyn-lyapunov-note")).to_contain_text("quasi-periodic")
    expect(page.locator(".fd-dyn-lyapunov-note")).to_contain_text("predictability horizon")
    # the backbone: 24 impacts up to twice the current one
    impacts = np.linspace(0.05, 2.0, 24) * initial.theta_dot
    bb = backbone(system, State(initial.u, initial.theta, initial.u_dot, 0.0), impacts)
    np.testing.assert_allclose(column(page, "fd-dyn-backbone", "energy_J"), bb.energy_J,
                               rtol=1e-12)
    np.testing.assert_allclose(column(page, "fd-dyn-backbone", "theta_dot0"), impacts,
                               rtol=1e-12)
    # the spectrum of the Response tab's run, the zones' natural frequencies marked
    r = simulate(system, initial, t_end=p.t_end, n_points=2001)
    spec = spectrum(r)
    np.testing.assert_allclose(column(page, "fd-dyn-spectrum", "amplitude"), spec.u_m,
                               rtol=1e-9, atol=1e-18)
    marked = sorted(v for rr in figure_data(page, "fd-dyn-spectrum") if rr["glyph"] == "VSpan"
                    for v in rr["data"]["f_hz"])
    natural = sorted(v for fs in spec.natural_frequencies_hz.values() for v in fs if v > 0)
    np.testing.assert_allclose(marked, natural, rtol=1e-9)
    assert page.locator(".fd-dynamics canvas").count() >= 4
    assert console_errors == []
    # on a 390 px phone the tab fits the screen: its row of controls wraps (fixed
    # widths side by side made the page 764 px wide)
    page.set_viewport_size({"width": 390, "height": 844})
    width = settled(page, lambda: page.evaluate("document.documentElement.scrollWidth"),
                    "the page's width on a phone")
    assert width <= 390, width
    page.set_viewport_size({"width": 1600, "height": 1000})
    # downloads
    with page.expect_download() as dl:
        page.locator(".fd-dyn-download button").click()
    assert open(dl.value.path(), "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    page.locator(".fd-dyn-export-kind select").select_option("spectrum")
    page.locator(".fd-dyn-export-fmt select").select_option("svg")
    let_the_server_take_the_values(page)
    with page.expect_download() as dl:
        page.locator(".fd-dyn-download button").click()
    assert dl.value.suggested_filename == "flangedyn-spectrum.svg"
    assert b"<svg" in open(dl.value.path(), "rb").read(2000)
    # a click on the backbone
    energy = column(page, "fd-dyn-backbone", "energy_J")
    impacts = column(page, "fd-dyn-backbone", "theta_dot0")
    f = column(page, "fd-dyn-backbone", "f_hz")
    i = 17
    g = frame(page, "fd-dyn-backbone")
    page.mouse.click(*to_screen(g, energy[i], f[i]))
    entry = page.locator(".fd-theta_dot0-entry input")
    expect(entry).to_have_value(re.compile("^" + re.escape(f"{impacts[i]:.5g}")), timeout=15000)
    assert float(entry.input_value()) == pytest.approx(impacts[i], rel=1e-9)
    # over the budget (the section's view to download again, as PNG)
    open_tab(page, "Dynamics")
    page.locator(".fd-dyn-export-kind select").select_option("section")
    page.locator(".fd-dyn-export-fmt select").select_option("png")
    box = page.locator(".fd-dyn-t input")
    box.fill("50000")
    box.press("Enter")
    expect(page.locator(".fd-dyn-section-note")).to_contain_text("not computed", timeout=30000)
    expect(page.locator(".fd-dyn-section-note")).to_contain_text("limit of 2 s")
    # nothing to download for it: the button is disabled and says why (never an
    # empty file); the spectrum, computed, still downloads
    button = page.locator(".fd-dyn-download button")
    expect(button).to_be_disabled()
    expect(button).to_contain_text("Download view (not computed)")
    page.locator(".fd-dyn-export-kind select").select_option("spectrum")
    expect(button).to_be_enabled()
    expect(button).to_have_text("Download view")
    with page.expect_download() as dl:
        button.click()
    assert open(dl.value.path(), "rb").read(8) == b"\x89PNG\r\n\x1a\n"


def _run_study(page, server, returns=100, **fields):
    open_app(page, server["url"], "?preset=fig22")
    open_tab(page, "Studies")
    page.locator(".fd-study-metric select").select_option(
        label="axial-to-transverse ratio max|u| / max|Lθ| [-]")
    for k, v in {"returns": returns, **fields}.items():
        box = page.locator(f".fd-study-{k} input")
        box.fill(str(v))
        box.press("Enter")
    let_the_server_take_the_values(page)
    page.locator(".fd-study-run button").click()
    figs = ("fd-study-curves", "fd-study-metric", "fd-study-bifurcation")
    wait_figures(page, figs)

    def drawn():
        """The glyphs and column lengths of the study's figures, once each has data."""
        out = []
        for fig in figs:
            layers = figure_data(page, fig) or []
            if not any(len(v) for r in layers for v in r["data"].values()):
                return None
            out.append(tuple((r["glyph"], tuple(sorted((k, len(v)) for k, v in r["data"].items())))
                             for r in layers))
        return tuple(out)
    # its figures are sent after its summary, and take a moment to draw
    assert settled(page, drawn, "the study's figures", timeout=60, still=6) is not None


def _shown_runs(page, fig):
    """The runs a linked view draws in its selected colour: the smallest set of runs
    among its layers (the unselected layer draws them all)."""
    sets = [frozenset(int(v) for v in r["data"]["run"]) for r in figure_data(page, fig)
            if "run" in r["data"]]
    return min(sets, key=len)


def _image_columns(page, fig="fd-study-bifurcation"):
    """x of each column with data in each image layer of the diagram."""
    out = []
    for r in figure_data(page, fig):
        if r["glyph"] != "Image":
            continue
        a = np.array(r["data"]["image"][0], dtype=float).reshape(r["shapes"][0])
        x0, dw = r["data"]["x"][0], r["data"]["dw"][0]
        centres = x0 + (np.arange(a.shape[1]) + 0.5) * dw / a.shape[1]
        filled = np.isfinite(a) & (a > 0)
        out.append(centres[filled.any(axis=0)])
    return out


def test_linked_selection_and_a_click_on_the_bifurcation_diagram(page, server, console_errors):
    """A box on one study view selects the same runs in every view (the diagram
    re-rasterized); a click on the bifurcation diagram loads that run."""
    _run_study(page, server)
    xs = column(page, "fd-study-curves", "x")
    assert xs.size == 10
    assert _shown_runs(page, "fd-study-metric") == frozenset(range(10))
    # a box on the frequency curves over L from 1.0 to 2.5 m, all frequencies
    page.locator(".fd-study-curves .bk-tool-icon-box-select").first.click()
    g = frame(page, "fd-study-curves")
    x0, y0 = to_screen(g, 1.0, g["y"][1])
    x1, y1 = to_screen(g, 2.5, g["y"][0])
    page.mouse.move(x0, y0 + 2)
    page.mouse.down()
    page.mouse.move((x0 + x1) / 2, (y0 + y1) / 2, steps=5)
    page.mouse.move(x1, y1 - 2, steps=5)
    page.mouse.up()
    expected = frozenset(int(i) for i in np.flatnonzero((xs >= 1.0) & (xs <= 2.5)))
    assert len(expected) == 4
    page.wait_for_function(
        """(n) => { const f = window.Bokeh.documents[0].get_model_by_name('fd-study-metric');
           return f && f.renderers.some((r) => r.data_source && r.data_source.data.run
                                          && r.data_source.data.run.length === n); }""",
        arg=len(expected), timeout=30000)
    # (each view is updated in a patch of its own)
    linked = ("fd-study-curves", "fd-study-metric")
    shown = until(page, lambda: [_shown_runs(page, f) for f in linked],
                  lambda v: v == [expected, expected])
    assert shown == [expected, expected]
    # the diagram: the unselected layer has every run's column, the selected only theirs
    # (re-rasterized on the server)
    layers = until(page, lambda: sorted(_image_columns(page), key=len),
                   lambda v: len(v) == 2 and len(v[0]) < len(v[1]))
    assert len(layers) == 2
    selected, everything = layers
    step = xs[1] - xs[0]
    near = {int(np.argmin(np.abs(xs - c))) for c in selected}
    assert near == set(expected)
    assert {int(np.argmin(np.abs(xs - c))) for c in everything} == set(range(10))
    assert all(np.min(np.abs(xs - c)) < step / 2 for c in selected)
    assert console_errors == []
    xs = column(page, "fd-study-curves", "x")
    g = frame(page, "fd-study-bifurcation")
    page.mouse.click(*to_screen(g, xs[6] + 0.02, 0.5 * (g["y"][0] + g["y"][1])))
    expect(page.locator(".fd-L-entry input")).to_have_value(
        re.compile("^" + re.escape(f"{xs[6]:.4g}")), timeout=15000)
    assert float(page.locator(".fd-L-entry input").input_value()) == pytest.approx(xs[6])


@pytest.fixture(scope="module")
def claims():
    return reproduce.claims()


def test_article_tab_shows_every_claim_and_a_row_loads_its_preset(page, server, claims,
                                                                  console_errors):
    open_app(page, server["url"])
    open_tab(page, "Article")
    rows = page.locator(".fd-claim")
    expect(rows).to_have_count(len(claims), timeout=120000)
    shown = rows.evaluate_all("(els) => els.map((e) => [e.dataset.id, e.dataset.verdict])")
    assert shown == [[c["id"], c["verdict"]] for c in claims]
    expect(page.locator(".fd-article-progress").first).to_be_hidden()
    # each row names its case; fig17's chosen, its button loads the preset and shows
    # the Response tab
    cases = rows.locator(".fd-claim-case").all_inner_texts()
    assert cases == [f"case {c['preset']}" for c in claims]
    page.locator(".fd-claim-case-select select").select_option(
        label=f"fig17 — {PRESETS['fig17'].title}")
    let_the_server_take_the_values(page)
    page.locator(".fd-claim-load button").click()
    expect(page.locator(".fd-preset select")).to_have_value(re.compile("^fig17"), timeout=15000)
    expect(page.locator(".fd-model select")).to_have_value("quadratic")
    expect(page.locator(".fd-summary-body").first).to_be_visible(timeout=15000)
    assert console_errors == []
