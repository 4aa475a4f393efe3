"""Every way of serving the dashboard gives the same page, with no 404 and no console
error: ``flangedyn serve`` from a directory outside the checkout, ``python
app/serve.py`` and a plain ``panel serve app/dashboard.py`` from the checkout root
(the HoloViz way; no warm-up, no limits of our own, the same page).

FLANGEDYN_SERVE_PYTHON names another install's interpreter to serve with (say a
fresh venv with ``pip install ".[app]"`` only); by default this one's."""

from __future__ import annotations

import os
import pathlib
import sys

import pytest

from conftest import (ROOT, free_port, open_app, our_tracebacks, source, stop_server,
                      wait_http, wait_ready)

pytestmark = pytest.mark.ui

#: the interpreter of the install that serves
PYTHON = os.environ.get("FLANGEDYN_SERVE_PYTHON", sys.executable)


def ways(port: int, outside: pathlib.Path) -> dict:
    """name -> (command line, working directory)."""
    opts = ["--address", "127.0.0.1", "--port", str(port),
            "--allow-websocket-origin", f"127.0.0.1:{port}"]
    bin_ = pathlib.Path(PYTHON).parent
    return {"flangedyn serve": ([str(bin_ / "flangedyn"), "serve", *opts], outside),
            "python app/serve.py": ([PYTHON, "app/serve.py", *opts], ROOT),
            "panel serve app/dashboard.py": ([str(bin_ / "panel"), "serve", "app/dashboard.py",
                                              *opts], ROOT)}


@pytest.mark.parametrize("way", ["flangedyn serve", "python app/serve.py",
                                 "panel serve app/dashboard.py"])
def test_every_way_of_serving_gives_the_same_page_without_a_404_or_an_error(
        way, page, console_errors, tmp_path, request):
    import subprocess

    proc, log_from = None, 0
    if way == "flangedyn serve" and PYTHON == sys.executable:
        # the browser tests' own server is this way already (conftest.start_server:
        # flangedyn serve from outside the checkout, its options given): its page,
        # and what it logged from its start
        server = request.getfixturevalue("server")
        base, log_path = server["url"].rsplit("/", 1)[0], server["log"]
    else:
        port = free_port()
        outside = tmp_path / "elsewhere"
        outside.mkdir()
        cmd, cwd = ways(port, outside)[way]
        log_path = tmp_path / "server.log"
        with open(log_path, "w") as log:
            proc = subprocess.Popen(cmd, cwd=cwd, stdout=log, stderr=subprocess.STDOUT,
                                    text=True)
        base = f"http://127.0.0.1:{port}"
    try:
        if proc is None:
            log_from = log_path.stat().st_size
        elif way == "panel serve app/dashboard.py":
            wait_http(base + "/dashboard", 180)  # no /liveness without our options
        else:
            wait_ready(base, proc, log_path)
        failed = []
        page.on("response", lambda r: failed.append(f"{r.status} {r.url}")
                if r.status >= 400 else None)
        loaded = []
        page.on("response", lambda r: loaded.append(r.status)
                if r.url.endswith("/bokeh-paint.js") else None)
        open_app(page, base + "/dashboard")
        # the same page: its run drawn, its seven tabs, the page's own script loaded
        # from the package (BokehJS without its CSS lookups)
        assert len(source(page, "fd-src-time")["data"]["t"]) == 2001
        tabs = [t.strip() for t in page.locator(".fd-tabs .bk-tab").all_inner_texts()]
        assert tabs == ["Response", "Studies", "Compare", "Flange", "Dynamics", "Article",
                        "Notes"]
        assert loaded == [200]
        assert page.evaluate("window.__fdCssVisualsOff === true")
        assert failed == []
        assert console_errors == []
        whole = log_path.read_text()
        text = whole[log_from:]  # (a shared server: what it logged meanwhile)
        assert our_tracebacks(text) == [] and "Traceback" not in text, text[-3000:]
        if way != "panel serve app/dashboard.py":
            # where to open it, and our options taken (the warm start ran first)
            assert f"{base}/dashboard" in whole
            assert "warm start:" in whole
    finally:
        if proc is not None:
            stop_server(proc)
