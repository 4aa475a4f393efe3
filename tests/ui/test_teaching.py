"""The dashboard for a teacher's demo and a student's phone: Compare for teaching,
one way to show numbers, labels that read at 1×, presentation mode on every tab,
the phone's upload box (the quiet server log over a visit of every tab:
tests/ui/test_offline.py)."""

from __future__ import annotations

import re
import urllib.parse

from playwright.sync_api import expect

from conftest import open_app, open_tab, settled, stable_box

#: a figure's tick label and axis label sizes as the browser has them
JS_FONTS = """(names) => { const d = window.Bokeh.documents[0]; const out = {};
  for (const m of d.all_models) {
    if (m.type !== 'Figure' || !names.some((n) => (m.name || '').startsWith(n))) continue;
    out[m.name] = [...m.left, ...m.below].filter((a) => a.major_label_text_font_size)
      .map((a) => parseFloat(a.major_label_text_font_size)); }
  return out; }"""

#: the frame height of each named figure, once drawn
JS_HEIGHTS = """(names) => names.map((n) => {
  const m = window.Bokeh.documents[0].get_model_by_name(n);
  const v = m && window.Bokeh.index.find_one_by_id(m.id);
  return v && v.has_finished() ? v.frame.bbox.height : null; })"""

COMPARE_FIGURES = ["fd-compare-u", "fd-compare-theta", "fd-compare-du"]


def wait_compare(page):
    page.wait_for_function(
        "() => { const d = window.Bokeh.documents[0].get_model_by_name('fd-src-compare');"
        " return d && d.data.t && d.data.t.length > 0; }", timeout=60000)
    expect(page.locator(".fd-compare-table")).to_be_visible(timeout=30000)


#: the view BokehJS draws the figure ``name`` with, kept on the window as ``key``, or
#: whether the one drawn now is that same view (and is on the screen)
JS_VIEW = """([name, key, keep]) => {
  const m = window.Bokeh.documents[0].get_model_by_name(name);
  const v = Object.values(window.Bokeh.index).map((r) => r.owner.find_one(m)).find((x) => x);
  if (keep) { window[key] = v; return !!v; }
  return v === window[key] && v.has_finished() && v.el.getBoundingClientRect().width > 0; }"""


def test_compare_reads_in_mm_and_mrad_with_two_laws_first(page, server, console_errors):
    """Compare at 1600×1000: its table in mm and mrad, two laws first, its figures
    tall enough; and coming back to Response (or to Compare from Response) shows
    the figures the browser drew before: the same views, not views built anew from
    the tab's models sent again (1.2-1.5 s; benchmarks/bench_dashboard.py times the
    return)."""
    page.set_viewport_size({"width": 1600, "height": 1000})
    open_app(page, server["url"], "?preset=fig22")
    assert page.evaluate(JS_VIEW, ["fd-u-theta-fig", "__fdResponse", True])
    open_tab(page, "Compare")
    wait_compare(page)
    assert page.evaluate(JS_VIEW, ["fd-compare-u", "__fdCompare", True])
    table = page.locator(".fd-compare-table")
    headers = table.locator("th").all_inner_texts()
    assert [h.replace("\n", " ") for h in headers] == [
        "law", "max |u| [mm]", "max |θ| [mrad]", "max |u − ulin| [mm]",
        "max |θ − θlin| [mrad]", "status"], headers
    rows = table.locator("tr").all_inner_texts()[1:]
    assert len(rows) == 6
    for row in rows:
        cells = row.split("\t")
        for cell in cells[1:5]:  # fixed decimals, no e-notation, never "−0.000"
            assert re.fullmatch(r"\d+\.\d{3}", cell.strip()), row
    # the bilinear law's largest |u| of fig22 is 3.861 mm (the library's 3.861e-3 m)
    assert "3.861" in rows[1], rows[1]
    # the linear reference's stiffness is stated, and how it was chosen
    expect(page.locator(".fd-compare-reference")).to_contain_text("22.102 MN/m")
    expect(page.locator(".fd-compare-reference")).to_contain_text("article's linear spring")
    # linear and the current law overlaid first; the others one click away
    active = page.locator(".fd-compare-laws .bk-btn.bk-active").all_inner_texts()
    assert active == ["linear", "bilinear"], active
    heights = settled(page, lambda: page.evaluate(JS_HEIGHTS, COMPARE_FIGURES),
                      "the Compare figures' heights")
    assert None not in heights and min(heights) >= 180, heights
    # each legend above its frame, over none of the curves
    placed = page.evaluate("""(names) => names.map((n) => {
      const m = window.Bokeh.documents[0].get_model_by_name(n);
      const legend = (x) => x.type === 'Legend';
      return m.above.some(legend) && !m.center.some(legend); })""", COMPARE_FIGURES)
    assert all(placed), dict(zip(COMPARE_FIGURES, placed))
    # the difference plot's y-label fits its figure (it ran out as "ference [mm]…")
    label = page.evaluate("""() => {
      const m = window.Bokeh.documents[0].get_model_by_name('fd-compare-du');
      return [m.left[0].axis_label, m.min_border_left]; }""")
    assert label == ["difference [mm]", 70], label
    page.locator(".fd-compare-laws .bk-btn").filter(has_text="cubic (paper)").click()
    page.wait_for_function("""() => { const m = window.Bokeh.documents[0]
      .get_model_by_name('fd-compare-u'); return m.renderers.filter((r) => r.visible
      && r.data_source.name === 'fd-src-compare').length === 3; }""")
    assert console_errors == []
    for tab, name, key in (("Response", "fd-u-theta-fig", "__fdResponse"),
                           ("Compare", "fd-compare-u", "__fdCompare"),
                           ("Response", "fd-u-theta-fig", "__fdResponse")):
        open_tab(page, tab)
        page.wait_for_function(JS_VIEW, arg=[name, key, False], timeout=15000)


def test_the_labels_read_at_1x_and_a_fit_used_has_no_float_noise(page, server, console_errors):
    """The impact's label and the Studies' controls read as what they are; then a
    fit used from the Flange tab puts no float noise in the sidebar or the URL."""
    open_app(page, server["url"], "?preset=fig22")
    expect(page.locator(".fd-theta_dot0").first).to_contain_text("dθ/dt at t = 0")
    expect(page.locator(".fd-theta_dot0").first).not_to_contain_text("θ̇0")
    open_tab(page, "Studies")
    for css, text in ((".fd-study-p1", "first parameter"), (".fd-study-start1", "from [m]"),
                      (".fd-study-stop1", "to [m]"), (".fd-study-count1", "runs")):
        expect(page.locator(f"{css} label").first).to_have_text(text)
    # the metric's whole label in view: the select is as wide as its text
    # (once the row is laid out: a select measured before has no width yet)
    select = page.locator(".fd-study-metric select").element_handle()
    page.wait_for_function("(s) => s.clientWidth > 0 && s.scrollWidth <= s.clientWidth + 1",
                           arg=select, timeout=15000)
    open_tab(page, "Flange")
    expect(page.locator(".fd-fit-bilinear")).to_be_visible(timeout=30000)
    page.locator(".fd-flange-model select").select_option("bilinear")
    page.locator(".fd-flange-use button").click()
    page.wait_for_function("() => location.search.includes('formulation=load-curve')",
                           timeout=30000)
    query = urllib.parse.parse_qs(urllib.parse.urlparse(page.url).query)
    for k in ("a", "b"):
        digits = query[k][0].replace(".", "").rstrip("0").lstrip("0")
        assert len(digits) <= 5, (k, query[k])  # what a fit can tell, not 300467735.0317238
    a_field = page.locator(".fd-a input")
    expect(a_field).not_to_have_value(re.compile(r"^\+|e\+"))
    label = page.locator(".fd-a label").inner_text()
    assert re.search(r": \d+(\.\d+)? [MG]N/m$", label), label
    assert console_errors == []


def test_presentation_mode_enlarges_compare_and_studies(page, server):
    page.set_viewport_size({"width": 1280, "height": 720})
    open_app(page, server["url"], "?preset=fig22&present=1")
    open_tab(page, "Compare")
    wait_compare(page)
    sizes = until_fonts(page, ["fd-compare-"])
    assert sizes and all(s >= 16 for v in sizes.values() for s in v), sizes
    tab = page.locator(".fd-tabs .bk-tab").filter(has_text=re.compile("^Compare$"))
    px = tab.evaluate("(e) => parseFloat(getComputedStyle(e).fontSize)")
    assert px >= 18, px
    open_tab(page, "Studies")
    # the controls' type too, not only the figures'
    label = page.locator(".fd-study-count1 label").first
    expect(label).to_be_visible()
    px = label.evaluate("(e) => parseFloat(getComputedStyle(e).fontSize)")
    assert px >= 16, px
    for k, v in {"count1": 3, "returns": 0}.items():
        page.locator(f".fd-study-{k} input").fill(str(v))
        page.locator(f".fd-study-{k} input").press("Enter")
    expect(page.locator(".fd-study-count1 input")).to_have_value("3")
    page.locator(".fd-study-run button").click()
    page.locator(".fd-study-info").filter(has_text=re.compile("runs")).wait_for(timeout=120000)
    page.wait_for_function("""() => [...window.Bokeh.documents[0].all_models].some((m) =>
      m.type === 'Figure' && (m.name || '').startsWith('fd-study'))""", timeout=60000)
    sizes = until_fonts(page, ["fd-study"])
    assert sizes and all(s >= 16 for v in sizes.values() for s in v), sizes
    # the Flange inputs' long labels, in the larger type, wrap in their column
    open_tab(page, "Flange")
    labels = page.locator("[class*='fd-flange-'] label")
    expect(labels.first).to_be_visible(timeout=30000)
    # (a label too long runs past its widget's edge, where the column cuts it; read
    # once the tab's layout has settled)
    cut = settled(page, lambda: [e.evaluate("""(l) => l.getBoundingClientRect().right
                  > l.getRootNode().host.getBoundingClientRect().right + 1
                  ? l.textContent : null""") for e in labels.element_handles()],
                  "the Flange labels' extents")
    assert labels.count() >= 5 and not any(cut), cut


def until_fonts(page, names):
    """The tick sizes of the figures named ``names…`` once they are all presented."""
    return settled(page, lambda: page.evaluate(JS_FONTS, names) or None,
                   f"the fonts of {names}")


def test_phone_upload_box_holds_its_words(page, server):
    page.set_viewport_size({"width": 390, "height": 844})
    open_app(page, server["url"], "?preset=fig22")
    open_tab(page, "Flange")
    box = page.locator(".fd-flange-upload").first
    expect(box).to_be_attached(timeout=30000)
    label = box.locator(".filepond--drop-label")
    expect(label).to_be_attached(timeout=30000)
    outer = stable_box(box)
    inner = label.evaluate("""(e) => { const l = e.querySelector('label') || e;
      const r = l.getBoundingClientRect(); return {x: r.x, width: r.width,
      sw: l.scrollWidth, cw: l.clientWidth}; }""")
    assert outer["width"] >= 200, outer
    assert inner["sw"] <= inner["cw"] + 1, inner  # its words do not run out of it
    assert outer["x"] - 1 <= inner["x"] and inner["x"] + inner["width"] <= \
        outer["x"] + outer["width"] + 1, (outer, inner)
