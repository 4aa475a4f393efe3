"""Reproduce the article's dynamics part (Figs. 11-33) and judge its claims.

Every claim the article makes in its sections 5-8 is one `Claim` in `CLAIMS`: an id,
the figure it is about, what the article says and a check that *computes* the
verdict from simulations of the article's parameter sets (`flangedyn.presets`),
each time it runs: zones visited, the axial ratio ``max|u| / (L max|θ|)``,
frequency fits, Poincaré return counts and Lyapunov exponents
(`flangedyn.dynamics.poincare`, `lyapunov`, `classify`), predictability horizons,
thresholds found by bisection. Change a
preset and the verdicts follow; nothing here is typed in.

``claims(quick=False)`` is the list of judged claims (cached per process) that the
dashboard reads; ``write_report(out, quick=False)`` writes the self-contained
``index.html``, the figures (PNG and SVG, matplotlib, no browser) and
``claims.json``; ``add_arguments``/``run`` are the ``flangedyn reproduce`` command,
this module's own job. The rest lives in `flangedyn.report`, one module a job;
its names are importable from here too (``flangedyn.reproduce.claims()``).

Verdicts are ``holds``, ``holds-partly``, ``does-not-hold`` and ``cannot-tell``.
Where a verdict depends on the spring-force formulation (``paper`` vs
``load-curve``, docs/model.md §2) both are computed and the ``why`` says so; the
headline is the preset's own formulation (``paper``: what the article's figures
were computed with). Where the article and the equations part ways
(docs/model.md §8) the verdict shows what the equations give.

References: the article's sections 5-8, Figs. 12-33; docs/model.md §§5, 8, 9.
"""

from __future__ import annotations

import os
import sys
import time

# the report's public names, importable from here as they always were
from .report import (CLAIMS, CLAIMS_BY_ID, DEPENDS, FIGURES, FIRST, FREQ_SPREAD, FULL, G12, G13,
                     G17, G22, G26, G30, G_ALL, G_MODEL, GROUPS, MIRROR, PROPORTIONAL, QUICK,
                     RUN_SECONDS, SECOND, THETA_DOT_MIN, THIRD, VERDICT_COLORS, VERDICTS,
                     VISIBLE, ZERO, ZONE_COLORS, I, II, III, IV, Claim, Context, Figure, Outcome,
                     Settings, bisect, claims, evaluate, evaluate_all, render_html, write_report)

__all__ = [
    "DEPENDS", "FREQ_SPREAD", "FULL", "MIRROR", "PROPORTIONAL", "QUICK", "RUN_SECONDS",
    "THETA_DOT_MIN", "VERDICTS", "VISIBLE", "ZERO", "Claim", "Context", "Outcome",
    "Settings", "bisect", "FIGURES", "FIRST", "GROUPS", "SECOND", "THIRD", "VERDICT_COLORS",
    "ZONE_COLORS", "Figure", "claims", "evaluate", "evaluate_all", "render_html",
    "write_report", "CLAIMS", "CLAIMS_BY_ID", "G12", "G13", "G17", "G22", "G26", "G30",
    "G_ALL", "G_MODEL", "I", "II", "III", "IV", "add_arguments", "run",
]


def add_arguments(parser) -> None:
    """The ``flangedyn reproduce`` flags."""
    parser.add_argument("--out", required=True,
                        help="directory for index.html, figures/ and claims.json")
    parser.add_argument("--quick", action="store_true",
                        help="shorter runs and coarser scans (CI, ~10 s)")


def run(args) -> int:
    """Write the report; print where and the verdict counts. Bad --out: ValueError."""
    t0 = time.perf_counter()
    items = write_report(args.out, quick=args.quick,
                         log=lambda m: print(f"reproduce: {m}", file=sys.stderr))
    counts = ", ".join(f"{sum(c['verdict'] == v for c in items)} {v}" for v in VERDICTS)
    print(f"{len(items)} claims: {counts}")
    print(f"wrote {os.path.join(args.out, 'index.html')} in {time.perf_counter() - t0:.1f} s")
    return 0
