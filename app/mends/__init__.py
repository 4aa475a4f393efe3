"""Every change the dashboard makes to internals of Panel, Bokeh, BokehJS and
Tornado, one module a mend; no other module of the app names a private attribute of
those libraries (tests/test_private_names.py).

Each module says what it changes, why, the versions it is verified for and the
upstream report it stands in for (its text, with the measurements, is in
docs/upstream/, ready to file), and has a canary test in tests/test_mends.py that
fails when the internal it patches changes shape or the mend stops taking effect.

Two kinds:

- process-wide mends, with ``install()`` (idempotent), ``uninstall()`` (for the
  tests) and ``installed()``: `MENDS`, installed by every served page's first session
  (`install_all`, from app/serve.py's ``mend_the_server``), and `SERVER_MENDS`, the
  pages built beside the loop and made ahead, installed by ``flangedyn serve``'s
  warm-up only (app/warm.py), which logs every mend installed, by name;
- mends of one object, a function that changes that object only and nothing else:
  `PER_OBJECT` (a widget's debounce and held changes, a change without Bokeh's walk
  of the document, freeing a page built outside a session, BokehJS's paint script);
- classes of ours that override a private method of a Panel class: `SUBCLASSES`
  (live HTML panes that keep their stylesheets, a column drawn in two steps, the
  upload bounded while it streams).
"""

from __future__ import annotations

from . import (curdocs, debounce, decoding, discard, held_changes, kept_stylesheets,
               local_styles, nodelay, page_css, pages_ahead, paint, pull, refusals,
               same_models, shown_later, stranded_writes, upload)

#: process-wide mends every served page needs, in the order installed
MENDS = (decoding, refusals, nodelay, stranded_writes, local_styles, page_css)
#: process-wide mends of ``flangedyn serve`` only (pages_ahead installs the other two)
SERVER_MENDS = (curdocs, pull, pages_ahead)
#: mends applied to one object at a time
PER_OBJECT = (debounce, held_changes, same_models, discard, paint)
#: classes of ours that override a method of Panel's (their objects are mended)
SUBCLASSES = (kept_stylesheets, shown_later, upload)


def name(mend) -> str:
    return mend.__name__.rsplit(".", 1)[-1]


def install_all(server: bool = False) -> list[str]:
    """Install every process-wide mend (`MENDS`; with ``server``, `SERVER_MENDS` too);
    the names of those installed."""
    for mend in MENDS + (SERVER_MENDS if server else ()):
        mend.install()
    return installed()


def installed() -> list[str]:
    """The names of the process-wide mends installed."""
    return [name(m) for m in MENDS + SERVER_MENDS if m.installed()]


def uninstall_all() -> None:
    for mend in reversed(MENDS + SERVER_MENDS):
        mend.uninstall()


def summary() -> str:
    """The start-up log's line: the process-wide mends installed, the per-object ones
    and the mended classes."""
    return (f"mends installed: {', '.join(installed()) or 'none'}; "
            f"per object: {', '.join(name(m) for m in PER_OBJECT)}; "
            f"classes: {', '.join(name(m) for m in SUBCLASSES)}")
