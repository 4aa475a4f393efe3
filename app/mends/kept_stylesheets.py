"""Kept stylesheets: a live HTML pane's updates send its text, not its stylesheets again.

What it changes (panel 1.9.6, verified; bokeh 3.9.2), per class of ours: `LiveHTML`
and `LiveAlert` (``pn.pane.HTML`` and ``pn.pane.Alert``) override
``HTMLBasePane._update(ref, model)``, the method Panel calls when the pane's object
changed, to send only what the new object makes, without the ``stylesheets`` that
Panel's ``_process_param_change`` adds to it (the design's, looked up anew).

Why: a pane made before the page's template was rendered was given one set of
stylesheet models; its first update brought another (the page design's, new models
with the same addresses): Bokeh then walked the session's whole document again (0.1-0.2
s on the event loop, once for each such pane of each new session) and the browser
restyled the pane. These panes keep the stylesheets they were rendered with, as every
other component of the page does; everything else they send as before.

Upstream: docs/upstream/panel-html-update-resends-stylesheets.md.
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
