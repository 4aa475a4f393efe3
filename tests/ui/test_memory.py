"""The server process gives the memory of closed sessions back (the real server,
app/serve.py as the image runs it; its resident memory read from /proc). A module of
its own: it waits on the server, so it runs beside tests/ui/test_sessions.py on the
other pytest worker."""

from __future__ import annotations

import ctypes.util
import pathlib
import shutil
import time

import pytest

from browser import rss_mb, stop_server
from conftest import (CHROMIUM_ARGS, free_port, generation_now, open_pages, start_server,
                      wait_generation_above, wait_ready)

pytestmark = pytest.mark.ui


def test_server_memory_returns_after_sessions_close(playwright, tmp_path):
    """Four sessions at once, each stepping the impact slider, then closed: the
    server's RSS comes back within 10 % of its warm level (it runs on jemalloc,
    which scripts/test.sh installs: glibc's allocator keeps freed pages)."""
    assert ctypes.util.find_library("jemalloc"), "libjemalloc2 missing (scripts/test.sh installs it)"
    port = free_port()
    with open(tmp_path / "server.log", "w") as log:
        proc = start_server(port, log)
        try:
            url = f"http://127.0.0.1:{port}/dashboard"
            wait_ready(f"http://127.0.0.1:{port}", proc, tmp_path / "server.log")
            maps = pathlib.Path(f"/proc/{proc.pid}/maps").read_text()
            assert "libjemalloc" in maps
            browser = playwright.chromium.launch(executable_path=shutil.which("chromium"),
                                                 args=CHROMIUM_ARGS)

            def wave(n):
                opened = open_pages(browser, url, n)
                for k in range(3):
                    # every page steps; the next round once the last page has its answer
                    g = generation_now(opened[-1][1])
                    for _, page, _ in opened:
                        page.locator(".fd-theta_dot0 .noUi-handle").press("ArrowRight")
                    wait_generation_above(opened[-1][1], g, timeout=90000)
                for ctx, _, left in opened:
                    ctx.close()
                    assert left == []

            wave(2)  # warm: every kernel, model class and cache loaded once
            before = settled_rss(proc.pid)
            wave(4)
            browser.close()
            deadline = time.monotonic() + 40  # sessions cleaned, pages purged (under load: slower)
            while (after := rss_mb(proc.pid)) > 1.10 * before and time.monotonic() < deadline:
                time.sleep(0.5)
            print(f"server RSS {before:.0f} MB -> {after:.0f} MB")
            assert after <= 1.10 * before, (before, after)
        finally:
            stop_server(proc)


def settled_rss(pid: int, timeout: float = 30.0) -> float:
    """The server's resident memory once it stops falling: closed sessions are
    discarded within ~4 s (checked every 2 s, unused for 2 s), then jemalloc
    returns their pages within ~1 s."""
    readings, end = [], time.monotonic() + timeout
    while time.monotonic() < end:
        readings.append(rss_mb(pid))
        if len(readings) >= 12 and max(readings[-4:]) - min(readings[-4:]) < 2.0:
            break
        time.sleep(0.5)
    return readings[-1]
