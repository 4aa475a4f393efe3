"""Measured time histories: read them, estimate a damping ratio from their decay,
and give the simulated quantity to set beside them.

The CSV has a header ``t`` and one of ``u`` [m], ``theta`` [rad], ``u_ddot``
[m/s²] or ``theta_ddot`` [rad/s²] (an accelerometer), SI units, ≤ 100 000 rows
and ≤ 8 MB (`flangedyn.limits`), times strictly increasing.
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np

from .limits import MAX_BYTES, MAX_ROWS

QUANTITIES = {"u": "m", "theta": "rad", "u_ddot": "m/s²", "theta_ddot": "rad/s²"}
#: at most this much of a bad line is quoted back
QUOTE = 60


def _quote(row) -> str:
    text = ",".join(row)
    return repr(text if len(text) <= QUOTE else text[:QUOTE] + "…")


def csv_text(data: str | bytes, what: str) -> str:
    """The text of an uploaded or read CSV, refused (ValueError, one line, none of
    its content) when it is larger than `MAX_BYTES` or binary."""
    if len(data) > MAX_BYTES:
        raise ValueError(f"{what} is larger than {MAX_BYTES // 1_000_000} MB: not a CSV of "
                         f"at most {MAX_ROWS} rows")
    if isinstance(data, bytes):
        if b"\0" in data:
            raise ValueError(f"{what} is not a CSV text file (it holds binary data)")
        data = data.decode("utf-8-sig", errors="replace")
    elif "\0" in data:
        raise ValueError(f"{what} is not a CSV text file (it holds binary data)")
    return data


def csv_rows(text: str | bytes, header: str) -> list[list[str]]:
    """The non-blank rows of a CSV text (or bytes); ValueError for a file that is
    binary, malformed (one message, none of the content) or empty (saying the
    ``header`` expected)."""
    text = csv_text(text, "the file")
    try:
        rows = [r for r in csv.reader(io.StringIO(text)) if any(c.strip() for c in r)]
    except csv.Error as e:
        raise ValueError(f"not a CSV file ({type(e).__name__})") from None
    if not rows:
        raise ValueError(f"empty file: expected a header {header}")
    return rows


def parse_measured_csv(text: str | bytes) -> tuple[str, np.ndarray, np.ndarray]:
    """(quantity, t, values) from the CSV text (or bytes, e.g. an upload);
    ValueError naming the line, or the problem with the whole file, and never more
    than a short quote of it."""
    rows = csv_rows(text, "t,<quantity>")
    head = [c.strip() for c in rows[0]]
    if len(head) != 2 or head[0] != "t" or head[1] not in QUANTITIES:
        raise ValueError(f"header must be t and one of {', '.join(QUANTITIES)}, "
                         f"got {_quote(head)}")
    body = rows[1:]
    if len(body) < 8:
        raise ValueError(f"at least 8 data rows needed, got {len(body)}")
    if len(body) > MAX_ROWS:
        raise ValueError(f"at most {MAX_ROWS} data rows, got {len(body)}")
    t = np.empty(len(body))
    x = np.empty(len(body))
    for i, r in enumerate(body, start=2):
        try:
            t[i - 2], x[i - 2] = float(r[0]), float(r[1])
        except (ValueError, IndexError):
            raise ValueError(f"line {i}: expected two numbers, got {_quote(r)}") from None
        if not (math.isfinite(t[i - 2]) and math.isfinite(x[i - 2])):
            raise ValueError(f"line {i}: not a finite number: {_quote(r)}")
    if np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0)) + 3
        raise ValueError(f"line {i}: times must increase strictly")
    return head[1], t, x


def estimate_damping_ratio(t, x) -> dict:
    """Damping ratio ζ from the decay of the peaks of an oscillation.

    The positive peaks ``A_k`` at ``t_k`` decay like ``exp(−σ t)``; a straight-line
    fit of ``ln A_k`` gives σ, the peak spacing the damped frequency ω_d, and
    ``ζ = σ / √(σ² + ω_d²)`` (the logarithmic decrement, over all the peaks).
    Returns ζ, σ [1/s], f_d [Hz], the number of peaks, or ζ None with a reason.
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    i = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]) & (x[1:-1] > 0)) + 1
    if i.size < 3:
        return {"zeta": None, "sigma": None, "f_d_hz": None, "peaks": int(i.size),
                "reason": "fewer than 3 positive peaks: no decay to measure"}
    tp, ap = t[i], x[i]
    # refine each peak by a parabola through its three samples
    for j, k in enumerate(i):
        y0, y1, y2 = x[k - 1], x[k], x[k + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            p = 0.5 * (y0 - y2) / den
            h = 0.5 * (t[k + 1] - t[k - 1])
            tp[j] = t[k] + p * h
            ap[j] = y1 - 0.25 * (y0 - y2) * p
    slope, _ = np.polyfit(tp, np.log(ap), 1)
    sigma = -slope
    wd = 2 * math.pi / float(np.mean(np.diff(tp)))
    zeta = sigma / math.hypot(sigma, wd)
    return {"zeta": float(zeta), "sigma": float(sigma), "f_d_hz": wd / (2 * math.pi),
            "peaks": int(i.size), "reason": ""}


def model_acceleration(result, quantity: str) -> np.ndarray:
    """The simulated counterpart of a measured acceleration: ü [m/s²] for
    ``quantity == "u_ddot"``, θ̈ [rad/s²] for ``"theta_ddot"``, at ``result.t``.

    From the equations of motion of `flangedyn.System` (its docstring), with each
    spring's force and its damper's: ``m ü = −(f1 + f2)``, ``J θ̈ = −L (f1 − f2)``,
    ``fi = f(δi) + c δ̇i``.
    """
    if quantity not in ("u_ddot", "theta_ddot"):
        raise ValueError(f"quantity must be u_ddot or theta_ddot, got {quantity!r}")
    s = result.system
    f1 = s.force(result.delta1) + s.damping * result.delta_dot1
    f2 = s.force(result.delta2) + s.damping * result.delta_dot2
    if quantity == "u_ddot":
        return -(f1 + f2) / s.m
    return -s.L * (f1 - f2) / s.J
