"""How long a computed motion stays predictable (docs/model.md §9).

The solvers are exact to round-off (closed form, exact modal propagation) or to a
stated tolerance (DOP853) *for each finite time*. That does not make the motion
predictable for all time: a bilinear system with a large stiffness ratio is
chaotic, and two initial states a round-off apart part company exponentially.
This module measures that by running the motion twice, a tiny distance apart.

`separation` returns the whole separation curve; `predictability_horizon` reads
the first time it reaches a stated fraction of the motion's amplitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..result import Result
from ..simulate import simulate
from ..system import State, System


#: default relative size of the initial perturbation: far above the round-off
#: (~1e-16) and integration error (rtol 1e-12) of a run, far below the motion
DEFAULT_REL_PERTURBATION = 1e-9
#: default fraction of the amplitude at which two runs count as separated
DEFAULT_THRESHOLD = 0.1
#: a fixed, generic direction in the scaled state (u/X, Lθ/X, u̇/V, Lθ̇/V): all
#: four components non-zero and in no special ratio (see `separation`)
GENERIC_DIRECTION = (0.5377, -0.4313, 0.6190, 0.3684)


@dataclass(frozen=True)
class Separation:
    """Two runs a small distance apart and how far apart they drift.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Output instants [s] (the reference run's grid).
    distance : ndarray, shape (n,)
        ``max(|Δδ1(t)|, |Δδ2(t)|) / amplitude_m`` [-]: the separation of the
        spring deformations relative to the motion's amplitude; ``inf`` at
        instants that only one of the two runs reached (the other escaped or
        failed first).
    amplitude_m : float
        ``max over the reference run of max(|δ1|, |δ2|)`` [m].
    perturbation : State
        The initial perturbation Δx0 added to the reference's initial state
        (u [m], θ [rad], u̇ [m/s], θ̇ [rad/s]).
    rel_perturbation : float
        Its size relative to the motion's scales (see `separation`).
    reference, perturbed : Result
        The two runs (for other measures of their separation, e.g. in phase space).
    """

    t: np.ndarray
    distance: np.ndarray
    amplitude_m: float
    perturbation: State
    rel_perturbation: float
    reference: Result
    perturbed: Result

    def first_time_above(self, threshold: float) -> float | None:
        """First time [s] at which `distance` reaches ``threshold``, or None.

        Between output instants the crossing is located by linear interpolation
        of ``log(distance)`` (exponential growth is a straight line there), so its
        resolution is the output spacing.
        """
        d = self.distance
        above = np.flatnonzero(d >= threshold)
        if above.size == 0:
            return None
        i = int(above[0])
        if i == 0:
            return float(self.t[0])
        d0, d1 = d[i - 1], d[i]
        if not (d0 > 0 and math.isfinite(d1)):
            return float(self.t[i])
        frac = math.log(threshold / d0) / math.log(d1 / d0)
        return float(self.t[i - 1] + frac * (self.t[i] - self.t[i - 1]))


def _unit_direction(direction) -> np.ndarray:
    """``direction`` (four numbers, in state space) scaled to length 1; ValueError
    for anything else."""
    try:
        n = np.asarray(direction, dtype=float)
    except (TypeError, ValueError):
        n = np.zeros(0)
    if n.shape != (4,) or not np.all(np.isfinite(n)) or not np.any(n):
        raise ValueError(f"direction must be four finite numbers, not all zero, got {direction!r}")
    return n / np.linalg.norm(n)


def _rel_perturbation(value) -> float:
    try:
        eps = float(value)
    except (TypeError, ValueError):
        eps = math.nan
    if not (math.isfinite(eps) and 0 < eps < 1e-2):
        raise ValueError(f"rel_perturbation must be a number in (0, 0.01), got {value!r}")
    return eps


def _motion_scales(system: System, r: Result) -> tuple[float, float]:
    """X = max(|u|, L|θ|) [m] and V = max(|u̇|, L|θ̇|) [m/s] over a run."""
    if r.t.size == 0:
        return 0.0, 0.0
    L = system.L
    x = float(max(np.max(np.abs(r.u)), L * np.max(np.abs(r.theta))))
    v = float(max(np.max(np.abs(r.u_dot)), L * np.max(np.abs(r.theta_dot))))
    return x, v


def _check_reference(reference: Result, system: System, initial: State, grid: np.ndarray):
    if reference.system != system or reference.initial != initial:
        raise ValueError("reference must be a run of the same system from the same initial state")
    n = reference.t.size
    if n > grid.size or not np.array_equal(reference.t, grid[:n]):
        raise ValueError("reference must be computed on the output grid "
                         "linspace(0, t_end, n_points)")


def separation(system: System, initial: State, t_end: float, *,
               rel_perturbation: float = DEFAULT_REL_PERTURBATION,
               direction=GENERIC_DIRECTION, n_points: int = 2001,
               reference: Result | None = None, rtol: float | None = None,
               method: str | None = None) -> Separation:
    """Run the motion twice, a small generic distance apart, and measure the gap.

    Parameters
    ----------
    system : System
    initial : State
        The reference initial state (u [m], θ [rad], u̇ [m/s], θ̇ [rad/s]).
    t_end : float
        Simulated time [s].
    rel_perturbation : float
        Size ε of the initial perturbation relative to the motion's scales
        (default 1e-9): with X = max(|u|, L|θ|) [m] and V = max(|u̇|, L|θ̇|) [m/s]
        over the reference run, and n the unit vector along ``direction``,
        ``Δx0 = ε (X n1, X n2 / L, V n3, V n4 / L)``.
    direction : sequence of 4 floats
        Direction of the perturbation in the scaled state (u/X, Lθ/X, u̇/V, Lθ̇/V);
        normalised here. The default is generic: all four components non-zero.
        A special direction can hide the divergence: a bilinear law is
        positively homogeneous (f(λδ) = λ f(δ) for λ > 0), so perturbing an
        impact along (0, 0, 0, 1) only rescales the whole motion by 1 + ε and
        the runs never part (until round-off, which is generic, catches up).
    n_points : int
        Output instants, evenly spaced from 0 to ``t_end`` (the resolution of
        the separation curve).
    reference : Result, optional
        An existing run of ``system`` from ``initial`` on the same output grid
        (e.g. the one being reported): it is reused, and only the perturbed run
        is computed.
    rtol, method : optional
        Passed to `flangedyn.simulate` for both runs.

    Returns
    -------
    Separation
        ``distance[k] = max(|Δδ1|, |Δδ2|)(t_k) / max(|δ1|, |δ2|)`` [-]; both runs.

    Notes
    -----
    Cost: one simulation, two without ``reference``. For a motion at rest
    (X = V = 0) the perturbation is zero and so is the distance.
    """
    eps = _rel_perturbation(rel_perturbation)
    n = _unit_direction(direction)
    kw = dict(t_end=t_end, n_points=n_points, rtol=rtol, method=method)
    if reference is None:
        reference = simulate(system, initial, **kw)
    else:
        _check_reference(reference, system, initial, np.linspace(0.0, float(t_end), n_points))
    X, V = _motion_scales(system, reference)
    L = system.L
    dx = State(eps * X * n[0], eps * X * n[1] / L, eps * V * n[2], eps * V * n[3] / L)
    start = State(initial.u + dx.u, initial.theta + dx.theta,
                  initial.u_dot + dx.u_dot, initial.theta_dot + dx.theta_dot)
    perturbed = simulate(system, start, **kw)
    k = min(reference.t.size, perturbed.t.size)
    size = max(reference.t.size, perturbed.t.size)
    amp = float(max(np.max(np.abs(reference.delta1), initial=0.0),
                    np.max(np.abs(reference.delta2), initial=0.0)))
    dist = np.full(size, np.inf)
    if amp > 0:
        gap = np.maximum(np.abs(reference.delta1[:k] - perturbed.delta1[:k]),
                         np.abs(reference.delta2[:k] - perturbed.delta2[:k]))
        dist[:k] = gap / amp
    else:
        dist[:k] = 0.0
    t = reference.t if reference.t.size >= perturbed.t.size else perturbed.t
    return Separation(t.copy(), dist, amp, dx, eps, reference, perturbed)


def predictability_horizon(system: System, initial: State, t_end: float, *,
                           rel_perturbation: float = DEFAULT_REL_PERTURBATION,
                           threshold: float = DEFAULT_THRESHOLD,
                           direction=GENERIC_DIRECTION, n_points: int = 2001,
                           reference: Result | None = None, rtol: float | None = None,
                           method: str | None = None) -> float | None:
    """First time [s] at which a tiny change of the initial state has grown to
    ``threshold`` of the motion's amplitude; None if it never does before ``t_end``.

    Method: the motion from ``initial`` and from ``initial + Δx0``, Δx0 of relative
    size ``rel_perturbation`` in a generic direction of the four-component state
    (see `separation`), are computed with `flangedyn.simulate` on the same
    output grid; their distance ``max(|Δδ1|, |Δδ2|) / max(|δ1|, |δ2|)`` is
    followed until it reaches ``threshold`` (default 0.1: 10 % of the amplitude).
    Beyond that time the computed trajectory is exact for its own initial state
    but says nothing about the motion from a state known to any finite precision;
    only its statistics (zones visited, frequency content, amplitudes) remain
    meaningful.

    For a chaotic motion the separation grows like ``ε e^{λt}`` (λ the largest
    Lyapunov exponent), so the horizon is about ``ln(threshold/ε) / λ``: it grows
    only logarithmically as ε shrinks, and even ε = 1e-16 (round-off) buys little
    time. For a regular motion (linear springs, uncoupled bilinear springs) the
    separation stays of order ε, or grows only linearly for an amplitude-dependent
    period, and the result is None or far beyond the run.

    Parameters
    ----------
    system, initial, t_end, rel_perturbation, direction, n_points, reference, rtol, method
        As for `separation`.
    threshold : float
        Fraction of the amplitude (``rel_perturbation < threshold <= 2``).

    Returns
    -------
    float or None
        The horizon [s], resolved to the output spacing ``t_end / (n_points − 1)``
        (log-linear interpolation between instants); None when the two runs stay
        closer than ``threshold`` over the whole computed motion. A run that
        escapes or fails earlier than the other counts as separated from then on.
    """
    eps = _rel_perturbation(rel_perturbation)
    try:
        thr = float(threshold)
    except (TypeError, ValueError):
        thr = math.nan
    if not (math.isfinite(thr) and eps < thr <= 2):
        raise ValueError(f"threshold must be in (rel_perturbation, 2], got {threshold!r}")
    sep = separation(system, initial, t_end, rel_perturbation=rel_perturbation,
                     direction=direction, n_points=n_points, reference=reference,
                     rtol=rtol, method=method)
    return sep.first_time_above(thr)
