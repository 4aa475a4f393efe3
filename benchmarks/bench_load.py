"""Server capacity with headless protocol-level clients (no browser).

Run: ``python benchmarks/bench_load.py --clients 30 --pace 2 --duration 60``

Each client is what a browser tab is to the server, minus the drawing: it GETs the
page (the server builds the session), opens the session's websocket with the
page's token, pulls the document, sends ``document_ready`` as BokehJS does once
the page has rendered, then moves θ̇0 (the θ̇0 slider's ``value`` and
``value_throttled``, as one keyboard step in the browser) every ``--pace`` s. A
step is timed from its scheduled instant to the arrival of the complete message
carrying the NEW RESPONSE DATA: the change of the response's ColumnDataSource
(``fd-src-time``, which feeds the time histories and both planes) with a higher
generation tag, all its binary buffers received. Other messages (the echo of the
value to the entry box, the URL) do not count.

Why ``document_ready``: Panel only sends the changes made under ``pn.io.hold``
(the dashboard redraws under it) once the session is *connected*, which it marks on
the page's ``document_ready`` event; before that, it drops them (the document is
serialised in full on connect). ``bokeh.client.pull_session`` never sends that
event, so a client built on it sees every change Panel makes outside a hold (the
entry box, the URL, the summary) but never the new data.

The clients speak the Bokeh protocol over tornado's websocket client, all in this
process: parsing a message's JSON is all they do (no Bokeh Document is built), so
they take little of the machine from the server. Their sockets set TCP_NODELAY, as
browsers' do: without it, the frames of a message after the first wait for a delayed
ACK (Nagle), ~45 ms a step that no browser user sees.

Without ``--url`` it starts one server itself (``app/serve.py``, the command line of
the Docker image: jemalloc where installed, ``--liveness``) on a free port; with
``--cluster K`` it starts ``scripts/cluster.sh start K PORT`` (K servers behind
nginx) and stops it at the end. With ``--url`` it uses a running server;
``--server-pid`` (repeatable) names its processes for the CPU and memory figures.

Each session's first step costs the server more than the later ones (~0.25 s
against ~0.08 s): it is made, and timed apart ("its first step"), as soon as the
session is open, so that the trial measures steady stepping, not 30 first steps
falling in the same second.

Prints p50/p95/p99/max latency, errors, the server's CPU per step and its use of a
core, what the proxy, the clients and the rest of the machine used, the servers'
resident memory (before the sessions, with them open, after), the time to open a
session, and how the sessions were spread over the servers (the proxy's routing
cookie). ``--find-capacity`` raises N (``--clients``, then +``--step``) until p95 >
``--goal-ms`` or an error, bisects down to ``--resolution`` clients and reports the
largest N that held; ``--json FILE`` writes every trial with each step's instants.
``--gc-trace`` logs the servers' garbage collections and counts the steps that
waited for one. On a shared machine, ``--wait-quiet C`` waits before each trial
until other processes use < C cores and ``--max-other C`` repeats a trial during
which they used more.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import pathlib
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
import urllib.parse
from dataclasses import dataclass, field

import psutil
from bokeh.protocol import Protocol
from bokeh.protocol.receiver import Receiver
from tornado.httpclient import AsyncHTTPClient, HTTPRequest
from tornado.websocket import websocket_connect

ROOT = pathlib.Path(__file__).resolve().parent.parent
SOURCE = "fd-src-time"          # the response's data source
SLIDER_CLASS = "fd-theta_dot0"  # css class of the θ̇0 slider (its entry box: -entry)
THETA_DOT0 = [round(0.5 + 0.1 * i, 2) for i in range(26)]  # 0.5 … 3.0 rad/s

_TOKEN = re.compile(r'"token"\s*:\s*"([^"]+)"')
_PROTOCOL = Protocol()


# ---- the Bokeh protocol, the few messages a page sends ---------------------------
def frames(msgtype: str, content: dict, msgid: str) -> list[str]:
    """A Bokeh protocol message without buffers as its three websocket frames."""
    header = {"msgid": msgid, "msgtype": msgtype, "num_buffers": 0}
    return [json.dumps(header), "{}", json.dumps(content, separators=(",", ":"))]


def document_ready(msgid: str) -> list[str]:
    """What BokehJS sends once the page has rendered (Panel then marks the session
    connected and starts sending what it changes under a hold)."""
    return frames("PATCH-DOC", {"events": [{
        "kind": "MessageSent", "msg_type": "bokeh_event",
        "msg_data": {"type": "event", "name": "document_ready", "values": {"type": "map"}}}]},
        msgid)


def set_value(model_id: str, value: float, msgid: str) -> list[str]:
    """A keyboard step on a slider: its value and value_throttled, in one patch."""
    return frames("PATCH-DOC", {"events": [
        {"kind": "ModelChanged", "model": {"id": model_id}, "attr": attr, "new": value}
        for attr in ("value", "value_throttled")]}, msgid)


def find_models(doc_json: dict) -> dict:
    """The ids of the θ̇0 slider and of the response source in a PULL-DOC reply's
    document, and the source's generation tag."""
    found = {}

    def walk(node):
        if isinstance(node, dict):
            attrs = node.get("attributes")
            if isinstance(attrs, dict) and "id" in node:
                css = attrs.get("css_classes") or []
                if attrs.get("name") == SOURCE:
                    found["source"] = node["id"]
                    tags = attrs.get("tags") or [None]
                    found["generation"] = tags[0]
                elif SLIDER_CLASS in css and "start" in attrs and "end" in attrs:
                    found["slider"] = node["id"]
                    found["value"] = attrs.get("value")
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)
    walk(doc_json)
    missing = {"slider", "source"} - found.keys()
    if missing:
        raise RuntimeError(f"the document has no {', '.join(sorted(missing))} "
                           f"({SLIDER_CLASS!r} slider, {SOURCE!r} source)")
    return found


def new_data(content: dict, source_id: str) -> tuple[bool, object]:
    """(the patch carries new data of the source, its generation tag if it carries one)."""
    data = False
    gen = None
    for ev in content.get("events", ()):
        model = ev.get("model")
        if not isinstance(model, dict) or model.get("id") != source_id:
            continue
        kind, attr = ev.get("kind"), ev.get("attr")
        if kind in ("ColumnDataChanged", "ColumnsStreamed", "ColumnsPatched") or (
                kind == "ModelChanged" and attr == "data"):
            data = True
        elif kind == "ModelChanged" and attr == "tags" and ev.get("new"):
            gen = ev["new"][0]
    return data, gen


def pct(xs, q):
    """The q-quantile of xs (nearest rank), None for no data."""
    if not xs:
        return None
    xs = sorted(xs)
    return xs[min(len(xs) - 1, max(0, int(round(q * (len(xs) - 1)))))]


def ws_url(page_url: str) -> str:
    u = urllib.parse.urlsplit(page_url)
    scheme = "wss" if u.scheme == "https" else "ws"
    return urllib.parse.urlunsplit((scheme, u.netloc, u.path.rstrip("/") + "/ws", "", ""))


# ---- one client ------------------------------------------------------------------
@dataclass
class Client:
    url: str
    index: int = 0
    timeout: float = 15.0
    latencies: list = field(default_factory=list)   # s, one per answered step
    trace: list = field(default_factory=list)       # (scheduled, sent, answered) instants
    errors: list = field(default_factory=list)
    late: int = 0            # steps sent > 50 ms after their scheduled instant
    open_s: float | None = None
    backend: str | None = None   # the proxy's routing cookie, if any
    generation: object = None

    def __post_init__(self):
        self._ws = None
        self._receiver = Receiver(_PROTOCOL)
        self._msg = 0
        self._cookies: dict[str, str] = {}
        self._read = None   # the task reading the websocket (`_start_reading`)
        self._inbox = None  # its complete messages
        self.value = None

    def _id(self) -> str:
        self._msg += 1
        return f"c{self.index}-{self._msg}"

    async def _send(self, parts):
        for p in parts:
            await self._ws.write_message(p)

    def _start_reading(self):
        """Read the websocket continuously, as a browser does, into an inbox of
        complete protocol messages. (tornado's client reads ahead by one message
        only: a client that read only while waiting for its step left the server's
        later messages unread between steps, and the server's writes to it waited,
        holding that session's lock, so its next step waited too.)"""
        self._inbox = asyncio.Queue()

        async def pump():
            while True:
                frag = await self._ws.read_message()
                if frag is None:
                    self._inbox.put_nowait(ConnectionError(
                        f"websocket closed by the server ({self._ws.close_code} "
                        f"{self._ws.close_reason})"))
                    return
                try:
                    msg = await self._receiver.consume(frag)
                except Exception as e:  # a malformed message: this client is done
                    self._inbox.put_nowait(e)
                    return
                if msg is not None:
                    self._inbox.put_nowait(msg)
        self._read = asyncio.ensure_future(pump())

    async def _message(self, deadline: float):
        """The next complete protocol message (all buffers in) before ``deadline``."""
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        try:
            item = await asyncio.wait_for(self._inbox.get(), left)
        except asyncio.TimeoutError:
            raise TimeoutError from None
        if isinstance(item, Exception):
            raise item
        if item.msgtype == "ERROR":
            raise RuntimeError(f"server ERROR: {item.content}")
        return item

    async def open(self, http: AsyncHTTPClient):
        t0 = time.monotonic()
        origin = "{0}://{1}".format(*urllib.parse.urlsplit(self.url)[:2])
        resp = await http.fetch(HTTPRequest(self.url, request_timeout=120))
        for c in resp.headers.get_list("Set-Cookie"):
            k, _, v = c.split(";", 1)[0].partition("=")
            self._cookies[k.strip()] = v.strip()
        self.backend = self._cookies.get("fdb")
        m = _TOKEN.search(resp.body.decode())
        if m is None:
            raise RuntimeError("no session token in the page")
        headers = {"Origin": origin}
        if self._cookies:
            headers["Cookie"] = "; ".join(f"{k}={v}" for k, v in self._cookies.items())
        self._ws = await websocket_connect(
            HTTPRequest(ws_url(self.url), headers=headers, request_timeout=120),
            subprotocols=["bokeh", m.group(1)], max_message_size=64 * 2**20)
        # as browsers do: without TCP_NODELAY, the second and third frames of a message
        # wait for the ACK of the first (Nagle), which the server delays (~40 ms)
        self._ws.protocol.set_nodelay(True)
        self._start_reading()
        deadline = time.monotonic() + 120
        ack = await self._message(deadline)
        if ack.msgtype != "ACK":
            raise RuntimeError(f"expected ACK, got {ack.msgtype}")
        await self._send(frames("PULL-DOC-REQ", {}, self._id()))
        while True:
            msg = await self._message(deadline)
            if msg.msgtype == "PULL-DOC-REPLY":
                break
        ids = find_models(msg.content["doc"])
        self.slider, self.source, self.generation = ids["slider"], ids["source"], ids["generation"]
        self.value = ids.get("value")
        await self._send(document_ready(self._id()))
        self.open_s = time.monotonic() - t0

    async def step(self, value: float, scheduled: float):
        """One step; its latency from ``scheduled`` (not from the send: a step held
        back by the previous one's slow answer counts the wait)."""
        if value == self.value:
            raise ValueError(f"θ̇0 is {value} already: no step")
        sent = time.monotonic()
        if sent - scheduled > 0.05:
            self.late += 1
        await self._send(set_value(self.slider, value, self._id()))
        self.value = value
        deadline = time.monotonic() + self.timeout
        while True:
            msg = await self._message(deadline)
            if msg.msgtype != "PATCH-DOC":
                continue   # OK (the server's reply to our patch)
            data, gen = new_data(msg.content, self.source)
            if data and (gen is None or self.generation is None or gen > self.generation):
                self.generation = gen if gen is not None else self.generation
                now = time.monotonic()
                self.latencies.append(now - scheduled)
                self.trace.append((scheduled, sent, now))
                return

    async def run(self, pace: float, t_start: float, t_stop: float, rng: random.Random):
        """Step every ``pace`` s from a random phase after ``t_start`` until ``t_stop``."""
        k = 0
        scheduled = t_start + rng.uniform(0, pace)
        values = THETA_DOT0[:]
        rng.shuffle(values)
        while scheduled < t_stop:
            await asyncio.sleep(max(0.0, scheduled - time.monotonic()))
            try:
                value = values[k % len(values)]
                if value == self.value:  # a step must change the value
                    value = values[(k + 1) % len(values)]
                await self.step(value, scheduled)
            except (TimeoutError, asyncio.TimeoutError):
                self.errors.append(f"step {k}: no new data within {self.timeout:g} s")
                await self._drain_until_data(t_stop + self.timeout)
            except Exception as e:  # a closed socket, a server error: this client is done
                self.errors.append(f"step {k}: {type(e).__name__}: {e}")
                return
            k += 1
            scheduled += pace

    async def _drain_until_data(self, until: float):
        """After a timed-out step: wait for its data, so the next step is not
        credited with it."""
        try:
            while True:
                msg = await self._message(until)
                if msg.msgtype == "PATCH-DOC":
                    data, gen = new_data(msg.content, self.source)
                    if data:
                        self.generation = gen if gen is not None else self.generation
                        return
        except Exception:
            return

    def close(self):
        if self._read is not None:
            self._read.cancel()
            self._read = None
        if self._ws is not None:
            self._ws.close()
            self._ws = None


# ---- the servers under test --------------------------------------------------------
#: --gc-trace: a sitecustomize put on the server's PYTHONPATH that logs each garbage
#: collection of generation 2 (and any longer than 5 ms), on the clock of time.monotonic
GC_TRACE = """
import gc, os, time
_log = open(os.path.join(os.environ["FD_GC_TRACE_DIR"], f"gc-{os.getpid()}.log"), "a", buffering=1)
_t0 = [0.0]
def _cb(phase, info):
    if phase == "start":
        _t0[0] = time.monotonic()
    else:
        t1 = time.monotonic()
        if info["generation"] == 2 or t1 - _t0[0] > 0.005:
            _log.write(f"{_t0[0]:.4f} {t1:.4f} {info['generation']} {info['collected']}\\n")
gc.callbacks.append(_cb)
"""


def gc_pauses(trace_dir: str | None, t0: float, t1: float) -> list[tuple[float, float, int]]:
    """(start, end, generation) of the servers' collections between t0 and t1."""
    if trace_dir is None:
        return []
    out = []
    for f in pathlib.Path(trace_dir).glob("gc-*.log"):
        for line in f.read_text().splitlines():
            a, b, g, _ = line.split()
            if t0 <= float(a) <= t1:
                out.append((float(a), float(b), int(g)))
    return sorted(out)


def free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_ports(n: int) -> int:
    """A port p with p .. p+n-1 all free (the proxy and the servers of a cluster)."""
    import socket
    for _ in range(50):
        base = free_port()
        try:
            for p in range(base, base + n):
                with socket.socket() as s:
                    s.bind(("127.0.0.1", p))
            return base
        except OSError:
            continue
    raise RuntimeError(f"no {n} consecutive free ports")


def wait_http(url: str, timeout: float = 90.0):
    import urllib.request
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            urllib.request.urlopen(url, timeout=10).read()
            return
        except OSError:
            time.sleep(0.2)
    raise RuntimeError(f"{url} did not answer within {timeout:g} s")


class Servers:
    """The process(es) measured: one server started here, a cluster started with
    scripts/cluster.sh, or pids given for a running server."""

    def __init__(self, args):
        self.proc = None
        self.cluster_dir = None
        self.url = args.url
        self.pids = list(args.server_pid or [])
        self.proxy_pids: list[int] = []
        self.gc_dir = None
        extra = {}
        if args.gc_trace:
            if self.url:
                raise SystemExit("--gc-trace needs a server started here (no --url)")
            self.gc_dir = tempfile.mkdtemp(prefix="fd-bench-gc.")
            pathlib.Path(self.gc_dir, "sitecustomize.py").write_text(GC_TRACE)
            extra = {"PYTHONPATH": os.pathsep.join(
                [self.gc_dir] + [p for p in [os.environ.get("PYTHONPATH")] if p]),
                "FD_GC_TRACE_DIR": self.gc_dir}
        if args.cluster:
            port = args.port or free_ports(args.cluster + 1)
            self.cluster_dir = tempfile.mkdtemp(prefix="fd-bench-cluster.")
            env = {**os.environ, **extra, "FLANGEDYN_CLUSTER_DIR": self.cluster_dir}
            subprocess.run(["bash", str(ROOT / "scripts" / "cluster.sh"), "start",
                            str(args.cluster), str(port)], check=True, env=env,
                           stdout=sys.stderr)
            self._env = env
            run = pathlib.Path(self.cluster_dir)
            self.pids = [int(p.read_text()) for p in sorted(run.glob("server-*.pid"))]
            self.proxy_pids = [int((run / "nginx.pid").read_text())]
            self.url = f"http://127.0.0.1:{port}/dashboard"
        elif self.url is None:
            port = args.port or free_port()
            env = ({**os.environ, **extra, "FLANGEDYN_PORT": str(port),
                              "FLANGEDYN_ADDRESS": "127.0.0.1",
                              "FLANGEDYN_ALLOWED_ORIGIN": f"127.0.0.1:{port}"})
            self.log = tempfile.NamedTemporaryFile("w+", prefix="fd-bench-server.", suffix=".log",
                                                   delete=False)
            # flangedyn serve, as the image runs it (jemalloc preloaded where installed)
            self.proc = subprocess.Popen([sys.executable, "-m", "flangedyn", "serve"],
                                         cwd=ROOT, env=env, stdout=self.log,
                                         stderr=subprocess.STDOUT)
            self.pids = [self.proc.pid]
            self.url = f"http://127.0.0.1:{port}/dashboard"
            try:
                # a first start compiles every kernel (app/warm.py) before it listens
                wait_http(f"http://127.0.0.1:{port}/liveness",
                          timeout=float(os.environ.get("FLANGEDYN_START_TIMEOUT", 300)))
            except RuntimeError:
                self.stop()
                raise
        if self.gc_dir and not list(pathlib.Path(self.gc_dir).glob("gc-*.log")):
            self.stop()
            raise SystemExit(f"--gc-trace: the servers did not load {self.gc_dir}/sitecustomize.py")
        self.ps = [psutil.Process(p) for p in self.pids]
        proxy = [psutil.Process(p) for p in self.proxy_pids]
        self.proxy_ps = proxy + [c for p in proxy for c in p.children(recursive=True)]

    def renice(self, value: int):
        """Every thread of the servers, the proxy and this process at ``value``
        (Linux: nice is per thread)."""
        for p in [*self.ps, *self.proxy_ps, psutil.Process()]:
            for t in p.threads():
                try:
                    os.setpriority(os.PRIO_PROCESS, t.id, value)
                except (PermissionError, ProcessLookupError) as e:
                    raise SystemExit(f"--nice {value}: {e}") from None

    def cpu(self) -> list[float]:
        return [sum(p.cpu_times()[:2]) for p in self.ps]

    def proxy_cpu(self) -> float:
        total = 0.0
        for p in self.proxy_ps:
            try:
                total += sum(p.cpu_times()[:2])
            except psutil.NoSuchProcess:
                pass
        return total

    def rss_mb(self) -> list[float]:
        return [p.memory_info().rss / 2**20 for p in self.ps]

    def stop(self):
        if self.proc is not None:
            self.proc.terminate()
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
            self.proc = None
            print(f"(server log: {self.log.name})", file=sys.stderr)
        if self.cluster_dir is not None:
            subprocess.run(["bash", str(ROOT / "scripts" / "cluster.sh"), "stop"],
                           env=self._env, stdout=sys.stderr)
            self.cluster_dir = None


# ---- one trial ---------------------------------------------------------------------
async def trial(servers: Servers, n: int, pace: float, duration: float, *,
                concurrency: int = 4, timeout: float = 15.0, seed: int = 0) -> dict:
    http = AsyncHTTPClient(force_instance=True, max_clients=max(10, concurrency))
    rng = random.Random(seed)
    me = psutil.Process()
    clients = [Client(servers.url, index=i, timeout=timeout) for i in range(n)]
    rss0 = servers.rss_mb()
    sem = asyncio.Semaphore(concurrency)
    open_errors = []

    first = []  # s: each session's first step (it costs more; not in the figures)

    async def open_one(c):
        async with sem:
            try:
                await c.open(http)
                t = time.monotonic()
                await c.step(THETA_DOT0[-1] if c.value != THETA_DOT0[-1] else THETA_DOT0[0], t)
                first.append(time.monotonic() - t)
                c.latencies.clear()
                c.trace.clear()
            except Exception as e:
                open_errors.append(f"client {c.index} open: {type(e).__name__}: {e}")
                c.close()

    t_open = time.monotonic()
    await asyncio.gather(*(open_one(c) for c in clients))
    open_wall = time.monotonic() - t_open
    live = [c for c in clients if c._ws is not None]
    await asyncio.sleep(1.0)  # the last sessions' onload work
    rss_open = servers.rss_mb()

    cpu0, pcpu0, me0 = servers.cpu(), servers.proxy_cpu(), sum(me.cpu_times()[:2])
    busy0 = machine_busy()
    t0 = time.monotonic() + 0.2
    await asyncio.gather(*(c.run(pace, t0, t0 + duration, random.Random(rng.random()))
                           for c in live))
    wall = time.monotonic() - t0
    cpu1, pcpu1, me1 = servers.cpu(), servers.proxy_cpu(), sum(me.cpu_times()[:2])
    busy1 = machine_busy()
    rss_end = servers.rss_mb()
    for c in clients:
        c.close()
    http.close()

    pauses = gc_pauses(servers.gc_dir, t0, t0 + wall)
    full = [b - a for a, b, g in pauses if g == 2]
    # steps in flight while a collection ran
    hit = sum(1 for c in live for a, _, b in c.trace
              if any(pa < b and pb > a for pa, pb, _ in pauses))
    lat = [x for c in live for x in c.latencies]
    steps = len(lat)
    errors = open_errors + [e for c in clients for e in c.errors]
    cpu = [b - a for a, b in zip(cpu0, cpu1)]
    split = {}
    for c in live:
        split[c.backend or "-"] = split.get(c.backend or "-", 0) + 1
    opens = [c.open_s for c in live if c.open_s is not None]
    trace = sorted((round(a - t0, 4), round(b - t0, 4), round(c - t0, 4), cl.index)
                   for cl in live for a, b, c in cl.trace)
    ms = lambda x: None if x is None else round(1000 * x, 1)  # noqa: E731
    return {
        "clients": n, "pace_s": pace, "duration_s": duration, "url": servers.url,
        "steps": steps, "steps_per_s": round(steps / wall, 2),
        "errors": len(errors), "error_samples": errors[:5],
        "late_steps": sum(c.late for c in live),
        "p50_ms": ms(pct(lat, 0.50)), "p95_ms": ms(pct(lat, 0.95)),
        "p99_ms": ms(pct(lat, 0.99)), "max_ms": ms(max(lat) if lat else None),
        "server_cpu_ms_per_step": round(1000 * sum(cpu) / steps, 1) if steps else None,
        "server_core_use": [round(c / wall, 2) for c in cpu],
        "proxy_cpu_ms_per_step": (round(1000 * (pcpu1 - pcpu0) / steps, 1)
                                  if steps and servers.proxy_ps else None),
        "clients_cpu_ms_per_step": round(1000 * (me1 - me0) / steps, 1) if steps else None,
        "machine_cpu_cores": psutil.cpu_count(),
        # what the rest of the machine (not the servers, proxy or clients) used
        "other_cores": round(((busy1 - busy0) - sum(cpu) - (pcpu1 - pcpu0) - (me1 - me0)) / wall, 2),
        "first_step_ms_p50": ms(pct(first, 0.5)), "first_step_ms_max": ms(max(first) if first else None),
        "rss_mb_before": [round(x) for x in rss0], "rss_mb_open": [round(x) for x in rss_open],
        "rss_mb_end": [round(x) for x in rss_end],
        "rss_mb_per_session": (round((sum(rss_open) - sum(rss0)) / len(live), 1)
                               if live else None),
        "open_s_p50": round(pct(opens, 0.5), 2) if opens else None,
        "open_s_max": round(max(opens), 2) if opens else None,
        "open_wall_s": round(open_wall, 1), "sessions_per_backend": split,
        "gc_full_collections": len(full) if servers.gc_dir else None,
        "gc_full_ms_total": round(1000 * sum(full)) if servers.gc_dir else None,
        "gc_full_ms_max": round(1000 * max(full)) if full else None,
        "gc_ms_total_all": round(1000 * sum(b - a for a, b, _ in pauses)) if servers.gc_dir else None,
        "steps_during_gc": hit if servers.gc_dir else None,
        "trace": trace,
    }


def machine_busy() -> float:
    """CPU seconds the whole machine has been busy (all cores)."""
    t = psutil.cpu_times()
    return sum(t) - t.idle - getattr(t, "iowait", 0.0)


async def wait_quiet(servers: "Servers", cores: float, window: float = 5.0,
                     give_up: float = 900.0):
    """Until the rest of the machine uses < ``cores`` (over ``window`` s): on a shared
    machine, a trial measured while other work runs measures that work too."""
    me = psutil.Process()
    end = time.monotonic() + give_up
    while True:
        b0, s0, p0, m0 = machine_busy(), sum(servers.cpu()), servers.proxy_cpu(), sum(me.cpu_times()[:2])
        await asyncio.sleep(window)
        other = (machine_busy() - b0 - (sum(servers.cpu()) - s0) - (servers.proxy_cpu() - p0)
                 - (sum(me.cpu_times()[:2]) - m0)) / window
        if other < cores:
            return
        if time.monotonic() > end:
            print(f"(the machine stayed busy: {other:.2f} cores used by other processes)")
            return
        print(f"(waiting: other processes use {other:.2f} cores)", file=sys.stderr)


def show(r: dict, goal_ms: float):
    ok = r["errors"] == 0 and r["p95_ms"] is not None and r["p95_ms"] <= goal_ms
    print(f"N={r['clients']:3d} pace {r['pace_s']:g} s, {r['duration_s']:g} s: "
          f"{r['steps']} steps ({r['steps_per_s']}/s), p50 {r['p50_ms']} ms, "
          f"p95 {r['p95_ms']} ms, p99 {r['p99_ms']} ms, max {r['max_ms']} ms, "
          f"errors {r['errors']}, late {r['late_steps']}  -> {'OK' if ok else 'FAIL'}")
    print(f"      server CPU {r['server_cpu_ms_per_step']} ms/step, use of a core "
          f"{r['server_core_use']}; proxy {r['proxy_cpu_ms_per_step']} ms/step; "
          f"clients {r['clients_cpu_ms_per_step']} ms/step; other processes "
          f"{r['other_cores']} of {r['machine_cpu_cores']} cores")
    print(f"      RSS MB before {r['rss_mb_before']}, open {r['rss_mb_open']}, "
          f"end {r['rss_mb_end']} ({r['rss_mb_per_session']} MB/session); open a session "
          f"p50 {r['open_s_p50']} s, max {r['open_s_max']} s ({r['open_wall_s']} s for all), "
          f"its first step p50 {r['first_step_ms_p50']} ms, max {r['first_step_ms_max']} ms; "
          f"sessions per backend {r['sessions_per_backend']}")
    if r["gc_full_collections"] is not None:
        print(f"      server GC: {r['gc_full_collections']} full collections, "
              f"{r['gc_full_ms_total']} ms in all, longest {r['gc_full_ms_max']} ms; "
              f"all collections > 5 ms: {r['gc_ms_total_all']} ms; "
              f"{r['steps_during_gc']} of {r['steps']} steps waited for one")
    for e in r["error_samples"]:
        print(f"      error: {e}")
    sys.stdout.flush()
    return ok


async def main_async(args):
    # TERM (like Ctrl-C) ends the run and stops the servers started here
    task = asyncio.current_task()
    asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, task.cancel)
    servers = Servers(args)
    results = []
    try:
        if args.nice is not None:
            servers.renice(args.nice)
        if not args.no_warmup:  # the first session compiles what numba caches not
            await trial(servers, 1, 0.5, 2.0, seed=-1)
            await asyncio.sleep(args.settle)

        async def run(n):
            for attempt in range(args.retries + 1):
                if args.wait_quiet is not None:
                    await wait_quiet(servers, args.wait_quiet)
                r = await trial(servers, n, args.pace, args.duration,
                                concurrency=args.open_concurrency, timeout=args.timeout, seed=n)
                if (args.max_other is None or r["other_cores"] <= args.max_other
                        or attempt == args.retries):
                    break
                print(f"(N={n} discarded: other processes used {r['other_cores']} cores; "
                      f"p95 was {r['p95_ms']} ms)")
                await asyncio.sleep(args.settle)
            results.append(r)
            ok = show(r, args.goal_ms)
            await asyncio.sleep(args.settle)  # closed sessions are cleaned up
            return ok

        if not args.find_capacity:
            for n in args.clients:
                await run(n)
        else:
            good, bad = 0, None
            n = args.clients[0]
            while bad is None and n <= args.max_clients:
                if await run(n):
                    good, n = n, n + args.step
                else:
                    bad = n
            while bad is not None and bad - good > args.resolution:
                mid = (good + bad) // 2
                if await run(mid):
                    good = mid
                else:
                    bad = mid
            print(f"capacity: {good} clients at p95 <= {args.goal_ms:g} ms, 0 errors "
                  f"(pace {args.pace:g} s, {args.duration:g} s"
                  + (f"; {bad} failed)" if bad is not None else f"; not bounded up to "
                     f"{args.max_clients})"))
            results.append({"capacity": good, "first_failing": bad})
    finally:
        servers.stop()
    if args.json:  # with each step's (scheduled, sent, answered) instants and client
        pathlib.Path(args.json).write_text(json.dumps(results))
    return results


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, nargs="+", default=[30],
                    help="N (several: one trial each; with --find-capacity: the start)")
    ap.add_argument("--pace", type=float, default=2.0, help="s between one client's steps")
    ap.add_argument("--duration", type=float, default=60.0, help="s of stepping per trial")
    ap.add_argument("--url", help="a running server's page (default: start one)")
    ap.add_argument("--server-pid", type=int, action="append",
                    help="with --url: the server process(es) to measure")
    ap.add_argument("--cluster", type=int, metavar="K",
                    help="start K servers behind nginx (scripts/cluster.sh) and load the proxy")
    ap.add_argument("--port", type=int, help="port of the server or proxy started here")
    ap.add_argument("--find-capacity", action="store_true")
    ap.add_argument("--step", type=int, default=10)
    ap.add_argument("--resolution", type=int, default=2)
    ap.add_argument("--max-clients", type=int, default=400)
    ap.add_argument("--goal-ms", type=float, default=250.0)
    ap.add_argument("--timeout", type=float, default=15.0, help="s to wait for a step's data")
    ap.add_argument("--open-concurrency", type=int, default=4,
                    help="sessions being opened at once")
    ap.add_argument("--settle", type=float, default=6.0,
                    help="s between trials (closed sessions are cleaned up)")
    ap.add_argument("--no-warmup", action="store_true")
    ap.add_argument("--wait-quiet", type=float, metavar="CORES",
                    help="before each trial, wait until other processes use < CORES")
    ap.add_argument("--max-other", type=float, metavar="CORES",
                    help="repeat a trial (up to --retries times) during which other "
                         "processes used more than CORES")
    ap.add_argument("--retries", type=int, default=4)
    ap.add_argument("--nice", type=int, metavar="N",
                    help="run the servers, the proxy and the clients at nice N (negative: "
                         "root; on a shared machine, ahead of the other work)")
    ap.add_argument("--gc-trace", action="store_true",
                    help="log the servers' garbage collections (a sitecustomize on their "
                         "PYTHONPATH) and report the pauses")
    ap.add_argument("--json", help="write every trial's figures to this file")
    args = ap.parse_args(argv)
    if args.server_pid and not args.url:
        ap.error("--server-pid goes with --url")
    if args.cluster and args.url:
        ap.error("--cluster starts its own proxy: no --url")
    try:
        results = asyncio.run(main_async(args))
    except (asyncio.CancelledError, KeyboardInterrupt):
        print("interrupted (servers stopped)", file=sys.stderr)
        return 143
    trials = [r for r in results if "clients" in r]
    failed = any(r["errors"] or r["p95_ms"] is None or r["p95_ms"] > args.goal_ms
                 for r in trials)
    return 0 if args.find_capacity or not failed else 1


if __name__ == "__main__":
    sys.exit(main())
