"""A hostile visitor's messages against a real server on loopback (no mocks): what
anyone who can open the page can send down its websocket. Each attack must leave the
server's memory, its log and the other visitors' steps as they were (app/mends/).

The clients speak the Bokeh protocol as benchmarks/bench_load.py's do (a page's
session, its token, the document pulled); the attack frames are written by hand.
"""

from __future__ import annotations

import asyncio
import pathlib
import sys
import time

import psutil
import pytest

from browser import rss_mb
from conftest import ROOT, own_server

sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_hostile as bh  # noqa: E402  (the attacks, as the benchmark sends them)
import bench_load as bl  # noqa: E402

pytestmark = pytest.mark.ui


@pytest.fixture(scope="module")
def target(tmp_path_factory):
    """A server of this module's own, its process, its log and its psutil handle."""
    with own_server(tmp_path_factory, "hostile") as srv:
        yield {**srv, "ps": psutil.Process(srv["proc"].pid)}


async def opened(url: str, index: int) -> bl.Client:
    from tornado.httpclient import AsyncHTTPClient
    c = bl.Client(url, index=index, timeout=30)
    await c.open(AsyncHTTPClient())
    return c


async def closed_by_server(c: bl.Client, timeout: float = 15.0) -> tuple[bool, list]:
    """Read what the server sends until it closes the connection (True) or ``timeout``
    passes (False); the messages read."""
    got, end = [], time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            got.append(await c._message(end))
        except ConnectionError:
            return True, got
        except RuntimeError as e:  # an ERROR reply
            got.append(str(e))
        except (TimeoutError, asyncio.TimeoutError):
            break
    return False, got


async def honest_step(c: bl.Client) -> float:
    """One slider step of an honest visitor; seconds until its new data came."""
    t0 = time.monotonic()
    await c.step(1.3 if c.value != 1.3 else 1.4, t0)
    return time.monotonic() - t0


def log_size(t) -> int:
    return pathlib.Path(t["log"]).stat().st_size


def log_since(t, offset: int) -> str:
    with open(t["log"], errors="replace") as f:
        f.seek(offset)
        return f.read()


def run(coro):
    """``coro`` to its end on a loop of its own, in a thread: a browser test before
    it on this worker leaves Playwright's event loop running in the main thread."""
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(1) as ex:
        return ex.submit(asyncio.run, coro).result()


def test_a_compressed_bomb_closes_its_connection_and_nothing_else(target):
    """A slider value given as a ``bytes`` value of gzip'd zeros: 16 MB -> 64 KB sent.
    Before: decoded without a limit (64 MB from 87 KB, RSS +3 GB for 348 KB) and
    logged as its repr (604 MB of log)."""
    async def attack():
        honest, bad = await opened(target["url"], 1), await opened(target["url"], 2)
        rss0, log0 = rss_mb(target["proc"].pid), log_size(target)
        peak = [rss0]
        await bad._send(bh.bomb_frames(bad, decoded_mb=64))
        closed, _ = await closed_by_server(bad)
        peak.append(rss_mb(target["proc"].pid))
        step = await honest_step(honest)
        honest.close()
        return closed, rss0, max(peak), log_size(target) - log0, step, log_since(target, log0)

    closed, rss0, peak, logged, step, text = run(attack())
    assert closed, "the server kept the connection that sent the bomb"
    assert peak - rss0 < 100, (rss0, peak)
    assert logged < 1000 and "Traceback" not in text, text[:2000]
    assert step < 10


def test_a_flood_of_invalid_patches_is_a_few_short_lines_and_a_closed_connection(target):
    """500 patches with a string for the θ̇0 slider's value, as fast as they go. Before:
    500 tracebacks (1.5 MB of log) and the connection kept."""
    async def attack():
        bad = await opened(target["url"], 3)
        log0 = log_size(target)
        await bh.send_all(bad, (bh.invalid_patch(bad, i) for i in range(500)))
        closed, replies = await closed_by_server(bad)
        return closed, replies, log_size(target) - log0, log_since(target, log0)

    closed, replies, logged, text = run(attack())
    assert closed
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert logged < 3000 and len(lines) <= 10, text[:3000]
    assert all(len(ln) <= 400 for ln in lines), lines
    assert "Traceback" not in text and "not a number" not in text
    # the visitor is told it was refused, and nothing of the server's insides
    errors = [r for r in replies if isinstance(r, str)]
    assert errors and all("refused" in e and "'traceback': None" in e and "File " not in e
                          for e in errors), errors[:3]


def test_pulling_the_document_over_and_over_costs_the_server_one_pull(target):
    """50 PULL-DOC-REQ in a row on one connection. Before: each serialised the whole
    document (12.5 s of CPU for 50)."""
    async def attack():
        bad = await opened(target["url"], 4)  # it pulled once, as a page does
        cpu0 = sum(target["ps"].cpu_times()[:2])
        for _ in range(50):
            await bad._send(bl.frames("PULL-DOC-REQ", {}, bad._id()))
        closed, replies = await closed_by_server(bad, timeout=10)
        cpu = sum(target["ps"].cpu_times()[:2]) - cpu0
        return closed, replies, cpu

    closed, replies, cpu = run(attack())
    served = [r for r in replies if not isinstance(r, str) and r.msgtype == "PULL-DOC-REPLY"]
    assert len(served) <= 2, len(served)
    assert closed
    assert cpu < 2.5, cpu


def test_a_message_promising_a_million_buffers_is_refused_at_its_first(target):
    """A header promising 1e6 binary buffers, then 3 MB frames. Before: 100 frames
    held 300 MB until the connection closed."""
    async def attack():
        bad = await opened(target["url"], 5)
        rss0 = rss_mb(target["proc"].pid)
        sent = await bh.buffers_attack(bad, frames=100, mb=3)
        closed, _ = await closed_by_server(bad)
        return closed, sent, rss_mb(target["proc"].pid) - rss0

    closed, sent, grew = run(attack())
    assert closed
    assert grew < 60, (sent, grew)


def test_pages_asked_for_and_abandoned_are_not_built_and_keep_no_one_waiting(target):
    """60 page requests whose client goes at once, then a real visitor. Before: the
    server built every abandoned page (94.6 s of CPU for 100) and the visitor behind
    60 of them waited 48 s for a page that takes 0.2 s."""
    import urllib.request

    cpu0 = sum(target["ps"].cpu_times()[:2])
    bh.abandoned_gets(target["url"], 60)
    t0 = time.monotonic()
    page = urllib.request.urlopen(target["url"], timeout=120).read().decode()
    waited = time.monotonic() - t0
    assert '"token"' in page
    cpu = sum(target["ps"].cpu_times()[:2]) - cpu0
    assert waited < 10, waited
    assert cpu < 20, cpu
