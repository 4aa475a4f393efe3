"""Stranded writes sent: the page changes Panel queued for a busy websocket are
sent by the next write task, even when an earlier task cleared the queue's flag.

What it changes (panel 1.9.6, verified; bokeh 3.9.2):
``panel.io.document._dispatch_msgs(doc)``, the coroutine that writes the messages
Panel queued for a document's connections (``_WRITE_MSGS``, guarded by the flag
``_WRITE_BLOCK``), is wrapped: a task that finds messages queued and the flag clear
sets the flag, so that Panel's own code sends them instead of returning at once.

Why: when a session's websocket is busy writing, Panel queues the changes it cannot
send and starts a task to send them. A task that finishes clears the flag; a later
task that finds the flag clear returns at once, and what was queued for it stays
queued until some other change of that session comes behind it: under load, a
slider step's result then never came.

Upstream (with the measurement): docs/upstream/panel-stranded-writes.md.
"""

from __future__ import annotations

_ORIGINAL = {}


def install() -> None:
    import panel.io.document as pdoc

    if _ORIGINAL:
        return
    dispatch = pdoc._dispatch_msgs

    async def _dispatch_msgs(doc):
        if doc not in pdoc._WRITE_BLOCK and pdoc._WRITE_MSGS.get(doc):
            pdoc._WRITE_BLOCK[doc] = True
        return await dispatch(doc)
    _ORIGINAL["dispatch"] = dispatch
    pdoc._dispatch_msgs = _dispatch_msgs


def uninstall() -> None:
    import panel.io.document as pdoc

    if _ORIGINAL:
        pdoc._dispatch_msgs = _ORIGINAL.pop("dispatch")


def installed() -> bool:
    return bool(_ORIGINAL)
