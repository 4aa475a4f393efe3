"""Current documents per thread: Bokeh's stack of patched current documents is one
stack per thread.

What it changes (bokeh 3.9.2, verified; panel 1.9.6):
``bokeh.io.doc._PATCHED_CURDOCS``, the module-wide list that ``patch_curdoc`` pushes
a document on and ``curdoc()`` reads, is replaced by `CurdocStacks`, a list-like
object with one stack per thread (the importing thread keeps what it had).

Why: the server builds pages on a thread beside the event loop
(app/mends/pages_ahead.py) while the loop runs sessions' callbacks: with one stack
for all threads, a callback on the loop could see the document being built as its
current document, and the build the loop's.

Upstream: docs/upstream/bokeh-curdoc-per-thread.md.
"""

from __future__ import annotations

import threading

_ORIGINAL = {}


class CurdocStacks:
    """The list operations Bokeh uses of ``_PATCHED_CURDOCS``, on a stack per thread."""

    def __init__(self, items=()):
        self._local = threading.local()
        self._first = list(items)  # what the importing thread had

    @property
    def _stack(self) -> list:
        if not hasattr(self._local, "stack"):
            self._local.stack, self._first = self._first, []
        return self._local.stack

    def __len__(self):
        return len(self._stack)

    def __getitem__(self, i):
        return self._stack[i]

    def append(self, item):
        self._stack.append(item)

    def pop(self, *i):
        return self._stack.pop(*i)


def install() -> None:
    import bokeh.io.doc

    if _ORIGINAL:
        return
    _ORIGINAL["stacks"] = bokeh.io.doc._PATCHED_CURDOCS
    bokeh.io.doc._PATCHED_CURDOCS = CurdocStacks(bokeh.io.doc._PATCHED_CURDOCS)


def uninstall() -> None:
    import bokeh.io.doc

    if _ORIGINAL:
        bokeh.io.doc._PATCHED_CURDOCS = _ORIGINAL.pop("stacks")


def installed() -> bool:
    return bool(_ORIGINAL)
