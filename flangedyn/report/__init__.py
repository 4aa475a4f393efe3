"""The article's dynamics part (Figs. 11-33) reproduced, and its claims judged.

One module a job: `cases` (verdicts, settings, the `Context` a check runs the
cases in, the `Claim`, shared measurements), `checks` (the checks themselves),
`registry` (`CLAIMS`: every claim as data), `judge` (`evaluate`, and `claims()`
cached per process), `figures` (matplotlib, no browser) and `page` (the HTML
report and `write_report`). ``flangedyn reproduce`` is `flangedyn.reproduce`,
which re-exports these names too. This ``__init__`` only re-exports.
"""

from __future__ import annotations

from .cases import (DEPENDS, FREQ_SPREAD, FULL, MIRROR, PROPORTIONAL, QUICK, RUN_SECONDS,
                    THETA_DOT_MIN, VERDICTS, VISIBLE, ZERO, Claim, Context, Outcome, Settings,
                    bisect)
from .figures import (FIGURES, FIRST, GROUPS, SECOND, THIRD, VERDICT_COLORS, ZONE_COLORS,
                      Figure)
from .judge import claims, evaluate, evaluate_all
from .page import render_html, write_report
from .registry import (CLAIMS, CLAIMS_BY_ID, G12, G13, G17, G22, G26, G30, G_ALL, G_MODEL, I,
                       II, III, IV)

__all__ = [
    "DEPENDS", "FREQ_SPREAD", "FULL", "MIRROR", "PROPORTIONAL", "QUICK", "RUN_SECONDS",
    "THETA_DOT_MIN", "VERDICTS", "VISIBLE", "ZERO", "Claim", "Context", "Outcome", "Settings",
    "bisect", "FIGURES", "FIRST", "GROUPS", "SECOND", "THIRD", "VERDICT_COLORS", "ZONE_COLORS",
    "Figure", "claims", "evaluate", "evaluate_all", "render_html", "write_report", "CLAIMS",
    "CLAIMS_BY_ID", "G12", "G13", "G17", "G22", "G26", "G30", "G_ALL", "G_MODEL", "I", "II",
    "III", "IV",
]
