"""The motion in the browser: the player, the mechanism, the cursors, the energy bars,
starting from a click, the introduction, presentation mode and the phone layout."""

from __future__ import annotations

import re
import time
import urllib.parse

import numpy as np
import pytest
from playwright.sync_api import expect

import flangedyn as fd
from flangedyn_app.energy import energies
from flangedyn_app.mechanism import body_outline, spring_ends
from flangedyn.presets import PRESETS
from flangedyn.system import ZONE_SPRINGS
from conftest import (DRAWN_FIGURES, generation, open_app, open_tab, settled, source,
                      stable_box, until, wait_generation_above)

pytestmark = pytest.mark.ui

#: one instant as the page shows it: the player's time, what the mechanism draws,
#: the cursors and the bars (read in one go, so that all belong to the same frame)
FRAME_JS = """() => {
  const d = window.Bokeh.documents[0];
  const data = (n) => { const m = d.get_model_by_name(n); const out = {};
    for (const [k, v] of (m.data instanceof Map ? m.data : Object.entries(m.data)))
      out[k] = Array.from(v, (x) => (Array.isArray(x) || ArrayBuffer.isView(x)) ? Array.from(x) : x);
    return out; };
  const spans = [];
  for (const m of d.all_models) {
    if (m.type === 'Span' && m.name && m.name.startsWith('fd-cursor-')) spans.push([m.name, m.location]);
  }
  const figs = {};
  for (const m of d.all_models) {
    if (m.type === 'Figure' && m.name && m.name.startsWith('fd-time-')) {
      figs[m.name] = m.center.filter((r) => r.type === 'Span').map((r) => r.name);
    }
  }
  const dot = (n) => { const m = d.get_model_by_name(n); return [m.x, m.y]; };
  const bars = ['T', 'V1', 'V2', 'E'].map((c) => d.get_model_by_name('fd-energy-bar-' + c).top);
  return {t: window.fdPlayer.t, mechanismT: window.fdPlayer.mechanismT, frames: window.fdPlayer.frames, playing: window.fdPlayer.playing,
          body: data('fd-src-mech-body'), springs: data('fd-src-mech-springs'),
          info: data('fd-src-mech-info'), bars, spans, figs,
          dots: {'u-theta': dot('fd-cursor-dot-u-theta'), delta: dot('fd-cursor-dot-delta')}};
}"""


def frame(page):
    return page.evaluate(FRAME_JS)


def library_run(name="fig22"):
    p = PRESETS[name]
    return fd.simulate(p.system(), p.initial(), t_end=p.t_end, n_points=2001)


def at(res, t, values):
    return float(np.interp(t, res.t, values))


def wait_player(page):
    page.wait_for_function("() => window.fdPlayer && window.fdPlayer.frames > 0", timeout=15000)


def test_the_mechanism_moves_as_the_result_says_while_playing_and_says_nothing(
        page, server, console_errors):
    """The mechanism drawn while playing is the result's (u, θ) at the player's
    instant; and playing sends no websocket message, nor receives one."""
    frames = []

    def on_ws(ws):
        ws.on("framesent", lambda _: frames.append(("sent", time.monotonic())))
        ws.on("framereceived", lambda _: frames.append(("received", time.monotonic())))
    page.on("websocket", on_ws)
    open_app(page, server["url"], "?preset=fig22")
    wait_player(page)
    res = library_run()
    page.locator(".fd-play").click()
    # (the mechanism is drawn anew once it has moved half a pixel)
    page.wait_for_function("() => fdPlayer.playing && fdPlayer.mechanismT > 0", timeout=15000)
    seen = [frame(page)]
    page.wait_for_function("(t) => fdPlayer.mechanismT > t", arg=seen[0]["mechanismT"],
                           timeout=15000)
    seen.append(frame(page))
    assert all(f["playing"] for f in seen)
    assert seen[1]["t"] > seen[0]["t"] > 0  # it moves
    L = res.system.L
    for f in seen:
        # the mechanism is redrawn only when it moves by half a pixel: it shows the
        # instant it was last drawn at, at most a frame or two before the player's
        t, factor = f["mechanismT"], f["info"]["factor"][0]
        assert 0 < t <= f["t"]
        u, th = at(res, t, res.u), at(res, t, res.theta)
        # the drawn body is the result's (u, θ) at the player's instant, exaggerated
        # by the stated factor (float32 data: a relative 1e-5 of the picture)
        bx, by = body_outline(u, th, L, factor)
        np.testing.assert_allclose(f["body"]["x"], bx, atol=1e-5 * L)
        np.testing.assert_allclose(f["body"]["y"], by, atol=1e-5 * L)
        for line, (ground, top) in zip(zip(f["springs"]["xs"], f["springs"]["ys"]),
                                       spring_ends(u, th, L, factor)):
            np.testing.assert_allclose([line[0][0], line[1][0]], ground, atol=1e-9)
            np.testing.assert_allclose([line[0][-1], line[1][-1]], top, atol=1e-5 * L)
        # the springs' colours say tension / compression as the zone at t does
        z = res.initial_zone
        for sw in res.switches:  # the zone at t: the exact switch instants decide
            if sw.t <= t:
                z = sw.to_zone
        tension, compression = f["info"]["tension"][0], f["info"]["compression"][0]
        expected = [tension if s else compression for s in ZONE_SPRINGS[z]]
        assert f["springs"]["color"] == expected
    page.locator(".fd-play").click()  # pause
    expect(page.locator(".fd-play")).to_contain_text("Play")
    assert console_errors == []
    page.locator(".fd-play").click()  # one message: the play button's state...
    # ...and the server's answer: none for a second (a loaded server answers late)
    settled(page, lambda: len(frames) if frames and frames[-1][0] == "received" else None,
            "the websocket", timeout=20, still=9)
    n0, drawn0 = len(frames), frame(page)["frames"]
    page.wait_for_timeout(2500)  # measuring window: 2.5 s of playing, frames counted
    drawn = frame(page)["frames"] - drawn0
    assert drawn > 20, drawn  # it was drawing...
    assert frames[n0:] == []  # ...and said nothing to the server, nor heard from it


def test_one_instant_is_marked_in_every_plot_and_no_request_leaves_the_server(page, server):
    """A scrubbed instant is shown in every view; then playing, the typeset
    equations, the Notes and the Compare tabs ask nothing of another host."""
    requests = []
    page.on("request", lambda r: requests.append(r.url))
    open_app(page, server["url"], "?preset=fig22")
    wait_player(page)
    res = library_run()
    # scrub to an instant: every view shows it
    page.locator(".fd-time-cursor").evaluate(
        "(e) => { e.value = '0.3125'; e.dispatchEvent(new Event('input')); }")
    page.wait_for_function("() => Math.abs(fdPlayer.t - 0.3125) < 1e-3 && !fdPlayer.playing")
    f = frame(page)
    t = f["t"]
    assert t == pytest.approx(0.3125, abs=1e-3)
    # a cursor line in every time plot (displacement, velocity, springs, energy)
    assert set(f["figs"]) == {"fd-time-displacement", "fd-time-velocity", "fd-time-springs",
                              "fd-time-energy"}
    for name, spans in f["figs"].items():
        assert spans == [name.replace("fd-time-", "fd-cursor-")], name
    assert len(f["spans"]) == 4 and all(loc == t for _, loc in f["spans"])
    # the dot on both planes: (θ, u) and (δ1, δ2) at t
    for plane, cols in (("u-theta", (res.theta, res.u)), ("delta", (res.delta1, res.delta2))):
        for got, values in zip(f["dots"][plane], cols):
            assert got == pytest.approx(at(res, t, values),
                                        abs=1e-5 * np.abs(values).max()), plane
    # the energy bars: T, V(δ1), V(δ2), E of the library at t
    e = energies(res)
    scale = e["E"].max()
    for top, col in zip(f["bars"], ("T", "V1", "V2", "E")):
        assert top == pytest.approx(at(res, t, e[col]), abs=1e-5 * scale), col
    expect(page.locator(".fd-time-readout")).to_contain_text("t = 0.31")
    drawn = frame(page)["frames"]
    page.locator(".fd-play").click()
    page.wait_for_function("(n) => window.fdPlayer.frames > n + 10", arg=drawn)  # playing
    expect(page.locator(".fd-intro mjx-container").first).to_be_attached()  # equations typeset
    open_tab(page, "Notes")
    expect(page.locator(".fd-model-notes")).to_contain_text("The model, written out cleanly")
    open_tab(page, "Compare")
    # the Compare figures drawn: everything they load has been asked for
    page.wait_for_function("() => (%s)(window.Bokeh.documents[0]).some("
                           "(n) => n.startsWith('fd-compare'))" % DRAWN_FIGURES)
    origin = server["url"].rsplit("/", 1)[0]
    foreign = [u for u in requests
               if not (u.startswith(origin) or u.startswith(("data:", "blob:")))]
    assert requests and foreign == []


def _page_point(page, fig, x, y):
    """The page coordinates of data point (x, y) in the named figure's frame."""
    return page.evaluate("""([name, x, y]) => {
      const m = window.Bokeh.documents[0].get_model_by_name(name);
      const v = window.Bokeh.index.find_one_by_id(m.id);
      const r = v.canvas_view.events_el.getBoundingClientRect();
      return [r.left + v.frame.x_scale.compute(x), r.top + v.frame.y_scale.compute(y)]; }""",
                         [fig, x, y])


def test_a_click_in_the_plane_starts_the_motion_there_and_no_value_has_float_noise(
        page, server, console_errors):
    """A click in the u–θ plane starts the motion there; twenty steps of the L
    slider and the uncoupling button leave no float noise in the controls or the
    URL."""
    open_app(page, server["url"], "?preset=fig22")
    wait_player(page)
    page.locator(".fd-u-theta").scroll_into_view_if_needed()
    stable_box(page.locator(".fd-u-theta"))
    g = generation(page)
    px, py = _page_point(page, "fd-u-theta-fig", 3.0e-3, 1.5e-3)  # θ = 3 mrad, u = 1.5 mm
    page.mouse.click(px, py)
    wait_generation_above(page, g)
    q = query(page)
    u0, th0 = float(q["u0"]), float(q["theta0"])
    # where the click was, to about a pixel; and no float noise in the URL
    assert u0 == pytest.approx(1.5e-3, abs=3e-5) and th0 == pytest.approx(3.0e-3, abs=6e-5)
    assert max(len(q["u0"]), len(q["theta0"])) <= 9, q
    # the fields in mm and mrad, as the plots (the URL stays SI)
    for css, v in ((".fd-u0 input", u0), (".fd-theta0 input", th0)):
        field = page.locator(css)
        until(page, field.input_value, lambda x, v=v: x and float(x) == pytest.approx(1e3 * v))
        assert float(field.input_value()) == pytest.approx(1e3 * v, rel=1e-9), css
    # the run starts there, and the player plays it from its start
    data = source(page, "fd-src-time")["data"]
    assert data["u"][0] == pytest.approx(u0, rel=1e-6)
    assert data["theta"][0] == pytest.approx(th0, rel=1e-6)
    p = PRESETS["fig22"]
    r = fd.simulate(p.system(), u0=u0, theta0=th0, theta_dot0=p.theta_dot0, t_end=p.t_end,
                    n_points=2001)
    np.testing.assert_allclose(data["delta1"], r.delta1, atol=1e-6 * np.abs(r.delta1).max())
    page.wait_for_function("() => window.fdPlayer.playing")
    assert frame(page)["t"] < 0.2
    assert console_errors == []
    handle = page.locator(".fd-L .noUi-handle")
    handle.focus()
    for _ in range(20):  # 1 + 20 × 0.01 in floating point is 1.2000000000000002
        now = handle.get_attribute("aria-valuetext")  # (aria-valuenow has one decimal)
        # one key, one step: the slider has moved before the next key. The server's
        # answer to the step before may take the focus (the key is then lost: the
        # slider has not moved): the key is pressed again, at most three times
        for attempt in range(3):
            handle.focus()
            handle.press("ArrowRight")
            moved = until(page, lambda: handle.get_attribute("aria-valuetext"),
                          lambda v, now=now: v != now, timeout=5)
            if moved != now:
                break
        assert moved != now, (now, moved)
    page.wait_for_function("() => /[?&]L=1\\.[12]/.test(location.search)")
    L = query(page)["L"]
    assert re.fullmatch(r"1\.[12]\d?", L), L  # 1.19 or 1.2, never 1.2000000000000002
    expect(page.locator(".fd-L-entry input")).to_have_value(L)
    page.locator(".fd-uncouple button").click()
    # (J is in the address from the start: every synced control is)
    expect(page.locator(".fd-coupling")).to_contain_text("uncoupled")
    J = query(page)["J"]
    # 1440 (or 1440.0), not 1440.0000000000005
    assert float(J) == float(f"{1000 * float(L) ** 2:.12g}") and len(J) <= 7, J
    expect(page.locator(".fd-J-entry input")).to_have_value(re.compile(r"^\d+(\.\d{1,2})?$"))
    expect(page.locator(".fd-coupling")).to_contain_text("uncoupled")


def test_presentation_mode_fits_a_1280x720_screen(page, server):
    page.set_viewport_size({"width": 1280, "height": 720})
    open_app(page, server["url"], "?preset=fig22&present=1")
    for css in (".fd-mechanism", ".fd-u-theta"):
        box = stable_box(page.locator(css).first)
        assert box["y"] >= 0 and box["y"] + box["height"] <= 720, (css, box)
    first_plot = stable_box(page.locator(".fd-time canvas").first)
    assert first_plot["y"] + first_plot["height"] <= 720, first_plot
    # larger type, the details folded away
    sizes = page.evaluate("""() => { const d = window.Bokeh.documents[0]; const out = [];
      for (const n of ['fd-time-displacement', 'fd-u-theta-fig', 'fd-delta-fig'])
        for (const a of d.get_model_by_name(n).left) out.push(a.major_label_text_font_size);
      return out; }""")
    assert sizes and all(int(s.rstrip("px")) >= 16 for s in sizes), sizes
    expect(page.locator(".fd-modes")).to_be_hidden()
    expect(page.locator(".fd-summary .fd-zones")).to_be_visible()
    expect(page.locator(".fd-summary .fd-energy")).to_contain_text("conserved to")
    expect(page.locator(".fd-details-card")).to_be_hidden()
    expect(page.locator("#sidebar")).to_be_hidden()
    # the toggle leaves it (and the URL says so)
    page.locator(".fd-present-toggle").click()
    page.wait_for_function("() => !document.body.classList.contains('fd-present')")
    page.wait_for_function("() => location.search.includes('present=false')")
    expect(page.locator(".fd-modes")).to_be_visible()
    # the details card is back, folded: its header shown, the solver in it once opened
    card = page.locator(".fd-details-card")
    expect(card).to_be_visible()
    expect(card.get_by_text("Solver:")).to_be_hidden()
    card.get_by_text("Details:").click()
    expect(card.get_by_text("Solver:")).to_be_visible()


def page_width(page) -> int:
    """The page's width once its layout stays put."""
    return settled(page, lambda: page.evaluate("document.documentElement.scrollWidth"),
                   "the page's width")


def test_phone_layout_has_no_horizontal_overflow(page, server):
    page.set_viewport_size({"width": 390, "height": 844})
    open_app(page, server["url"], "?preset=fig22")
    assert page_width(page) <= 390
    viewport = page.locator('meta[name="viewport"]').get_attribute("content")
    assert "width=device-width" in viewport
    # the controls fold above the plots: folded at first, unfolded by the menu button
    expect(page.locator("#sidebar")).to_be_hidden()
    page.locator("#sidebar-toggle").click()
    expect(page.locator(".fd-theta_dot0")).to_be_visible()
    stable_box(page.locator(".fd-mechanism"))  # the unfolded controls laid out
    assert (page.locator("#sidebar").bounding_box()["y"]
            < page.locator(".fd-mechanism").bounding_box()["y"])
    # every plot of the Response tab the width of the screen, one under the other (a
    # figure not displayed, e.g. the Identify overlay before a fit, is not laid out)
    widths = page.evaluate("""() => { const out = {};
      for (const m of window.Bokeh.documents[0].all_models) {
        if (m.type === 'Figure' && m.name && m.name.startsWith('fd-') && m.name !== 'fd-energy-bars') {
          const v = window.Bokeh.index.find_one_by_id(m.id);
          if (v && v.el.offsetParent !== null) out[m.name] = v.frame.bbox.width;
        } }
      return out; }""")
    assert len(widths) >= 7 and min(widths.values()) >= 250, widths
    assert page_width(page) <= 390
    # the Compare tab is not squashed either
    open_tab(page, "Compare")
    page.wait_for_function(
        "() => { const d = window.Bokeh.documents[0].get_model_by_name('fd-src-compare');"
        " return d && d.data.t && d.data.t.length > 0; }", timeout=30000)
    # both of its figures drawn, and laid out
    js = """() => { const out = ['fd-compare-u', 'fd-compare-plane'].map((n) => {
      const m = window.Bokeh.documents[0].get_model_by_name(n);
      const v = m && window.Bokeh.index.find_one_by_id(m.id);
      return v && v.has_finished() ? v.frame.bbox.width : null; });
      return out.includes(null) ? null : out; }"""
    frames = settled(page, lambda: page.evaluate(js), "the Compare figures", timeout=30)
    assert frames is not None and min(frames) >= 250, frames
    assert page_width(page) <= 390
    # nor the Flange tab: its inputs above its curve, its fit table scrolled in its box
    open_tab(page, "Flange")
    expect(page.locator(".fd-flange-info")).to_contain_text("static model", timeout=30000)
    assert settled(page, lambda: page_width(page), "the Flange tab's width") <= 390
    # nor any other tab: their rows of controls wrap (a tab seen stays in the page,
    # so each is measured once it is drawn, the others still there; Dynamics, whose
    # computation is dear, is measured on a phone by tests/ui/test_dynamics_tab.py)
    for tab, shown in (("Studies", ".fd-study-returns"), ("Article", ".fd-claim"),
                       ("Notes", ".fd-model-notes")):
        open_tab(page, tab)
        expect(page.locator(shown).first).to_be_visible(timeout=60000)
        assert settled(page, lambda: page_width(page), f"the {tab} tab's width") <= 390, tab


def test_the_introduction_on_a_first_visit_and_remembered_when_hidden(page, server):
    open_app(page, server["url"])
    intro = page.locator(".fd-intro")
    expect(intro).to_be_visible()
    expect(intro).to_contain_text("The model in two sentences")
    expect(intro.locator("mjx-container").first).to_be_visible()
    for z in ("I", "II", "III", "IV"):
        expect(page.locator(f".fd-zone-card-{z} svg")).to_be_visible()
    expect(page.locator(".fd-schematic svg, .fd-schematic img").first).to_be_visible()
    # the schematic's labels do not overlap
    boxes = page.locator(".fd-schematic svg text").evaluate_all(
        "(ts) => ts.map((t) => { const b = t.getBBox(); return [b.x, b.y, b.width, b.height]; })")
    assert len(boxes) >= 8
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not (a[0] < b[0] + b[2] and b[0] < a[0] + a[2]
                        and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]), (a, b)
    # docs/model.md is a link that opens the rendered notes
    link = page.locator(".fd-intro a.fd-model-link")
    assert link.get_attribute("href") == "?tab=notes"
    with page.context.expect_page() as info:
        link.click()
    notes = info.value
    notes.locator(".fd-model-notes").wait_for(timeout=30000)
    expect(notes.locator(".fd-model-notes")).to_contain_text("Where the article and the "
                                                              "equations part ways")
    notes.close()
    # hidden, and still hidden on the next visit (localStorage); the button brings it back
    page.locator(".fd-intro-dismiss").click()
    expect(intro).to_be_hidden()
    page.reload()
    open_app(page, server["url"])
    # the page has read localStorage (the button that brings the introduction back is
    # shown) and the introduction is there, hidden: not merely not yet drawn
    expect(page.locator(".fd-intro-show button")).to_be_visible()
    expect(page.locator(".fd-intro")).to_be_attached()
    expect(page.locator(".fd-intro")).to_be_hidden()
    page.locator(".fd-intro-show button").click()
    expect(page.locator(".fd-intro")).to_be_visible()


def query(page) -> dict:
    """The page's address's query, once the address stays the same for a second
    (the server writes it after each change it handled)."""
    url = settled(page, lambda: page.url, "the address", still=9)
    return {k: v[0] for k, v in urllib.parse.parse_qs(urllib.parse.urlparse(url).query).items()}


