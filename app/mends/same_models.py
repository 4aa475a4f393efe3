"""Same models: changes of a document that only move its models about do not make
Bokeh walk its whole model graph.

What it changes (bokeh 3.9.2, verified; panel 1.9.6), per change (`same_models`):
the document's ``DocumentModelManager._freeze_count`` is held up for the change, so
that ``invalidate()`` (called at each model that gains references) does not
``recompute()``; and, unlike the public ``doc.models.freeze()``, the count is let
down without a recompute at the end.

Why: a column given back children it held in its tags (shown_later.py's ShownLater)
changes no set of models, yet Bokeh walked the dashboard's whole document (some 670
models) on the server's loop at each such change, to find nothing new. Only for
changes that add or drop no model: one that did would leave the document's set of
models wrong.

Upstream (with the measurement): docs/upstream/bokeh-freeze-without-recompute.md.
"""

from __future__ import annotations

import contextlib


@contextlib.contextmanager
def same_models(doc):
    """Changes of ``doc`` that leave its set of models as it is (models moved from
    one property to another), made without Bokeh's walk of the whole document."""
    models = doc.models
    models._freeze_count += 1
    try:
        yield
    finally:
        models._freeze_count -= 1
