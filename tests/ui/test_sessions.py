"""Closed sessions are cleaned up: every per-session object is freed on the server
(tests/ui/test_memory.py: and the server process gives the memory back).

The server is the dashboard served by ``panel.serve`` in a process of its own that
counts its live objects on request (tests/ui/counting_server.py): nothing of this
worker's other tests is in it. The browsers are real chromium pages.
"""

from __future__ import annotations

import json
import pathlib
import shutil
import subprocess
import sys
import time
import urllib.parse
import urllib.request

import pytest
from playwright.sync_api import expect

from conftest import (CHROMIUM_ARGS, free_port, let_the_server_take_the_values, open_pages,
                      open_tab, stop_server, wait_http)

pytestmark = pytest.mark.ui
HERE = pathlib.Path(__file__).resolve().parent


def live(base: str, *names: str):
    """How many objects of each class named are alive in the server (one collection,
    one pass over its objects: tests/ui/counting_server.py)."""
    query = urllib.parse.urlencode([("name", n) for n in names])
    with urllib.request.urlopen(f"{base}/live?{query}", timeout=60) as r:
        counts = json.load(r)
    return counts[names[0]] if len(names) == 1 else counts


def test_closed_sessions_free_every_session_object(playwright, tmp_path):
    """Two sessions: one opens the Compare tab, the other the Dynamics and Studies
    tabs and runs a study (HoloViews objects, streams, linked selections, threads);
    once closed, none of their objects is left on the server."""
    names = ("FlangeState", "FlangeApp", "CompareView", "TimeView", "Result", "DynamicsView",
             "StudiesView", "StudyPlots", "DynamicMap", "PoincareSection")
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    log_path = tmp_path / "server.log"
    with open(log_path, "w") as log:
        proc = subprocess.Popen([sys.executable, str(HERE / "counting_server.py"), str(port)],
                                stdout=log, stderr=subprocess.STDOUT)
    try:
        wait_http(base + "/live?name=FlangeState", 120)
        # what the server holds with no session (the page made to answer
        # wait_http's request is gone once its session is): counted above it
        held = live(base, *names)
        url = base + "/dashboard"
        wait_http(url, 120)
        deadline = time.monotonic() + 30
        while live(base, "FlangeState") > held["FlangeState"] and time.monotonic() < deadline:
            time.sleep(0.2)  # wait_http's session
        assert live(base, "FlangeState") == held["FlangeState"]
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
        n = live(base, "FlangeState", "CompareView", "DynamicsView", "StudiesView")
        assert {k: v - held[k] for k, v in n.items()} == {
            "FlangeState": 2, "CompareView": 1, "DynamicsView": 1, "StudiesView": 1}
        for ctx, _, left in opened:
            ctx.close()
            assert left == []
        browser.close()
        # every kind, not only the first: a study's thread may let go of its plots
        # after the session's state is gone (a study cancelled while its pool's fork
        # server starts waits for that start: tens of seconds on a loaded machine)
        deadline = time.monotonic() + 120
        while live(base, *names) != held and time.monotonic() < deadline:
            time.sleep(0.5)
        assert live(base, *names) == held
    finally:
        stop_server(proc)
