"""Playing the motion in Chromium: painted frames per second and websocket messages.

Run: ``python benchmarks/bench_motion.py [--seconds 10] [--width 1600 --height 1000]``

The dashboard is served as the Docker image serves it (app/serve.py). In Debian's
chromium (software rendering: --disable-gpu), at 1600×1000, the page plays fig22
at 1/50 of real time, the player drawing every frame in the browser (the cursor
line of the four time plots, the dots on both planes, the mechanism, the energy
bars). For ``--seconds`` it counts

* painted frames: requestAnimationFrame callbacks of an independent counter in the
  page (the frames the browser produced), and the frames the player drew;
* the frame intervals: median, p95, and frames longer than 50 ms;
* websocket frames, sent and received (Playwright ``page.on("websocket")`` →
  ``ws.on("framesent")`` / ``ws.on("framereceived")``), per painted frame;
* CPU time of chromium (all its processes) and of the server, per second (another
  program busy on the machine lowers the frame rate: the load average is printed).
* how often the player had something to redraw: a move of half a pixel or more (at
  1/50 of real time the cursor moves a third of a pixel a frame; a smaller move is
  not drawn).

Three views: the desktop (the introduction hidden, as on a return visit), the same
with the introduction shown (a first visit), and presentation mode. Goal: ≥ 24
painted frames per second and 0 websocket messages per frame in each. The slider
latency while paused is benchmarks/bench_dashboard.py's.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import time

from playwright.sync_api import sync_playwright

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
sys.path.insert(0, str(ROOT / "benchmarks"))
from browser import CHROMIUM_ARGS, free_port, wait_http  # noqa: E402
from bench_dashboard import cpu_seconds, pct  # noqa: E402


def chromium_cpu() -> dict[int, float]:
    """CPU seconds of each chromium process on the machine, by pid."""
    out = {}
    for d in pathlib.Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if "chrom" in (d / "comm").read_text():
                    out[int(d.name)] = cpu_seconds(int(d.name))
            except (OSError, IndexError, ValueError):
                continue
    return out


def chromium_cpu_since(before: dict[int, float]) -> float:
    """CPU seconds chromium used since ``before`` (processes that ended are not
    counted; those that started, wholly)."""
    return sum(v - before.get(pid, 0.0) for pid, v in chromium_cpu().items())

COUNTER = """() => {
  window.__fdBench = {stamps: []};
  const f = (ts) => { window.__fdBench.stamps.push(ts); requestAnimationFrame(f); };
  requestAnimationFrame(f);
}"""

VIEWS = {  # name: (query, hide the introduction first)
    "desktop": ("?preset=fig22", True),
    "desktop, first visit (introduction shown)": ("?preset=fig22", False),
    "presentation mode": ("?preset=fig22&present=1", True),
}


def measure(browser, url, query, hide_intro, seconds, size, server_pid):
    ctx = browser.new_context(viewport=size)
    if hide_intro:  # a return visit: the introduction was dismissed before
        ctx.add_init_script("localStorage.setItem('fd-intro-dismissed', '1')")
    page = ctx.new_page()
    ws_frames = []

    def on_ws(ws):
        ws.on("framesent", lambda _: ws_frames.append(("sent", time.monotonic())))
        ws.on("framereceived", lambda _: ws_frames.append(("received", time.monotonic())))
    page.on("websocket", on_ws)
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url + query)
    page.wait_for_function("() => window.fdPlayer && window.fdPlayer.frames > 0", timeout=60000)
    page.wait_for_timeout(1500)  # the page settled: every figure painted once
    page.locator(".fd-play").click()
    page.wait_for_function("() => window.fdPlayer.playing")
    page.wait_for_timeout(1000)  # the play message and its echo are out of the window
    page.evaluate(COUNTER)
    n_ws = len(ws_frames)
    drawn0, redrawn0 = page.evaluate("[window.fdPlayer.frames, window.fdPlayer.redrawn]")
    b0, s0, t0 = chromium_cpu(), cpu_seconds(server_pid), time.monotonic()
    page.wait_for_timeout(seconds * 1000)
    stamps = page.evaluate("window.__fdBench.stamps")
    drawn, redrawn = page.evaluate("[window.fdPlayer.frames, window.fdPlayer.redrawn]")
    drawn, redrawn = drawn - drawn0, redrawn - redrawn0
    wall = time.monotonic() - t0
    cpu_b, cpu_s = chromium_cpu_since(b0), cpu_seconds(server_pid) - s0
    during = ws_frames[n_ws:]
    playing = page.evaluate("window.fdPlayer.playing")
    ctx.close()
    span = (stamps[-1] - stamps[0]) / 1000 if len(stamps) > 1 else float("nan")
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    return dict(fps=(len(stamps) - 1) / span, drawn_fps=drawn / wall,
                redrawn_fps=redrawn / wall,
                median_ms=statistics.median(gaps), p95_ms=pct(gaps, 0.95),
                long=sum(g > 50 for g in gaps), frames=len(stamps),
                sent=sum(k == "sent" for k, _ in during),
                received=sum(k == "received" for k, _ in during),
                cpu_b=cpu_b / wall, cpu_s=cpu_s / wall, playing=playing, errors=errors)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--width", type=int, default=1600)
    ap.add_argument("--height", type=int, default=1000)
    args = ap.parse_args()
    port = free_port()
    env = {**os.environ, "FLANGEDYN_PORT": str(port), "FLANGEDYN_ADDRESS": "127.0.0.1",
           "FLANGEDYN_ALLOWED_ORIGIN": f"127.0.0.1:{port}"}
    server = subprocess.Popen([sys.executable, "-m", "flangedyn", "serve"], cwd=ROOT, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/dashboard"
    size = {"width": args.width, "height": args.height}
    ok = True
    try:
        wait_http(url)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=shutil.which("chromium"),
                                         args=CHROMIUM_ARGS)
            print(f"playing fig22 at 1/50 of real time for {args.seconds:g} s, "
                  f"{args.width}×{args.height}, chromium with software rendering "
                  f"({os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}):")
            for name, (query, hide) in VIEWS.items():
                r = measure(browser, url, query, hide, args.seconds, size, server.pid)
                per_frame = (r["sent"] + r["received"]) / max(r["frames"], 1)
                good = r["fps"] >= 24 and per_frame == 0 and r["playing"] and not r["errors"]
                ok &= good
                print(f"  {name}: {r['fps']:.1f} painted frames/s (the player drew "
                      f"{r['drawn_fps']:.1f}/s, {r['redrawn_fps']:.1f}/s with a move of half a "
                      f"pixel or more); "
                      f"frame interval median {r['median_ms']:.1f} ms, p95 {r['p95_ms']:.1f} ms, "
                      f"{r['long']} of {r['frames']} over 50 ms; websocket frames while playing: "
                      f"{r['sent']} sent, {r['received']} received ({per_frame:g} per frame); "
                      f"CPU: chromium {100 * r['cpu_b']:.0f} %, server {100 * r['cpu_s']:.0f} % "
                      f"of one core; page errors {len(r['errors'])}"
                      f"{'' if good else '  <-- below the goal'}")
            browser.close()
        print(f"goal (>= 24 painted frames/s, 0 websocket messages per frame): "
              f"{'met' if ok else 'NOT met'}")
    finally:
        server.terminate()
        server.wait(10)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
