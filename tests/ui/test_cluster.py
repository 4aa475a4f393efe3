"""Two dashboard servers behind nginx (scripts/cluster.sh), one cluster for the
module: two browser sessions through the proxy land on different servers, each page
renders and answers a slider step (its websocket reached the process that built its
page); nginx's per-address limits refuse a flood but not a class; a hung server is
out of rotation within seconds (new pages, and pages whose cookie names it, are
served by the other; its pages say their connection was lost); a killed server's
page comes back on the other with its values, and the supervisor starts the killed
one again; stop leaves no process and no port behind.

The tests run in this order (pytest runs the browser tests first; each checks what
it needs of the cluster first, `_healthy`, and leaves the servers running): the hung
server, the killed one, then the limits (their flood empties the page bucket)."""

from __future__ import annotations

import concurrent.futures
import http.client
import os
import pathlib
import re
import signal
import subprocess
import time

import pytest
from playwright.sync_api import expect

from conftest import (block_external, free_port, generation, open_app, settled, source,
                      step_impact, wait_app)

pytestmark = pytest.mark.ui
ROOT = pathlib.Path(__file__).resolve().parents[2]
K = 2
QUERY = "?preset=custom&model=linear"


def _ports_free(base: int, n: int) -> bool:
    """Whether a server could listen on each of the ports, as nginx and the servers
    do (SO_REUSEADDR: a closed connection waiting out TIME_WAIT keeps no port; a
    process still listening, or holding the socket, does)."""
    import socket
    for p in range(base, base + n):
        with socket.socket() as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                s.bind(("127.0.0.1", p))
                s.listen()
            except OSError:
                return False
    return True


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = pathlib.Path(f"/proc/{pid}/stat")
    return stat.exists() and stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"


def _children(pid: int) -> list[int]:
    out = []
    for d in pathlib.Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _cluster_pids(run: pathlib.Path) -> list[int]:
    """Every process the cluster's pid files name (servers, supervisors, prober,
    nginx) and nginx's workers."""
    pids = [int(f.read_text()) for f in sorted(run.glob("*.pid")) if f.read_text().strip()]
    nginx = run / "nginx.pid"
    if nginx.exists():
        pids += _children(int(nginx.read_text()))
    return pids


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    base = free_port()
    for _ in range(20):
        if _ports_free(base, K + 1):
            break
        base = free_port()
    run = tmp_path_factory.mktemp("cluster") / "run"
    # loopback is limited too (the default exempts it): the test's clients are local
    env = {**os.environ, "FLANGEDYN_CLUSTER_DIR": str(run), "FLANGEDYN_LIMIT_EXEMPT": ""}
    script = ["bash", str(ROOT / "scripts" / "cluster.sh")]
    r = subprocess.run([*script, "start", str(K), str(base)], check=False, env=env, cwd=ROOT,
                       capture_output=True, text=True, timeout=400)
    if r.returncode != 0:
        subprocess.run([*script, "stop"], check=False, env=env, cwd=ROOT,
                       capture_output=True, timeout=60)
        pytest.fail(f"scripts/cluster.sh start {K} {base} failed (exit {r.returncode}):\n"
                    f"{r.stderr.strip()}\n{r.stdout.strip()}", pytrace=False)
    seen = set(_cluster_pids(run))
    c = {"url": f"http://127.0.0.1:{base}/dashboard", "run": run, "base": base,
         "ports": [base + i for i in range(1, K + 1)], "seen": seen}
    try:
        yield c
    finally:
        seen |= set(_cluster_pids(run))
        r = subprocess.run([*script, "stop"], check=False, env=env, cwd=ROOT, capture_output=True,
                           text=True, timeout=90)
    left = [p for p in seen if _alive(p)]
    assert r.returncode == 0 and not left, f"cluster.sh stop left {left} running: {r.stderr}"
    # a start right after finds every port free
    if not _ports_free(base, K + 1):
        ss = subprocess.run(["ss", "-tanp"], check=False, capture_output=True, text=True).stdout
        held = [ln for ln in ss.splitlines() if any(f":{base + i} " in ln for i in range(K + 1))]
        pytest.fail("cluster.sh stop left a port of the cluster in use:\n" + "\n".join(held))


def _ask(port: int, path: str, method: str = "GET", cookie: str | None = None,
         timeout: float = 10.0):
    """One request to 127.0.0.1:port: (status, headers, seconds)."""
    t = time.monotonic()
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        conn.request(method, path, headers={"Cookie": f"fdb={cookie}"} if cookie else {})
        r = conn.getresponse()
        r.read()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, time.monotonic() - t
    finally:
        conn.close()


def _answered_by(cluster, cookie: str | None = None) -> int | None:
    """The port of the server that answered /liveness through nginx (X-Fd-Upstream,
    told to local clients: the last server tried), None if none did."""
    try:
        status, headers, _ = _ask(cluster["base"], "/liveness", cookie=cookie)
    except OSError:
        return None
    m = re.search(r":(\d+)$", headers.get("x-fd-upstream", ""))
    return int(m.group(1)) if status == 200 and m else None


def _healthy(cluster, rotation: bool, timeout: float = 90.0) -> None:
    """Until every server answers /liveness, and (``rotation``) until nginx sends
    requests to each again: asks without a cookie reach every server (in turn), and
    each cookie's ask its own server (a server nginx marked failed is asked again
    60 s after: fail_timeout)."""
    end = time.monotonic() + timeout
    while True:
        missing = []
        for p in cluster["ports"]:
            try:
                if _ask(p, "/liveness", timeout=3)[0] != 200:
                    missing.append(f"{p} does not answer")
            except OSError:
                missing.append(f"{p} does not answer")
        if rotation and not missing:
            reached = {_answered_by(cluster) for _ in range(2 * K)}
            missing += [f"{p} not in rotation" for p in cluster["ports"] if p not in reached]
            missing += [f"fdb=b{i} not to {p}" for i, p in enumerate(cluster["ports"], 1)
                        if _answered_by(cluster, f"b{i}") != p]
        if not missing:
            return
        if time.monotonic() > end:
            pytest.fail(f"the cluster is not healthy: {missing}", pytrace=False)
        time.sleep(0.5)


def _route(page) -> str | None:
    return {c["name"]: c["value"] for c in page.context.cookies()}.get("fdb")


def _index(route: str) -> int:
    assert route and re.fullmatch(r"b\d+", route), route
    return int(route[1:])


def _new_page(browser, errors=None):
    ctx = browser.new_context()
    left = block_external(ctx)  # offline, as every browser test
    page = ctx.new_page()
    if errors is not None:
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    return page, left


def _amplitude(page) -> float:
    return max(abs(x) for x in source(page, "fd-src-time")["data"]["Ltheta"])


def _step(page, ratio: float = 1.1):
    before = _amplitude(page)
    step_impact(page, timeout=20000)
    # linear springs: the rotation amplitude is proportional to θ̇0 (1.0 -> 1.1)
    assert _amplitude(page) / before == pytest.approx(ratio, rel=1e-6)


#: the page notes when its lost-connection banner appears (window.__fdLostAt, ms)
WATCH_LOST = """() => new MutationObserver(() => {
  if (!window.__fdLostAt && document.querySelector('.fd-lost')) window.__fdLostAt = Date.now();
}).observe(document.body, {childList: true})"""


def _reload(page, timeout: float) -> float:
    """Click the lost-connection banner's Reload: the seconds until the new page's
    answer came (its HTML, built by the server it reached)."""
    t = time.monotonic()
    with page.expect_navigation(wait_until="commit", timeout=timeout * 1000):
        page.locator(".fd-lost-reload").click()
    return time.monotonic() - t


def test_two_sessions_through_the_proxy_each_on_its_own_server(browser, cluster):
    _healthy(cluster, rotation=True)
    logs = [cluster["run"] / "logs" / f"server-{i}.log" for i in range(1, K + 1)]
    opened = [log.read_text().count("WebSocket connection opened") for log in logs]
    pages, errors, left = [], [], []
    # new browsers go to the servers in turn, then stay there (cookie fdb). The
    # prober's /liveness requests share the turn, two a second: pages asked for one
    # after the other, each once the last was drawn (6 s apart on a loaded machine),
    # landed on the same server four times in a row (CI). So the pages are asked for
    # together, K at a time, and drawn after (a probe between two of them is rare),
    # until every server has one
    while len(pages) < 3 * K and len({_route(p) for p in pages}) < K:
        batch = [_new_page(browser, errors) for _ in range(K)]
        for page, lft in batch:
            left.append(lft)
            page.goto(cluster["url"] + QUERY, wait_until="commit")
        for page, _ in batch:
            wait_app(page)
            pages.append(page)
    routes = [_route(p) for p in pages]
    assert sorted(set(routes)) == ["b1", "b2"], routes
    for page in pages:
        _step(page)
        assert page.locator(".fd-summary .fd-status").inner_text() == "ok"
    # each server's log shows the websockets of its own sessions (not the other's)
    for i, (log, n) in enumerate(zip(logs, opened), 1):
        text = log.read_text()
        mine = routes.count(f"b{i}")
        assert text.count("WebSocket connection opened") == n + mine, \
            f"{log.name}:\n{text[-2000:]}"
    for page in pages:
        page.context.close()
    assert errors == [] and all(lft == [] for lft in left), (errors, left)


def test_a_hung_server_is_out_of_rotation_within_seconds(browser, cluster):
    """SIGSTOP one server (it accepts connections and never answers): from 5 s after,
    new pages without a cookie are served by the other within 10 s each; its own
    page says the connection was lost (nginx closes a websocket silent for 12 s; a
    live server pings every 5 s) and reloads on the other (its cookie re-routed);
    /liveness through nginx answers, with and without that cookie."""
    _healthy(cluster, rotation=True)
    errors = []
    page, left = _new_page(browser)
    open_app(page, cluster["url"], QUERY)
    page.evaluate(WATCH_LOST)
    hung = _index(_route(page))
    other = [i for i in range(1, K + 1) if i != hung]
    pid = int((cluster["run"] / f"server-{hung}.pid").read_text())
    t0, t0_epoch = time.monotonic(), time.time()
    os.kill(pid, signal.SIGSTOP)
    news = []
    try:
        page.wait_for_timeout(5000)  # measuring window: the 5 s of the docstring
        served = []
        for n in range(2):  # two: in turn, one of them would be the hung server's
            new, lft = _new_page(browser, errors)
            news.append((new, lft))
            t = time.monotonic()
            new.goto(cluster["url"] + QUERY, wait_until="commit", timeout=60000)
            served.append(time.monotonic() - t)
            if n == 0:  # it works (and the next is not built beside its first result)
                wait_app(new)
        assert [_index(_route(n)) for n, _ in news] == [other[0]] * 2
        assert max(served) < 10, served
        page.locator(".fd-lost").wait_for(state="visible",
                                          timeout=max(1.0, 20 - (time.monotonic() - t0)) * 1000)
        lost = page.evaluate("() => window.__fdLostAt") / 1000 - t0_epoch
        rerouted = _reload(page, timeout=60)
        wait_app(page)
        assert _index(_route(page)) == other[0]  # the cookie names the new server
        assert page.locator(".fd-lost").count() == 0
        _step(page)  # its websocket reached the server that built it
        asks = []
        for cookie in (None, f"b{hung}", None):
            t = time.monotonic()
            by = _answered_by(cluster, cookie)
            asks.append((by, time.monotonic() - t))
        assert all(by == cluster["ports"][other[0] - 1] and dt < 4 for by, dt in asks), asks
        print(f"\nhung server {hung}: banner after {lost:.1f} s, new pages served in "
              f"{', '.join(f'{s:.1f}' for s in served)} s, its page re-routed in "
              f"{rerouted:.1f} s; /liveness {', '.join(f'{dt:.2f}' for _, dt in asks)} s")
    finally:
        os.kill(pid, signal.SIGCONT)
        for new, _ in news:
            new.context.close()
    page.context.close()
    assert errors == [] and left == [] and all(lft == [] for _, lft in news), (errors, left)


def test_a_killed_server_page_reloads_on_the_other_and_it_is_restarted(browser, cluster):
    """kill -9 the server of a page: the page says so at once; its Reload brings it
    back on the other server (the cookie re-routed) with the same values (they are in
    the address); the supervisor starts the killed server again (a new process, its
    /liveness answers, the restart is in its log)."""
    _healthy(cluster, rotation=False)
    page, left = _new_page(browser)
    open_app(page, cluster["url"], QUERY)
    # the result of the query's values, not one drawn before them (CI9: a first
    # amplitude 1/1.126 of the stepped one): the law chosen, no newer result coming
    expect(page.locator(".fd-model select")).to_have_value("linear")
    settled(page, lambda: generation(page), "the page's first result", still=6)
    _step(page)  # θ̇0 1.0 -> 1.1: the address keeps it
    url, amplitude = page.url, _amplitude(page)
    assert "theta_dot0=1.1" in url, url
    killed = _index(_route(page))
    pid_file = cluster["run"] / f"server-{killed}.pid"
    pid = int(pid_file.read_text())
    t0 = time.monotonic()
    os.kill(pid, signal.SIGKILL)
    page.locator(".fd-lost").wait_for(state="visible", timeout=10000)
    lost = time.monotonic() - t0
    rerouted = _reload(page, timeout=60)
    wait_app(page)
    assert _index(_route(page)) != killed
    assert page.url == url and _amplitude(page) == pytest.approx(amplitude, rel=1e-9)
    assert page.locator(".fd-lost").count() == 0
    _step(page, 1.2 / 1.1)  # 1.1 -> 1.2 on the server that built the reloaded page
    page.context.close()
    assert left == [], left
    # the supervisor: a new process, answering within the start timeout
    port = cluster["ports"][killed - 1]
    end = time.monotonic() + float(os.environ.get("FLANGEDYN_START_TIMEOUT", "300"))
    while True:
        try:
            if _ask(port, "/liveness", timeout=3)[0] == 200:
                break
        except OSError:
            pass
        assert time.monotonic() < end, "the killed server was not started again"
        time.sleep(0.5)
    restarted = time.monotonic() - t0
    new = int(pid_file.read_text())
    assert new != pid and _alive(new)
    assert b"panel\0serve" in pathlib.Path(f"/proc/{new}/cmdline").read_bytes()
    log = (cluster["run"] / "logs" / f"server-{killed}.log").read_text()
    assert re.search(rf"server {killed} \(pid {pid}, .*\) exited \(killed by signal 9\)", log)
    cluster["seen"].add(new)
    print(f"\nkilled server {killed}: banner after {lost:.2f} s, re-routed page in "
          f"{rerouted:.1f} s, restarted (answering) after {restarted:.1f} s")


def test_limits_refuse_a_flood_from_one_address_not_a_class(cluster):
    """A class behind one NAT (30 pages within seconds) passes nginx's per-address
    page limit; a flood from that address is refused (429) at once, and its statics
    and /liveness are not limited.

    The requests for the page are HEADs: nginx limits the page's location whatever the
    method, and the server answers a HEAD at once (405: Bokeh serves pages to GET),
    where 30 GETs would build 30 pages (a minute of this machine's two cores). One
    GET checks that a page GET meets the same refusal."""
    base = cluster["base"]
    _healthy(cluster, rotation=False)
    t = time.monotonic()
    class_ = [_ask(base, "/dashboard" + QUERY, "HEAD")[0] for _ in range(30)]
    took = time.monotonic() - t
    assert class_ == [405] * 30, class_  # every one reached a server (nginx's no is 429)
    assert took < 10
    with concurrent.futures.ThreadPoolExecutor(32) as pool:
        flood = list(pool.map(lambda _: _ask(base, "/dashboard", "HEAD")[0], range(200)))
    refused, passed = flood.count(429), flood.count(405)
    assert refused + passed == 200, sorted(set(flood))
    # a burst of 60 (30 of it used above), then 1 a second
    assert refused >= 120 and passed <= 45, (refused, passed)
    status, _, dt = _ask(base, "/dashboard" + QUERY)   # a page GET: refused, at once
    assert status == 429 and dt < 1.0, (status, dt)
    # statics are not limited (a page loads ~30 of them), nor is /liveness
    statics = ["/static/extensions/panel/css/loading.css", "/favicon.ico"]
    assert {_ask(base, statics[i % 2])[0] for i in range(60)} == {200}
    assert {_ask(base, "/liveness")[0] for _ in range(20)} == {200}
    # the bucket refills at 1 a second: a page passes again
    end = time.monotonic() + 10
    while _ask(base, "/dashboard", "HEAD")[0] == 429:
        assert time.monotonic() < end, "the page limit did not refill"
        time.sleep(0.5)
