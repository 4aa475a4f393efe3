"""Run by ``panel serve --setup`` (``flangedyn serve``, app/serve.py) in the server process, before it
accepts a connection: the first visitor of a freshly started server waits for
nothing that the server could have done beforehand.

- every numba kernel compiled, or loaded from its on-disk cache (``flangedyn.warmup``;
  scripts/test.sh and the image fill that cache at install time);
- the dashboard's modules imported (the page's first session otherwise imports them);
- one throw-away session document built and serialised, so that the classes and
  caches Panel and Bokeh fill on first use are filled;

and from then on every session's document is built beside the event loop, the next
visitor's made ahead (app/mends/pages_ahead.py); the interpreter's
threads switch every `SWITCH_INTERVAL_S`, so that the loop gets it back quickly.
"""

from __future__ import annotations

import gc
import logging
import pathlib
import runpy
import sys
import time

from flangedyn_app.mends.discard import discard  # (the tests free their pages with it)

log = logging.getLogger("flangedyn.app")
DASHBOARD = pathlib.Path(__file__).resolve().parent / "dashboard.py"
#: the interpreter's thread switch interval in the server [s] (see the end)
SWITCH_INTERVAL_S = 0.001


def warm() -> dict:
    """Warm this process; returns the seconds each step took."""
    seconds = {}
    t = time.perf_counter()
    import flangedyn
    flangedyn.warmup()
    seconds["kernels"] = time.perf_counter() - t

    t = time.perf_counter()
    from bokeh.document import Document
    from panel.io.state import set_curdoc

    doc = Document()
    with set_curdoc(doc):
        # the served module itself, as a session runs it (not servable: not served)
        ns = runpy.run_path(str(DASHBOARD), run_name="flangedyn_warmup")
        ns["serve_app"]().server_doc(doc)
        doc.to_json()
        discard(doc)  # nothing of the throw-away document stays behind
    del ns
    gc.collect()
    seconds["first document"] = time.perf_counter() - t
    return seconds


if __name__ in ("__main__", "panel_setup_module"):
    from flangedyn_app import mends

    try:
        took = warm()
    except Exception as e:  # the sessions will show what is wrong; the server serves
        log.error("warm start failed: %s: %s", type(e).__name__, e)
        took = {}
    # every mend, those of this server's pages built beside the loop and made ahead
    # (of the page served: app/dashboard.py) among them; the log says which
    mends.install_all(server=True)
    print(mends.summary(), file=sys.stderr, flush=True)
    # the study workers' fork server (started by the first study) preloads the
    # workers' code and compiled kernels (app/worker.py)
    import multiprocessing

    multiprocessing.set_forkserver_preload(["flangedyn_app.worker"])
    # SIGTERM cancels the studies and ends their workers first (app/shutdown.py)
    from tornado.ioloop import IOLoop

    from flangedyn_app import shutdown
    IOLoop.current().add_callback(shutdown.install)
    # The loop hands the interpreter to the session threads (a page being built, a
    # document being serialised) at each of its reads and writes, and waits for it
    # back up to the switch interval each time (5 ms by default: a request that the
    # loop handles in twenty such steps waits up to 0.1 s). The threads give it
    # back sooner: 1 ms.
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    # what is alive now (modules, classes, caches) lives as long as the server: out
    # of the collector's sight, so that the collections a closed session starts
    # walk only what sessions made (a full collection otherwise stops the loop
    # for a good part of a second)
    gc.collect()
    gc.freeze()
    print("warm start:", ", ".join(f"{k} {v:.2f} s" for k, v in took.items()), file=sys.stderr,
          flush=True)
