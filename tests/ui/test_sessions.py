"""Closed sessions are cleaned up: every per-session object is freed on the server.

The app is served in this process (panel.serve in a thread) so that the test can
count the server's live objects; the browsers are real chromium pages.
"""

from __future__ import annotations

import gc
import pathlib
import shutil
import time

import panel as pn
import pytest

from conftest import CHROMIUM_ARGS, free_port, wait_http

pytestmark = pytest.mark.ui
ROOT = pathlib.Path(__file__).resolve().parents[2]


def live(name: str) -> int:
    gc.collect()
    return sum(type(o).__name__ == name for o in gc.get_objects())


def test_closed_sessions_free_every_session_object(playwright):
    port = free_port()
    server = pn.serve({"app": str(ROOT / "app" / "app.py")}, port=port, address="127.0.0.1",
                      threaded=True, show=False, websocket_origin=[f"127.0.0.1:{port}"],
                      check_unused_sessions_milliseconds=500,
                      unused_session_lifetime_milliseconds=500)
    try:
        url = f"http://127.0.0.1:{port}/app"
        wait_http(url)
        deadline = time.monotonic() + 30
        while live("FlangeState") and time.monotonic() < deadline:  # wait_http's session
            time.sleep(0.2)
        assert live("FlangeState") == 0
        browser = playwright.chromium.launch(executable_path=shutil.which("chromium"),
                                             args=CHROMIUM_ARGS)
        contexts = []
        for _ in range(4):
            ctx = browser.new_context()
            page = ctx.new_page()
            page.goto(url)
            page.locator(".fd-summary-body").wait_for(timeout=30000)
            page.get_by_text("Compare", exact=True).click()  # build a lazy tab too
            page.wait_for_timeout(300)
            contexts.append(ctx)
        assert live("FlangeState") == 4 and live("CompareView") == 4
        for ctx in contexts:
            ctx.close()
        browser.close()
        deadline = time.monotonic() + 30
        while live("FlangeState") and time.monotonic() < deadline:
            time.sleep(0.2)
        for name in ("FlangeState", "FlangeApp", "CompareView", "TimeView", "Result"):
            assert live(name) == 0, name
    finally:
        server.stop()
