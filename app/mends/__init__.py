"""The server's mends of Bokeh and Panel internals, one module a mend.

Each module says what it changes, why, the versions it is verified for and the
upstream report it stands in for (its text is in docs/upstream/, ready to file). Each
has ``install()`` (idempotent) and ``uninstall()`` (for the tests), and a canary test
(tests/test_mends.py) that fails when the internal it patches changes shape or the
mend stops taking effect. `install_all` is called once per server process before it
accepts a connection (app/warm.py), which logs what it installed.
"""

from __future__ import annotations

from . import decoding, refusals

#: every mend, in the order installed
MENDS = (decoding, refusals)


def install_all() -> list[str]:
    """Install every mend; their names."""
    for mend in MENDS:
        mend.install()
    return [m.__name__.rsplit(".", 1)[-1] for m in MENDS]


def uninstall_all() -> None:
    for mend in reversed(MENDS):
        mend.uninstall()
