"""What kind of motion it is (docs/model.md §10): `classify` reads periodic,
quasi-periodic or chaotic off a Poincaré section and, when it needs one, the
largest Lyapunov exponent."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .exponents import Lyapunov
from .sections import DISTINCT_RTOL, MIN_RETURNS, PERIODIC_MAX_POINTS, PoincareSection


#: what `classify` can answer
CLASSES = ("periodic", "quasi-periodic", "chaotic", "undetermined")


@dataclass(frozen=True)
class Classification:
    """``kind`` (one of `CLASSES`) and the reason, in one sentence."""

    kind: str
    reason: str


def needs_lyapunov(section: PoincareSection) -> bool:
    """Whether `classify` needs a Lyapunov exponent for this section: enough returns,
    too many distinct points for a periodic motion."""
    n = section.n_returns
    if not section.result.ok or section.system.damping > 0 or n < MIN_RETURNS:
        return False
    return not section.n_distinct() <= min(PERIODIC_MAX_POINTS, n // 2)


def classify(section: PoincareSection, lyap: Lyapunov | None = None) -> Classification:
    """Periodic, quasi-periodic, chaotic or undetermined (docs/model.md §10).

    The rule, in order:

    1. **undetermined** if the motion escaped or failed, is damped (it decays to
       rest: nothing to classify), or returned fewer than `MIN_RETURNS` (16)
       times;
    2. **periodic** if the returns fall on at most ``min(16, n/2)`` distinct points
       (to `DISTINCT_RTOL` = 1e-9 of the amplitude): each is revisited;
    3. otherwise the largest Lyapunov exponent ``lyap`` of the same motion
       decides, against the finite-time exponent a regular motion's linear
       separation can show over the same time, ``b = ln(1 + 2π f t)/t``
       (`regular_bound`): **quasi-periodic** if λ ≤ b (many points on closed
       curves, zero exponent); **chaotic** if λ ≥ 3b and the spread over the last
       half is below λ/2 (a clearly positive, settled exponent); **undetermined**
       otherwise (run longer), or without ``lyap``.
    """
    n = section.n_returns
    r = section.result
    if not r.ok:
        return Classification("undetermined", f"the motion did not run its course ({r.status}: "
                              f"{r.message})")
    if section.system.damping > 0:
        return Classification("undetermined", "a damped motion decays to rest: the "
                              "classification is for the undamped model")
    if n < MIN_RETURNS:
        return Classification("undetermined", f"{n} returns to the {section.section} section, "
                              f"fewer than {MIN_RETURNS}: lengthen t_end"
                              + (" or take another section" if n == 0 else ""))
    k = section.n_distinct()
    if k <= min(PERIODIC_MAX_POINTS, n // 2):
        return Classification("periodic", f"{n} returns fall on {k} distinct point"
                              f"{'s' if k > 1 else ''} (to {DISTINCT_RTOL:g} of the amplitude)")
    if lyap is None or not math.isfinite(lyap.lambda_per_s):
        return Classification("undetermined", f"{k} distinct points of {n} returns, and no "
                              "Lyapunov exponent to tell quasi-periodic from chaotic")
    lam, b, spread = lyap.lambda_per_s, lyap.regular_bound_per_s, lyap.spread_per_s
    what = (f"{k} distinct points of {n} returns; largest Lyapunov exponent {lam:.3g} 1/s "
            f"(spread {spread:.2g}) against {b:.2g} 1/s for a regular motion over "
            f"{lyap.t_reached:g} s")
    if lam <= b:
        return Classification("quasi-periodic", what + ": zero exponent")
    if lam >= 3 * b and spread < 0.5 * lam:
        return Classification("chaotic", what + ": positive exponent")
    return Classification("undetermined", what + ": not clearly positive; lengthen t_end")
