"""Work off the event loop: a function on the server's solve threads
(`app.state.SOLVE_POOL`, shared by every session), its outcome handed back to the
session's own loop, where the page may be changed.

Outside a served session (tests, a notebook) the function simply runs now.
"""

from __future__ import annotations

from concurrent.futures import Future
from functools import partial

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

    def back(future):
        try:  # add_next_tick_callback is the document's one thread-safe method
            doc.add_next_tick_callback(partial(then, future))
        except Exception:  # the session was closed meanwhile: nothing to show it in
            pass
    SOLVE_POOL.submit(fn, *args).add_done_callback(back)
