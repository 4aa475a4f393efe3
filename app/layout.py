"""Rows of controls that wrap onto more lines on a narrow screen.

A `pn.Row` of stretching widgets keeps them on one line however narrow the page: on a
390 px phone a row of four number fields made the page 530 px wide, and their labels
ran into each other. A wrapping row lays them out as a row on a desk and folds them
under one another when they no longer fit at their smallest width.
"""

from __future__ import annotations

import panel as pn

#: [px] the narrowest a stretching control of a wrapping row is drawn: its label on
#: one line
MIN_WIDTH = 150
#: the row's own rules: its children wrap (Bokeh's Row is a one-line flex box), and a
#: stretching child keeps a smallest width (a rule of the row's wins over the child's
#: own ``min-width: 0``; Panel's ``min_width`` does not reach a stretching widget). A
#: child of a fixed ``width`` would make the row (and every layout around it) at least
#: as wide as all of them side by side: give it a ``max_width`` instead
WRAP = (":host { flex-wrap: wrap; row-gap: 6px; max-width: 100%; } "
        f".fd-wrap-item {{ min-width: {MIN_WIDTH}px; }}")


#: a widget's stylesheet: its label wraps in a narrow column (in presentation mode's
#: larger type too) instead of running past the widget's edge, where the column cuts
#: it or the next widget's label runs into it (Bokeh draws a label on one line)
WRAPPED_LABEL = "label { white-space: normal; }"


def wrapping_row(*objects, **params) -> pn.Row:
    """A `pn.Row` of ``objects`` that wraps, each at least `MIN_WIDTH` px wide."""
    for o in objects:
        o.css_classes = [*o.css_classes, "fd-wrap-item"]
    params.setdefault("sizing_mode", "stretch_width")
    return pn.Row(*objects, stylesheets=[WRAP], **params)
