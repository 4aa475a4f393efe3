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
