"""Discard a page built outside a session: Panel's records of its components and
template are dropped, and the document destroyed as a session's end would.

What it changes (panel 1.9.6, verified; bokeh 3.9.2), per document (`discard`): it
reads ``panel.io.state.state._views`` (each component's rendered roots) and calls
each component's ``_cleanup(root)`` for the document's and drops its record, pops
``state._templates[doc]``, and destroys the document with
``panel.io.document._destroy_document``, as Panel's session end does.

Why: the server's warm-up (app/warm.py) and the tests build pages with no session;
nothing frees them, and Panel's records keep every model of them alive for the
life of the process. Panel has no public call to free a document it served.

Upstream: docs/upstream/panel-free-a-document.md.
"""

from __future__ import annotations


def discard(doc) -> None:
    """Free ``doc``, a page built outside a session (no session's end will)."""
    from panel.io.document import _destroy_document
    from panel.io.state import state

    for ref, (viewable, root, root_doc, _) in list(state._views.items()):
        if root_doc is doc:
            viewable._cleanup(root)
            state._views.pop(ref, None)  # (Panel's session end drops them too)
    state._templates.pop(doc, None)
    doc.destroy = lambda session=None: _destroy_document(doc, session)  # as Panel does
    doc.destroy(None)


def kept(doc) -> int:
    """How many of Panel's records still hold ``doc`` (0 once discarded)."""
    from panel.io.state import state

    return (sum(1 for v in state._views.values() if v[2] is doc)
            + (doc in state._templates))
