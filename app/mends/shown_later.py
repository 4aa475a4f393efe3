"""Shown later: a column whose children below the fold are drawn once the page is.

What it changes (panel 1.9.6, verified; bokeh 3.9.2), per class of ours: `ShownLater`
(a ``pn.Column``) overrides ``layout.base.Panel._get_model`` to leave the children listed as
``later`` out of the column's first ``children`` (their models go to the page in the
column's ``tags``, so they are in the document but no view is built for them) and, on
Panel's ``onload``, gives the column all its children in one change made without
Bokeh's walk of the document (`same_models`); and ``Panel._update_model`` so that a
new list of objects given before then drops what it held back.

Why: a page's first render is what its visitor waits for, and BokehJS builds and lays
out a view for every model the layout shows before it draws any; the dashboard's
Response tab holds eight figures, four of them below the fold. Panel has no way to
draw part of a layout after the rest (its Tabs' ``dynamic`` sends a tab's models anew
at every visit). Outside a served page not yet drawn the column is an ordinary one.

Upstream: docs/upstream/panel-layout-shown-later.md.
"""

from __future__ import annotations

import panel as pn

from .same_models import same_models


class ShownLater(pn.Column):
    """`pn.Column` whose objects listed as ``later`` are drawn once the rest of the
    page is.

    A page's first render is what its visitor waits for: BokehJS builds and lays out
    a view for every model the document's layout shows before it draws any, and the
    dashboard's Response tab holds eight figures, four of them below the fold (the
    time histories, the energy). Here the column's first children leave those out:
    their models are made with the page's (on the session's build thread, as every
    other model) and go to the page in its document (in the column's ``tags``), but
    nothing shows them, so the browser builds no view for them. When the page says
    it is drawn (Panel's ``onload``), the column is given its whole list of
    children: a small message (the models are the page's already) and a few
    milliseconds of the server's loop. Outside a served page not yet drawn (a
    notebook, a tab opened later) the column is an ordinary one."""

    def __init__(self, *objects, later=(), **params):
        super().__init__(*objects, **params)
        self._later = [pn.panel(o) for o in later]
        self._held_back = {}  # root ref -> (the column's model, all its children, its tags)

    def _get_model(self, doc, root=None, parent=None, comm=None):
        model = super()._get_model(doc, root, parent, comm)
        ref = (root or model).ref["id"]
        served = doc is not None and doc.session_context is not None and comm is None
        if not served or pn.state.loaded or not self._later:
            return model
        children, tags = list(model.children), list(model.tags)
        later = [m for o, m in zip(self.objects, children) if any(o is x for x in self._later)]
        if later:
            model.update(children=[m for m in children if m not in later], tags=tags + later)
            self._held_back[ref] = (model, children, tags)
            pn.state.onload(lambda: self._show_all(ref, doc))
        return model

    def _show_all(self, ref, doc):
        held = self._held_back.pop(ref, None)
        if held is not None:  # (not if the column was given new objects since)
            model, children, tags = held
            with pn.io.hold(doc), same_models(doc):
                model.update(children=children, tags=tags)

    def _update_model(self, events, msg, root, model, doc, comm=None):
        ref = root.ref["id"]
        if "objects" in events and ref in self._held_back:  # a new list: all of it shown
            msg = {**msg, "tags": self._held_back.pop(ref)[2]}
        return super()._update_model(events, msg, root, model, doc, comm)
