"""The Docker image, built and run with podman on a locally made base (no registry,
no Docker daemon here: docs/containers.md). Slow: about two minutes from nothing."""

from __future__ import annotations

import os
import re
import subprocess
import time
import urllib.request

import pytest

from conftest import ROOT, free_port, open_app, source, wait_http

pytestmark = [pytest.mark.docker, pytest.mark.ui]
TAG = "localhost/flangedyn:test"


@pytest.fixture(scope="module")
def podman(tmp_path_factory):
    pdir = os.environ.get("FLANGEDYN_PODMAN_DIR") or str(tmp_path_factory.mktemp("podman"))
    env = {**os.environ, "FLANGEDYN_PODMAN_DIR": pdir}
    script = str(ROOT / "scripts" / "container.sh")
    build = subprocess.run([script, "build", TAG], cwd=ROOT, env=env, capture_output=True,
                           text=True, timeout=900)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]

    def pm(*args, **kw):
        return subprocess.run([script, "podman", *args], cwd=ROOT, env=env,
                              capture_output=True, text=True, **kw)
    yield pm
    pm("rm", "-af", timeout=120)
    pm("rmi", "-af", timeout=120)
    pm("system", "reset", "-f", timeout=120)  # leave nothing behind


def test_image_is_small_non_root_and_healthchecked(podman):
    info = podman("image", "inspect", TAG, "--format",
                  "{{.Config.User}}|{{.Config.Cmd}}|{{.Size}}|{{.HealthCheck}}").stdout.strip()
    user, cmd, size, health = info.split("|", 3)
    assert user == "flangedyn"
    assert cmd == "[python app/serve.py]"
    assert "liveness" in health
    assert int(size) < 1_000_000_000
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
        url = f"http://{origin}/app"
        wait_http(url, timeout=60)
        html = urllib.request.urlopen(url, timeout=10).read().decode()
        assert re.search(r"<title>flangedyn", html)
        # a real browser session from the allowed origin works
        open_app(page, url)
        assert len(source(page, "fd-src-time")["data"]["t"]) == 2001
        # from another origin (localhost is not 127.0.0.1 to the server) the page
        # loads but its websocket is refused: no session, no figures
        page2 = page.context.new_page()
        page2.goto(f"http://localhost:{port}/app")
        page2.wait_for_timeout(4000)
        assert page2.evaluate("() => !window.Bokeh || window.Bokeh.documents.length === 0 || "
                              "!window.Bokeh.documents[0].get_model_by_name('fd-src-time')")
        page2.close()
        logs = podman("logs", cid, timeout=30)
        assert "Refusing websocket connection from Origin 'http://localhost:" in (
            logs.stdout + logs.stderr)
        # SIGTERM: the server is PID 1 in exec form and stops within 5 s
        t0 = time.monotonic()
        podman("kill", "--signal", "TERM", cid, timeout=30)
        waited = podman("wait", cid, timeout=30)
        elapsed = time.monotonic() - t0
        assert elapsed < 5.0, elapsed
        logs = podman("logs", cid, timeout=30).stdout + podman("logs", cid, timeout=30).stderr
        assert "Traceback" not in logs
        assert waited.returncode == 0
    finally:
        podman("rm", "-f", cid, timeout=60)
