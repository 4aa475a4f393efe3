"""The next visitor's dashboard, made before they arrive.

Most of a page's build is making the dashboard's objects (`FlangeApp`: its state,
the first result, the figures, the controls); only the rest needs the visitor's
document. While the server is idle its session builder thread makes one such
dashboard ahead (`make`, after each session's build and after the warm start), and
the next session takes it (`take`) instead of making its own. A class arriving at
once takes the one spare and builds the others as before; nothing waits for a spare.
The spare is made outside any document and attached to the session's document when
taken (`FlangeApp.attach`).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

log = logging.getLogger("flangedyn.app")

_lock = threading.Lock()
_spare = None
_factory: Callable | None = None


def register(factory: Callable) -> None:
    """How a spare is made (the dashboard's own ``FlangeApp`` with default values);
    the served module registers it at each session."""
    global _factory
    _factory = factory


def take():
    """The spare dashboard, or None (then the session makes its own)."""
    global _spare
    with _lock:
        app, _spare = _spare, None
    return app


def make() -> bool:
    """Make the spare if there is none and a factory is registered; True if made.
    Run on the session builder thread (one build at a time)."""
    global _spare
    factory = _factory
    with _lock:
        if _spare is not None or factory is None:
            return False
    try:
        app = factory()
    except Exception as e:  # the next session builds its own and shows what is wrong
        log.error("spare dashboard failed: %s: %s", type(e).__name__, e)
        return False
    with _lock:
        if _spare is None:
            _spare = app
    return True
