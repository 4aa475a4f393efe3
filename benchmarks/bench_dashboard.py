"""Dashboard latency in Chromium against a minimal Panel app, same server process.

Run: ``python benchmarks/bench_dashboard.py [--steps 25] [--sessions 1] [--duration 0]``

One `panel serve` process serves both the dashboard (app/dashboard.py) and a minimal app
(benchmarks/minimal_app.py: one slider, one 2000-point curve). In Debian's
chromium, a keyboard step on the θ̇0 slider is timed in the page, from the keydown
event to the arrival of the new data in every figure's data source (the one
response source of the time histories, the u–θ and δ1–δ2 planes; the zone bands;
the summary), median and p95 over
the steps. The same is done on the minimal app's slider; the ratio of medians is
the figure of merit (goal: ≤ 1.5, p95 ≤ 250 ms). The first page of a fresh session
(a new browser context: nothing cached) is timed from navigation start, three times
in a row (the first takes the page the server made ahead at its start; the next
ones, opened within the server's quiet time, are built on request) and twice more,
each after the server was quiet (app/mends/pages_ahead.py: each takes the page made
ahead then),
to three instants: its document arrived (the response source's data in the page), it
is drawn (BokehJS's document idle: every root rendered and painted) and all of it is
drawn (the figures below the fold, drawn once the rest is, app/mends/shown_later.py,
are there and the document idle again); the medians and the largest drawn are
printed, then the page made ahead and those built on request apart, each with the
instant its request was answered (for a page built on request: its session's build).

With ``--sessions 20 --duration 60`` it opens that many sessions at once, each
stepping the slider for the duration, and reports errors, p95 against the
single-session p95, and the server's memory (RSS) before the sessions opened and
after they closed and were cleaned up. ``--pace S`` makes each session step once
every S seconds (a user pressing the arrow key at a steady rate) instead of as fast
as its page answers; ``--sessions-app minimal`` puts the same load on the minimal
app instead, for comparison. The server runs as app/serve.py runs it: its warm start
(``--setup app/warm.py``: kernels, the first document, websockets without Nagle's
delay, sessions built beside the loop) and its environment (jemalloc where installed;
``FLANGEDYN_JEMALLOC=0`` to compare without). Both apps are served by that process.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import pathlib
import random
import shutil
import statistics
import subprocess
import sys
import time

from playwright.async_api import async_playwright

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
from browser import CHROMIUM_ARGS as ARGS, free_port, rss_mb, wait_http  # noqa: E402

from flangedyn_app.mends import pages_ahead  # noqa: E402
from flangedyn_app.serve import HERE, server_env  # noqa: E402
#: first pages opened after a quiet moment (each takes the page made ahead then)
AFTER_QUIET = 2
#: [ms] a first page answered within this was made ahead (a page built on request is
#: answered once its session is built: 0.8 s and more on this machine)
MADE_AHEAD_MS = 300
# fd-src-time feeds the time histories and both planes; fd-src-zones the zone bands
DASH_SOURCES = ["fd-src-time", "fd-src-zones", "fd-summary"]
MIN_SOURCES = ["fd-src-minimal"]

HOOK = """(names) => {
  const doc = window.Bokeh.documents[0];
  window.__lat = {key: [], got: {}};
  document.addEventListener('keydown', () => window.__lat.key.push(performance.now()), true);
  for (const n of names) {
    let m = doc.get_model_by_name(n);
    let prop = 'tags';
    if (!m) {  // the summary: the HTML model carrying the css class
      for (const x of doc.all_models) {
        if (x.css_classes && Array.from(x.css_classes).includes(n) && x.properties.text) { m = x; prop = 'text'; break; }
      }
    }
    window.__lat.got[n] = [];
    m.connect(m.properties[prop].change, () => {
      window.__lat.got[n].push(performance.now());
      if (window.__lat.check) window.__lat.check();
    });
  }
  return true;
}"""


#: all of the page drawn: every source timed is there, and every figure of the
#: document has a view that has finished rendering (BokehJS's document idle says so
#: only of the first render)
ALL_DRAWN = """(names) => {
  const d = window.Bokeh.documents[0];
  if (!names.every((n) => d.get_model_by_name(n) || n === 'fd-summary')) return false;
  const roots = Object.values(window.Bokeh.index);
  for (const m of d.all_models) {
    if (!('renderers' in m.properties && 'toolbar' in m.properties)) continue;  // a plot
    const v = roots.map((r) => r.owner.find_one(m)).find((x) => x);
    if (!v || !v.has_finished()) return false;
  }
  return performance.now();
}"""


#: the names of the document's figures whose views are drawn and on the screen (a
#: hidden tab's figures have views too, with no size)
SHOWN_FIGURES = """() => {
  const d = window.Bokeh.documents[0], roots = Object.values(window.Bokeh.index), out = [];
  for (const m of d.all_models) {
    if (m.type !== 'Figure' || !m.name) continue;
    const v = roots.map((r) => r.owner.find_one(m)).find((x) => x);
    if (v && v.has_finished() && v.el.isConnected && v.el.getBoundingClientRect().width > 0
        && v.el.checkVisibility({visibilityProperty: true}))
      out.push(m.name);
  }
  return out.sort();
}"""

#: a click on the tab header named ``name``, timed in the page
CLICK_TAB = """(name) => {
  // the headers are in the Tabs view's shadow root: looked for in every shadow root
  const find = (root) => {
    for (const h of root.querySelectorAll('.bk-tab'))
      if (h.textContent.trim() === name) return h;
    for (const el of root.querySelectorAll('*'))
      if (el.shadowRoot) { const h = find(el.shadowRoot); if (h) return h; }
    return null;
  };
  const h = find(document);
  if (!h) return false;
  window.__tab_t0 = performance.now();
  h.click();
  return true;
}"""


async def tab_returns(page, away=("Compare", "Notes", "Studies", "Compare")):
    """[ms] from a click on the Response tab's header, coming back from each tab of
    ``away`` (opened and drawn first), until every figure the Response tab showed is
    drawn and on the screen again (two animation frames after: painted)."""
    shown = await page.evaluate(SHOWN_FIGURES)
    out = []
    for name in away:
        assert await page.evaluate(CLICK_TAB, name), name
        await page.wait_for_function(f"() => !({SHOWN_FIGURES})().includes({shown[0]!r})",
                                     timeout=60000, polling=20)
        await page.wait_for_function("() => window.Bokeh.documents[0].is_idle",
                                     timeout=60000, polling=20)
        await page.wait_for_timeout(1500)  # its own computation (Compare) drawn
        assert await page.evaluate(CLICK_TAB, "Response")
        done = await page.wait_for_function(
            "(names) => { const s = (%s)(); if (!names.every((n) => s.includes(n))) return false;"
            " return new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame("
            "() => ok(performance.now() - window.__tab_t0)))); }" % SHOWN_FIGURES,
            arg=shown, timeout=60000, polling=20)
        out.append(await done.json_value())
    return out, shown


def cpu_seconds(pid: int) -> float:
    fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def wait_idle(pid: int, timeout: float = 60.0) -> None:
    """Until process ``pid`` uses under a tenth of a core over half a second."""
    end = time.monotonic() + timeout
    last = cpu_seconds(pid)
    while time.monotonic() < end:
        time.sleep(0.5)
        now = cpu_seconds(pid)
        if now - last < 0.05:
            return
        last = now


def browser_cpu_seconds() -> float:
    """CPU time of every chromium process on the machine (the pages' rendering)."""
    total = 0.0
    for d in pathlib.Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            if "chrom" not in (d / "comm").read_text():
                continue
            total += cpu_seconds(int(d.name))
        except (OSError, IndexError, ValueError):
            continue
    return total


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


async def open_page(browser, url, names):
    ctx = await browser.new_context()  # a separate session, as a separate user has
    page = await ctx.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    # the page reports each step's latency by calling back (no polling, no promise
    # kept waiting across the driver)
    waiting = {}

    def step_done(ms):
        fut = waiting.pop("step", None)
        if fut is not None and not fut.done():
            fut.set_result(ms)
    await page.expose_function("__fdStepDone", step_done)
    page.fd_waiting = waiting
    await page.goto(url)
    first = await page.wait_for_function(
        "(n) => { const d = window.Bokeh && window.Bokeh.documents[0];"
        " const m = d && d.get_model_by_name(n); return m && m.tags.length ? performance.now() : false; }",
        arg=names[0], timeout=120000, polling=20)
    first_ms = await first.json_value()
    # drawn: every root of the document rendered and painted (BokehJS's idle)
    drawn = await page.wait_for_function(
        "() => window.Bokeh.documents[0].is_idle ? performance.now() : false",
        timeout=120000, polling=20)
    page.fd_drawn_ms = await drawn.json_value()
    # all of it: the figures drawn once the rest is (below the fold) are there
    # and drawn too (every data source timed below is one of the page's models)
    complete = await page.wait_for_function(ALL_DRAWN, arg=names, timeout=120000, polling=20)
    page.fd_complete_ms = await complete.json_value()
    # when the server answered the page's request (its session built: the page made
    # ahead is answered at once, one built on request once it is built)
    page.fd_answered_ms = await page.evaluate(
        "() => performance.getEntriesByType('navigation')[0].responseStart")
    await page.wait_for_timeout(300)
    await page.evaluate(HOOK, names)
    page.fd_handle = await page.locator(".fd-theta_dot0 .noUi-handle").element_handle()
    return page, errors, first_ms


STEP_JS = """([handle, names, key]) => {
  // one keyboard step, timed in the page: keydown on the slider handle, then the
  // next data change of every named source, reported by the sources' change
  // callbacks (event-driven: a waiting page costs no CPU; with 20 pages on two
  // cores, polling would steal the time it measures)
  const got = window.__lat.got;
  const before = names.map(n => got[n].length);
  const t0 = performance.now();
  window.__lat.check = () => {
    if (names.every((n, j) => got[n].length > before[j])) {
      window.__lat.check = null;
      window.__fdStepDone(Math.max(...names.map((n, j) => got[n][before[j]])) - t0);
    }
  };
  handle.dispatchEvent(new KeyboardEvent('keydown', {key, code: key, bubbles: true, composed: true}));
  handle.dispatchEvent(new KeyboardEvent('keyup', {key, code: key, bubbles: true, composed: true}));
}"""


async def step(page, names, i, timeout=30.0):
    key = "ArrowRight" if (i // 40) % 2 == 0 else "ArrowLeft"
    fut = asyncio.get_running_loop().create_future()
    page.fd_waiting["step"] = fut
    await page.evaluate(STEP_JS, [page.fd_handle, names, key])
    try:
        return await asyncio.wait_for(fut, timeout)
    except asyncio.TimeoutError:
        raise RuntimeError(f"no new data within {timeout:g} s") from None


async def run_steps(page, names, steps=None, duration=None, pause=0.1, pace=0.0, phase=0.0):
    """Step the slider ``steps`` times or for ``duration`` s. With ``pace`` > 0 a step
    starts every ``pace`` seconds (a user pressing the arrow key at a steady rate,
    first press after ``phase`` s), otherwise the next step follows ``pause`` s after
    the previous one's data arrived (as fast as the page answers)."""
    lat = []
    t_end = time.monotonic() + duration if duration else None
    i = 0
    if pace:
        await asyncio.sleep(phase)
    next_t = time.monotonic()
    while (steps is not None and i < steps) or (t_end is not None and time.monotonic() < t_end):
        lat.append(await step(page, names, i))
        i += 1
        if pace:
            next_t += pace
            await asyncio.sleep(max(0.0, next_t - time.monotonic()))
        else:
            await asyncio.sleep(pause)
    return lat


async def main_async(args, base):
    async with async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path=shutil.which("chromium"), args=ARGS)
        results = {}
        for label, path, names in (("minimal", "/minimal_app", MIN_SOURCES),
                                   ("dashboard", "/dashboard", DASH_SOURCES)):
            # first full render: three fresh sessions (each a new browser context,
            # nothing cached), the last one then stepped
            firsts, drawns, completes, answered = [], [], [], []
            for k in range(3 + AFTER_QUIET):
                if k >= 3:  # a visitor after a quiet moment: the next page made ahead
                    await asyncio.sleep(pages_ahead.SPARE_QUIET_S + 0.5)
                    await asyncio.get_running_loop().run_in_executor(
                        None, wait_idle, args.server_pid)
                page, errors, first_ms = await open_page(browser, base + path, names)
                firsts.append(first_ms)
                drawns.append(page.fd_drawn_ms)
                completes.append(page.fd_complete_ms)
                answered.append(page.fd_answered_ms)
                if k < 2 + AFTER_QUIET:
                    await page.context.close()
            # the steps from a settled server (the next visitor's page is made once
            # this one has its document)
            await asyncio.get_running_loop().run_in_executor(None, wait_idle, args.server_pid)
            await run_steps(page, names, steps=3)  # warm-up, not counted
            await page.evaluate("() => { window.__lat.key = []; for (const k in window.__lat.got) window.__lat.got[k] = []; }")
            b0, s0 = browser_cpu_seconds(), cpu_seconds(args.server_pid)
            lat = await run_steps(page, names, steps=args.steps)
            await asyncio.sleep(0.5)  # let the last step's painting finish
            cpu = (browser_cpu_seconds() - b0) / args.steps
            scpu = (cpu_seconds(args.server_pid) - s0) / args.steps
            returns = (await tab_returns(page))[0] if label == "dashboard" else [float("nan")]
            results[label] = dict(median=statistics.median(lat), p95=pct(lat, 0.95),
                                  returns=returns,
                                  first=statistics.median(firsts), first_max=max(firsts),
                                  drawn=statistics.median(drawns), drawn_max=max(drawns),
                                  complete=statistics.median(completes),
                                  drawns=drawns, answered=answered,
                                  errors=errors, cpu=cpu, scpu=scpu)
            await page.context.close()
        m, d = results["minimal"], results["dashboard"]
        print(f"single session, {args.steps} keyboard steps on the θ̇0 slider "
              f"(keydown -> new data in every figure):")
        for k, r in results.items():
            print(f"  {k:9}: median {r['median']:6.1f} ms, p95 {r['p95']:6.1f} ms, "
                  f"first page: document {r['first']:.0f} ms, drawn {r['drawn']:.0f} ms "
                  f"(median of {len(r['drawns'])}, max {r['drawn_max']:.0f}), "
                  f"all drawn {r['complete']:.0f} ms, "
                  f"console errors {len(r['errors'])}, "
                  f"CPU per step: browser {r['cpu'] * 1e3:.0f} ms (all its processes), "
                  f"server {r['scpu'] * 1e3:.0f} ms")
        print(f"  ratio of medians dashboard/minimal: {d['median'] / m['median']:.2f} "
              f"(goal <= 1.5); dashboard p95 {d['p95']:.0f} ms (goal <= 250); "
              f"first page drawn {d['drawn'] / 1000:.2f} s, at most {d['drawn_max'] / 1000:.2f} s "
              f"= {d['drawn'] / m['drawn']:.2f}x the minimal app's {m['drawn'] / 1000:.2f} s "
              f"(goal <= 2)")
        # the first of the three in a row takes the page made ahead at the server's
        # start, the next two are built on request (opened within the server's quiet
        # time); the last ones come after a quiet moment and take a page made ahead.
        # Told apart by what happened, not by their place: a page made ahead is
        # answered at once, one built on request once its session is built
        ahead = [k for k, t in enumerate(d["answered"]) if t < MADE_AHEAD_MS]
        built = [k for k in range(len(d["answered"])) if k not in ahead]

        def first_pages(ks, what):
            """The dashboard's first pages ``ks`` against the minimal app's opened
            at the same turns."""
            if not ks:
                return f"{what}: none"
            dm = statistics.mean(d["drawns"][k] for k in ks)
            mm = statistics.mean(m["drawns"][k] for k in ks)
            each = ", ".join(f"{d['drawns'][k] / m['drawns'][k]:.2f}x" for k in ks)
            return (f"{what} ({len(ks)} pages): drawn {dm / 1000:.2f} s = {dm / mm:.2f}x "
                    f"the minimal app's {mm / 1000:.2f} s (each {each}; answered at "
                    f"{statistics.mean(d['answered'][k] for k in ks):.0f} ms, the minimal "
                    f"app's at {statistics.mean(m['answered'][k] for k in ks):.0f} ms)")
        print("  first page " + first_pages(ahead, "made ahead (goal <= 2)") + "; "
              + first_pages(built, "built on request (its session's build first)"))
        r = d["returns"]
        print(f"  back to Response from another tab (Compare, Notes, Studies, Compare): "
              f"median {statistics.median(r):.0f} ms, max {max(r):.0f} ms (goal <= 500); "
              f"each {', '.join(f'{x:.0f}' for x in r)} ms")
        if args.sessions > 1:
            # the baseline: the server warm (both apps served, kernels loaded), the
            # single-session pages closed and cleaned up, before the sessions open
            await asyncio.sleep(8)
            args.rss0 = rss_mb(args.server_pid)
            path, names, single = (("/dashboard", DASH_SOURCES, d) if args.sessions_app == "dashboard"
                                   else ("/minimal_app", MIN_SOURCES, m))
            pages = []
            for i in range(args.sessions):
                p = await open_page(browser, base + path, names)
                await run_steps(p[0], names, steps=3)  # warm-up, as for one session
                pages.append(p)
            b0, t0 = browser_cpu_seconds(), time.monotonic()
            await asyncio.sleep(5)
            idle = (browser_cpu_seconds() - b0) / (time.monotonic() - t0)
            print(f"{args.sessions} sessions open; server RSS {rss_mb(args.server_pid):.0f} MB; "
                  f"chromium at rest {100 * idle:.0f} % of one core")
            cpu0, wall0 = cpu_seconds(args.server_pid), time.monotonic()
            bcpu0 = browser_cpu_seconds()
            rng = random.Random(1)
            lats = await asyncio.gather(*[run_steps(p, names, duration=args.duration,
                                                    pace=args.pace, phase=rng.uniform(0, args.pace))
                                          for p, _, _ in pages], return_exceptions=True)
            cpu1, wall1 = cpu_seconds(args.server_pid), time.monotonic()
            bcpu1 = browser_cpu_seconds()
            print(f"  server CPU while stepping: {cpu1 - cpu0:.1f} s in {wall1 - wall0:.1f} s "
                  f"({100 * (cpu1 - cpu0) / (wall1 - wall0):.0f} % of one core); chromium "
                  f"{bcpu1 - bcpu0:.1f} s ({100 * (bcpu1 - bcpu0) / (wall1 - wall0):.0f} % of one "
                  f"core, {os.cpu_count()} cores in all)")
            failures = [x for x in lats if isinstance(x, BaseException)]
            allv = [v for x in lats if not isinstance(x, BaseException) for v in x]
            errs = sum(len(e) for _, e, _ in pages)
            for p, _, _ in pages:
                await p.context.close()
            mode = (f"one step every {args.pace:g} s per session" if args.pace
                    else "each session stepping as fast as its page answers")
            mode += f", {args.sessions_app}"
            print(f"  {len(allv)} steps in {args.duration:.0f} s over {args.sessions} sessions ({mode}), "
                  f"{(cpu1 - cpu0 + bcpu1 - bcpu0) / max(len(allv), 1) * 1e3:.0f} ms CPU per step: "
                  f"median {statistics.median(allv):.0f} ms, p95 {pct(allv, 0.95):.0f} ms "
                  f"= {pct(allv, 0.95) / single['p95']:.2f}x the single-session p95 (goal <= 3); "
                  f"failed sessions {len(failures)}, console errors {errs}")
            for f in failures[:3]:
                print("   failure:", repr(f)[:200])
            results["sessions"] = dict(p95=pct(allv, 0.95), failures=len(failures), errors=errs)
        await browser.close()
        return results


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=25)
    ap.add_argument("--sessions", type=int, default=1)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--sessions-app", choices=("dashboard", "minimal"), default="dashboard",
                    help="the app the --sessions pages open (minimal: the same load on "
                         "the one-slider app, for comparison)")
    ap.add_argument("--pace", type=float, default=0.0,
                    help="with --sessions: seconds between one session's steps (0: each "
                         "session steps again 0.1 s after its last step's data arrived)")
    args = ap.parse_args()
    port = free_port()
    env_origin = f"127.0.0.1:{port}"
    cmd = [sys.executable, "-m", "panel", "serve", str(HERE / "dashboard.py"),
           "benchmarks/minimal_app.py",
           "--address", "127.0.0.1", "--port", str(port), f"--allow-websocket-origin={env_origin}",
           "--num-procs", "1", "--check-unused-sessions", "2000",
           "--unused-session-lifetime", "2000", "--setup", str(HERE / "warm.py"),
           "--liveness"]
    env = server_env()  # the environment flangedyn serve gives the server (allocator)
    print(f"server allocator: {env.get('LD_PRELOAD') or 'default (no jemalloc)'}")
    server = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    args.server_pid = server.pid
    base = f"http://{env_origin}"
    try:
        # ready, and done with what it does at its start (the next visitor's page,
        # made ahead): no page is opened to find out, and no work of the server's
        # falls into the minimal app's figures
        wait_http(base + "/liveness")
        wait_idle(server.pid)
        asyncio.run(main_async(args, base))
        if args.sessions > 1:
            # unused sessions are cleaned up every 2 s; the allocator returns freed
            # pages within a second or two: the RSS once it has settled (≤ 30 s)
            rss0, t0 = args.rss0, time.monotonic()
            time.sleep(8)
            while (rss1 := rss_mb(server.pid)) > 1.10 * rss0 and time.monotonic() - t0 < 30:
                time.sleep(0.5)
            print(f"server RSS: {rss0:.0f} MB before the sessions opened (server warm, "
                  f"single-session pages closed), {rss1:.0f} MB {time.monotonic() - t0:.0f} s "
                  f"after they closed: {100 * (rss1 / rss0 - 1):+.1f} % (goal within 10 %)")
    finally:
        server.terminate()
        server.wait(10)


if __name__ == "__main__":
    main()
