"""The Docker image, built and run with podman on a locally made base (no registry,
no Docker daemon here: docs/containers.md). About two minutes from nothing; the base
image and podman's layer cache are kept between runs (FLANGEDYN_PODMAN_DIR, default
/var/tmp/flangedyn-podman), so a run with an unchanged pyproject.toml and library
rebuilds only the last layers. The image is tested like the page: offline, every
tab; the first page of a freshly started container is timed (printed; its figure is
benchmarks/bench_liveness.py's)."""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import time
import urllib.request

import pytest

from conftest import ROOT, free_port, open_app, open_tab, our_tracebacks, source
from test_offline import stylesheets_loaded

pytestmark = [pytest.mark.docker, pytest.mark.ui]
TAG = "localhost/flangedyn:test"
#: kept between runs: the debootstrapped base and the build's layers
CACHE = os.environ.get("FLANGEDYN_PODMAN_DIR", "/var/tmp/flangedyn-podman")


def ws_handshake(hostport: str, origin: str) -> int:
    """HTTP status of a websocket upgrade of /dashboard/ws with the given Origin."""
    import http.client
    conn = http.client.HTTPConnection(hostport, timeout=10)
    conn.request("GET", "/dashboard/ws", headers={
        "Connection": "Upgrade", "Upgrade": "websocket", "Origin": origin,
        "Sec-WebSocket-Version": "13", "Sec-WebSocket-Key": "x3JJHMbDL1EzLkh9GBhXDw=="})
    status = conn.getresponse().status
    conn.close()
    return status


@pytest.fixture(scope="module")
def podman():
    env = {**os.environ, "FLANGEDYN_PODMAN_DIR": CACHE}
    script = str(ROOT / "scripts" / "container.sh")
    started = os.environ.get("FLANGEDYN_IMAGE_BUILD")
    if started:  # scripts/test.sh started the build beside the install: wait for it
        rc, log = pathlib.Path(started, "rc"), pathlib.Path(started, "log")
        end = time.monotonic() + 900
        while not rc.exists():
            assert time.monotonic() < end, "the image build started by scripts/test.sh never ended"
            time.sleep(1)
        assert rc.read_text().strip() == "0", log.read_text()[-6000:]
    else:
        build = subprocess.run([script, "build", TAG], cwd=ROOT, env=env,
                               capture_output=True, text=True, timeout=900)
        assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]

    def pm(*args, **kw):
        return subprocess.run([script, "podman", *args], cwd=ROOT, env=env,
                              capture_output=True, text=True, **kw)
    yield pm
    pm("rm", "-af", timeout=120)  # no container left running; the caches stay


def test_image_is_small_non_root_and_healthchecked(podman):
    info = podman("image", "inspect", TAG, "--format",
                  "{{.Config.User}}|{{.Config.Cmd}}|{{.Size}}|{{.HealthCheck}}").stdout.strip()
    user, cmd, size, health = info.split("|", 3)
    assert user == "flangedyn"
    assert cmd == "[python app/serve.py]"
    assert "liveness" in health
    # the runtime itself is most of it (llvmlite, scipy, panel and its pandas, numpy,
    # the base's python3): the limit catches test tools or build caches left inside
    assert int(size) < 1_100_000_000, size
    # no test dependencies inside
    r = podman("run", "--rm", TAG, "python", "-c",
               "import importlib.util as u; print([m for m in ('pytest', 'playwright', "
               "'hypothesis') if u.find_spec(m)])", timeout=120)
    assert r.stdout.strip() == "[]", r.stderr


def test_container_serves_allows_only_its_origin_and_stops_on_sigterm(podman, page):
    port = free_port()
    origin = f"127.0.0.1:{port}"
    run = podman("run", "-d", "--network", "host", "-e", f"FLANGEDYN_PORT={port}",
                 "-e", f"FLANGEDYN_ALLOWED_ORIGIN={origin}", TAG, timeout=120)
    assert run.returncode == 0, run.stderr
    cid = run.stdout.strip()
    try:
        url = f"http://{origin}/dashboard"
        end = time.monotonic() + 90
        while True:  # accepting connections (after its warm-up): /liveness answers
            try:
                urllib.request.urlopen(f"http://{origin}/liveness", timeout=5)
                break
            except OSError:
                assert time.monotonic() < end, "the container's server never answered"
                time.sleep(0.1)
        # the first page of the fresh container, in a browser with nothing cached,
        # offline (conftest's `offline`: a request leaving the server fails the test)
        t0 = time.monotonic()
        open_app(page, url)
        first = time.monotonic() - t0
        print(f"first page of a fresh container: {first:.2f} s")
        assert len(source(page, "fd-src-time")["data"]["t"]) == 2001
        # every tab renders from what the image holds
        for name in [t.strip() for t in page.locator(".fd-tabs .bk-tab").all_inner_texts()]:
            open_tab(page, name)
            page.wait_for_timeout(500)
        stylesheets_loaded(page, f"http://{origin}")
        html = urllib.request.urlopen(url, timeout=10).read().decode()
        assert re.search(r"<title>flangedyn", html)
        # the server (PID 1) runs on jemalloc, as app/serve.py sets it up
        maps = podman("exec", cid, "cat", "/proc/1/maps", timeout=30)
        assert "libjemalloc" in maps.stdout, maps.stderr
        # A websocket handshake from another origin is refused, from the allowed
        # one accepted: what a browser page on another site would send. (Chromium
        # itself will not let such a page reach loopback at all, so the check is
        # made with the handshake a browser sends.)
        assert ws_handshake(origin, f"http://127.0.0.2:{port}") == 403
        assert ws_handshake(origin, f"http://localhost:{port + 1}") == 403
        # (the allowed origin was shown above by a real browser session; a raw
        # handshake without Bokeh's subprotocol would only provoke an error log)
        logs = podman("logs", cid, timeout=30)
        assert f"Refusing websocket connection from Origin 'http://127.0.0.2:{port}'" in (
            logs.stdout + logs.stderr)
        # SIGTERM: the server is PID 1 in exec form and stops within 5 s
        t0 = time.monotonic()
        podman("kill", "--signal", "TERM", cid, timeout=30)
        waited = podman("wait", cid, timeout=30)
        elapsed = time.monotonic() - t0
        assert elapsed < 5.0, elapsed
        logs = podman("logs", cid, timeout=30).stdout + podman("logs", cid, timeout=30).stderr
        assert our_tracebacks(logs) == [], logs[-3000:]
        assert waited.returncode == 0
    finally:
        podman("rm", "-f", cid, timeout=60)
