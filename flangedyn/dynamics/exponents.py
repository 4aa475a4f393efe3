"""The largest Lyapunov exponent (docs/model.md §10): `lyapunov` renormalises the
separation of two runs every few periods (Benettin's two-trajectory method)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..simulate import simulate
from ..system import State, System
from .predictability import (GENERIC_DIRECTION, _motion_scales, _rel_perturbation,
                             _unit_direction)
from .sections import _t_end


#: default relative size of the Lyapunov perturbation: far above round-off and the
#: integration error (rtol 1e-12), far below the motion even after a segment's growth
DEFAULT_LYAPUNOV_PERTURBATION = 1e-8
#: the first renormalisation interval, in mean natural periods
TAU_PERIODS = 8
#: growth per segment the adaptive interval aims at (ln 1e3): ε·1e3 = 1e-5 of the
#: motion stays in the linear regime
_LN_TARGET = math.log(1e3)
#: growth per segment past which the separation has left the linear regime (ln 1e5)
_LN_SATURATED = math.log(1e5)
#: at most this many renormalisations of one run (`lyapunov(max_segments=...)`)
MAX_SEGMENTS = 4096
#: wall time of one short `simulate` call [s] (validation, set-up, Result): the
#: per-segment cost of `lyapunov` beside the integration itself
_SECONDS_PER_CALL = 6e-4


@dataclass(frozen=True)
class Lyapunov:
    """The largest Lyapunov exponent of a motion (`lyapunov`).

    Attributes
    ----------
    lambda_per_s : float
        The estimate [1/s] over the computed motion: ``Σ ln(d_k/ε) / t``; NaN when
        no segment was completed.
    spread_per_s : float
        ``max − min`` of the running estimate over the segments ending in the last
        half of the motion [1/s]: how settled ``lambda_per_s`` is.
    t : ndarray, shape (k,)
        End of each renormalisation segment [s].
    running : ndarray, shape (k,)
        Running estimate ``Σ_{i≤j} ln(d_i/ε) / t_j`` [1/s].
    tau_s : ndarray, shape (k,)
        Length of each segment [s].
    rel_perturbation : float
        ε, the perturbation's size in the scaled state (u/X, Lθ/X, u̇/V, Lθ̇/V).
    frequency_hz : float
        The fastest motion's frequency bound (`flangedyn.estimate_cost`).
    regular_bound_per_s : float
        ``ln(1 + 2π f t) / t`` [1/s]: the finite-time exponent that a regular
        motion's linear (phase-drift) separation can show over this time; see
        `classify`.
    saturated : int
        Segments over which the separation grew past 1e5·ε (out of the linear
        regime: the exponent is then underestimated).
    status, message : str
        "ok", or why the computation stopped early (a run escaped or failed).
    seconds : float
        Wall time [s].
    """

    lambda_per_s: float
    spread_per_s: float
    t: np.ndarray
    running: np.ndarray
    tau_s: np.ndarray
    rel_perturbation: float
    frequency_hz: float
    regular_bound_per_s: float
    saturated: int
    status: str
    message: str
    seconds: float

    @property
    def t_reached(self) -> float:
        return float(self.t[-1]) if self.t.size else 0.0


def regular_bound(frequency_hz: float, t: float) -> float:
    """``ln(1 + 2π f t) / t`` [1/s]: the largest finite-time Lyapunov exponent over
    ``t`` of a motion whose separation grows only linearly, by a phase drift of
    up to one radian per radian of the fastest motion (a generous bound for an
    amplitude-dependent frequency)."""
    if not t > 0:
        return math.inf
    return math.log1p(2 * math.pi * frequency_hz * t) / t


def _mean_frequency(system: System) -> float:
    from .modes import natural_frequencies_hz
    f = [v for fs in natural_frequencies_hz(system).values() for v in fs if v > 0]
    return float(np.mean(f)) if f else 1.0


def _tau_limits(system: System, t_end: float, max_segments: int) -> tuple[float, float, float]:
    """(τ0, τ_lo, τ_hi) [s]: the first renormalisation interval (`TAU_PERIODS` mean
    natural periods) and the adaptive interval's bounds (at most `max_segments`
    segments; at least 32 over the run)."""
    tau0 = TAU_PERIODS / _mean_frequency(system)
    lo = max(tau0 / 16, t_end / max_segments)
    hi = max(tau0, t_end / 32)
    return min(max(tau0, lo), hi), lo, hi


def _segments(value) -> int:
    from numbers import Integral
    if isinstance(value, bool) or not isinstance(value, Integral) or not 2 <= value <= 10**6:
        raise ValueError(f"max_segments must be an integer from 2 to 1e6, got {value!r}")
    return int(value)


def _benettin(system, x, dz, eps, t_end, h, tau_lo, tau_hi, adaptive, max_segments, kw,
              ends, logs, taus):
    """The renormalisation loop of `lyapunov`: fills ``ends``, ``logs`` (ln d/ε)
    and ``taus``; returns (t reached, status, message, saturated segments)."""
    L = system.L
    sc = None
    t = 0.0
    status, message, saturated = "ok", "", 0

    def end(r):
        return np.array([r.u[-1], r.theta[-1], r.u_dot[-1], r.theta_dot[-1]])

    while t < t_end and len(logs) < max_segments:
        h = min(h, t_end - t)
        if t_end - t - h < 1e-9 * t_end:
            h = t_end - t
        ref = simulate(system, State(*x), t_end=h, n_points=257 if sc is None else 2, **kw)
        if sc is None:   # the motion's scales, from the first segment
            X, V = _motion_scales(system, ref)
            if X == 0 and V == 0:
                raise ValueError("the motion is at rest: it has no Lyapunov exponent")
            sc = np.array([X, X / L, V, V / L])
        pert = simulate(system, State(*(x + dz * sc)), t_end=h, n_points=2, **kw)
        if not (ref.ok and pert.ok):
            bad = ref if not ref.ok else pert
            which = "reference" if bad is ref else "perturbed"
            status = bad.status
            message = (f"stopped at t = {t:.6g} s: the {which} run of the next segment "
                       f"ended '{bad.status}' ({bad.message})")
            break
        xe = end(ref)
        dze = (end(pert) - xe) / sc
        d = float(np.linalg.norm(dze))
        if not (d > 0 and math.isfinite(d)):
            status = "failed"
            message = f"the separation vanished or overflowed at t = {t + h:.6g} s"
            break
        g = math.log(d / eps)
        if adaptive and g > _LN_SATURATED and h > tau_lo * (1 + 1e-9):
            h = max(h * _LN_TARGET / g, tau_lo)   # out of the linear regime: redo, shorter
            continue
        saturated += g > _LN_SATURATED
        t += h
        ends.append(t)
        logs.append(g)
        taus.append(h)
        dz = dze * (eps / d)
        x = xe
        if adaptive:
            # grow slowly (chaotic growth is intermittent), shrink at once
            h = min(max(h * min(max(_LN_TARGET / max(g, 1e-300), 0.5), 1.5), tau_lo), tau_hi)
    return t, status, message, saturated


def lyapunov(system: System, initial: State, t_end: float, *,
             rel_perturbation: float = DEFAULT_LYAPUNOV_PERTURBATION,
             direction=GENERIC_DIRECTION, tau: float | None = None,
             max_segments: int = MAX_SEGMENTS, rtol: float | None = None,
             method: str | None = None) -> Lyapunov:
    """The largest Lyapunov exponent [1/s], by Benettin's two-trajectory method.

    Method: the motion and a copy moved by ε (``rel_perturbation``) along
    ``direction`` in the scaled state (u/X, Lθ/X, u̇/V, Lθ̇/V) (X, V: the motion's
    scales over the first segment, as in `separation`) are run for τ; their
    scaled distance d is measured, ``ln(d/ε)`` accumulated, and both runs are
    restarted from the reference's end state and from it plus the difference
    scaled back to size ε (so the perturbation keeps the direction the motion
    has turned it into and stays in the linear regime). ``λ = Σ ln(d/ε) / t``.

    The direction must be generic (the default `GENERIC_DIRECTION`): along the
    motion's own scaling (an impact's θ̇0 for a bilinear law, f(λδ) = λ f(δ)) the
    perturbation never grows.

    Parameters
    ----------
    system, initial, t_end
        The motion: system, initial (u, θ, u̇, θ̇), simulated time [s].
    rel_perturbation : float
        ε in (0, 0.01); default 1e-8.
    direction : sequence of 4 floats
        Initial direction in the scaled state (normalised).
    tau : float, optional
        A fixed renormalisation interval [s]. By default adaptive: it starts at
        `TAU_PERIODS` mean natural periods and is lengthened (at most 1.5× per
        segment) or shortened so that the separation grows by about 1e3 per
        segment, between ``t_end/max_segments`` (and τ0/16) and
        ``max(τ0, t_end/32)``; a segment over which it grew past 1e5 (out of the
        linear regime) is redone shorter.
    max_segments : int
        The most renormalisations allowed (bounds the work: each is two short
        runs).
    rtol, method
        Passed to `flangedyn.simulate`.

    Returns
    -------
    Lyapunov
        ``lambda_per_s``, its ``spread_per_s`` over the last half, the running
        estimate; a status other than "ok" when a run escaped or failed (the
        estimate then covers the motion up to there).

    Notes
    -----
    A regular motion gives λ → 0 like ln(t)/t (linear separation); a chaotic one
    a λ that settles at a positive value. With the exact solvers the separation
    is exact to round-off; with DOP853 its integration error (~1e-12 of the
    motion) is 1e-4 of ε. Cost: 2 runs of t_end plus two `simulate` calls per
    segment (see `lyapunov_cost`).
    """
    import time
    t_start = time.perf_counter()
    eps = _rel_perturbation(rel_perturbation)
    t_end = _t_end(t_end)
    max_segments = _segments(max_segments)
    n = _unit_direction(direction)
    tau0, tau_lo, tau_hi = _tau_limits(system, t_end, max_segments)
    adaptive = tau is None
    if not adaptive:
        try:
            tau = float(tau)
        except (TypeError, ValueError):
            tau = math.nan
        if not (math.isfinite(tau) and t_end / max_segments <= tau):
            raise ValueError(f"tau must be a number of seconds >= t_end / max_segments = "
                             f"{t_end / max_segments:.3g} s, got {tau!r}")
        tau0 = min(tau, t_end)
    from ..simulate import estimate_cost
    f_max = estimate_cost(system, t_end, 2, initial, method=method).frequency_hz
    x = np.array([initial.u, initial.theta, initial.u_dot, initial.theta_dot])
    ends, logs, taus = [], [], []
    kw = dict(rtol=rtol, method=method)
    t, status, message, saturated = _benettin(
        system, x, eps * n, eps, t_end, tau0, tau_lo, tau_hi, adaptive, max_segments, kw,
        ends, logs, taus)
    t_arr = np.array(ends)
    running = np.cumsum(logs) / t_arr if logs else np.empty(0)
    lam = float(running[-1]) if logs else math.nan
    last = running[t_arr >= 0.5 * t_arr[-1]] if logs else running
    spread = float(np.ptp(last)) if last.size >= 2 else math.nan
    if status == "ok" and t < t_end:
        status = "failed"
        message = (f"max_segments {max_segments} reached at t = {t:.6g} s; pass "
                   "max_segments to raise it")
    if saturated and not message:
        message = (f"the separation left the linear regime in {saturated} segments "
                   "(λ underestimated): pass a smaller tau or rel_perturbation")
    return Lyapunov(lam, spread, t_arr, running, np.array(taus), eps, f_max,
                    regular_bound(f_max, t), int(saturated), status, message,
                    time.perf_counter() - t_start)


def lyapunov_cost(system: System, initial: State, t_end: float, *,
                  max_segments: int = MAX_SEGMENTS, tau: float | None = None,
                  method: str | None = None):
    """An upper `flangedyn.estimate_cost` of `lyapunov`: two runs of ``t_end`` and
    two short `simulate` calls per segment, at the most segments the adaptive
    interval allows."""
    from ..simulate import estimate_cost
    t_end = _t_end(t_end)
    max_segments = _segments(max_segments)
    c = estimate_cost(system, t_end, 2, initial, method=method)
    _, lo, _ = _tau_limits(system, t_end, max_segments)
    if tau is not None:
        lo = max(float(tau), t_end / max_segments)
    segments = min(max_segments, math.ceil(t_end / lo)) + 1
    return c._replace(seconds=2 * c.seconds + 2 * segments * _SECONDS_PER_CALL,
                      switches=2 * c.switches, steps=2 * c.steps)
