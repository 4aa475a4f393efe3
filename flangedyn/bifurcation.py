"""The bifurcation-style diagram of a one-parameter study: for each run, δ1 at each
upward crossing of δ2 = 0 (the Poincaré section of `flangedyn.dynamics.poincare`),
to be drawn against the swept value, so that a periodic motion is a few dots above
its value, a quasi-periodic one a line and a chaotic one a smear.

`sections` computes the runs' returns as a sweep runs its cases (`flangedyn.executor`:
local worker processes or a Dask cluster, the same cancel and progress), each run
bounded before it starts (`check_sections`); `returns_table` gives the diagram's
points as columns. (The Studies tab draws them: app/bifurcation.py.)
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence

import numpy as np

from .analysis import natural_frequencies_hz
from .dynamics import poincare, poincare_cost
from .executor import run_chunks
from .params import build
from .system import State

#: Poincaré returns per run of the diagram by default, and the most allowed
RETURNS = 500
MAX_RETURNS = 5000
#: the most points of one diagram (runs × returns)
MAX_DIAGRAM_POINTS = 1_000_000
#: estimated solver seconds (`flangedyn.dynamics.poincare_cost`, summed over the runs)
#: above which a diagram is refused before it starts
BUDGET_SECONDS = 120.0
#: a run looks for its returns over at most this many periods of its slowest mode
#: per return (a motion that stops crossing, e.g. a damped one, ends there)
_LOOK_PERIODS = 4.0
#: at most this many continuations of one run to collect its returns
_MAX_PIECES = 8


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
    if len(cases) * int(n_returns) > MAX_DIAGRAM_POINTS:
        raise ValueError(f"{len(cases)} runs × {n_returns} returns is over the diagram's "
                         f"{MAX_DIAGRAM_POINTS:.0e} points: fewer values or returns per run")
    # a large study: the cost of an even sample of its runs, scaled
    step = max(1, len(cases) // 64)
    total = 0.0
    for c in cases[::step]:
        try:
            total += section_cost(c, n_returns).seconds * step
        except ValueError:
            pass  # the sweep reports an invalid case in its row
    if total > BUDGET_SECONDS:
        raise ValueError(
            f"the bifurcation diagram needs about {total:.3g} s of solver work "
            f"({len(cases)} runs × {n_returns} returns), over its limit of "
            f"{BUDGET_SECONDS:g} s: fewer values or returns per run")
    return total


def sections(cases: Sequence[dict], n_returns: int = RETURNS, *, workers: int = 2,
             client=None, progress: Callable[[int, int], None] | None = None,
             cancel: threading.Event | None = None, nice: int = 10) -> list[dict | None]:
    """`section_returns` of every case, in order, on ``workers`` local processes (0 or
    1: in this process) or on a Dask cluster (``client``), as a sweep runs
    (`flangedyn.executor`: warm, niced workers from a fork server). A case not done
    when ``cancel`` is set is None."""
    cases = list(cases)
    total = len(cases)
    size = max(1, min(50, total // max(1, 4 * max(workers, 1))))
    if client is None and workers > 1:
        workers = min(workers, os.cpu_count() or workers)
    return run_chunks(_sections_chunk, cases, size, int(n_returns), workers=workers,
                      client=client, nice=nice, progress=progress, cancel=cancel,
                      warm_here=False)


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
