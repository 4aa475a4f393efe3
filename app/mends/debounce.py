"""Shorter debounce: a control's change from the browser is processed after a few
milliseconds, not Panel's 50.

What it changes (panel 1.9.6, verified; bokeh 3.9.2), per widget (`debounce`): the
widget's ``_debounce`` [ms], the delay that ``Syncable._server_change`` gives Bokeh's
``add_timeout_callback`` before it processes a change from the browser (a class
attribute, 50, with no parameter or option for it).

Why: a slider step's two messages (value, value_throttled) arrive within a few
milliseconds, and the bursts of a drag are gathered by the dashboard itself
(``FlangeApp._schedule``): Panel's 50 ms were added to every step's answer.

Upstream: docs/upstream/panel-debounce-option.md.
"""

from __future__ import annotations


def debounce(widget, ms: int) -> None:
    """Process ``widget``'s changes from the browser ``ms`` milliseconds after they come."""
    widget._debounce = ms


def debounce_of(widget) -> int:
    """The delay [ms] after which Panel processes ``widget``'s changes from the browser."""
    return widget._debounce


def panels_debounce() -> int:
    """Panel's own delay [ms], every widget's unless mended."""
    from panel.reactive import Syncable

    return Syncable._debounce
