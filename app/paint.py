"""BokehJS without its CSS lookups of plot styles (app/static/bokeh-paint.js).

The script is listed by `BokehPaint`, a component that is never shown: Panel puts
the ``__javascript__`` of every component class it knows into each page it serves,
after BokehJS, and serves the file from the installed package at its component
route (``/components/flangedyn_app.paint/BokehPaint/...``). So every way of serving
the dashboard loads it (``flangedyn serve``, ``python app/serve.py``, a plain
``panel serve app/dashboard.py``), with no static route of our own and wherever the
package is installed. Why the script exists is said at its top.
"""

from __future__ import annotations

import panel as pn


class BokehPaint(pn.custom.JSComponent):
    """Lists app/static/bokeh-paint.js for every page; never instantiated."""

    __javascript__ = ["static/bokeh-paint.js"]
    _esm = "export function render() {}"
