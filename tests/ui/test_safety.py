"""One visitor cannot freeze, flood or crash the server for the others (issue 12).

A server of this module's own (app/serve.py, as the image runs it) is started fresh:
its first page is timed, then it is attacked with the URLs that used to block its
event loop for a minute and more, while another client measures /liveness. The
other tests use the shared server: refused values said in the page and marked
stale, uploads bounded and their problems one message, studies queued.
"""

from __future__ import annotations

import os
import re
import shutil
import statistics
import threading
import time
import urllib.request

import pytest
from playwright.sync_api import expect, sync_playwright

from browser import rss_mb
from conftest import (CHROMIUM_ARGS, block_external, let_the_server_take_the_values,
                      open_app, open_tab, our_tracebacks, own_server, source, step_impact)

pytestmark = pytest.mark.ui

#: the issue's URL (a minute of bilinear switches, 200 001 points) and a cubic one
#: inside every plausible range that only the work budget refuses
ATTACKS = ["?preset=custom&model=bilinear&a=1e15&b=1e15&t_end=120&n_points=200001",
           "?preset=custom&model=cubic&a=1e15&b=1e12&c=1e12&t_end=120&n_points=100000"]
#: the attack used to hold the event loop for 70 s: no /liveness answer may take
#: seconds (a correctness bound, not the speed figure: benchmarks/bench_liveness.py
#: measures the p95 against an idle server's)
LIVENESS_MAX_S = 5.0


#: what an attack page says (the alert's text is in its shadow root: expect() reads it)
REFUSED = re.compile("must be from 2 to|over this limit of")


def hammer_pages(browser, url: str, stop, counts: dict, errors: list) -> None:
    """Load the attack URLs one after the other in a fresh offline context of
    ``browser`` until ``stop`` is set; each page must say it refused the URL."""
    ctx = browser.new_context()
    block_external(ctx)
    i = 0
    while not stop.is_set():
        page = ctx.new_page()
        try:
            page.goto(url + ATTACKS[i % 2], timeout=30000)
            expect(page.locator(".fd-message")).to_contain_text(REFUSED, timeout=30000)
            counts["refused"] += 1
            counts["loads"] += 1
        except Exception as e:  # recorded: a page that never came is a failure
            errors.append(f"{type(e).__name__}: {str(e)[:160]}")
        finally:
            page.close()
        i += 1
    ctx.close()


def hammer_gets(url: str, stop, counts: dict, errors: list) -> None:
    """GET the attack URLs (a session built each time) until ``stop`` is set."""
    i = 0
    while not stop.is_set():
        try:
            urllib.request.urlopen(url + ATTACKS[i % 2], timeout=60).read()
            counts["loads"] += 1
        except OSError as e:
            errors.append(f"GET: {e}")
        i += 1


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """A server started for this module: nothing has visited it yet."""
    with own_server(tmp_path_factory, "fresh") as srv:
        yield srv


def test_the_first_page_of_a_fresh_server_needs_no_compilation(fresh, browser):
    """The server compiled its kernels and built a page before it accepted
    connections (app/warm.py): its log says so before the first visitor, whose page
    (a browser with nothing cached, offline) draws. The time it takes is a figure of
    benchmarks/bench_liveness.py, not an assert here."""
    log = fresh["log"].read_text()
    assert "warm start:" in log, log[-2000:]
    ctx = browser.new_context()
    left = block_external(ctx)
    page = ctx.new_page()
    open_app(page, fresh["url"])
    assert len(source(page, "fd-src-time")["data"]["t"]) == 2001
    ctx.close()
    assert left == []


def _liveness_s(base: str) -> float:
    t = time.perf_counter()
    with urllib.request.urlopen(base + "/liveness", timeout=120) as r:
        r.read()
    return time.perf_counter() - t


def test_liveness_answers_while_the_attack_urls_are_hammered(fresh):
    """Two clients request the attack URLs over and over (a browser loading the
    pages, and plain GETs that make a session each); every page is refused with a
    message, /liveness (asked every 50 ms by a third) is never held for seconds, and
    the server's memory stays put. (The first URL used to hold the event loop for
    70 s and take the server from 270 MB to 3.7 GB.)"""
    base, pid = fresh["base"], fresh["proc"].pid
    stop = threading.Event()
    counts, errors = {"loads": 0, "refused": 0}, []

    def browser_hammer():
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=shutil.which("chromium"), args=CHROMIUM_ARGS)
            hammer_pages(b, fresh["url"], stop, counts, errors)
            b.close()

    _liveness_s(base)
    before = rss_mb(pid)
    threads = [threading.Thread(target=browser_hammer, daemon=True),
               threading.Thread(target=hammer_gets, args=(fresh["url"], stop, counts, errors),
                                daemon=True)]
    for t in threads:
        t.start()
    try:
        time.sleep(2)  # the attack under way
        lat, peak = [], before
        end = time.monotonic() + 10
        while time.monotonic() < end or counts["refused"] < 2:
            lat.append(_liveness_s(base))
            peak = max(peak, rss_mb(pid))
            time.sleep(0.05)
            assert time.monotonic() < end + 60, "no attack page was refused in a minute"
    finally:
        stop.set()
        for t in threads:
            t.join(60)
    after = rss_mb(pid)
    lat.sort()
    print(f"/liveness under attack: n={len(lat)} median {1e3 * statistics.median(lat):.1f} ms, "
          f"max {1e3 * lat[-1]:.1f} ms; {counts['loads']} attack requests ({counts['refused']} pages "
          f"refused in the page); server RSS {before:.0f} MB before, {peak:.0f} MB peak, "
          f"{after:.0f} MB after")
    assert errors == [], errors[:5]
    assert counts["refused"] >= 2
    assert our_tracebacks(fresh["log"].read_text()) == []
    assert lat[-1] <= LIVENESS_MAX_S, lat[-10:]
    assert peak - before < 400, (before, peak)


def test_a_refused_url_is_said_in_the_page_and_marked_stale(page, server, console_errors):
    open_app(page, server["url"], ATTACKS[0])
    msg = page.locator(".fd-message")
    expect(msg).to_contain_text("n_points must be from 2 to 100000")
    # what is drawn is not what the URL asked for, and the page says so
    expect(page.locator(".fd-freshness")).to_contain_text("stale: showing the previous result")
    expect(page.locator(".fd-summary .fd-status")).to_have_text("stale: not run")
    opacity = page.locator(".fd-planes").first.evaluate("el => getComputedStyle(el).opacity")
    assert float(opacity) < 1, opacity
    # the cubic URL: every value plausible, its work over the page's budget
    open_app(page, server["url"], ATTACKS[1])
    expect(msg).to_contain_text("over this limit of 1 s: lower t_end to about")
    # the page stays usable: a good value is run, and the marks go
    box = page.locator(".fd-t_end input")
    box.fill("0.5")
    box.press("Enter")
    box = page.locator(".fd-n_points input")
    box.fill("2001")
    box.press("Enter")
    expect(page.locator(".fd-summary .fd-status")).to_have_text("ok", timeout=15000)
    expect(msg).to_be_hidden()
    assert page.locator(".fd-planes").first.evaluate(
        "el => getComputedStyle(el).opacity") == "1"
    assert console_errors == []
    assert our_tracebacks(server["log"].read_text()) == []


def test_a_bad_value_marks_the_figures_stale_and_no_derived_value(page, server):
    """A negative, a vanishing and a huge J in turn (one page: each is put back
    before the next)."""
    open_app(page, server["url"], "?preset=fig22")
    expect(page.locator(".fd-coupling")).to_contain_text("mL²/J = 0.4")
    box = page.locator(".fd-J-entry input")
    for value in ("-2500", "1e-300", "1e300"):
        box.fill(value)
        box.press("Enter")
        expect(page.locator(".fd-message")).to_contain_text("J must")
        expect(page.locator(".fd-message")).not_to_contain_text("internal error")
        expect(page.locator(".fd-summary .fd-status")).to_have_text("stale: not run")
        expect(page.locator(".fd-freshness")).to_contain_text("stale")
        # no mL²/J = −0.4 (or 4e+302) from a value that was refused
        expect(page.locator(".fd-coupling")).to_contain_text("undefined")
        box.fill("2500")
        box.press("Enter")
        expect(page.locator(".fd-summary .fd-status")).to_have_text("ok")
        expect(page.locator(".fd-coupling")).to_contain_text("mL²/J = 0.4")
        expect(page.locator(".fd-message")).to_be_hidden()


BINARY = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + b"FDSECRET" * 64 + os.urandom(4000)


def test_an_upload_that_is_no_csv_is_one_message_and_nothing_in_the_log(
        page, server, tmp_path):
    """The measured-record upload (Response) and the load-curve upload (Flange), in
    one page."""
    open_app(page, server["url"])
    bad = tmp_path / "photo.csv"
    bad.write_bytes(BINARY)
    # a huge file never leaves the browser: refused there, the session goes on
    huge = tmp_path / "huge.csv"
    with open(huge, "wb") as f:
        f.write(b"t,u\n" + b"0.001,0.002\n" * (26_000_000 // 12))
    for where, css, info in (("Response", ".fd-measured-upload", ".fd-measured-info"),
                             ("Flange", ".fd-flange-upload", ".fd-flange-info")):
        if where != "Response":
            open_tab(page, where)
        page.locator(f"{css} input[type=file]").set_input_files(str(bad))
        expect(page.locator(info)).to_contain_text("upload: the file is not a CSV text file",
                                                   timeout=20000)
        page.locator(f"{css} input[type=file]").set_input_files(str(huge))
        expect(page.locator(css)).to_contain_text("too large", timeout=20000)
        if where != "Response":
            open_tab(page, "Response")
        step_impact(page, timeout=15000)
    log = server["log"].read_text(errors="replace")
    assert our_tracebacks(log) == [] and "_csv.Error" not in log
    assert "FDSECRET" not in log  # no upload's bytes in the log


JS_WORKERS = """(() => { for (const m of window.Bokeh.documents[0].all_models)
  if (m.css_classes && Array.from(m.css_classes).includes('fd-study-workers')) return m.value;
  return null; })()"""


def test_studies_share_the_servers_workers_in_turn(browser, server):
    """Two visitors each start a study asking for every worker: the second waits,
    told its place in line, and runs when the first is done (or cancelled); nobody
    can ask for more workers than the server has."""
    cores = os.cpu_count() or 1
    pages = []
    for _ in range(2):
        ctx = browser.new_context()
        block_external(ctx)
        p = ctx.new_page()
        open_app(p, server["url"], "?preset=fig22")
        open_tab(p, "Studies")
        workers = p.locator(".fd-study-workers input")
        workers.fill("64")
        workers.press("Enter")
        # taken as the server's cores (the browser's entry keeps the typed text)
        p.wait_for_function("(n) => " + JS_WORKERS + " === n", arg=cores)
        workers.fill(str(cores))
        workers.press("Enter")
        for k, v in (("count1", 200), ("count2", 200)):
            box = p.locator(f".fd-study-{k} input")
            box.fill(str(v))
            box.press("Enter")
        p.locator(".fd-study-p2 select").select_option("theta_dot0")
        returns = p.locator(".fd-study-returns input")
        returns.fill("0")
        returns.press("Enter")
        let_the_server_take_the_values(p)
        pages.append(p)
    first, second = pages
    first.locator(".fd-study-run button").click()
    expect(first.locator(".fd-study-info")).to_contain_text("running", timeout=20000)
    second.locator(".fd-study-run button").click()
    expect(second.locator(".fd-study-info")).to_contain_text("1. in line", timeout=20000)
    first.locator(".fd-study-cancel button").click()
    # a cancel takes effect once the study's pool has started: on a loaded machine the
    # server's first fork server and its workers' warm-up took over 30 s (CI18)
    expect(first.locator(".fd-study-info")).to_contain_text("cancelled", timeout=90000)
    expect(second.locator(".fd-study-info")).to_contain_text("running", timeout=30000)
    second.locator(".fd-study-cancel button").click()
    expect(second.locator(".fd-study-info")).to_contain_text("cancelled", timeout=30000)
    for p in pages:
        p.context.close()
