"""Stopping the server at once: SIGTERM cancels the running studies, ends their
worker processes and stops the server.

Bokeh's own SIGTERM handler only stops the event loop; the interpreter then waited
at its exit for every process pool to finish its queued runs (35 s with a study
running), and a server killed after a grace period (``docker stop``, ``cluster.sh
stop``) left its study workers behind, holding its listening socket (forked workers
inherit it; the pools now start theirs from a fork server: flangedyn/executor.py,
for sweeps and diagrams). `install` replaces Bokeh's handler, once the server's loop runs,
with one that sets every event of `CANCELS` (each study's), ends the worker processes of this
process, and then stops the loop as Bokeh's did (asyncio's public
``add_signal_handler``: no Bokeh internals).
"""

from __future__ import annotations

import multiprocessing
import signal
import weakref

#: set at SIGTERM: each study's cancel event (app/studies.py; held weakly: a closed
#: session's study goes with it)
CANCELS: weakref.WeakSet = weakref.WeakSet()


def stop_work() -> int:
    """Set every event of `CANCELS` and end this process's worker processes; how many."""
    import time

    for event in list(CANCELS):
        event.set()
    ended = set()
    # a pool may be starting a worker meanwhile: ended too, for half a second more.
    # Killed, not terminated: a worker holds nothing to save, and one forked from the
    # server has the server's SIGTERM handler (it would ignore a SIGTERM)
    end = time.monotonic() + 0.5
    while True:
        children = multiprocessing.active_children()
        for p in children:
            p.kill()
        ended.update(p.pid for p in children)
        if time.monotonic() > end:
            break
        time.sleep(0.05)
    for p in multiprocessing.active_children():
        p.join(1.0)
    return len(ended)


def install() -> None:
    """SIGTERM: `stop_work`, then stop the server's loop. Run on the loop, once it
    runs (Bokeh installs its own handler just before it starts the loop)."""
    import asyncio

    from tornado.ioloop import IOLoop

    loop, io = asyncio.get_running_loop(), IOLoop.current()

    def sigterm():
        n = stop_work()
        print(f"Received signal SIGTERM: studies cancelled, {n} worker process(es) ended, "
              "shutting down", flush=True)
        io.stop()
    loop.add_signal_handler(signal.SIGTERM, sigterm)
