"""Closed sessions are cleaned up: every per-session object is freed on the server,
and the server process gives the memory back.

The first test serves the app in this process (panel.serve in a thread) so that it
can count the server's live objects; the second runs the real server (app/serve.py,
as the image does) and reads its resident memory. The browsers are real chromium
pages.
"""

from __future__ import annotations

import ctypes.util
import gc
import pathlib
import shutil
import subprocess
import time

import panel as pn
import pytest

from conftest import CHROMIUM_ARGS, free_port, start_server, wait_http
from browser import rss_mb

pytestmark = pytest.mark.ui
ROOT = pathlib.Path(__file__).resolve().parents[2]


def live(name: str) -> int:
    gc.collect()
    return sum(type(o).__name__ == name for o in gc.get_objects())


def test_closed_sessions_free_every_session_object(playwright):
    port = free_port()
    server = pn.serve({"dashboard": str(ROOT / "app" / "dashboard.py")}, port=port,
                      address="127.0.0.1",
                      threaded=True, show=False, websocket_origin=[f"127.0.0.1:{port}"],
                      check_unused_sessions_milliseconds=500,
                      unused_session_lifetime_milliseconds=500)
    try:
        url = f"http://127.0.0.1:{port}/dashboard"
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


def test_server_memory_returns_after_sessions_close(playwright, tmp_path):
    """Twelve sessions at once, each stepping the impact slider, then closed: the
    server's RSS comes back within 10 % of its warm level (it runs on jemalloc,
    which scripts/test.sh installs: glibc's allocator keeps freed pages)."""
    assert ctypes.util.find_library("jemalloc"), "libjemalloc2 missing (scripts/test.sh installs it)"
    port = free_port()
    with open(tmp_path / "server.log", "w") as log:
        proc = start_server(port, log)
        try:
            url = f"http://127.0.0.1:{port}/dashboard"
            wait_http(url)
            maps = pathlib.Path(f"/proc/{proc.pid}/maps").read_text()
            assert "libjemalloc" in maps
            browser = playwright.chromium.launch(executable_path=shutil.which("chromium"),
                                                 args=CHROMIUM_ARGS)

            def wave(n):
                contexts = []
                for _ in range(n):
                    ctx = browser.new_context()
                    page = ctx.new_page()
                    page.goto(url)
                    page.locator(".fd-summary-body").wait_for(timeout=60000)
                    contexts.append((ctx, page))
                for k in range(3):
                    for _, page in contexts:
                        page.locator(".fd-theta_dot0 .noUi-handle").press("ArrowRight")
                    contexts[-1][1].wait_for_timeout(300)
                for ctx, _ in contexts:
                    ctx.close()
                time.sleep(6)  # unused sessions are cleaned up every 2 s; 1 s decay

            wave(2)  # warm: every kernel, model class and cache loaded once
            before = rss_mb(proc.pid)
            wave(12)
            browser.close()
            deadline = time.monotonic() + 20  # sessions cleaned, pages purged
            while (after := rss_mb(proc.pid)) > 1.10 * before and time.monotonic() < deadline:
                time.sleep(0.5)
            print(f"server RSS {before:.0f} MB -> {after:.0f} MB")
            assert after <= 1.10 * before, (before, after)
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
