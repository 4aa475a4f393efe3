"""Held changes: what a change from the browser to a widget causes is sent to the
page as one message.

What it changes (panel 1.9.6, verified; bokeh 3.9.2), per widget (`hold_changes`):
the widget's ``_change_event(doc)``, where Panel handles what the browser changed
(``Syncable._change_coroutine`` and ``_schedule_change`` call it), is wrapped in
``panel.io.hold(doc)``.

Why: a slider step sets its parameter, whose watchers each change the page (the
paired entry's value, the URL's query, the badge). Panel sends each change as a
message of its own, and Bokeh serialises each message against every model of the
session's document; held, they are one. Panel offers no public hook for it.

Upstream (with the measurement): docs/upstream/panel-hold-browser-changes.md.
"""

from __future__ import annotations


def hold_changes(widget) -> None:
    """Hold (``pn.io.hold``) the page's changes that a browser change of ``widget``
    causes, and send them as one message."""
    from panel.io import hold

    change = widget._change_event

    def held_change(doc):
        with hold(doc):
            change(doc)
    widget._change_event = held_change


def held(widget) -> bool:
    """``widget``'s browser changes are held."""
    return getattr(widget._change_event, "__name__", "") == "held_change"
