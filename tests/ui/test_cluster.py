"""Two dashboard servers behind nginx (scripts/cluster.sh): two browser sessions
through the proxy land on different servers, each page renders and answers a
slider step (its websocket reached the process that built its page), and stop
leaves nothing running."""

from __future__ import annotations

import os
import pathlib
import subprocess

import pytest

from conftest import block_external, free_port, open_app, source, step_impact

pytestmark = pytest.mark.ui
ROOT = pathlib.Path(__file__).resolve().parents[2]
K = 2


def _ports_free(base: int, n: int) -> bool:
    import socket
    for p in range(base, base + n):
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", p))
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


@pytest.fixture
def cluster(tmp_path):
    base = free_port()
    for _ in range(20):
        if _ports_free(base, K + 1):
            break
        base = free_port()
    env = {**os.environ, "FLANGEDYN_CLUSTER_DIR": str(tmp_path / "run")}
    script = ["bash", str(ROOT / "scripts" / "cluster.sh")]
    r = subprocess.run([*script, "start", str(K), str(base)], env=env, cwd=ROOT,
                       capture_output=True, text=True, timeout=150)
    run = tmp_path / "run"
    if r.returncode != 0:
        subprocess.run([*script, "stop"], env=env, cwd=ROOT, capture_output=True, timeout=60)
        pytest.fail(f"scripts/cluster.sh start {K} {base} failed (exit {r.returncode}):\n"
                    f"{r.stderr.strip()}\n{r.stdout.strip()}", pytrace=False)
    pids = [int((run / f"server-{i}.pid").read_text()) for i in range(1, K + 1)]
    pids.append(int((run / "nginx.pid").read_text()))
    try:
        yield {"url": f"http://127.0.0.1:{base}/dashboard", "run": run, "pids": pids}
    finally:
        subprocess.run([*script, "stop"], env=env, cwd=ROOT, capture_output=True, timeout=60)
    assert not [p for p in pids if _alive(p)], "cluster.sh stop left processes running"


def _step(page):
    before = source(page, "fd-src-time")["data"]
    step_impact(page, timeout=20000)
    after = source(page, "fd-src-time")["data"]
    amp = lambda d: max(abs(x) for x in d["Ltheta"])  # noqa: E731
    # linear springs: the rotation amplitude is proportional to θ̇0 (1.0 -> 1.1)
    assert amp(after) / amp(before) == pytest.approx(1.1, rel=1e-6)


def test_two_sessions_through_the_proxy_each_on_its_own_server(browser, cluster):
    pages, errors, left = [], [], []
    for _ in range(2):  # two users: separate contexts, separate cookies
        ctx = browser.new_context()
        left.append(block_external(ctx))  # offline, as every browser test
        page = ctx.new_page()
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        open_app(page, cluster["url"], "?preset=custom&model=linear")
        pages.append(page)
    routes = [{c["name"]: c["value"] for c in p.context.cookies()}.get("fdb") for p in pages]
    # a new browser goes to the next server in turn, then stays there (cookie fdb)
    assert sorted(routes) == ["b1", "b2"], routes
    for page in pages:
        _step(page)
        assert page.locator(".fd-summary .fd-status").inner_text() == "ok"
    # each server's log shows the websocket of one session (not the other's)
    for i in range(1, K + 1):
        log = (cluster["run"] / "logs" / f"server-{i}.log").read_text()
        assert log.count("WebSocket connection opened") == 1, f"server {i}:\n{log[-2000:]}"
    for page in pages:
        page.context.close()
    assert errors == [] and left == [[], []], (errors, left)
