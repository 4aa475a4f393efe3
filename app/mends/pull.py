"""The whole document serialised beside the loop: a page's first message (a
``PULL-DOC-REQ``) is answered from a thread, not on the event loop.

What it changes (bokeh 3.9.2, verified; panel 1.9.6):
``bokeh.server.session.ServerSession._handle_pull``, the handler of a connection's
``PULL-DOC-REQ``, is replaced by the same reply made in an executor of its own (one
thread), under the document's lock as Bokeh's other handlers are
(``bokeh.server.session._needs_document_lock``).

Why: the first message of a page's websocket asks for the whole document, whose
serialisation is a fifth of a page's build: on the loop, every other session, the
/liveness check and new requests waited for it.

Upstream (with the measurement): docs/upstream/bokeh-pull-beside-the-loop.md.
"""

from __future__ import annotations

_ORIGINAL = {}


def install() -> None:
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    from bokeh.server.session import ServerSession, _needs_document_lock

    if _ORIGINAL:
        return
    puller = ThreadPoolExecutor(max_workers=1, thread_name_prefix="flangedyn-pull")

    @_needs_document_lock
    async def _handle_pull(self, message, connection):
        return await asyncio.get_running_loop().run_in_executor(
            puller, connection.protocol.create, "PULL-DOC-REPLY", message.header["msgid"],
            self.document)
    _ORIGINAL.update(handle_pull=ServerSession._handle_pull, puller=puller)
    ServerSession._handle_pull = _handle_pull


def uninstall() -> None:
    from bokeh.server.session import ServerSession

    if _ORIGINAL:
        ServerSession._handle_pull = _ORIGINAL.pop("handle_pull")
        _ORIGINAL.pop("puller").shutdown(wait=False)


def installed() -> bool:
    return bool(_ORIGINAL)
