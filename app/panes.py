"""Panes that the page updates with every result (the summary, the badges, notes).

A Panel HTML pane sends every one of its properties at each update, its stylesheets
among them. A component made before the page's template was rendered was given one
set of stylesheet models; its first update brings another (the page design's,
new models with the same addresses): Bokeh then walks the session's whole document
again (0.1-0.2 s on the event loop, once for each such pane of each new session)
and the browser restyles the pane. These panes keep the stylesheets they were
rendered with, as every other component of the page does; everything else they send
as before.
"""

from __future__ import annotations

import panel as pn

from flangedyn_app.mends.same_models import same_models


class _KeepStylesheets:
    # HTMLBasePane._update without its "stylesheets" (and without its streaming of
    # text, which these panes do not use: enable_streaming stays False)
    def _update(self, ref, model):
        # called when the pane's object changed: only the text it makes can differ
        # (the other parameters are sent by their own watchers); the design's
        # stylesheets are not looked up again
        assert not self.enable_streaming, "a live pane sends its whole text"
        props = self._process_param_change({"object": self.object})
        props.pop("stylesheets", None)
        model.update(**props)


class LiveHTML(_KeepStylesheets, pn.pane.HTML):
    """`pn.pane.HTML` whose updates leave its stylesheets as rendered."""


class LiveAlert(_KeepStylesheets, pn.pane.Alert):
    """`pn.pane.Alert` whose updates leave its stylesheets as rendered."""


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
