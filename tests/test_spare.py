"""The next visitor's page is made ahead (`app.serve.build_sessions_beside_the_loop`)
and becomes theirs with what their address asks for.

The server runs in a child process (the mends patch Bokeh and Panel process-wide);
the child checks the server's own objects and prints what it found."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]

CHILD = r"""
import gc, json, sys, time, urllib.request
ROOT = sys.argv[1]
sys.path[:0] = [ROOT, ROOT + "/scripts"]
from browser import free_port
from app import serve
serve.SPARE_QUIET_S = 0.5  # the next spare once the server has been quiet that long
serve.build_sessions_beside_the_loop()
import panel as pn

def spare(timeout=120):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for ctx, (doc, _, build) in list(serve.SPARES.items()):
            if build.done():
                build.result()  # a failed build raises here
                return ctx, doc
        time.sleep(0.05)
    raise SystemExit("no spare page was made")

port = free_port()
server = pn.serve({"dashboard": ROOT + "/app/dashboard.py"}, port=port, address="127.0.0.1",
                  threaded=True, show=False, websocket_origin=[f"127.0.0.1:{port}"],
                  static_dirs={"fd-assets": ROOT + "/assets"})
out = {}
try:
    ctx, first = spare()
    query = "preset=custom&theta_dot0=0.35&model=linear&present=true&tab=notes"
    t = time.perf_counter()
    html = urllib.request.urlopen(f"http://127.0.0.1:{port}/dashboard?{query}", timeout=60).read()
    out["html_s"] = time.perf_counter() - t
    [session] = ctx.sessions
    doc = session.document
    out["took_the_spare"] = doc is first
    out["session_in_page"] = session.token.encode() in html
    out["session_context"] = doc.session_context.id == session.id
    from panel.io.state import state

    def dashboard(doc):  # the page's FlangeApp (of the session's own run of the script)
        [app] = [o for o in gc.get_objects()
                 if type(o).__name__ == "FlangeApp" and o._doc is doc]
        return app
    app = dashboard(doc)
    out["theta_dot0"] = app.state.theta_dot0
    out["model"] = app.state.model
    out["present"] = app.page_mode.present
    out["tab"] = app._tabs.active
    loc = state._locations[doc]
    out["location"] = [loc.hostname, loc.port, loc.pathname, loc.search]
    # the next spare, made once no session was made for SPARE_QUIET_S
    _, second = spare(serve.SPARE_QUIET_S + 120)
    out["next_spare_is_new"] = second is not first
    t = time.perf_counter()
    urllib.request.urlopen(f"http://127.0.0.1:{port}/dashboard", timeout=60).read()
    out["html2_s"] = time.perf_counter() - t
    doc2 = [s for s in ctx.sessions if s is not session][0].document
    app2 = dashboard(doc2)
    out["second"] = [doc2 is second, app2.state.theta_dot0, app2.state.model, app2.page_mode.present, app2._tabs.active]
finally:
    server.stop()
print("RESULT " + json.dumps(out))
"""


def test_the_next_visitors_page_is_made_ahead_and_reads_their_address():
    proc = subprocess.run([sys.executable, "-c", CHILD, str(ROOT)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert lines, proc.stdout[-2000:] + proc.stderr[-4000:]
    got = json.loads(lines[-1][len("RESULT "):])
    sys.path.insert(0, str(ROOT))
    from app.state import FlangeState
    default = FlangeState()
    assert got["took_the_spare"] and got["session_in_page"] and got["session_context"]
    # what the address asked for, read when the page became the visitor's
    assert (got["theta_dot0"], got["model"], got["present"], got["tab"]) == (
        0.35, "linear", True, 6)
    assert default.theta_dot0 != 0.35 and default.model != "linear"
    # the page's address is the visitor's, not the stand-in's (none)
    host, port, path, search = got["location"]
    assert (host, path) == ("127.0.0.1", "/dashboard") and port.isdigit()
    assert search.startswith("?") and "theta_dot0=0.35" in search and "tab=notes" in search
    # the next page: a spare of its own, with the defaults (nothing of the first)
    assert got["next_spare_is_new"]
    assert got["second"] == [True, default.theta_dot0, default.model, False, 0]
