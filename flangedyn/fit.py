"""Fit a spring law (Eq. 10) to a sampled load–displacement curve.

Least squares through the origin (F(0) = 0): linear F = aδ; bilinear F = aδ for
δ ≥ 0, bδ for δ < 0 (a = tension, b = compression slope, each branch fitted on
its own); quadratic F = aδ² + bδ; cubic F = aδ³ + bδ² + cδ. A displacement may
repeat (repeated measurements); a fit needs one point more than its coefficients,
as many distinct displacements off δ = 0 as coefficients (polynomial laws) and
loads that are not all equal, else ValueError naming the law. Reports the
coefficients, R², the largest residual, and warnings where the fitted spring is
not stiff at δ = 0 or has a load maximum or minimum (a turning point of the load
curve, dF/dδ = 0: the fitted stiffness changes sign there) inside the range of
the data.

Not to be confused with the *potential barrier* of the dynamics (docs/model.md
§2, `SpringLaw.barriers`): the maximum of V, where the spring *force* f(δ)
returns to zero and past which a motion escapes. They are different points: for
a quadratic law the load maximum is at δ = −b/(2a), the barrier at −b/a
(load-curve formulation) or −b/(3a) (paper).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field

import numpy as np

from .limits import MAX_BYTES, MAX_ROWS
from .springs import SPRING_MODELS, make_spring

HEADER = ("displacement_m", "load_N")
#: model -> coefficient names, highest power first (the Eq. 10 columns)
_TERMS = {"linear": ("a",), "quadratic": ("a", "b"), "cubic": ("a", "b", "c")}


@dataclass(frozen=True)
class Fit:
    model: str
    coefficients: dict
    r2: float
    max_residual_N: float
    warnings: list = field(default_factory=list)

    def spring(self):
        return make_spring(self.model, **self.coefficients)

    def predict(self, delta) -> np.ndarray:
        return np.asarray(self.spring().load(np.asarray(delta, float)), float)

    def as_dict(self) -> dict:
        return {"model": self.model, "coefficients": self.coefficients, "r2": self.r2,
                "max_residual_N": self.max_residual_N, "warnings": list(self.warnings)}


def _check(delta, load):
    d = np.asarray(delta, dtype=float)
    f = np.asarray(load, dtype=float)
    if d.shape != f.shape or d.ndim != 1:
        raise ValueError("displacement and load must be two columns of equal length")
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(f))):
        raise ValueError("displacement and load must be finite numbers")
    if d.size > MAX_ROWS:
        raise ValueError(f"at most {MAX_ROWS} rows, got {d.size}")
    # repeated displacements (repeated measurements) are fine: least squares
    # weighs them; what a fit needs is enough *distinct* ones (`_check_enough`)
    return d, f


def _repeats(values: np.ndarray) -> str:
    """" (1e-05 m given 3 times)" for the most repeated of ``values``, or ""."""
    if values.size == 0:
        return ""
    u, counts = np.unique(values, return_counts=True)
    i = int(np.argmax(counts))
    return f" ({u[i]:g} m given {counts[i]} times)" if counts[i] > 1 else ""


def _check_enough(model: str, d: np.ndarray, f: np.ndarray, n_coef: int) -> None:
    """Refuse data that cannot determine ``model``'s ``n_coef`` coefficients and
    judge the fit: at least n_coef + 1 points (one to spare, or R² is undefined), the
    loads not all equal, and for the polynomial laws at least n_coef distinct
    displacements off δ = 0 (the bilinear branches are checked by the caller)."""
    names = "coefficient" if n_coef == 1 else "coefficients"
    if d.size < n_coef + 1:
        raise ValueError(f"too few points for a {model} fit: it has {n_coef} {names}, so it "
                         f"needs at least {n_coef + 1} points (one more than its {names}, "
                         f"to judge the fit by R²), got {d.size}")
    if model != "bilinear":
        off = d[d != 0]
        distinct = np.unique(off).size
        if distinct < n_coef:
            raise ValueError(f"too few distinct displacements for a {model} fit: its "
                             f"{n_coef} {names} need at least {n_coef} distinct "
                             f"displacements off δ = 0, got {distinct}{_repeats(off)}")
    if np.ptp(f) == 0:
        raise ValueError(f"all {f.size} loads are {f[0]:g} N: nothing to fit (R² is "
                         "undefined for a constant load)")


def fit_spring(delta, load, model: str) -> Fit:
    """Fit ``model`` to the points (δ [m], F [N]). ValueError on unusable data."""
    if model not in SPRING_MODELS:
        raise ValueError(f"model must be one of {', '.join(SPRING_MODELS)}, got {model!r}")
    d, f = _check(delta, load)
    _check_enough(model, d, f, 2 if model == "bilinear" else len(_TERMS[model]))
    warnings = []
    if model == "bilinear":
        pos, neg = d > 0, d < 0
        if not pos.any() or not neg.any():
            side = "tension (δ > 0)" if pos.any() else "compression (δ < 0)"
            raise ValueError(f"single-branch data: only {side} points; a bilinear fit "
                             "needs both a tension and a compression branch")
        kt = float(d[pos] @ f[pos] / (d[pos] @ d[pos]))
        kc = float(d[neg] @ f[neg] / (d[neg] @ d[neg]))
        coeffs = {"a": kt, "b": kc}
        pred = np.where(d >= 0, kt * d, kc * d)
        if kt <= 0 or kc <= 0:
            warnings.append("not stiff at δ = 0: a fitted slope is <= 0 "
                            f"(a = {kt:.4g}, b = {kc:.4g} N/m)")
    else:
        names = _TERMS[model]
        need = len(names)
        powers = np.arange(need, 0, -1)
        # scale δ so the columns are of order one (δ ~ 1e-5 m, δ³ ~ 1e-15)
        s = float(np.max(np.abs(d)))
        X = (d[:, None] / s) ** powers[None, :]
        sol, *_ = np.linalg.lstsq(X, f, rcond=None)
        values = sol / s ** powers
        coeffs = {n: float(v) for n, v in zip(names, values)}
        pred = X @ sol
        k0 = coeffs[names[-1]]
        if k0 <= 0:
            warnings.append(f"not stiff at δ = 0: the linear coefficient {names[-1]} = "
                            f"{k0:.4g} N/m is <= 0")
        # a turning point of the load curve, dF/dδ = 0, inside the data's range
        # (not the dynamics' escape barrier, where the force itself returns to 0)
        load = np.r_[values, 0.0]
        deriv = np.polyder(load)
        for r in np.roots(deriv) if deriv.size > 1 else []:
            if abs(r.imag) < 1e-12 * max(1.0, abs(r.real)) and d.min() <= r.real <= d.max():
                x = float(r.real)
                curv = float(np.polyval(np.polyder(deriv), x)) if deriv.size > 1 else 0.0
                kind = ("load maximum" if curv < 0 else "load minimum" if curv > 0
                        else "stiffness turning point")
                warnings.append(f"{kind} inside the data: dF/dδ = 0 at δ = {x:.4g} m, "
                                f"F = {float(np.polyval(load, x)):.4g} N (the fitted stiffness "
                                "changes sign there)")
        if not (d > 0).any() or not (d < 0).any():
            side = "tension" if (d > 0).any() else "compression"
            warnings.append(f"single-branch data: only {side}; the fit says nothing "
                            "about the other side")
    resid = f - pred
    ss = float(np.sum((f - f.mean()) ** 2))
    r2 = 1.0 - float(resid @ resid) / ss if ss > 0 else float("nan")
    return Fit(model, coeffs, r2, float(np.max(np.abs(resid))), warnings)


def read_curve_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a ``displacement_m,load_N`` file; ValueError naming the line on anything
    unusable (see `parse_curve_csv`)."""
    try:
        with open(path, "rb") as fh:
            # a size cap before parsing: /dev/zero or a huge file must not be read
            data = fh.read(MAX_BYTES + 1)
    except OSError as e:
        raise ValueError(f"cannot read {path}: {e.strerror}") from None
    if len(data) > MAX_BYTES:
        raise ValueError(f"{path} is larger than {MAX_BYTES // 1_000_000} MB: not a "
                         f"load–displacement CSV of at most {MAX_ROWS} rows")
    return parse_curve_csv(data)


def parse_curve_csv(text: str | bytes) -> tuple[np.ndarray, np.ndarray]:
    """Parse the text (or bytes, e.g. an upload) of a ``displacement_m,load_N`` CSV."""
    if isinstance(text, bytes):
        text = text.decode("utf-8-sig", errors="replace")
    try:
        rows = list(csv.reader(io.StringIO(text)))
    except csv.Error as e:   # binary or malformed: one message, never the bytes
        raise ValueError(f"not a CSV file ({e.__class__.__name__}: {str(e)[:60]})") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise ValueError("empty file: expected the header displacement_m,load_N")
    head = tuple(c.strip() for c in rows[0])
    if head != HEADER:
        raise ValueError(f"header must be {','.join(HEADER)}, got {','.join(head)}")
    body = rows[1:]
    if not body:
        raise ValueError("no data rows after the header")
    if len(body) > MAX_ROWS:
        raise ValueError(f"at most {MAX_ROWS} data rows, got {len(body)}")
    d = np.empty(len(body))
    f = np.empty(len(body))
    for i, r in enumerate(body, start=2):
        if len(r) != 2 or any(c.strip() == "" for c in r):
            raise ValueError(f"line {i}: missing value (expected two numbers), got {','.join(r)!r}")
        try:
            d[i - 2], f[i - 2] = float(r[0]), float(r[1])
        except ValueError:
            raise ValueError(f"line {i}: not a number: {','.join(r)!r}") from None
        if not (math.isfinite(d[i - 2]) and math.isfinite(f[i - 2])):
            raise ValueError(f"line {i}: not a finite number: {','.join(r)!r}")
    return _check(d, f)
