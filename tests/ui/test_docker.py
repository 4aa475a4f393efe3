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

from playwright.sync_api import expect

from conftest import ROOT, free_port, open_app, open_tab, our_tracebacks, source
from installed import IMPORT_ALL, imported_modules
from test_dynamics_tab import DYN, _run_study, column, wait_figures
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
    assert cmd == "[flangedyn serve]"
    assert "liveness" in health
    # the runtime itself is most of it (llvmlite, scipy, panel and its pandas, numpy,
    # the base's python3; matplotlib with fontTools and pillow, ~105 MB, for the PNG/SVG
    # downloads: 1.16 GB in all, measured): the limit catches a build cache left inside
    # (pip's alone is hundreds of MB); test tools are looked for below
    assert int(size) < 1_200_000_000, size
    # no test dependencies inside
    r = podman("run", "--rm", TAG, "python", "-c",
               "import importlib.util as u; print([m for m in ('pytest', 'playwright', "
               "'hypothesis') if u.find_spec(m)])", timeout=120)
    assert r.stdout.strip() == "[]", r.stderr


def test_the_image_holds_every_module_the_app_imports_and_nothing_conflicts(podman):
    """The image installs ``.[app]`` only: every module the library and the dashboard
    import on any tab (inside functions too: tests/installed.py) imports there, and
    pip finds no conflict. A dependency missing from the ``app`` extra fails here."""
    mods = imported_modules()
    r = podman("run", "--rm", "-i", TAG, "python", "-P", "-c", IMPORT_ALL,
               input="\n".join(mods), timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.strip() == "", r.stdout
    check = podman("run", "--rm", TAG, "pip", "check", timeout=120)
    assert check.returncode == 0 and "No broken requirements" in check.stdout, (
        check.stdout + check.stderr)
    # the versions are the locked ones
    pins = dict(line.split("==") for line in (ROOT / "constraints.txt").read_text().splitlines()
                if "==" in line and not line.startswith("#"))
    got = podman("run", "--rm", TAG, "python", "-c",
                 "from importlib.metadata import version as v; "
                 "print(*(f'{n}=={v(n)}' for n in ('panel', 'bokeh', 'param', 'holoviews')))",
                 timeout=120).stdout.split()
    assert got == [f"{n}=={pins[n]}" for n in ("panel", "bokeh", "param", "holoviews")]


def problems_in(logs: str) -> list[str]:
    """The lines of a server log that report an error or a traceback."""
    return [ln for ln in logs.splitlines()
            if "Traceback" in ln or " ERROR " in ln or ln.startswith("ERROR")
            or "Error:" in ln]


def every_tab_shows_what_it_should(page, url: str) -> None:
    """Each tab of the page at ``url``, with what it must show (its computations are
    the image's: the numbers are the other browser tests' to check)."""
    # Response: the run drawn (open_app waits for its figures below the fold too)
    open_app(page, url)
    assert len(source(page, "fd-src-time")["data"]["t"]) == 2001
    # Compare: every law overlaid
    open_tab(page, "Compare")
    page.wait_for_function(
        "() => { const d = window.Bokeh.documents[0].get_model_by_name('fd-src-compare');"
        " return d && d.data.t && d.data.t.length > 0; }", timeout=60000)
    assert sum(k.startswith("u") for k in source(page, "fd-src-compare")["data"]) == 6
    # Flange: the static model's curve and its fits
    open_tab(page, "Flange")
    expect(page.locator(".fd-flange-info")).to_contain_text("static model", timeout=60000)
    page.wait_for_function(
        "() => { const d = window.Bokeh.documents[0].get_model_by_name('fd-src-flange-fits');"
        " return d && d.data.x && d.data.x.length > 0; }", timeout=30000)
    assert len(source(page, "fd-src-flange")["data"]["x"]) > 10
    # Studies: a study's three figures drawn with data (HoloViews, datashader)
    _run_study(page, {"url": url}, returns=50, count1=4)
    expect(page.locator(".fd-study-info")).not_to_contain_text("failed")
    # Dynamics: its four views drawn, each with data, none failed
    open_tab(page, "Dynamics")
    wait_figures(page, DYN)
    expect(page.locator(".fd-dyn-backbone-note")).to_contain_text("impacts", timeout=90000)
    expect(page.locator(".fd-dyn-progress").first).to_be_hidden(timeout=90000)
    for fig, col in (("fd-dyn-section", "delta1"), ("fd-dyn-lyapunov", "lambda"),
                     ("fd-dyn-backbone", "energy_J"), ("fd-dyn-spectrum", "amplitude")):
        values = column(page, fig, col)
        assert values is not None and values.size > 0, fig
    notes = " ".join(page.locator(".fd-dynamics").all_inner_texts())
    assert "failed" not in notes and "error" not in notes.lower(), notes[:2000]
    # Article: the claims table, each with a verdict
    open_tab(page, "Article")
    rows = page.locator(".fd-claim")
    expect(rows.nth(9)).to_be_attached(timeout=180000)
    expect(page.locator(".fd-article-progress").first).to_be_hidden(timeout=180000)
    verdicts = rows.evaluate_all("(els) => els.map((e) => e.dataset.verdict)")
    assert set(verdicts) <= {"holds", "holds-partly", "does-not-hold", "cannot-tell"}, verdicts
    # Notes: docs/model.md, rendered (the package carries it)
    open_tab(page, "Notes")
    heading = (ROOT / "docs" / "model.md").read_text(encoding="utf-8").splitlines()[0].lstrip("# ")
    expect(page.locator(".fd-model-notes")).to_contain_text(heading, timeout=30000)
    expect(page.locator(".fd-model-notes")).to_contain_text("Zones")


def test_container_serves_every_tab_allows_only_its_origin_and_stops_on_sigterm(
        podman, page, console_errors):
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
        # every tab renders from what the image holds, and shows what it should
        names = [t.strip() for t in page.locator(".fd-tabs .bk-tab").all_inner_texts()]
        assert names == ["Response", "Studies", "Compare", "Flange", "Dynamics", "Article",
                         "Notes"]
        every_tab_shows_what_it_should(page, url)
        stylesheets_loaded(page, f"http://{origin}")
        assert console_errors == []
        logs = podman("logs", cid, timeout=30)
        assert problems_in(logs.stdout + logs.stderr) == [], (logs.stdout + logs.stderr)[-4000:]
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
