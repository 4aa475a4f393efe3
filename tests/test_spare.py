"""The next visitor's page is made ahead (app/mends/pages_ahead.py)
and becomes theirs; a page asked for with a query is built for it.

The server runs in a child process (the mends patch Bokeh and Panel process-wide);
the child checks the server's own objects and prints what it found."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time, urllib.request
ROOT = sys.argv[1]
sys.path.insert(0, ROOT + "/scripts")
sys.path.insert(0, ROOT + "/tests")
from browser import free_port
from helpers import objects_where
from flangedyn_app import serve
from flangedyn_app.mends import pages_ahead
# the next spare once the server has been quiet that long: twenty times the sender's
# 0.1 s cadence below (at 0.5 s, a loaded machine let the sender fall silent for longer,
# and a spare was rightly made "while busy")
pages_ahead.SPARE_QUIET_S = 2.0
pages_ahead.install(ahead=serve.DASHBOARD)
import panel as pn

def spare(timeout=120):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for ctx, (doc, _, build) in list(pages_ahead.SPARES.items()):
            if build.done():
                build.result()  # a failed build raises here
                return ctx, doc
        time.sleep(0.05)
    raise SystemExit("no spare page was made")

port = free_port()
server = pn.serve({"dashboard": str(serve.DASHBOARD)}, port=port, address="127.0.0.1",
                  threaded=True, show=False, websocket_origin=[f"127.0.0.1:{port}"])
out = {}
try:
    from panel.io.state import state

    def dashboard(doc):  # the page's FlangeApp (of the session's own run of the script)
        [app] = objects_where(lambda o: type(o).__name__ == "FlangeApp" and o._doc is doc)
        return app

    def get(query=""):  # a page's HTML; its session
        before = set(ctx_sessions())
        html = urllib.request.urlopen(f"http://127.0.0.1:{port}/dashboard{query}",
                                      timeout=60).read()
        [session] = [x for x in ctx_sessions() if x not in before]
        assert session.token.encode() in html
        return session

    ctx, first = spare()
    ctx_sessions = lambda: ctx.sessions
    # a page asked for with a query is built for it: the spare stays
    asked = get("?preset=custom&theta_dot0=0.35&model=linear&present=true&tab=notes")
    app = dashboard(asked.document)
    out["asked"] = [asked.document is first, app.state.theta_dot0, app.state.model,
                    app.page_mode.present, app._tabs.active,
                    len(app._tabs.objects[6].objects)]  # the Notes tab built, not only chosen
    out["spare_kept"] = any(d is first for d, _, _ in pages_ahead.SPARES.values())
    # the plain page takes it, as its own session's: context, Location, defaults
    plain = get()
    doc = plain.document
    app = dashboard(doc)
    loc = state._locations[doc]
    out["plain"] = [doc is first, doc.session_context.id == plain.id, app.state.theta_dot0,
                    app.state.model, app.page_mode.present, app._tabs.active]
    out["location"] = [loc.hostname, loc.port, loc.pathname, loc.search]
    # while a page sends messages the server is not quiet: once a spare is taken, no
    # other is made
    async def talk(seconds):
        import re
        from tornado.httpclient import HTTPRequest
        from tornado.websocket import websocket_connect
        html = urllib.request.urlopen(f"http://127.0.0.1:{port}/dashboard", timeout=60).read()
        token = re.search(rb'"token"\s*:\s*"([^"]+)"', html).group(1).decode()
        ws = await websocket_connect(HTTPRequest(
            f"ws://127.0.0.1:{port}/dashboard/ws", headers={"Origin": f"http://127.0.0.1:{port}"}),
            subprotocols=["bokeh", token])
        await ws.read_message()  # the server's ACK
        done = asyncio.Event()

        async def send():  # an empty patch every 0.1 s, from before the take on
            i = 0
            while not done.is_set():
                i += 1
                for f in (json.dumps({"msgid": f"m{i}", "msgtype": "PATCH-DOC",
                                      "num_buffers": 0}), "{}", json.dumps({"events": []})):
                    await ws.write_message(f)
                await asyncio.sleep(0.1)
        spare()
        sender = asyncio.create_task(send())
        await asyncio.sleep(0.3)
        await asyncio.get_running_loop().run_in_executor(None, lambda: urllib.request.urlopen(
            f"http://127.0.0.1:{port}/dashboard", timeout=60).read())
        assert not pages_ahead.SPARES  # taken: the next is made once the server is quiet
        made, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            await asyncio.sleep(0.1)
            made.append(bool(pages_ahead.SPARES))
        done.set()
        await sender
        ws.close()
        return made
    import asyncio
    busy_made = asyncio.run(talk(6 * pages_ahead.SPARE_QUIET_S))
    out["spare_while_busy"] = [sum(busy_made), len(busy_made)]
    # the next spare, made once the server has been quiet for SPARE_QUIET_S; the next
    # plain page takes it
    _, second = spare(pages_ahead.SPARE_QUIET_S + 120)
    out["next_spare_is_new"] = second is not first
    out["second_taken"] = get().document is second
finally:
    server.stop()
print("RESULT " + json.dumps(out))
"""


def test_the_next_plain_page_is_made_ahead_and_a_query_page_is_built_for_it():
    proc = subprocess.run([sys.executable, "-P", "-c", CHILD, str(ROOT)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert lines, proc.stdout[-2000:] + proc.stderr[-4000:]
    got = json.loads(lines[-1][len("RESULT "):])
    from flangedyn_app.state import FlangeState
    default = FlangeState()
    assert got["asked"] == [False, 0.35, "linear", True, 6, 1]
    assert default.theta_dot0 != 0.35 and default.model != "linear"
    assert got["spare_kept"]
    assert got["plain"] == [True, True, default.theta_dot0, default.model, False, 0]
    # the page's address is the visitor's, not the stand-in's (none)
    host, port, path, search = got["location"]
    assert (host, path) == ("127.0.0.1", "/dashboard") and port.isdigit()
    assert "theta_dot0=0.35" not in search and "tab=" not in search  # nothing of the other
    made, steps = got["spare_while_busy"]
    assert steps >= 20 and made == 0, got["spare_while_busy"]
    assert got["next_spare_is_new"] and got["second_taken"]
