"""The page on a closed network: every request to any host but the server is aborted
(conftest's `offline`, as in every browser test). The page, every tab and the
interactions on them make no such request, and look the same as online: every
stylesheet each widget imports is the server's and has loaded, and the widgets'
own rules apply (holoviz/panel#7073: Panel's components point at its CDN)."""

from __future__ import annotations

import time

import pytest
from playwright.sync_api import expect

from conftest import (generation_now, open_app, open_tab, our_tracebacks, step_impact,
                      until, wait_generation_above)

pytestmark = pytest.mark.ui

#: every <link rel=stylesheet> of the page and of its components' shadow roots: the
#: addresses, and those whose sheet did not load
JS_STYLESHEETS = """() => {
  const out = {hrefs: [], unloaded: []};
  const visit = (root) => {
    for (const l of root.querySelectorAll('link[rel=stylesheet]')) {
      out.hrefs.push(l.href);
      let ok = false;
      try { ok = l.sheet !== null && l.sheet.cssRules !== null; } catch (e) { ok = false; }
      if (!ok) out.unloaded.push(l.href);
    }
    for (const el of root.querySelectorAll('*')) if (el.shadowRoot) visit(el.shadowRoot);
  };
  visit(document);
  return out;
}"""


#: [s] how long a tab or a change takes, on a loaded 2-core machine, to add the
#: models its callbacks make (each with its stylesheet links) to the page: the
#: window in which those links are looked for. Nothing marks the moment all are in.
CALLBACK_MODELS_S = 1.0


def models_made_in_callbacks(page) -> None:
    """The measuring window for the stylesheets of models a callback makes."""
    page.wait_for_timeout(CALLBACK_MODELS_S * 1000)


def stylesheets_loaded(page, origin: str, timeout: float = 15.0) -> dict:
    """Wait until every stylesheet link has loaded (a link just added may still be
    loading); assert they are all the server's."""
    sheets = until(page, lambda: page.evaluate(JS_STYLESHEETS), lambda s: not s["unloaded"],
                   timeout=timeout)
    foreign = [h for h in sheets["hrefs"] if not h.startswith(origin)]
    assert foreign == [], foreign
    assert sheets["unloaded"] == [], sheets["unloaded"]
    assert sheets["hrefs"], "no stylesheet at all: the check looked at nothing"
    return sheets


def computed(page, css: str, prop: str) -> str:
    return page.locator(css).first.evaluate(
        "(el, p) => getComputedStyle(el).getPropertyValue(p)", prop)


#: a tab -> what shows it has drawn its content
SHOWN = {"Studies": ".fd-study-run", "Compare": ".fd-compare-table",
         "Flange": ".fd-fit-bilinear", "Dynamics": ".fd-dynamics", "Article": ".fd-claim",
         "Notes": ".fd-model-notes", "Response": ".fd-summary-body"}


def test_every_tab_and_interaction_stays_on_the_server_and_is_styled(page, server, offline,
                                                                    tmp_path):
    """A visit of every tab (a study run, a curve uploaded, a control changed while
    another tab is shown): nothing is asked of another host, every stylesheet is
    the server's, and the server's log stays quiet (no Bokeh W-1005 warning, no
    "reference already known", no traceback of ours)."""
    origin = server["url"].rsplit("/", 1)[0]
    log_from = server["log"].stat().st_size
    open_app(page, server["url"], "?preset=fig22")
    stylesheets_loaded(page, origin)
    # Panel's own widget rules apply (select.css, button.css: not the browser's
    # defaults) and the Bootstrap theme's (its primary colour, not Bokeh's)
    select_radius = computed(page, ".fd-model select", "border-radius")
    assert select_radius not in ("", "0px"), select_radius
    primary = computed(page, ".fd-download-csv .bk-btn", "background-color")
    assert primary not in ("", "rgba(0, 0, 0, 0)", "rgb(239, 239, 239)"), primary

    # interactions on the Response tab: a slider step, a model, a refused value
    step_impact(page, timeout=15000)
    g = generation_now(page)
    page.locator(".fd-model select").select_option("cubic")
    wait_generation_above(page, g)
    box = page.locator(".fd-J-entry input")
    box.fill("0")
    box.press("Enter")
    expect(page.locator(".fd-message")).to_contain_text("J must")
    stylesheets_loaded(page, origin)
    box.fill("2500")
    box.press("Enter")
    expect(page.locator(".fd-message")).to_be_hidden()

    # every tab, in turn, and back: each built when first opened
    names = [t.strip() for t in page.locator(".fd-tabs .bk-tab").all_inner_texts()]
    assert {"Response", "Studies", "Compare", "Flange"} <= set(names), names
    for name in [*names[1:], names[0]]:
        open_tab(page, name)
        if name in SHOWN:
            page.locator(SHOWN[name]).first.wait_for(timeout=180000)
        models_made_in_callbacks(page)
        stylesheets_loaded(page, origin)
        if name == "Studies":
            # a study's progress bar and plots are models made in callbacks
            box = page.locator(".fd-study-count1 input")
            box.fill("3")
            box.press("Enter")
            page.locator(".fd-study-run button").click()
            expect(page.locator(".fd-study-info")).to_contain_text("runs", timeout=60000)
            stylesheets_loaded(page, origin)
        if name == "Flange":
            csv = tmp_path / "curve.csv"
            csv.write_text("displacement_m,load_N\n" + "".join(
                f"{d:.6g},{3e8 * d if d > 0 else 9e8 * d:.6g}\n"
                for d in [i * 1e-6 - 2e-5 for i in range(41)]))
            page.locator(".fd-flange-upload input[type=file]").set_input_files(str(csv))
            expect(page.locator(".fd-flange-info")).to_contain_text("uploaded curve.csv",
                                                                    timeout=20000)
            stylesheets_loaded(page, origin)
    # a control changed while another tab is shown (a new loading spinner, a
    # re-rendered pane: models made in callbacks)
    open_tab(page, "Compare")
    box = page.locator(".fd-J-entry input")
    box.fill("1500")
    box.press("Enter")
    models_made_in_callbacks(page)
    stylesheets_loaded(page, origin)
    assert offline == []
    with open(server["log"], errors="replace") as f:
        f.seek(log_from)
        text = f.read()
    assert "W-1005" not in text, text[-3000:]
    assert "reference already known" not in text, text[-3000:]
    assert our_tracebacks(text) == [], text[-3000:]


def test_a_session_made_when_its_websocket_connects_is_styled_from_the_server(
        page, server, offline):
    """A page whose own session expired before its scripts ran (a slow network, a
    busy server: the server keeps an unconnected session 5 s) gets a session made
    when its websocket connects, which never saw the page's HTML being rendered:
    its stylesheets must be the server's all the same."""
    origin = server["url"].rsplit("/", 1)[0]

    def slow(route):
        time.sleep(7.0)  # longer than the server keeps a session nobody connected to
        route.continue_()
    page.route("**/panel.min.js*", slow)
    open_app(page, server["url"], "?preset=fig12")
    stylesheets_loaded(page, origin)
    # ... and it shows what the page's query asked for (the websocket's request has
    # no query: the session's arguments do)
    expect(page.locator(".fd-model select")).to_have_value("linear")
    assert offline == []
