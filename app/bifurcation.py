"""The Studies tab's bifurcation-style diagram and its linked HoloViews views.

The diagram: for each run of a one-parameter study, δ1 at each upward crossing of
δ2 = 0 (the Poincaré section of `flangedyn.dynamics.poincare`), drawn against the
swept value, so that a periodic motion is a few dots above its value, a
quasi-periodic one a line and a chaotic one a smear. The sections are computed on
local worker processes like a sweep (`flangedyn.sweep`'s warm, niced workers, the
same cancel and progress), each run bounded before it starts.

`StudyPlots` draws a study as HoloViews objects: one `hv.Dataset` of the sweep
table (a ``run`` column numbering the rows) feeds the map or the metric curves,
and the diagram's points carry the same ``run``; `hv.link_selections` (in
``index_cols=["run"]`` mode) selects the same runs in every view, and a `Tap`
stream on any of them loads that run's case. HoloViews is imported only when a
study is first drawn (never at module import: a session that never opens the
Studies tab never pays for it).
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import NamedTuple

import numpy as np

from flangedyn.analysis import natural_frequencies_hz
from flangedyn.dynamics import poincare, poincare_cost
from flangedyn.params import build
from flangedyn.sweep import UNITS, Vary
from flangedyn.system import State

#: Poincaré returns per run of the diagram by default, and the most allowed
RETURNS = 500
MAX_RETURNS = 5000
#: estimated solver seconds (`flangedyn.dynamics.poincare_cost`, summed over the runs)
#: above which a diagram is refused before it starts
BUDGET_SECONDS = 120.0
#: a run looks for its returns over at most this many periods of its slowest mode
#: per return (a motion that stops crossing, e.g. a damped one, ends there)
_LOOK_PERIODS = 4.0
#: at most this many continuations of one run to collect its returns
_MAX_PIECES = 8


class Derived(NamedTuple):
    """A swept ratio that is not a parameter itself: the parameter it sets, how
    (``to(value, base)``), and the parameters it depends on (which cannot vary
    beside it)."""

    label: str
    sets: str
    to: Callable[[float, dict], float]
    depends: tuple[str, ...]


#: the ratios a study can sweep besides `flangedyn.sweep.NUMERIC`
DERIVED = {
    "b/a": Derived("k−/k+ = b/a (compression over tension stiffness) [-]", "b",
                   lambda r, p: r * float(p["a"]), ("a", "b")),
    "mL²/J": Derived("mL²/J (1: uncoupled) [-]", "J",
                     lambda r, p: float(p["m"]) * float(p["L"]) ** 2 / r, ("m", "L", "J")),
}


def label(name: str) -> str:
    """The axis label of a swept quantity."""
    if name in DERIVED:
        return DERIVED[name].label
    return f"{name} [{UNITS.get(name, '')}]"


def expand(names: Sequence[str], values: Sequence[Sequence[float]], base: dict) -> list[Vary]:
    """The `Vary` list a sweep runs for the swept ``names`` (ratios of `DERIVED`
    become the parameter they set). ValueError for a ratio beside what it depends on,
    or one that sets a non-positive parameter."""
    out = []
    for name, vals in zip(names, values):
        d = DERIVED.get(name)
        if d is None:
            out.append(Vary(name, tuple(vals)))
            continue
        others = [n for n in names if n != name]
        clash = [n for n in others
                 if n in d.depends or (n in DERIVED and DERIVED[n].sets in d.depends)]
        if clash:
            raise ValueError(f"{name} cannot be varied together with {clash[0]}")
        if d.sets == "b" and base.get("model") != "bilinear":
            raise ValueError("b/a is the bilinear law's stiffness ratio: choose the bilinear "
                             f"model (the current one is {base.get('model')})")
        if any(not (math.isfinite(v) and v > 0) for v in vals):
            raise ValueError(f"{name} must be > 0, got {min(vals):g}")
        out.append(Vary(d.sets, tuple(d.to(float(v), base) for v in vals)))
    return out


def relabel(table, names: Sequence[str], values: Sequence[Sequence[float]]):
    """The sweep ``table`` with each derived ratio as its varied column (the row keeps
    the parameter the ratio set, for `case`)."""
    if not any(n in DERIVED for n in names):
        return table
    grids = [np.asarray(v, dtype=float) for v in values]
    # the first parameter varies slowest (flangedyn.sweep's order)
    idx = np.indices([g.size for g in grids]).reshape(len(grids), -1)
    for k, row in enumerate(table.rows):
        for j, n in enumerate(names):
            if n in DERIVED:
                row[n] = float(grids[j][idx[j, k]])
    table.varied = tuple(names)
    return table


def case(table, i: int) -> dict:
    """The control values that load run ``i`` of ``table`` (a ratio as the parameter
    it set)."""
    row = table.rows[i]
    out = {}
    for n in table.varied:
        d = DERIVED.get(n)
        out[d.sets if d else n] = row[d.sets if d else n]
    return out


# ---- the sections ---------------------------------------------------------------

def _frequencies(system) -> tuple[float, float]:
    f = [v for fs in natural_frequencies_hz(system).values() for v in fs if v > 0]
    return (min(f), max(f)) if f else (1.0, 1.0)


def look_time(system, n_returns: int) -> float:
    """How long [s] a run is looked at for ``n_returns`` returns at most."""
    lo, _ = _frequencies(system)
    return _LOOK_PERIODS * n_returns / lo


def section_cost(params: dict, n_returns: int):
    """`poincare_cost` of one run's returns (over the time ``n_returns`` slow periods
    take: about what `section_returns` needs, the returns coming at least that often)."""
    system, state = build(params)
    lo, _ = _frequencies(system)
    return poincare_cost(system, state, 1.1 * n_returns / lo)


def section_returns(params: dict, n_returns: int = RETURNS) -> dict:
    """The first ``n_returns`` upward crossings of δ2 = 0 of one run.

    The run is computed in pieces: the first as long as ``n_returns`` periods of its
    fastest mode (the returns come at most about that often), each next one from the
    last one's end state (the motion is autonomous) as long as the rate seen so far
    says the missing returns need; at most `_MAX_PIECES` pieces and `look_time`.

    Returns a dict: ``t`` [s] and ``delta1`` [m] at the returns, ``status`` ("ok" or
    the run's), ``t_end`` [s] the time looked at.
    """
    system, state = build(params)
    lo, hi = _frequencies(system)
    limit = look_time(system, n_returns)
    times, d1 = [], []
    t0, remaining, status = 0.0, int(n_returns), "ok"
    piece = min(limit, 1.05 * n_returns / hi)
    for _ in range(_MAX_PIECES):
        sec = poincare(system, state, piece)
        take = min(remaining, sec.n_returns)
        times.append(sec.times[:take] + t0)
        d1.append(sec.delta1[:take])
        remaining -= take
        r = sec.result
        if not r.ok:
            status = r.status
            t0 += float(r.t[-1]) if r.t.size else 0.0
            break
        t0 += piece
        if remaining <= 0 or t0 >= limit * (1 - 1e-9):
            break
        rate = (n_returns - remaining) / t0
        state = State(float(r.u[-1]), float(r.theta[-1]), float(r.u_dot[-1]),
                      float(r.theta_dot[-1]))
        need = 1.1 * remaining / rate + 2.0 / lo if rate > 0 else limit
        piece = min(limit - t0, max(need, 2.0 / lo))
    return {"t": np.concatenate(times), "delta1": np.concatenate(d1), "status": status,
            "t_end": t0}


def _sections_chunk(cases, n_returns):
    out = []
    for c in cases:
        try:
            out.append(section_returns(c, n_returns))
        except ValueError as e:  # an invalid case is a run without points, never the end
            out.append({"t": np.zeros(0), "delta1": np.zeros(0), "status": f"invalid: {e}",
                        "t_end": 0.0})
    return out


def check_sections(cases: Sequence[dict], n_returns: int, workers: int = 1) -> float:
    """Refuse (ValueError, saying what to lower) a diagram whose estimated solver work
    is over `BUDGET_SECONDS`; returns the estimate [s]."""
    if not 1 <= int(n_returns) <= MAX_RETURNS:
        raise ValueError(f"returns per run must be from 1 to {MAX_RETURNS}, got {n_returns}")
    total = 0.0
    for c in cases:
        try:
            total += section_cost(c, n_returns).seconds
        except ValueError:
            pass  # the sweep reports an invalid case in its row
    if total > BUDGET_SECONDS:
        raise ValueError(
            f"the bifurcation diagram needs about {total:.3g} s of solver work "
            f"({len(cases)} runs × {n_returns} returns), over its limit of "
            f"{BUDGET_SECONDS:g} s: fewer values or returns per run")
    return total


def sections(cases: Sequence[dict], n_returns: int = RETURNS, *, workers: int = 2,
             progress: Callable[[int, int], None] | None = None,
             cancel: threading.Event | None = None, nice: int = 10) -> list[dict | None]:
    """`section_returns` of every case, in order, on ``workers`` local processes
    (flangedyn.sweep's warm, niced workers; 0 or 1: in this process). A case not
    done when ``cancel`` is set is None."""
    from flangedyn.sweep import _warm  # the sweep's worker set-up: kernels warm, niced
    cases = list(cases)
    total = len(cases)
    size = max(1, min(50, total // max(1, 4 * max(workers, 1))))
    chunks = [list(range(i, min(total, i + size))) for i in range(0, total, size)]
    out: list[dict | None] = [None] * total
    done = 0

    def record(idx, rows):
        nonlocal done
        for i, r in zip(idx, rows):
            out[i] = r
        done += len(idx)
        if progress:
            progress(done, total)

    if workers <= 1:
        for idx in chunks:
            if cancel is not None and cancel.is_set():
                break
            record(idx, _sections_chunk([cases[i] for i in idx], n_returns))
        return out
    with ProcessPoolExecutor(max_workers=min(workers, os.cpu_count() or workers),
                             initializer=_warm, initargs=(nice,)) as ex:
        pending = {ex.submit(_sections_chunk, [cases[i] for i in idx], n_returns): idx
                   for idx in chunks}
        try:
            while pending:
                finished, _ = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for f in finished:
                    record(pending.pop(f), f.result())
                if cancel is not None and cancel.is_set():
                    for f in pending:
                        f.cancel()
                    break
        finally:
            ex.shutdown(wait=True, cancel_futures=True)
    return out


def returns_table(x: np.ndarray, secs: Sequence[dict | None]) -> dict[str, np.ndarray]:
    """The diagram's points as columns: ``run`` (the sweep table's row), ``x`` (its
    swept value), ``delta1`` [m], ``k`` (the return's number, from 1)."""
    runs, xs, d1, k = [], [], [], []
    for i, s in enumerate(secs):
        if s is None or s["delta1"].size == 0:
            continue
        n = s["delta1"].size
        runs.append(np.full(n, i, dtype=np.int32))
        xs.append(np.full(n, float(x[i])))
        d1.append(np.asarray(s["delta1"], dtype=float))
        k.append(np.arange(1, n + 1, dtype=np.int32))
    cat = (lambda parts, dt: np.concatenate(parts) if parts else np.zeros(0, dtype=dt))
    return {"run": cat(runs, np.int32), "x": cat(xs, float), "delta1": cat(d1, float),
            "k": cat(k, np.int32)}
