"""The dashboard's document, built in this process: what a new result changes in it.

A pane that took new stylesheet models at its first update made Bokeh walk the
session's whole document again on the event loop (0.1-0.2 s for each such pane of
each new session: the /liveness stalls of issue 12).
"""

from __future__ import annotations

import sys

import pytest
from bokeh.document import Document
from panel.io.state import set_curdoc

from flangedyn_app.dashboard import FlangeApp
from flangedyn_app.state import FlangeState
from flangedyn_app.warm import discard


def stylesheets(doc):
    return {m.id: [s.id if hasattr(s, "id") else s for s in m.stylesheets]
            for m in doc.models if hasattr(m, "stylesheets")}


@pytest.fixture
def page():
    doc = Document()
    with set_curdoc(doc):
        app = FlangeApp(state=FlangeState(preset="fig22"))
        app.template().server_doc(doc)
    yield doc, app
    discard(doc)  # no session ends here to free it (tests/ui/test_sessions.py counts)


def test_new_results_change_no_stylesheet_and_no_model_graph(page, monkeypatch):
    doc, app = page
    before = stylesheets(doc)
    walks = []
    recompute = type(doc.models).recompute
    monkeypatch.setattr(type(doc.models), "recompute",
                        lambda self: (walks.append(1), recompute(self))[1])
    g = app.state.generation
    with set_curdoc(doc):
        for value in (1.1, 1.2, -1.0):  # two results, then a refused value (J < 0)
            if value > 0:
                app.state.theta_dot0 = value
            else:
                app.state.J = value
    assert app.state.generation == g + 2
    assert app.state.freshness == "stale"
    assert "J must" in app.state.message
    after = stylesheets(doc)
    changed = [k for k in before if before[k] != after.get(k)]
    assert changed == [], f"{len(changed)} models got new stylesheets"
    assert walks == [], "a result made Bokeh walk the whole document"


def test_the_page_shows_the_results_it_computed(page):
    """The other half of the test above: the updates themselves arrive."""
    doc, app = page
    src = app.time_view.source
    summary = app.summary.pane
    with set_curdoc(doc):
        app.state.theta_dot0 = 1.5
    assert src.tags == [app.state.generation]
    assert f'data-generation="{app.state.generation}"' in summary.object
    model = next(iter(summary._models.values()))[0]
    assert f"data-generation=&quot;{app.state.generation}&quot;" in model.text or \
        f'data-generation="{app.state.generation}"' in model.text


def test_the_controls_wait_less_than_panels_default_before_a_change(page):
    """Panel gathers changes from the browser for ``Syncable._debounce`` ms before it
    handles them; the sidebar's controls set their own (app/dashboard.py). Should
    Panel rename the knob, this fails instead of the setting silently doing nothing."""
    import inspect

    from panel.reactive import Syncable

    from flangedyn_app.dashboard import CONTROL_DEBOUNCE_MS
    assert "self._debounce" in inspect.getsource(Syncable._server_change)
    assert CONTROL_DEBOUNCE_MS < Syncable._debounce
    _, app = page
    slider, entry = app.w_sliders["theta_dot0"]
    for w in (slider, entry, app.w_t_end, *app.w_coeffs.values()):
        assert w._debounce == CONTROL_DEBOUNCE_MS, w


def test_the_first_page_imports_neither_holoviews_nor_datashader():
    """They are imported when the Studies or Dynamics tab is first built (issue 14):
    a page that never opens them never pays for them. In a fresh interpreter, since
    this one may have imported them for another test."""
    import subprocess
    code = ("import sys\n"
            "from bokeh.document import Document\n"
            "from panel.io.state import set_curdoc\n"
            "from flangedyn_app import dashboard\n"
            "doc = Document()\n"
            "with set_curdoc(doc):\n"
            "    dashboard.serve_app().server_doc(doc)\n"
            "assert any(m.name == 'fd-src-time' for m in doc.models)\n"
            "print(sorted(m for m in ('holoviews', 'datashader') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_a_holoviews_view_leaves_the_pages_theme_and_its_titles_alone(page):
    """A tab's HoloViews pane (Dynamics, a study's figures) is given the page's theme:
    HoloViews' renderer otherwise sets its own on the document, and Bokeh restyles
    every title of the page (12pt, black), sent to the browser as a patch of the
    whole page."""
    import holoviews as hv
    import panel as pn
    from flangedyn_app.dynamics_view import holoviews, page_theme
    holoviews()  # the bokeh backend, as the tab loads it
    doc, _ = page
    theme = doc.theme
    changed = []
    doc.on_change(lambda e: changed.append((type(getattr(e, "model", None)).__name__,
                                            getattr(e, "attr", None))))
    with set_curdoc(doc):
        pane = pn.pane.HoloViews(hv.Curve([1, 2, 3]).opts(title="x"), backend="bokeh",
                                 theme=page_theme())
        pane.get_root(doc)
    assert doc.theme is theme
    assert [c for c in changed if c[0] == "Title"] == [], changed
