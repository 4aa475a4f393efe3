"""BokehJS paints without its CSS lookups of plot styles (static/bokeh-paint.js).

What it changes (bokeh 3.9.2 / BokehJS 3.9.2, verified; panel 1.9.6): in the browser,
``VisualProperties.prototype._get_css_value`` of BokehJS's ``core/visuals/visual``
module returns "" (no ``--bk-*`` variable), so every visual property is read from
its model. The script leaves BokehJS as it is when the module or the method is not
there, and sets ``window.__fdCssVisualsOff`` when it took effect.

Why: BokehJS reads every visual property of every glyph, axis and annotation first
from the CSS cascade (getComputedStyle), and each such read after a DOM change makes
the browser recompute the page's styles; this page changes its DOM between the
paints of its eight plots. The dashboard defines no ``--bk-*`` variable (nor do
Panel's or Bokeh's stylesheets), so the lookup always fell through to the model.

How it gets to the page: `BokehPaint`, a component that is never shown, lists the
script; Panel puts the ``__javascript__`` of every component class it knows into
each page it serves, after BokehJS, and serves the file from the installed package
at its component route, so every way of serving the dashboard loads it.

Upstream (with the measurement): docs/upstream/bokehjs-css-visual-lookups.md
(bokeh/bokeh#15286).
"""

from __future__ import annotations

import pathlib

import panel as pn

#: the script, beside this module (package data)
SCRIPT = pathlib.Path(__file__).resolve().parent / "static" / "bokeh-paint.js"
#: the BokehJS method the script replaces
METHOD = "_get_css_value"


class BokehPaint(pn.custom.JSComponent):
    """Lists static/bokeh-paint.js for every page; never instantiated."""

    __javascript__ = ["static/bokeh-paint.js"]
    _esm = "export function render() {}"
