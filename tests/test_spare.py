"""The next visitor's dashboard made ahead (app/spare.py): one at a time, taken by
the next page, attached to that page's document. (tests/ui/test_safety.py drives
pages served from spares on the real server: a later change still computes.)"""

from __future__ import annotations

import pathlib
import sys

import panel as pn
from bokeh.document import Document
from panel.io.state import set_curdoc

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app import dashboard, spare  # noqa: E402
from app.warm import discard  # noqa: E402


def test_one_spare_is_made_and_the_next_page_takes_it():
    spare.take()  # none left by another test
    spare.register(dashboard.make_app)
    assert spare.make() is True
    assert spare.make() is False  # one at a time
    made = spare._spare
    assert isinstance(made, dashboard.FlangeApp) and made._doc is None
    assert made.state.result is not None and made.state.freshness == "fresh"
    doc = Document()
    try:
        with set_curdoc(doc):
            dashboard.serve_app().server_doc(doc)
        assert spare.take() is None  # taken by that page
        assert made._doc is doc and made.time_view.measured._doc is doc
        # the page shows the spare's figures: its response source is in the document
        assert doc.get_model_by_id(made.time_view.source.id) is made.time_view.source
    finally:
        discard(doc)


def test_a_page_without_a_spare_makes_its_own():
    spare.take()
    doc = Document()
    try:
        with set_curdoc(doc):
            dashboard.serve_app().server_doc(doc)
        assert any(m.name == "fd-src-time" for m in doc.models)
    finally:
        discard(doc)


def _sizing(app):
    """Every component's sizing mode, in a fixed order."""
    root = pn.Column(*app.sidebar, app.__panel__())
    return [(type(o).__name__, o.sizing_mode) for o in root.select(pn.viewable.Layoutable)]


def test_a_spare_is_laid_out_like_a_dashboard_made_in_its_page():
    # Panel's global default (None) is what a dashboard made outside any document
    # sees; inside a page `pn.extension(sizing_mode=...)` sets the document's
    with pn.config.set(sizing_mode=None):
        ahead = dashboard.make_app()
    doc = Document()
    try:
        with set_curdoc(doc), pn.config.set(sizing_mode="stretch_width"):
            in_page = dashboard.FlangeApp(state=dashboard.FlangeState())
        assert _sizing(ahead) == _sizing(in_page)
    finally:
        discard(doc)


class _Session:
    """What a served document's session context offers the dashboard."""


def test_a_taken_spare_computes_beside_its_sessions_loop():
    spare.take()
    spare.register(dashboard.make_app)
    spare.make()
    made = spare.take()
    assert made.state.scheduler is None  # no session yet: computed in place
    doc = Document()
    ctx = _Session()
    doc._session_context = lambda: ctx
    try:
        made.attach(doc)  # what serve_app does with the spare it takes
        assert made._doc is doc and made.time_view.measured._doc is doc
        assert made.state.scheduler == made._schedule
    finally:
        doc._session_context = None
        spare.take()
