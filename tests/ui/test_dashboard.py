"""The dashboard in a real browser (Debian's chromium via Playwright)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from playwright.sync_api import expect

import flangedyn as fd
from flangedyn.presets import PRESETS
from conftest import (DRAWN_FIGURES, figure_data, generation,
                      let_the_server_take_the_values, open_app, open_tab, our_tracebacks,
                      settled, source, stable_box, step_impact, until,
                      wait_generation_above, wait_settled)

pytestmark = pytest.mark.ui


def set_entry(page, css, value):
    box = page.locator(f"{css} input")
    box.fill(str(value))
    box.press("Enter")


def test_page_loads_without_console_errors_and_every_figure_renders(page, server,
                                                                    console_errors):
    """The default page: every figure drawn with its data, no console error; a
    legend click then hides its curve."""
    open_app(page, server["url"])
    for css in (".fd-time", ".fd-u-theta", ".fd-delta", ".fd-summary"):
        expect(page.locator(css).first).to_be_visible()
    # every Bokeh figure drew a canvas with its data
    for name in ("fd-src-time", "fd-src-zones"):
        s = source(page, name)
        assert s is not None and len(next(iter(s["data"].values()))) > 0, name
    assert page.locator(".fd-time canvas").count() >= 4
    expect(page.locator(".fd-summary .fd-status")).to_have_text("ok")
    page.wait_for_timeout(500)  # measuring window: an error the drawn page logs late
    assert console_errors == []
    # a legend click hides its curve
    visible = ("() => { const p = window.Bokeh.documents[0].get_model_by_name('fd-time-displacement');"
               " return p.renderers.filter(r => r.data_source && r.data_source.name === 'fd-src-time')"
               ".map(r => [r.glyph.y.field, r.visible]); }")
    assert page.evaluate(visible) == [["u", True], ["Ltheta", True]]
    page.locator(".fd-time").get_by_text("L·θ [mm]", exact=True).first.click()
    page.wait_for_function(f"() => ({visible})()[1][1] === false")
    assert page.evaluate(visible) == [["u", True], ["Ltheta", False]]


#: records, at the instant BokehJS first calls the page drawn (its document's idle
#: signal), which of the page's figures it had drawn
FIRST_DRAWN = """
window.__fdFirstDrawn = null;
const drawnFigures = %s;
const probe = setInterval(() => {
  const d = window.Bokeh && window.Bokeh.documents && window.Bokeh.documents[0];
  if (!d) return;
  clearInterval(probe);
  if (d.is_idle) { window.__fdFirstDrawn = {late: true}; return; }
  d.idle.connect(() => { window.__fdFirstDrawn = {figures: drawnFigures(d)}; });
}, 2);
""" % DRAWN_FIGURES
BELOW_THE_FOLD = {"fd-time-displacement", "fd-time-velocity", "fd-time-springs",
                  "fd-time-energy", "fd-energy-bars"}


def test_the_figures_below_the_fold_are_drawn_once_the_page_is(page, server):
    """The page is drawn with the motion (the mechanism, both planes) and without
    the time histories and the energy; those are drawn after, in the same page."""
    page.add_init_script(FIRST_DRAWN)
    page.goto(server["url"])
    first = page.wait_for_function("() => window.__fdFirstDrawn", timeout=60000).json_value()
    assert "late" not in first  # the probe saw the document before it was drawn
    assert {"fd-mechanism-fig", "fd-u-theta-fig", "fd-delta-fig"} <= set(first["figures"])
    assert not BELOW_THE_FOLD & set(first["figures"]), first
    page.wait_for_function(
        f"() => {{ const names = ({DRAWN_FIGURES})(window.Bokeh.documents[0]);"
        f" return {sorted(BELOW_THE_FOLD)}.every((n) => names.includes(n)); }}",
        timeout=30000)
    expect(page.locator(".fd-time canvas").first).to_be_visible()
    expect(page.locator(".fd-energy canvas").first).to_be_visible()
    expect(page.locator(".fd-modes-card")).to_be_attached()


def test_stepping_the_impact_slider_changes_the_data_and_the_views_keep_the_zoom(page, server):
    """A step of θ̇0 scales a linear motion (and the views follow the data); a view
    the user panned keeps its range until reset, then follows again."""
    open_app(page, server["url"], "?preset=custom&model=linear")
    before = source(page, "fd-src-time")["data"]
    r0 = _x_range(page)
    step_impact(page)
    after = source(page, "fd-src-time")["data"]
    amp_before = max(abs(x) for x in before["Ltheta"])
    amp_after = max(abs(x) for x in after["Ltheta"])
    # linear springs: the rotation amplitude is proportional to θ̇0 (1.0 -> 1.1)
    assert amp_after / amp_before == pytest.approx(1.1, rel=1e-6)
    expect(page.locator(".fd-theta_dot0-entry input")).to_have_value(re.compile(r"^1\.1"))
    r1 = _x_range(page)  # θ̇0 1.0 -> 1.1 scales the θ range by 1.1
    assert (r1[1] - r1[0]) / (r0[1] - r0[0]) == pytest.approx(1.1, rel=1e-3)
    # the user pans the u–θ plane
    box = stable_box(page.locator(".fd-u-theta canvas").first)
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 80, cy + 40, steps=5)
    page.mouse.up()
    panned = _x_range(page)
    assert panned != r1
    let_the_server_take_the_values(page)  # the pan reaches the server
    step_impact(page)
    assert _x_range(page) == panned  # kept: the new data did not move the view
    # reset: the view of the current data, and from then on it follows again
    page.locator(".fd-u-theta .bk-tool-icon-reset").first.click()
    r2 = until(page, lambda: _x_range(page), lambda r: r != panned)
    assert (r2[1] - r2[0]) / (r0[1] - r0[0]) == pytest.approx(1.2, rel=1e-3)
    step_impact(page)
    r3 = _x_range(page)
    assert (r3[1] - r3[0]) / (r0[1] - r0[0]) == pytest.approx(1.3, rel=1e-3)


def test_a_slider_step_reaches_the_page_in_two_messages_and_moves_nothing(page, server):
    """What a step changes comes as two document patches: at once the paired entry,
    the URL and the badge; then the result (figures, summary, badge). Each patch
    costs the server a pass over every model of the session's document, and a
    page five before (one per watcher). A third may come on a loaded machine: the
    dimming of figures whose computation takes longer than COMPUTING_DELAY_S."""
    patches = []

    def on_ws(ws):
        ws.on("framereceived", lambda f: patches.append(f) if isinstance(f, str)
              and re.search(r'"msgtype":\s*"PATCH-DOC"', f) else None)
    page.on("websocket", on_ws)
    open_app(page, server["url"], "?preset=fig22")
    counts = []
    for _ in range(3):
        # whatever came before (the page's first seconds, the step before) is over
        # once no patch has come for a second
        n0 = settled(page, lambda: len(patches), "the patches", timeout=20, still=9)
        step_impact(page)
        counts.append(settled(page, lambda: len(patches), "the patches", timeout=20,
                              still=9) - n0)
    assert min(counts) == 2 and max(counts) <= 3, counts
    _a_step_neither_dims_nor_moves(page)


#: every animation frame while the slider is stepped: its instant, the badge's
#: height and the figures' opacity; the instants of the keys; and how often the
#: badge's layout reported a new size (Bokeh lays a layout out again when it does)
WATCH_A_STEP = """([badge, planes]) => {
  const seen = {frames: [], keys: [], resized: 0};
  window.__fdStep = seen;
  document.addEventListener('keydown', () => seen.keys.push(performance.now()), true);
  const ro = new ResizeObserver(() => { seen.resized += 1; });
  ro.observe(badge);
  const frame = (t) => {
    if (window.__fdStep !== seen) return;
    seen.frames.push([performance.now(), badge.getBoundingClientRect().height,
                      getComputedStyle(planes).opacity]);
    requestAnimationFrame(frame);
  };
  requestAnimationFrame(frame);
  window.__fdStepStop = () => { ro.disconnect(); window.__fdStep = null; return seen; };
  return true;
}"""


def _a_step_neither_dims_nor_moves(page):
    """A step answered at once shows no "computing" state: the figures are not
    dimmed within COMPUTING_DELAY_S of the key (on a loaded machine a step may take
    longer, and then dims, as it should), and the badge above them keeps its height
    (a badge that grew and shrank made the browser lay the Response tab out twice a
    step). BokehJS runs without its CSS lookups of plot styles (assets/bokeh-paint.js)."""
    from flangedyn_app.dashboard import COMPUTING_DELAY_S
    assert page.evaluate("() => window.__fdCssVisualsOff === true")
    page.evaluate(WATCH_A_STEP, [page.locator(".fd-freshness").first.element_handle(),
                                 page.locator(".fd-planes").first.element_handle()])
    # the ResizeObserver's first report (it reports once on observe)
    page.wait_for_function("() => window.__fdStep.resized > 0")
    for _ in range(3):
        step_impact(page)
        page.wait_for_timeout(200)  # measuring window: the frames after a step's answer
    seen = page.evaluate("() => window.__fdStepStop()")
    frames, keys = seen["frames"], seen["keys"]
    assert len(keys) == 3 and len(frames) > 10, seen
    heights = {h for _, h, _ in frames}
    assert len(heights) == 1 and heights.pop() > 0, frames
    early = [o for t, _, o in frames
             if any(0 <= t - k < 1000 * COMPUTING_DELAY_S for k in keys)]
    assert early and set(early) == {"1"}, frames
    assert seen["resized"] <= 1, seen  # the report that observe() itself makes


def test_switching_to_bilinear_shows_the_four_zones(page, server):
    open_app(page, server["url"], "?preset=fig12")
    zones = set(source(page, "fd-src-zones")["data"]["zone"])
    assert zones == {"II", "IV"}  # linear springs under pure rotation
    g = generation(page)
    page.locator(".fd-model select").select_option("bilinear")
    wait_generation_above(page, g)
    zones = set(source(page, "fd-src-zones")["data"]["zone"])
    assert len(zones) >= 3 and zones <= {"I", "II", "III", "IV"}
    # the u–θ plane shades all four zones, labelled I–IV
    labels = until(page, lambda: page.evaluate("""() => { const d = window.Bokeh.documents[0];
        const out = []; for (const m of d.all_models) {
          if (m.type === 'ColumnDataSource' && m.data.text) out.push(Array.from(m.data.text)); }
        return out; }"""), lambda labels: ["I", "II", "III", "IV"] in labels)
    assert ["I", "II", "III", "IV"] in labels
    expect(page.locator(".fd-zones")).to_contain_text("II")


def test_preset_sets_every_control(page, server):
    open_app(page, server["url"])
    g = generation(page)
    from flangedyn.presets import PRESETS
    page.locator(".fd-preset select").select_option(label=f"fig29 — {PRESETS['fig29'].title}")
    wait_generation_above(page, g)
    expect(page.locator(".fd-model select")).to_have_value("cubic")
    expect(page.locator(".fd-J-entry input")).to_have_value("1000")
    expect(page.locator(".fd-c input")).to_be_visible()
    expect(page.locator(".fd-spring1_only input")).to_be_checked()
    expect(page.locator(".fd-coupling")).to_contain_text("uncoupled")
    d2 = source(page, "fd-src-time")["data"]["delta2"]
    assert max(abs(x) for x in d2) == 0.0  # uncoupled, only spring 1 moving


def test_url_round_trip_restores_the_state(page, server):
    open_app(page, server["url"])
    g = generation(page)
    set_entry(page, ".fd-J-entry", 1234)
    wait_generation_above(page, g)
    g = generation(page)
    page.locator(".fd-model select").select_option("quadratic")
    # the URL follows the control at once; the data only when the quadratic run is in
    wait_generation_above(page, g)
    wait_settled(page)
    page.wait_for_function("() => location.search.includes('model=quadratic')")
    page.wait_for_function("() => location.search.includes('J=1234')")
    url = page.url
    data = source(page, "fd-src-time")["data"]
    page2 = page.context.new_page()
    open_app(page2, url)
    expect(page2.locator(".fd-J-entry input")).to_have_value("1234")
    expect(page2.locator(".fd-model select")).to_have_value("quadratic")
    np.testing.assert_array_equal(source(page2, "fd-src-time")["data"]["delta1"], data["delta1"])
    page2.close()


def test_an_emptied_field_or_a_bad_value_says_why_and_the_page_stays_usable(
        page, server, console_errors):
    """Deleting the text of the J field used to log a traceback (a None for a number)
    and leave the old value without a word; a refused J keeps the last good figures;
    an escaping motion is drawn up to the escape, labelled."""
    open_app(page, server["url"])
    log_from = server["log"].stat().st_size
    g = generation(page)
    set_entry(page, ".fd-J-entry", "")
    msg = page.locator(".fd-message")
    expect(msg).to_contain_text("the J field was emptied: J keeps its value 2500")
    expect(page.locator(".fd-J-entry input")).to_have_value(re.compile(r"^2,?500(\.0*)?$"))
    # nothing recomputed, nothing refused: the figures are of the controls
    assert generation(page) == g
    wait_settled(page)
    set_entry(page, ".fd-J-entry", 2000)
    wait_generation_above(page, g)
    expect(msg).to_be_hidden()
    with open(server["log"], errors="replace") as f:
        f.seek(log_from)
        logged = f.read()
    assert "Traceback" not in logged and "Callback failed" not in logged, logged[-2000:]
    # a refused value: its message, and the last good figures stay
    good = source(page, "fd-src-time")["data"]["delta1"]
    set_entry(page, ".fd-J-entry", 0)
    expect(msg).to_be_visible()
    expect(msg).to_contain_text("J must be finite and > 0 kg·m²")
    assert source(page, "fd-src-time")["data"]["delta1"] == good
    g = generation(page)
    set_entry(page, ".fd-J-entry", 1500)
    wait_generation_above(page, g)
    expect(msg).to_be_hidden()
    # an escaping motion: partial motion, labelled
    page.locator(".fd-model select").select_option("quadratic")
    g = generation(page)
    set_entry(page, ".fd-theta_dot0-entry", 300)
    wait_generation_above(page, g)
    expect(msg).to_contain_text("escaped")
    expect(page.locator(".fd-status")).to_have_text("escaped")
    assert console_errors == []
    log = server["log"].read_text()
    assert our_tracebacks(log) == []


def test_downloaded_csv_equals_the_library_result(page, server, tmp_path):
    open_app(page, server["url"], "?preset=fig17")
    g = generation(page)
    set_entry(page, ".fd-theta_dot0-entry", 2.5)
    wait_generation_above(page, g)
    with page.expect_download() as info:
        page.locator(".fd-download-csv button, .fd-download-csv a").first.click()
    path = tmp_path / "r.csv"
    info.value.save_as(path)
    lines = path.read_text().splitlines()
    assert lines[0] == ",".join(fd.CSV_COLUMNS)
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    from flangedyn.presets import PRESETS
    p = PRESETS["fig17"]
    r = fd.simulate(p.system(), theta_dot0=2.5, t_end=1.0, n_points=2001)
    for i, c in enumerate(fd.CSV_COLUMNS):
        np.testing.assert_array_equal(data[:, i], r.columns()[c].astype(float), err_msg=c)
    with page.expect_download() as info:
        page.locator(".fd-download-json button, .fd-download-json a").first.click()
    jpath = tmp_path / "s.json"
    info.value.save_as(jpath)
    import json
    summary = json.loads(jpath.read_text())
    assert summary["parameters"]["theta_dot0"] == 2.5 and summary["status"] == "ok"


def test_studies_tab_runs_a_study_and_a_click_loads_the_case(page, server, console_errors):
    open_app(page, server["url"])
    open_tab(page, "Studies")
    count = page.locator(".fd-study-count1 input")
    count.fill("5")
    count.press("Enter")
    page.locator(".fd-study-run button").click()
    expect(page.locator(".fd-study-info")).to_contain_text("R²", timeout=60000)
    page.wait_for_function("() => window.Bokeh.documents[0].get_model_by_name('fd-study-curves')",
                           timeout=30000)
    runs = [r["data"] for r in figure_data(page, "fd-study-curves") if "f_theta_hz" in r["data"]
            and "run" in r["data"]]
    xs = runs[0]["x"]
    assert len(xs) == 5 and xs[0] == pytest.approx(0.4) and xs[-1] == pytest.approx(4.0)
    assert console_errors == []


def _studies(page, server, open_page=True, **fields):
    if open_page:
        open_app(page, server["url"], "?preset=fig22")
        open_tab(page, "Studies")
    for k, v in fields.items():
        if k in ("p1", "p2", "metric"):
            page.locator(f".fd-study-{k} select").select_option(label=v) if k == "metric" \
                else page.locator(f".fd-study-{k} select").select_option(v)
        else:
            box = page.locator(f".fd-study-{k} input")
            box.fill(str(v))
            box.press("Enter")
    let_the_server_take_the_values(page)
    page.locator(".fd-study-run button").click()


def test_studies_two_parameter_zones_map_is_categorical_and_a_study_can_be_cancelled(
        page, server, console_errors):
    """A 3 × 3 map of the zones visited, each cell the library's; then a study of
    40 000 runs cancelled while the main view stays live."""
    _studies(page, server, count1=3, p2="theta_dot0", start2=0.5, stop2=5, count2=3,
             metric="zones visited, in order")
    page.wait_for_function("() => window.Bokeh.documents[0].get_model_by_name('fd-study-map')",
                           timeout=60000)
    expect(page.locator(".fd-study-info")).to_contain_text("9 runs", timeout=30000)
    cells = next(r["data"] for r in figure_data(page, "fd-study-map") if r["data"].get("v"))
    assert len(cells["v"]) == 9
    # the same cases through the library: the map holds their zone sequences (a cell
    # spans its L and θ̇0 by half a step each way)
    s = PRESETS["fig22"].system()
    centres = zip((np.add(cells["left"], cells["right"]) / 2).tolist(),
                  (np.add(cells["bottom"], cells["top"]) / 2).tolist())
    for (L, w), v in zip(centres, cells["v"]):
        r = fd.simulate(fd.System(s.m, s.J, L, s.spring, s.formulation), theta_dot0=w,
                        t_end=1.0, n_points=2001)
        assert v == "-".join(fd.ZONE_NAMES[z] for z in r.zones_visited)
    expect(page.locator(".fd-study-info")).to_contain_text("9 runs")
    assert console_errors == []
    # 40 000 runs: minutes of work unless cancelled
    _studies(page, server, open_page=False, count1=200, count2=200)
    expect(page.locator(".fd-study-progress").first).to_be_visible(timeout=20000)
    # the main view still answers while the study runs (go to Response, step the
    # impact, come back)
    open_tab(page, "Response")
    step_impact(page, timeout=40000)
    open_tab(page, "Studies")
    expect(page.locator(".fd-study-progress").first).to_be_visible()
    page.locator(".fd-study-cancel button").click()
    expect(page.locator(".fd-study-info")).to_contain_text("cancelled", timeout=20000)
    expect(page.locator(".fd-study-run button")).to_be_enabled()
    expect(page.locator(".fd-study-progress").first).to_be_hidden()


def test_compare_view_overlays_every_law_and_the_damping_and_measured_overlay(
        page, server, tmp_path, console_errors):
    """Compare: every law, following the controls; then, back on Response, the
    damping control and a measured record's overlay (its decay gives back ζ)."""
    open_app(page, server["url"], "?preset=fig22")
    open_tab(page, "Compare")
    page.wait_for_function(
        "() => { const d = window.Bokeh.documents[0].get_model_by_name('fd-src-compare');"
        " return d && d.data.t && d.data.t.length > 0; }", timeout=30000)
    data = source(page, "fd-src-compare")["data"]
    # six cases: linear, bilinear, quadratic and cubic in both formulations
    assert sum(k.startswith("u") for k in data) == 6
    # the difference from linear is zero for linear itself, not for the others
    assert max(abs(x) for x in data["dLth0"]) == 0.0
    assert max(abs(x) for x in data["dLth1"]) > 0.0
    # the bilinear case equals the library's run of the same case
    s = PRESETS["fig22"].system()
    r = fd.simulate(s, theta_dot0=1.0, t_end=1.0, n_points=len(data["t"]))
    assert np.allclose(data["Lth1"], s.L * r.theta, rtol=1e-5, atol=1e-7)
    before = max(abs(x) for x in data["Lth0"])
    handle = page.locator(".fd-theta_dot0 .noUi-handle")
    handle.focus()
    handle.press("ArrowRight")
    page.wait_for_function(
        "(b) => { const d = window.Bokeh.documents[0].get_model_by_name('fd-src-compare');"
        " return d && d.data.Lth0 && Math.max(...d.data.Lth0.map(Math.abs)) > b * 1.05; }",
        arg=before, timeout=40000)
    expect(page.locator(".fd-compare-info")).to_contain_text("cubic (load-curve)")
    assert console_errors == []
    open_tab(page, "Response")
    g = generation(page)
    set_entry(page, ".fd-damping", 5000)
    wait_generation_above(page, g)
    expect(page.locator(".fd-summary")).to_contain_text("damped")
    # a measured record of the same damped system: its decay gives back ζ
    lin = fd.System(s.m, s.J, s.L, fd.make_spring("linear", a=2e7))
    c = lin.damping_for_ratio(0.03)
    r = fd.simulate(fd.System(s.m, s.J, s.L, lin.spring, damping=c), theta_dot0=1.0,
                    t_end=1.0, n_points=4001)
    csv = tmp_path / "measured.csv"
    csv.write_text("t,theta\n" + "".join(f"{t:.17g},{x:.17g}\n" for t, x in zip(r.t, r.theta)))
    page.locator(".fd-measured-upload input[type=file]").set_input_files(str(csv))
    expect(page.locator(".fd-measured-zeta")).to_contain_text("0.03", timeout=20000)
    page.wait_for_function(
        "() => window.Bokeh.documents[0].get_model_by_name('fd-src-measured').data.t.length === 4001",
        timeout=10000)
    # the joint identified from that record, on the served page: the law as simulated
    # (bilinear) fitted to a linear joint gives a = b = its stiffness, and the damping
    page.locator(".fd-identify-go button").click()
    expect(page.locator(".fd-identify-info")).to_contain_text("95 %", timeout=60000)
    page.wait_for_function(
        "() => { const d = window.Bokeh.documents[0].get_model_by_name('fd-src-identify');"
        " return d && d.data.fit && d.data.fit.length === 4001; }", timeout=20000)
    expect(page.locator(".fd-identify-load button")).to_be_visible()
    page.locator(".fd-identify-load button").click()

    def entry(css):
        return float(page.locator(f"{css} input").input_value().replace(",", ""))
    page.wait_for_function("() => new URLSearchParams(location.search).get('preset') === 'custom'",
                           timeout=20000)
    for css in (".fd-a", ".fd-b"):
        got = until(page, lambda: entry(css), lambda v: abs(v / 2e7 - 1) < 0.02, timeout=20)
        assert abs(got / 2e7 - 1) < 0.02, (css, got)
    assert abs(entry(".fd-damping") / c - 1) < 0.1, (entry(".fd-damping"), c)
    assert console_errors == []


def test_flange_view_upload_fit_and_simulate(page, server, tmp_path, console_errors):
    from flangedyn.fit import fit_spring
    # a measured curve: a bilinear joint, 3 % noise
    rng = np.random.default_rng(3)
    d = np.linspace(-2e-5, 2e-5, 81)
    d = d[d != 0]
    f = np.where(d >= 0, 3.0e8 * d, 9.0e8 * d)
    f = f + 0.03 * np.abs(f).max() * rng.standard_normal(d.size)
    csv = tmp_path / "joint.csv"
    csv.write_text("displacement_m,load_N\n" + "".join(f"{x:.17g},{y:.17g}\n" for x, y in zip(d, f)))
    expected = fit_spring(d, f, "bilinear").coefficients
    open_app(page, server["url"], "?preset=fig13")
    g = generation(page)
    open_tab(page, "Flange")
    expect(page.locator(".fd-flange-info")).to_contain_text("static model", timeout=20000)
    page.locator(".fd-flange-upload input[type=file]").set_input_files(str(csv))
    expect(page.locator(".fd-flange-info")).to_contain_text("uploaded joint.csv", timeout=20000)
    expect(page.locator(".fd-fit-bilinear")).to_be_visible()
    # bilinear is the law chosen to simulate from the start (no change to wait for)
    expect(page.locator(".fd-flange-model select")).to_have_value("bilinear")
    # a fit is of the load curve F(δ): it is simulated as f = F(δ), and the page says so
    expect(page.locator(".fd-flange-use-note")).to_contain_text("load-curve")
    page.locator(".fd-flange-use button").click()
    # back on the Response tab, simulating with the fitted law: the Response tab is
    # drawn again (tabs render on demand) and the fitted law is run (on a loaded
    # 2-core machine that took over 15 s once)
    wait_generation_above(page, g, timeout=40000)
    expect(page.locator(".fd-model select")).to_have_value("bilinear")
    a = float(page.locator(".fd-a input").input_value().replace(",", ""))  # 19,045,000
    b = float(page.locator(".fd-b input").input_value().replace(",", ""))
    # kept to what the fit can tell: five significant digits (no float noise)
    from flangedyn_app.numbers import significant
    assert a == significant(expected["a"]) and b == significant(expected["b"])
    expect(page.locator(".fd-formulation-help")).to_contain_text(
        "the fitted load curve F(δ) itself")
    expect(page.locator(".fd-summary .fd-status")).to_have_text("ok")
    assert console_errors == []


def _x_range(page, fig="fd-u-theta-fig"):
    return page.evaluate(
        "(f) => { const p = window.Bokeh.documents[0].get_model_by_name(f);"
        " return [p.x_range.start, p.x_range.end]; }", fig)


