"""A fresh server (app/serve.py, as the image runs it): its first page, and /liveness
while the attack URLs are hammered (issue 12).

Run: ``python benchmarks/bench_liveness.py [--seconds 25]``

Two figures, each with its baseline measured in the same run:

- the first page of the fresh server (a browser with nothing cached), timed to two
  instants: drawn (BokehJS's document idle: the controls, the motion, both planes
  and the summary on the screen) and all of it there (the figures below the fold,
  drawn once the rest is, and the figures showing the result of the controls),
  against the same page a second time (warm: what a later visitor waits). Goal:
  the first page drawn within 3 s.
- /liveness, asked every 50 ms: its p95 while two clients request the attack URLs
  over and over (a browser loading the pages, plain GETs that make a session each)
  against its p95 on the idle server. Goal: p95 under attack within 100 ms. The
  server's resident memory before, at its peak and after is printed beside it.

tests/ui/test_safety.py checks what must hold whatever the machine's speed (every
attack page refused with a message, no answer held for seconds, no traceback).
"""

from __future__ import annotations

import argparse
import pathlib
import shutil
import statistics
import sys
import tempfile
import threading
import time
import urllib.request

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "scripts"), str(ROOT / "tests" / "ui"), str(ROOT / "tests")]

from browser import CHROMIUM_ARGS, free_port, rss_mb, stop_server  # noqa: E402
from conftest import block_external, start_server, wait_app, wait_ready  # noqa: E402
from test_safety import hammer_gets, hammer_pages  # noqa: E402

FIRST_PAGE_GOAL_S = 3.0
LIVENESS_GOAL_MS = 100.0


def liveness_ms(base: str) -> float:
    t = time.perf_counter()
    with urllib.request.urlopen(base + "/liveness", timeout=120) as r:
        r.read()
    return (time.perf_counter() - t) * 1e3


def p95(xs: list[float]) -> float:
    xs = sorted(xs)
    return xs[int(0.95 * (len(xs) - 1))]


def sample(base: str, pid: int, seconds: float) -> tuple[list[float], float]:
    lat, peak, end = [], rss_mb(pid), time.monotonic() + seconds
    while time.monotonic() < end:
        lat.append(liveness_ms(base))
        peak = max(peak, rss_mb(pid))
        time.sleep(0.05)
    return lat, peak


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=25.0, help="each liveness sample [s]")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    port = free_port()
    base = f"http://127.0.0.1:{port}"
    log_path = pathlib.Path(tempfile.mkdtemp()) / "panel.log"
    with open(log_path, "w") as log, sync_playwright() as p:
        t_start = time.monotonic()
        proc = start_server(port, log)
        try:
            wait_ready(base, proc, log_path)
            print(f"server start (warm-up included) to /liveness: {time.monotonic() - t_start:.1f} s")
            browser = p.chromium.launch(executable_path=shutil.which("chromium"),
                                        args=CHROMIUM_ARGS)
            pages = []
            for _ in range(2):
                ctx = browser.new_context()  # nothing cached
                block_external(ctx)
                page = ctx.new_page()
                t0 = time.monotonic()
                page.goto(base + "/dashboard")
                page.wait_for_function("() => { const d = window.Bokeh && window.Bokeh.documents[0];"
                                       " return d && d.is_idle }", timeout=120000, polling=20)
                drawn = time.monotonic() - t0
                wait_app(page)
                pages.append((drawn, time.monotonic() - t0))
                ctx.close()
            (first, first_all), (warm, warm_all) = pages
            print(f"first page of the fresh server drawn in {first:.2f} s, all of it in "
                  f"{first_all:.2f} s; the second (baseline) {warm:.2f} s, {warm_all:.2f} s; "
                  f"ratio {first / warm:.2f}x (goal: first drawn <= {FIRST_PAGE_GOAL_S:g} s: "
                  f"{'met' if first <= FIRST_PAGE_GOAL_S else 'NOT met'})")

            idle, _ = sample(base, proc.pid, min(args.seconds, 10.0))
            stop = threading.Event()
            counts, errors = {"loads": 0, "refused": 0}, []
            url = base + "/dashboard"

            before = rss_mb(proc.pid)
            # playwright's sync API is bound to its thread: the browser hammer runs in
            # this one; the GETs and the /liveness sampler in two others
            threads = [threading.Thread(target=hammer_gets, args=(url, stop, counts, errors),
                                        daemon=True)]
            for t in threads:
                t.start()
            lat, peak = [], before

            def sampler():
                nonlocal lat, peak
                time.sleep(2.0)
                lat, peak = sample(base, proc.pid, args.seconds)
                stop.set()
            s = threading.Thread(target=sampler, daemon=True)
            s.start()
            hammer_pages(browser, url, stop, counts, errors)
            s.join()
            for t in threads:
                t.join(60)
            after = rss_mb(proc.pid)
            browser.close()
            idle95, att95 = p95(idle), p95(lat)
            print(f"/liveness idle (baseline): n={len(idle)} median {statistics.median(idle):.1f} ms, "
                  f"p95 {idle95:.1f} ms")
            print(f"/liveness under attack: n={len(lat)} median {statistics.median(lat):.1f} ms, "
                  f"p95 {att95:.1f} ms, max {max(lat):.1f} ms; ratio p95 {att95 / idle95:.1f}x "
                  f"the idle one; {counts['loads']} attack requests, {counts['refused']} pages refused, "
                  f"{len(errors)} errors (goal: p95 <= {LIVENESS_GOAL_MS:g} ms: "
                  f"{'met' if att95 <= LIVENESS_GOAL_MS else 'NOT met'})")
            print(f"server RSS {before:.0f} MB before the attack, {peak:.0f} MB peak, "
                  f"{after:.0f} MB after")
        finally:
            stop_server(proc)


if __name__ == "__main__":
    main()
