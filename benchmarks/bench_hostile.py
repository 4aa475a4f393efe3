"""A hostile visitor against a fresh server on loopback, attack by attack: what each
costs the server and the other visitors.

Run: ``python benchmarks/bench_hostile.py [--honest-pace 0.5]``

The server is ``flangedyn serve`` (as the image runs it). Beside each attack an honest
client (benchmarks/bench_load.py's) steps θ̇0 every ``--honest-pace`` s and another
thread asks /liveness every 50 ms. For each attack it prints what was sent, the
server's RSS before, at its peak (sampled every 20 ms) and after, the bytes its log
grew by, /liveness p95 and the honest client's step p95 during the attack, and
whether the attacking connection was closed. The attacks are the ones
tests/ui/test_hostile.py asserts on (app/mends/, app/serve.py's page builds).
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import gzip
import json
import os
import pathlib
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
import urllib.request

import psutil

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_load as bl  # noqa: E402


# ---- the attacks: each sends its frames on a connected client ---------------------

def bomb_frames(c: bl.Client, decoded_mb: int = 64) -> list[str]:
    """A slider value as a ``bytes`` value of gzip'd zeros (decoded_mb MB decoded)."""
    data = base64.b64encode(gzip.compress(b"\0" * (decoded_mb * 2**20), 9)).decode()
    return bl.frames("PATCH-DOC", {"events": [{
        "kind": "ModelChanged", "model": {"id": c.slider}, "attr": "value",
        "new": {"type": "bytes", "data": data}}]}, c._id())


def invalid_patch(c: bl.Client, i: int) -> list[str]:
    """A string for the θ̇0 slider's value."""
    return bl.frames("PATCH-DOC", {"events": [{
        "kind": "ModelChanged", "model": {"id": c.slider}, "attr": "value",
        "new": f"not a number {i}"}]}, c._id())


async def send_all(c: bl.Client, messages) -> int:
    """Send each message's frames until the server closes the socket; how many went."""
    n = 0
    try:
        for parts in messages:
            await c._send(parts)
            n += 1
    except Exception:  # closed under us
        pass
    return n


async def buffers_attack(c: bl.Client, frames: int = 100, mb: int = 3) -> int:
    header = {"msgid": c._id(), "msgtype": "PATCH-DOC", "num_buffers": 1_000_000}
    await c._send([json.dumps(header), "{}", json.dumps({"events": []})])
    payload = b"\1" * (mb * 2**20)
    sent = 0
    try:
        for i in range(frames):
            await c._ws.write_message(json.dumps({"id": f"b{i}"}))
            await c._ws.write_message(payload, binary=True)
            sent += 1
    except Exception:
        pass
    return sent


def abandoned_gets(url: str, n: int = 60) -> int:
    u = urllib.parse.urlsplit(url)
    for _ in range(n):
        s = socket.create_connection((u.hostname, u.port))
        s.sendall(f"GET {u.path} HTTP/1.1\r\nHost: {u.netloc}\r\n\r\n".encode())
        s.close()
    return n


async def closed_by_server(c: bl.Client, timeout: float = 15.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            await c._message(end)
        except ConnectionError:
            return True
        except RuntimeError:  # an ERROR reply
            continue
        except (TimeoutError, asyncio.TimeoutError):
            break
    return False


# ---- the measurement ----------------------------------------------------------------

class Watch:
    """RSS sampled every 20 ms and /liveness every 50 ms, in threads, while running."""

    def __init__(self, pid: int, base: str):
        self.ps, self.base = psutil.Process(pid), base
        self.rss, self.live, self._stop = [], [], threading.Event()

    def __enter__(self):
        self._threads = [threading.Thread(target=self._rss, daemon=True),
                         threading.Thread(target=self._liveness, daemon=True)]
        for t in self._threads:
            t.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        for t in self._threads:
            t.join()

    def _rss(self):
        while not self._stop.is_set():
            try:
                self.rss.append(self.ps.memory_info().rss / 2**20)
            except psutil.Error:
                return
            time.sleep(0.02)

    def _liveness(self):
        while not self._stop.is_set():
            t0 = time.monotonic()
            try:
                urllib.request.urlopen(self.base + "/liveness", timeout=10).read()
                self.live.append(time.monotonic() - t0)
            except OSError:
                self.live.append(float("inf"))
            time.sleep(0.05)


async def honest_steps(c: bl.Client, pace: float, stop: asyncio.Event, lat: list):
    values = [1.2, 1.5]
    k = 0
    while not stop.is_set():
        t0 = time.monotonic()
        try:
            await c.step(values[k % 2], t0)
            lat.append(time.monotonic() - t0)
        except Exception as e:
            lat.append(float("inf"))
            print(f"  honest step failed: {type(e).__name__}: {e}", file=sys.stderr)
        k += 1
        await asyncio.sleep(max(0.0, pace - (time.monotonic() - t0)))


def p95(xs):
    return bl.pct(xs, 0.95)


#: the attacks whose connection the server must close
CLOSES = ("bomb", "invalid flood", "pulls", "buffers")


async def run_attack(name, what, attack, url, pid, log, pace):
    from tornado.httpclient import AsyncHTTPClient
    http = AsyncHTTPClient()
    honest = bl.Client(url, index=900, timeout=30)
    await honest.open(http)
    bad = bl.Client(url, index=901, timeout=30)
    await bad.open(http)
    await asyncio.sleep(1.0)
    rss0 = psutil.Process(pid).memory_info().rss / 2**20
    log0 = os.path.getsize(log)
    lat, stop = [], asyncio.Event()
    base = url.rsplit("/", 1)[0]
    with Watch(pid, base) as w:
        steps = asyncio.ensure_future(honest_steps(honest, pace, stop, lat))
        t0 = time.monotonic()
        await attack(bad)
        closed = await closed_by_server(bad, timeout=5.0) if name in CLOSES else None
        took = time.monotonic() - t0
        await asyncio.sleep(max(0.0, 3.0 - took))  # at least 3 s of honest steps
        stop.set()
        await steps
    await asyncio.sleep(2.0)
    rss1 = psutil.Process(pid).memory_info().rss / 2**20
    honest.close()
    bad.close()
    return {"attack": name, "sent": what, "rss_before_mb": rss0, "rss_peak_mb": max(w.rss),
            "rss_after_mb": rss1, "log_bytes": os.path.getsize(log) - log0,
            "liveness_p95_ms": 1000 * p95(w.live), "step_p95_ms": 1000 * p95(lat),
            "steps": len(lat), "closed": closed}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--honest-pace", type=float, default=0.5)
    args = ap.parse_args(argv)
    port = bl.free_port()
    log = tempfile.NamedTemporaryFile("w+", prefix="fd-hostile.", suffix=".log", delete=False)
    env = {**os.environ, "FLANGEDYN_PORT": str(port), "FLANGEDYN_ADDRESS": "127.0.0.1",
           "FLANGEDYN_ALLOWED_ORIGIN": f"127.0.0.1:{port}"}
    proc = subprocess.Popen([sys.executable, "-m", "flangedyn", "serve"], env=env,
                            stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}/dashboard"
    try:
        bl.wait_http(f"http://127.0.0.1:{port}/liveness", 180)

        async def gets(c):
            await asyncio.get_running_loop().run_in_executor(None, abandoned_gets, url, 60)
            # a visitor behind them: its page's time
            t0 = time.monotonic()
            await asyncio.get_running_loop().run_in_executor(
                None, lambda: urllib.request.urlopen(url, timeout=120).read())
            print(f"  a visitor behind 60 abandoned requests got the page in "
                  f"{time.monotonic() - t0:.2f} s")

        async def pulls(c):
            await send_all(c, (bl.frames("PULL-DOC-REQ", {}, c._id()) for _ in range(50)))
        async def nothing(c):
            return None
        attacks = [
            ("none (baseline)", "nothing: the honest client alone", nothing),
            ("bomb", "1 PATCH-DOC, 64 MB of zeros gzip'd (~64 KB)",
             lambda c: send_all(c, [bomb_frames(c)])),
            ("invalid flood", "500 PATCH-DOC with a string for a number",
             lambda c: send_all(c, (invalid_patch(c, i) for i in range(500)))),
            ("pulls", "50 PULL-DOC-REQ at once", pulls),
            ("buffers", "a header promising 1e6 buffers, then 100 frames of 3 MB",
             buffers_attack),
            ("abandoned pages", "60 GET /dashboard closed at once", gets),
        ]
        rows = []
        for name, what, attack in attacks:
            r = asyncio.run(run_attack(name, what, attack, url, proc.pid, log.name,
                                       args.honest_pace))
            rows.append(r)
            print(f"{r['attack']:16s} RSS {r['rss_before_mb']:.0f}/{r['rss_peak_mb']:.0f}/"
                  f"{r['rss_after_mb']:.0f} MB  log +{r['log_bytes']} B  liveness p95 "
                  f"{r['liveness_p95_ms']:.1f} ms  honest step p95 {r['step_p95_ms']:.0f} ms "
                  f"({r['steps']} steps)  closed={r['closed']}  [{r['sent']}]", flush=True)
        print("\n| attack | sent | RSS before / peak / after [MB] | log added | "
              "/liveness p95 | honest step p95 | connection closed |")
        print("|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['attack']} | {r['sent']} | {r['rss_before_mb']:.0f} / "
                  f"{r['rss_peak_mb']:.0f} / {r['rss_after_mb']:.0f} | {r['log_bytes']} B | "
                  f"{r['liveness_p95_ms']:.1f} ms | {r['step_p95_ms']:.0f} ms | "
                  f"{ {True: 'yes', False: 'NO', None: 'n/a'}[r['closed']] } |")
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
        print(f"server log: {log.name}")


if __name__ == "__main__":
    main()
