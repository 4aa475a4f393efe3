"""Browser tests: the dashboard served by `panel serve` on a free port, driven by
Playwright in Debian's chromium."""

from __future__ import annotations

import contextlib
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import time
import warnings

import pytest
from playwright.sync_api import Error as PlaywrightError, expect

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
from browser import CHROMIUM_ARGS, free_port, stop_server, wait_http  # noqa: E402,F401

# a page waits on a condition, never a fixed time; on a loaded 2-core machine a
# condition can take longer than Playwright's default 5 s to come true
expect.set_options(timeout=15_000)


#: the console command users serve the dashboard with, of this interpreter's install
FLANGEDYN = str(pathlib.Path(sys.executable).with_name("flangedyn"))


def serve_env(port: int, origin: str | None = None) -> dict:
    """Environment for ``flangedyn serve``: the same serve command line the Docker
    image runs, its options given as the image gives them."""
    return {**os.environ, "FLANGEDYN_PORT": str(port), "FLANGEDYN_ADDRESS": "127.0.0.1",
            "FLANGEDYN_ALLOWED_ORIGIN": origin or f"127.0.0.1:{port}"}


def start_server(port: int, log, origin: str | None = None) -> subprocess.Popen:
    """``flangedyn serve`` as a user runs it: from a directory outside the checkout,
    its options on the command line (the image gives the same ones as environment
    variables, tests/ui/test_docker.py)."""
    return subprocess.Popen(
        [FLANGEDYN, "serve", "--address", "127.0.0.1", "--port", str(port),
         "--allow-websocket-origin", origin or f"127.0.0.1:{port}"],
        cwd=OUTSIDE, stdout=log, stderr=subprocess.STDOUT, text=True,
        env=serve_env(port, origin))


#: a directory outside the checkout, to serve from
OUTSIDE = tempfile.gettempdir()


def wait_ready(base: str, proc: subprocess.Popen, log_path, timeout: float = 180.0) -> None:
    """Until the server accepts connections: /liveness answers (it warms up first,
    app/warm.py; no page is built to find out). A server that exits says why."""
    import urllib.request
    end = time.monotonic() + timeout
    while True:
        try:
            urllib.request.urlopen(base + "/liveness", timeout=10)
            return
        except OSError:
            if proc.poll() is not None or time.monotonic() > end:
                raise RuntimeError(f"the server at {base} did not start:\n"
                                   + pathlib.Path(log_path).read_text()[-3000:]) from None
            time.sleep(0.1)


@contextlib.contextmanager
def own_server(tmp_path_factory, name: str):
    """A server of its own (``flangedyn serve`` on a free port), nothing visited yet:
    {base, url, proc, log}; stopped on exit."""
    port = free_port()
    log_path = tmp_path_factory.mktemp(name) / "server.log"
    with open(log_path, "w") as log:
        proc = start_server(port, log)
        base = f"http://127.0.0.1:{port}"
        try:
            wait_ready(base, proc, log_path)
            yield {"base": base, "url": base + "/dashboard", "proc": proc, "log": log_path}
        finally:
            stop_server(proc)


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    port = free_port()
    log_path = tmp_path_factory.mktemp("server") / "panel.log"
    log = open(log_path, "w")
    proc = start_server(port, log)
    url = f"http://127.0.0.1:{port}/dashboard"
    try:
        wait_ready(f"http://127.0.0.1:{port}", proc, log_path)
        yield {"url": url, "proc": proc, "port": port, "log": log_path}
    finally:
        log.close()
        stop_server(proc)


@pytest.fixture(scope="session")
def browser_type_launch_args(browser_type_launch_args):
    exe = shutil.which("chromium")
    assert exe, "Debian's chromium is not installed (scripts/test.sh installs it)"
    return {**browser_type_launch_args, "executable_path": exe, "args": CHROMIUM_ARGS}


#: any address but the machine's own: the page must need nothing from elsewhere
EXTERNAL = re.compile(r"^(?!(?:https?|wss?)://(?:127\.0\.0\.1|localhost)(?::\d+)?(?:/|$))"
                      r"(?!(?:data|blob|about):)")


def block_external(context) -> list[str]:
    """Abort every request of ``context`` that would leave the machine (as if the
    network were closed) and return the list it records them in."""
    left = []

    def refuse(route):
        left.append(route.request.url)
        route.abort()
    context.route(EXTERNAL, refuse)
    return left


@pytest.fixture(autouse=True)
def offline(request):
    """Every browser test runs offline: a request to any host but the server is
    aborted and fails the test (issue 11). The list is the test's to inspect."""
    if "page" not in request.fixturenames:
        yield None
        return
    page = request.getfixturevalue("page")
    left = block_external(page.context)
    yield left
    assert left == [], f"requests that left the server: {left}"


@pytest.fixture(autouse=True)
def exchange(request):
    """What a browser test's page and server said, kept to explain a failure
    (`pytest_runtest_makereport` adds it to the report): the page's websocket
    frames (time, direction, size, the start of a text frame), its console, and
    the lines the server logged meanwhile."""
    if "page" not in request.fixturenames:
        yield None
        return
    page = request.getfixturevalue("page")
    t0 = time.monotonic()
    seen = {"frames": [], "console": []}

    def frame(direction, payload):
        text = payload if isinstance(payload, str) else f"<{len(payload)} bytes>"
        seen["frames"].append(f"{time.monotonic() - t0:7.3f} s {direction} {text[:200]}")

    def socket(ws):
        frame("open", ws.url)
        ws.on("framesent", lambda p: frame("->", p))
        ws.on("framereceived", lambda p: frame("<-", p))
        ws.on("close", lambda _: frame("closed", ""))
    page.on("websocket", socket)
    page.on("console", lambda m: seen["console"].append(
        f"{time.monotonic() - t0:7.3f} s {m.type}: {m.text[:300]}"))
    server = request.getfixturevalue("server") if "server" in request.fixturenames else None
    log = pathlib.Path(server["log"]) if server else None
    seen["log_from"] = log.stat().st_size if log and log.exists() else 0
    seen["log"] = log
    request.node._fd_exchange = seen
    yield seen


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    seen = getattr(item, "_fd_exchange", None)
    if report.when not in ("call", "teardown") or not report.failed or not seen:
        return
    frames = seen["frames"]
    report.sections.append(("websocket frames (last 100 of %d)" % len(frames),
                            "\n".join(frames[-100:])))
    report.sections.append(("page console (last 40)", "\n".join(seen["console"][-40:])))
    if seen["log"] is not None and seen["log"].exists():
        with open(seen["log"], errors="replace") as f:
            f.seek(seen["log_from"])
            lines = f.read().splitlines()
        report.sections.append(("server log during the test", "\n".join(lines[-80:])))


@pytest.fixture
def console_errors(page, offline):
    """The page's console errors, failed requests and (from `offline`) any request
    that left the server."""
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    # a failed load names its address (the console message alone does not)
    page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url} {r.failure}"))
    return errors


JS_SOURCE = """(name) => {
  for (const doc of window.Bokeh.documents) {
    const m = doc.get_model_by_name(name);
    if (m) {
      const out = {};
      for (const [k, v] of m.data instanceof Map ? m.data : Object.entries(m.data)) out[k] = Array.from(v);
      return {data: out, tags: Array.from(m.tags)};
    }
  }
  return null;
}"""


def source(page, name):
    """The data and tags of a named ColumnDataSource as the browser has them."""
    return page.evaluate(JS_SOURCE, name)


def generation(page, name="fd-src-time"):
    s = source(page, name)
    return None if s is None or not s["tags"] else s["tags"][0]


def open_app(page, url, query=""):
    """Open the page and wait until it shows the result of its controls (a query's
    values are computed after the page is built: until then it says computing), and
    until its figures below the fold are drawn too (they are drawn once the rest is,
    app/mends/shown_later.py; the energy's time plot is one of them)."""
    page.goto(url + query)
    wait_app(page)


#: (a document) -> the names of its figures that have a view drawn (rendered and
#: finished) in the browser
DRAWN_FIGURES = """(d) => {
  const roots = Object.values(window.Bokeh.index), out = [];
  for (const m of d.all_models) {
    if (m.type !== 'Figure' || !m.name) continue;
    const v = roots.map((r) => r.owner.find_one(m)).find((x) => x);
    if (v && v.has_finished()) out.push(m.name);
  }
  return out.sort();
}"""


def wait_app(page):
    """`open_app`'s wait, for a page already asked for (a minute: on CI's machine a
    first page through the cluster's proxy, with both cores busy, once took over
    30 s)."""
    page.wait_for_function("""() => {
      const d = window.Bokeh && window.Bokeh.documents[0];
      const m = d && d.get_model_by_name('fd-src-time');
      if (!m || !m.tags.length) return false;
      return (%s)(d).includes('fd-time-energy'); }""" % DRAWN_FIGURES, timeout=60000)
    page.locator(".fd-summary-body").wait_for(timeout=30000)
    wait_settled(page)


def settled(page, read, what: str, timeout: float = 15.0, still: int = 4):
    """``read()`` once it has given the same (not None) for ``still`` reads 120 ms
    apart: a page whose layout still moves would have a click or a drag land where
    an element was. (Unfolding the phone's sidebar moves the tab headers 31 px down
    at once and 1450 px down 0.2 s later, once its widgets are laid out; Playwright's
    own check, two animation frames alike, passes in between.) Warns, and gives the
    last read, if it never settles."""
    end = time.monotonic() + timeout
    last, same = None, 0
    while True:
        value = read()
        same = same + 1 if value is not None and value == last else 0
        if same >= still - 1:
            return value
        if time.monotonic() > end:
            warnings.warn(f"{what} did not settle in {timeout} s")
            return value
        last = value
        _pause(page, 0.12)


def until(page, read, ok, timeout: float = 30.0, every: float = 0.2):
    """``read()`` polled until ``ok`` of it holds (or ``timeout`` s have gone): the
    last read, for the caller to assert on (so that a failure shows what was seen)."""
    end = time.monotonic() + timeout
    while True:
        value = read()
        if ok(value) or time.monotonic() > end:
            return value
        _pause(page, every)


def _pause(page, seconds: float) -> None:
    """The interval between two reads of a condition (`settled`, `until`): the page's
    own loop runs meanwhile (Playwright's wait, not a sleep of this thread)."""
    page.wait_for_timeout(seconds * 1000)


#: [s] Panel processes a change from the browser ``Syncable._debounce`` (50 ms) after
#: it arrives, to gather a burst, while a click is processed at once: a click that
#: follows a typed value within that time would run with the value before it. A
#: person takes longer than that between the two; a test takes this long (six
#: times the debounce, for a loaded 2-core machine), the one fixed wait of the
#: controls: nothing in the page changes when the server has taken a value that a
#: test could wait for instead.
SERVER_TAKES_S = 0.3


def let_the_server_take_the_values(page) -> None:
    """Before a click that runs with values just typed or chosen (`SERVER_TAKES_S`)."""
    page.wait_for_timeout(SERVER_TAKES_S * 1000)


def stable_box(locator, timeout: float = 15.0) -> dict:
    """``locator``'s bounding box once it stays put (`settled`)."""
    return settled(locator.page, locator.bounding_box, f"the layout of {locator}", timeout)


def open_tab(page, name: str) -> None:
    """Open the dashboard's tab ``name``: its header clicked once it stays where it
    is, until the page shows that tab as the chosen one.

    The headers are made again whenever the tabs change (Panel's dynamic tabs send
    the tabs anew when one is opened, and Bokeh then builds its headers anew), so
    the header found may be gone by the time it is scrolled to or measured
    (Playwright: "Element is not attached to the DOM"): then it is looked up again."""
    header = page.locator(".fd-tabs .bk-tab").filter(has_text=re.compile(f"^{re.escape(name)}$"))
    for attempt in range(4):
        try:
            header.scroll_into_view_if_needed(timeout=10000)
            stable_box(header)
            header.click(timeout=10000)
            expect(header).to_have_class(re.compile(r"\bbk-active\b"), timeout=5000)
            return
        except (AssertionError, PlaywrightError):
            if attempt == 3:
                raise


def our_tracebacks(log: str) -> list[str]:
    """The tracebacks in a server log that pass through the project's code (app/ or
    flangedyn_app/, flangedyn/) or name an error of ours; not the web server's own noise when a
    browser goes away in the middle of a write (tornado's WebSocketClosedError)."""
    blocks = log.split("Traceback (most recent call last):")[1:]
    return [b[:2000] for b in blocks
            if "/app/" in b or "/flangedyn_app/" in b or "/flangedyn/" in b
            or "ValueError" in b or "_csv.Error" in b]


def wait_settled(page, timeout=30000):
    """Until no computation is pending: the badge says the figures are of the
    controls, or that the controls were refused (the badge itself, not the absence
    of a "computing" one: the page may not have drawn it yet)."""
    page.locator(".fd-freshness [data-freshness='fresh'], "
                 ".fd-freshness [data-freshness='stale']").first.wait_for(
        state="attached", timeout=timeout)


JS_FIGURE = """(name) => {
  for (const doc of window.Bokeh.documents) {
    const f = doc.get_model_by_name(name);
    if (!f) continue;
    return f.renderers.map((r) => {
      const s = r.data_source;
      const out = {glyph: r.glyph ? r.glyph.type : r.type, data: {}};
      if (!s) return out;
      for (const [k, v] of s.data instanceof Map ? s.data : Object.entries(s.data)) {
        // an image column: its arrays (a list of images, flat) and their shapes
        out.data[k] = k === "image" ? Array.from(v).map((im) => Array.from(im)) : Array.from(v);
        if (k === "image") out.shapes = Array.from(v).map((im) => Array.from(im.shape || []));
      }
      return out;
    });
  }
  return null;
}"""


def figure_data(page, name):
    """Each renderer of the figure ``name`` (HoloViews plots are named by a hook): its
    glyph type and its source's columns, as the browser has them; None if absent."""
    return page.evaluate(JS_FIGURE, name)


def step_impact(page, timeout: float = 30000) -> None:
    """One keyboard step of the θ̇0 slider, then until the page holds the newer
    response (`wait_generation_above`)."""
    g = generation_now(page, timeout)
    handle = page.locator(".fd-theta_dot0 .noUi-handle")
    handle.focus()
    handle.press("ArrowRight")
    wait_generation_above(page, g, timeout)


def generation_now(page, timeout: float = 30000) -> int:
    """The generation of the response the page holds (the response source is made
    anew when the Response tab is shown again: it is waited for)."""
    page.wait_for_function(
        "() => { const m = window.Bokeh.documents[0].get_model_by_name('fd-src-time');"
        " return m && m.tags.length; }", timeout=timeout)
    return generation(page)


def wait_generation_above(page, g, timeout: float = 30000) -> None:
    """Until the page holds a response newer than generation ``g``."""
    page.wait_for_function(
        "(g) => { const m = window.Bokeh.documents[0].get_model_by_name('fd-src-time');"
        " return m && m.tags.length && m.tags[0] > g; }", arg=g, timeout=timeout)


def open_pages(browser, url: str, n: int) -> list:
    """``n`` sessions, each in a fresh offline context, loaded side by side (the
    server builds them one after the other while the browser loads the others):
    [(context, page, requests that left the server)]."""
    opened = []
    for _ in range(n):
        ctx = browser.new_context()
        left = block_external(ctx)
        page = ctx.new_page()
        page.goto(url, wait_until="commit")
        opened.append((ctx, page, left))
    for _, page, _ in opened:
        page.locator(".fd-summary-body").wait_for(timeout=90000)
    return opened
