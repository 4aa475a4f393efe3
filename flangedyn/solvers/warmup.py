"""Compile (or load from numba's on-disk cache) every kernel, once per process.

Below `simulate` (which calls it before timing a solve): it runs the registered
solvers on their `common.Problem` directly, as `simulate` would, not through
`simulate`.
"""

from __future__ import annotations

import time

import numpy as np

from ..limits import MAX_STEPS, MAX_SWITCHES
from ..springs import make_spring
from ..system import State, System
from . import modal
from .base import choose
from .common import DEFAULT_RTOL, make_problem

_compile_seconds: float | None = None


def warmup() -> float:
    """Run every kernel once on a tiny problem; returns the seconds it took the
    first time (0-cost afterwards). `simulate` calls it before timing a solve."""
    global _compile_seconds
    if _compile_seconds is None:
        t0 = time.perf_counter()
        _compile_seconds = 0.0   # set first: a warm-up that fails is not tried on every run
        for model, c in (("bilinear", 0.0), ("cubic", 0.0), ("bilinear", 0.1)):
            sys_ = System(1.0, 1.0, 1.0, make_spring(model), damping=c)
            # what simulate(sys_, State(theta_dot=1e-3), t_end=0.01, n_points=3) solves
            choose(sys_).solve(make_problem(sys_, State(theta_dot=1e-3), 0.01, 3, DEFAULT_RTOL,
                                            None, MAX_STEPS, MAX_SWITCHES))
        modal.advance(np.ones((4, 2)), np.ones((4, 2, 2)), np.ones((4, 2, 2)),
                      np.zeros(1, np.int64), np.zeros((1, 4)), np.zeros(1))
        _compile_seconds = time.perf_counter() - t0
    return _compile_seconds
