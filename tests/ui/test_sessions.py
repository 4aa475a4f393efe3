"""Closed sessions are cleaned up: every per-session object is freed on the server
(tests/ui/test_memory.py: and the server process gives the memory back).

The test serves the app in this process (panel.serve in a thread) so that it can
count the server's live objects. The browsers are real chromium pages.
"""

from __future__ import annotations

import gc
import pathlib
import shutil
import time

import panel as pn
import pytest
from playwright.sync_api import expect

from conftest import (CHROMIUM_ARGS, free_port, let_the_server_take_the_values, open_pages,
                      open_tab, wait_http)

pytestmark = pytest.mark.ui
ROOT = pathlib.Path(__file__).resolve().parents[2]


def live(*names: str):
    """How many objects of each class named are alive (one collection, one pass over
    the objects: this process holds the whole test session's)."""
    gc.collect()
    counts = dict.fromkeys(names, 0)
    for o in gc.get_objects():
        n = type(o).__name__
        if n in counts:
            counts[n] += 1
    return counts[names[0]] if len(names) == 1 else counts


def test_closed_sessions_free_every_session_object(playwright):
    """Two sessions: one opens the Compare tab, the other the Dynamics and Studies
    tabs and runs a study (HoloViews objects, streams, linked selections, threads);
    once closed, none of their objects is left on the server."""
    names = ("FlangeState", "FlangeApp", "CompareView", "TimeView", "Result", "DynamicsView",
             "StudiesView", "StudyPlots", "DynamicMap", "PoincareSection")
    # what this process held before (another test of the worker may have built
    # pages without a session, tests/test_page_document.py): the sessions' objects
    # are counted above it
    base = live(*names)
    port = free_port()
    from flangedyn_app.serve import DASHBOARD  # the installed package's page
    server = pn.serve({"dashboard": str(DASHBOARD)}, port=port,
                      address="127.0.0.1",
                      threaded=True, show=False, websocket_origin=[f"127.0.0.1:{port}"],
                      check_unused_sessions_milliseconds=500,
                      # a session unused for 5 s goes (at 0.5 s, a loaded machine
                      # lost pages whose scripts took longer to connect)
                      unused_session_lifetime_milliseconds=5000)
    try:
        url = f"http://127.0.0.1:{port}/dashboard"
        wait_http(url, 120)
        deadline = time.monotonic() + 30
        while live("FlangeState") > base["FlangeState"] and time.monotonic() < deadline:
            time.sleep(0.2)  # wait_http's session
        assert live("FlangeState") == base["FlangeState"]
        browser = playwright.chromium.launch(executable_path=shutil.which("chromium"),
                                             args=CHROMIUM_ARGS)
        opened = open_pages(browser, url, 2)
        page = opened[0][1]  # a lazy tab
        open_tab(page, "Compare")
        page.locator(".fd-compare").first.wait_for(timeout=120000)
        page = opened[1][1]
        open_tab(page, "Dynamics")
        expect(page.locator(".fd-dyn-backbone-note")).to_contain_text("impacts", timeout=120000)
        open_tab(page, "Studies")
        for k, v in (("count1", 4), ("returns", 50)):
            page.locator(f".fd-study-{k} input").fill(str(v))
            page.locator(f".fd-study-{k} input").press("Enter")
        let_the_server_take_the_values(page)
        page.locator(".fd-study-run button").click()
        page.wait_for_function("() => window.Bokeh.documents[0].get_model_by_name("
                               "'fd-study-bifurcation')", timeout=120000)
        n = live("FlangeState", "CompareView", "DynamicsView", "StudiesView")
        assert {k: v - base[k] for k, v in n.items()} == {
            "FlangeState": 2, "CompareView": 1, "DynamicsView": 1, "StudiesView": 1}
        for ctx, _, left in opened:
            ctx.close()
            assert left == []
        browser.close()
        # every kind, not only the first: a study's thread may let go of its plots
        # after the session's state is gone (a study cancelled while its pool's fork
        # server starts waits for that start: tens of seconds on a loaded machine)
        deadline = time.monotonic() + 120
        while live(*names) != base and time.monotonic() < deadline:
            time.sleep(0.5)
        assert live(*names) == base
    finally:
        server.stop()
