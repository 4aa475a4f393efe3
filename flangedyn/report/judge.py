"""Judging the claims: `evaluate` one (in both spring-force formulations where it
depends on them), `evaluate_all`, and `claims()`, the judged list computed once per
process and setting that the dashboard and the report both read."""

from __future__ import annotations

import copy
import threading

import numpy as np

from .. import presets as _presets
from ..analysis import json_safe
from ..springs import FORMULATIONS
from .cases import Claim, Context, FULL, Outcome, QUICK, VERDICTS
from .registry import CLAIMS


def _polynomial_cases(ctx: Context, claim: Claim) -> bool:
    names = claim.presets or (claim.preset,)
    return any(ctx.preset(n).model in ("quadratic", "cubic") for n in names if n in ctx.presets)


def evaluate(claim: Claim, ctx: Context) -> dict:
    """Judge one claim: a dict with ``id, figure, article_says, computed, verdict,
    why`` and ``preset``, ``presets``, ``group``."""
    try:
        main = claim.check(ctx)
    except ValueError as e:   # a refused or invalid case: say so, never guess
        main = Outcome("cannot-tell", f"the case could not be run: {e}.", {})
    own = ctx.preset(claim.preset).formulation if claim.preset in ctx.presets else None
    computed = {"formulation": own, **main.computed}
    why = main.why
    if claim.formulations and _polynomial_cases(ctx, claim):
        other = next(f for f in FORMULATIONS if f != own)
        try:
            alt = claim.check(ctx.with_formulation(other))
        except ValueError as e:
            alt = Outcome("cannot-tell", f"the case could not be run: {e}.", {})
        computed["other_formulation"] = {"formulation": other, "verdict": alt.verdict,
                                         "why": alt.why, **alt.computed}
        if alt.verdict != main.verdict:
            why = (why.rstrip(".") + f"; in the {other} formulation the verdict is "
                   f"{alt.verdict} instead ({alt.why.rstrip('.')}).")
    if main.verdict not in VERDICTS:
        raise RuntimeError(f"claim {claim.id}: unknown verdict {main.verdict!r}")
    return {"id": claim.id, "figure": claim.figure, "article_says": claim.article_says,
            "computed": json_safe(_plain(computed)), "verdict": main.verdict, "why": why,
            "preset": claim.preset, "presets": list(claim.presets or (claim.preset,)),
            "group": claim.group}


def _plain(x):
    """numpy scalars and arrays to Python, sets to sorted lists (for JSON)."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, set):
        return sorted(_plain(v) for v in x)
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    return x


def evaluate_all(ctx: Context, claims_list=None) -> list[dict]:
    return [evaluate(c, ctx) for c in (CLAIMS if claims_list is None else claims_list)]


_CACHE: dict[bool, list[dict]] = {}
_LOCK = threading.Lock()


def _judged(quick: bool, ctx: Context | None = None) -> list[dict]:
    with _LOCK:
        if quick not in _CACHE:
            if ctx is None:
                ctx = Context(_presets.PRESETS, QUICK if quick else FULL)
            _CACHE[quick] = evaluate_all(ctx)
        return copy.deepcopy(_CACHE[quick])


def claims(quick: bool = False) -> list[dict]:
    """The judged claims (`CLAIMS`, evaluated on `flangedyn.presets.PRESETS`), computed
    once per process and setting (``claims.cache_clear()`` forgets them): a list of
    dicts with ``id, figure, article_says, computed, verdict, why, preset, presets,
    group``."""
    return _judged(bool(quick))


claims.cache_clear = _CACHE.clear   # type: ignore[attr-defined]
