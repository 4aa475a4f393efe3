"""Stopping a server with a study running (SIGTERM, as ``docker stop`` and
``cluster.sh stop`` send it): the study is cancelled, its workers end, and the server
exits within 5 s, leaving nothing on its port. Before: 35 s (the pools finished their
queued runs), and a server killed after the grace left its forked workers holding the
listening socket."""

from __future__ import annotations

import signal
import socket
import time

import psutil
import pytest
from playwright.sync_api import expect

from conftest import (free_port, let_the_server_take_the_values, open_app, open_tab,
                      start_server, wait_ready)

pytestmark = pytest.mark.ui


def port_free(port: int) -> bool:
    """A new server could listen on ``port`` (as tornado binds: SO_REUSEADDR, so the
    closed connections' TIME_WAIT does not count) and no process listens there."""
    listening = [c for c in psutil.net_connections("tcp")
                 if c.laddr and c.laddr.port == port and c.status == psutil.CONN_LISTEN]
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return listening == []


def test_sigterm_with_a_study_running_exits_within_5_s_and_frees_the_port(page, tmp_path):
    port = free_port()
    log_path = tmp_path / "server.log"
    with open(log_path, "w") as log:
        proc = start_server(port, log)
    try:
        base = f"http://127.0.0.1:{port}"
        wait_ready(base, proc, log_path)
        open_app(page, base + "/dashboard", "?preset=fig22")
        open_tab(page, "Studies")
        # 200 × 40 runs of fig22 with 500 Poincaré returns each: minutes of work
        for k, v in {"count1": 200, "count2": 40}.items():
            box = page.locator(f".fd-study-{k} input")
            box.fill(str(v))
            box.press("Enter")
        page.locator(".fd-study-p2 select").select_option("theta_dot0")
        let_the_server_take_the_values(page)  # the last value, before the click
        page.locator(".fd-study-run button").click()
        expect(page.locator(".fd-study-info")).to_contain_text("running", timeout=30000)
        server = psutil.Process(proc.pid)

        def workers():
            """The pool's workers (not multiprocessing's resource tracker nor the
            fork server the workers are started from)."""
            out = []
            for c in server.children():
                try:
                    cmd = " ".join(c.cmdline())
                    if "resource_tracker" in cmd:
                        continue
                    if "forkserver import main" in cmd:  # its children are the workers
                        out.extend(c.children())
                    else:
                        out.append(c)
                except psutil.Error:
                    continue
            return out
        end = time.monotonic() + 60
        while len(workers()) < 2 and time.monotonic() < end:  # the pool is at work
            time.sleep(0.2)
        assert len(workers()) >= 2, "the study never started its workers"
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        proc.wait(30)
        took = time.monotonic() - t0
        print(f"SIGTERM to exit with a study running: {took:.2f} s")
        assert took < 5.0, took
        assert port_free(port), "something of the stopped server keeps its port"
        left = [p for p in psutil.process_iter(["cmdline"]) if p.info["cmdline"] and
                any("flangedyn" in a for a in p.info["cmdline"]) and p.ppid() == proc.pid]
        assert left == []
        assert "studies cancelled" in log_path.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
