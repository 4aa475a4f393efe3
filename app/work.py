"""Work off the event loop: a function on the server's solve threads
(`app.state.SOLVE_POOL`, shared by every session), its outcome handed back to the
session's own loop, where the page may be changed.

Outside a served session (tests, a notebook) the function simply runs now.
"""

from __future__ import annotations

import inspect
from concurrent.futures import Future
from functools import partial

import panel as pn

from .state import SOLVE_POOL


def beside_the_loop(doc, fn, *args, then) -> None:
    """Run ``fn(*args)`` on `SOLVE_POOL`, then ``then(future)`` on ``doc``'s event
    loop (``future.result()`` gives the value or raises what ``fn`` raised). Without
    a served document both run here, now."""
    if doc is None or doc.session_context is None:
        future = Future()
        try:
            future.set_result(fn(*args))
        except Exception as e:  # handed to `then`, as from a thread
            future.set_exception(e)
        then(future)
        return

    SOLVE_POOL.submit(fn, *args).add_done_callback(
        lambda future: on_the_loop(doc, partial(then, future)))


def later(doc, fn) -> None:
    """Run ``fn`` on ``doc``'s session loop (from a worker thread); at once without a
    document (tests); never once the session is gone."""
    if doc is None:
        fn()
    elif doc.session_context is not None:
        on_the_loop(doc, fn)


def on_the_loop(doc, fn) -> None:
    """Run ``fn`` as a callback of ``doc``'s session; callable from any thread.

    Bokeh calls ``doc.add_next_tick_callback`` the document's one thread-safe method,
    but it registers the callback in the document's own records and emits an event
    that the session must see to run it, and neither is safe against the loop's
    thread: while Panel holds the document there (every Panel update does, briefly),
    the event goes into the hold's list, which the loop empties and replaces; a
    callback registered at that instant would never run. (Sessions of a load trial
    that stopped getting results were first suspected of this; what they showed was
    the stranded writes of app/mends/stranded_writes.py. This is the safe way
    regardless.) Here the call is handed to the server's loop (tornado's
    ``add_callback``, which is thread-safe) and made there, between two of its
    callbacks, outside any hold. Without a server loop it is made here.

    ``fn`` runs under ``pn.io.hold(doc)``: whatever it changes goes to the page as one
    message, through Panel's write queue and in its turn. A change made outside a
    hold is written by Bokeh at once, and it can overtake the messages Panel still
    holds for a busy websocket. The page then gets references to models it does not
    have yet ("reference isn't known"), and a tab is never drawn
    (docs/upstream/panel-write-order.md)."""
    try:
        loop = doc.session_context.server_context.application_context.io_loop
    except AttributeError:  # no served session
        loop = None

    def add():
        try:
            doc.add_next_tick_callback(fn if inspect.iscoroutinefunction(fn)
                                       else partial(_held, doc, fn))
        except Exception:  # the session was closed meanwhile: nothing to show it in
            pass
    if loop is None:
        add()
    else:
        loop.add_callback(add)


def _held(doc, fn):
    with pn.io.hold(doc):
        return fn()
