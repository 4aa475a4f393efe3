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


def live(base: str, *names: str) -> dict:
    """How many objects of each class named are alive in the server (one collection,
    one pass over its objects: tests/ui/counting_server.py), with "_sessions" (its
    live sessions) and "_spare_ready" (the next visitor's page made ahead)."""
    query = urllib.parse.urlencode([("name", n) for n in names])
    with urllib.request.urlopen(f"{base}/live?{query}", timeout=60) as r:
        return json.load(r)


def at_rest(base: str, names, timeout: float, like: dict | None = None,
            sessions: int = 0) -> dict:
    """The server's counts of ``names`` once it is at rest: ``sessions`` sessions,
    the next page made ahead (and, with ``like``, the counts equal to it); what it
    holds then (the last reading, if ``timeout`` s pass first)."""
    deadline = time.monotonic() + timeout
    while True:
        c = live(base, *names)
        n, ready = c.pop("_sessions"), c.pop("_spare_ready")
        if n == sessions and ready and (like is None or c == like):
            return c
        if time.monotonic() > deadline:
            assert like is not None, f"not at rest in {timeout} s: {n} sessions, {c}"
            return c
        time.sleep(0.5)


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
        # what the server holds at rest (its page made ahead among it): the
        # sessions' objects are counted above it
        held = at_rest(base, names, 120)
        url = base + "/dashboard"
        browser = playwright.chromium.launch(executable_path=shutil.which("chromium"),
                                             args=CHROMIUM_ARGS)
        try:  # one page drawn, then the other (not both loading at once)
            opened = open_pages(browser, url, 1) + open_pages(browser, url, 1)
        except Exception:
            print(log_path.read_text()[-6000:])  # what the server said meanwhile
            raise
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
        # (counted with the next page made ahead again, as in what it held)
        n = at_rest(base, ("FlangeState", "CompareView", "DynamicsView", "StudiesView"), 120,
                    sessions=2)
        assert {k: n[k] - held[k] for k in ("FlangeState", "CompareView", "DynamicsView",
                                            "StudiesView")} == {
            "FlangeState": 2, "CompareView": 1, "DynamicsView": 1, "StudiesView": 1}
        for ctx, _, left in opened:
            ctx.close()
            assert left == []
        browser.close()
        # every kind, not only the first: a study's thread may let go of its plots
        # after the session's state is gone (a study cancelled while its pool's fork
        # server starts waits for that start: tens of seconds on a loaded machine)
        assert at_rest(base, names, 150, like=held) == held
    finally:
        stop_server(proc)
