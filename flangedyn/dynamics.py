"""How long a computed motion stays predictable, and what kind of motion it is
(docs/model.md §9-10).

The solvers are exact to round-off (closed form, exact modal propagation) or to a
stated tolerance (DOP853) *for each finite time*. That does not make the motion
predictable for all time: a bilinear system with a large stiffness ratio is
chaotic, and two initial states a round-off apart part company exponentially.
This module measures that by running the motion twice, a tiny distance apart.

`separation` returns the whole separation curve; `predictability_horizon` reads
the first time it reaches a stated fraction of the motion's amplitude.
`lyapunov` renormalises the separation every few periods (Benettin) to get the
largest Lyapunov exponent. `poincare` returns the state at every upward crossing
of a section (δ2 = 0 by default), and `classify` reads periodic, quasi-periodic
or chaotic off the section and the exponent. `backbone` follows the dominant
frequencies of u and θ as the impact θ̇0 (the energy) grows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .result import Result
from .simulate import simulate
from .system import State, System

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
    try:
        n = np.asarray(direction, dtype=float)
    except (TypeError, ValueError):
        n = np.zeros(0)
    if n.shape != (4,) or not np.all(np.isfinite(n)) or not np.any(n):
        raise ValueError(f"direction must be four finite numbers, not all zero, got {direction!r}")
    n = n / np.linalg.norm(n)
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


# ---------------------------------------------------------------------------
# Poincaré sections (docs/model.md §10)

#: section name -> (c, coordinates): the section is ``c · (δ1, δ2) = 0`` crossed
#: upward (``c · (δ̇1, δ̇2) > 0``); its points are the two named coordinates
SECTIONS = {
    "delta2": ((0.0, 1.0), ("delta1", "delta_dot1")),
    "delta1": ((1.0, 0.0), ("delta2", "delta_dot2")),
    "theta": ((1.0, -1.0), ("delta1", "delta_dot1")),   # δ1 − δ2 = 2Lθ
}
#: points closer than this, relative to the motion's amplitude in each coordinate,
#: are one point (`PoincareSection.n_distinct`)
DISTINCT_RTOL = 1e-9
#: fewer returns than this: too few to classify
MIN_RETURNS = 16
#: a periodic motion returns to at most this many distinct points
PERIODIC_MAX_POINTS = 16
#: output instants per period of the fastest motion (`estimate_cost`'s frequency)
#: of the run a section is taken from: starting points of the exact in-zone
#: propagation (δ sections), brackets of the θ crossings (θ section)
_SAMPLES_SWITCH = 4
_SAMPLES_THETA = 16
#: the largest output grid a section (or a backbone run) is taken from
MAX_SECTION_POINTS = 2_000_001


def _section(section) -> tuple[np.ndarray, tuple[str, str]]:
    if section not in SECTIONS:
        raise ValueError(f"section must be one of {', '.join(SECTIONS)}, got {section!r}")
    c, coords = SECTIONS[section]
    return np.array(c), coords


def _t_end(value) -> float:
    try:
        t = float(value)
    except (TypeError, ValueError):
        t = math.nan
    if not (math.isfinite(t) and t > 0):
        raise ValueError(f"t_end must be finite and > 0 s, got {value!r}")
    return t


def _state_array(r: Result) -> np.ndarray:
    """(n, 4) spring coordinates (δ1, δ2, δ̇1, δ̇2) of a run."""
    return np.column_stack([r.delta1, r.delta2, r.delta_dot1, r.delta_dot2])


def _exact_in_zone(system: System, method: str | None) -> bool:
    """Whether the in-zone motion is a sum of undamped normal modes that
    `_ZoneMotion` evaluates exactly (linear and bilinear springs, no dampers, an
    exact solver)."""
    from .solvers import choose
    from .springs import Bilinear, Linear
    return (system.damping == 0 and isinstance(system.spring, (Linear, Bilinear))
            and choose(system, method).exact)


def _grid_points(system, initial, t_end, section, method) -> int:
    """Output instants of the run a section is taken from (see `_SAMPLES_*`)."""
    from .simulate import estimate_cost
    f = estimate_cost(system, t_end, 2, initial, method=method).frequency_hz
    per = _SAMPLES_THETA if section == "theta" else _SAMPLES_SWITCH
    n = int(min(per * f * t_end, 1e15)) + 2
    if n > MAX_SECTION_POINTS:
        if section == "theta":
            raise ValueError(f"the θ section samples {per} points per period of the "
                             f"fastest motion ({f:.3g} Hz): {n:.3g} points over {t_end:g} s "
                             f"is over {MAX_SECTION_POINTS}; lower t_end to at most "
                             f"{MAX_SECTION_POINTS / (per * f):.3g} s")
        n = MAX_SECTION_POINTS   # coarser starting points: slower, still exact
    return max(n, 2001)


class _ZoneMotion:
    """The exact motion inside each zone of an undamped linear or bilinear system:
    a sum of the zone's two normal modes, with the solver's own mode data
    (`flangedyn.solvers.modal.zone_modes_delta`).

    Called with zones (n,) 1-4, spring states y (n, 4) = (δ1, δ2, δ̇1, δ̇2) and
    times τ (n,) [s]: the states τ later, assuming no switch in between.
    """

    def __init__(self, system: System):
        from .solvers.modal import zone_modes_delta
        from .springs import Bilinear
        sp = system.spring
        kt, kc = (sp.a, sp.b) if isinstance(sp, Bilinear) else (sp.a, sp.a)
        self.omega, self.phi, self.proj = zone_modes_delta(system, kt, kc)

    def __call__(self, zone, y, tau):
        from .solvers.modal import advance
        z = np.asarray(zone, dtype=np.int64) - 1
        tau = np.broadcast_to(np.asarray(tau, dtype=float), z.shape)
        return advance(self.omega, self.phi, self.proj, z,
                       np.ascontiguousarray(y, dtype=float), np.ascontiguousarray(tau))


def _tension(zone, spring: int) -> np.ndarray:
    """Is spring 0/1 in tension in zones (1-4)? (Eq. 13: I both, II 1, IV 2.)"""
    z = np.asarray(zone)
    return (z == 1) | (z == (2 if spring == 0 else 4))


def _switch_states(motion: _ZoneMotion, r: Result, ts, fz) -> np.ndarray:
    """The exact spring state at every switch instant: propagated within the zone
    from the last output instant after the previous switch, or, when no output
    instant lies between the two switches, from the previous switch's state."""
    y_out = _state_array(r)
    k = np.searchsorted(r.t, ts, side="left") - 1   # last output instant before
    prev = np.concatenate(([-math.inf], ts[:-1]))
    out = np.empty((ts.size, 4))
    known = r.t[k] >= prev
    idx = np.flatnonzero(known)
    out[idx] = motion(fz[idx], y_out[k[idx]], ts[idx] - r.t[k[idx]])
    todo = np.flatnonzero(~known)
    while todo.size:   # chains of switches without an output instant between them
        ready = todo[known[todo - 1]]
        out[ready] = motion(fz[ready], out[ready - 1], ts[ready] - ts[ready - 1])
        known[ready] = True
        todo = todo[~known[todo]]
    return out


def _exact_roots(motion: _ZoneMotion, zone, y0, width, c) -> tuple[np.ndarray, np.ndarray]:
    """Roots τ in [0, width] of ``c · δ(τ)`` for motions starting at y0 (with
    c·δ < 0 at 0 and >= 0 at width) inside one zone: safeguarded Newton on the
    exact modal solution, to a few ulps. Returns (τ, state at τ)."""
    lo = np.zeros(width.size)
    hi = width.copy()
    g0 = y0[:, :2] @ c
    g1 = motion(zone, y0, hi)[:, :2] @ c
    with np.errstate(all="ignore"):
        x = np.where(g1 > g0, hi * (-g0) / (g1 - g0), 0.5 * hi)
    for _ in range(100):
        st = motion(zone, y0, x)
        g, gd = st[:, :2] @ c, st[:, 2:] @ c
        neg = g < 0
        lo = np.where(neg, x, lo)
        hi = np.where(neg, hi, x)
        with np.errstate(all="ignore"):
            xn = x - g / gd
        bad = ~((xn > lo) & (xn < hi))
        xn = np.where(bad, 0.5 * (lo + hi), xn)
        xn = np.where(g == 0, x, xn)
        step = np.abs(xn - x)
        x = xn
        if np.all((step <= 4e-16 * np.maximum(np.abs(x), 1e-300)) | (hi - lo <= 0)):
            break
    return x, motion(zone, y0, x)


def _exact_polish(motion: _ZoneMotion, zone, t, y, c, iterations: int = 3):
    """Newton steps on the exact zone motion from states y at instants t close to
    a root of ``c · δ``: the crossing to round-off. (For bilinear springs the
    switch instants already are, to an ulp of t; the closed-form linear output
    and the switch list are two computations that differ by ~1e-11 s after 200 s.)"""
    for _ in range(iterations):
        g, gd = y[:, :2] @ c, y[:, 2:] @ c
        with np.errstate(all="ignore"):
            tau = np.where(gd > 0, -g / gd, 0.0)
        y = motion(zone, y, tau)
        t = t + tau
    return t, y


def _exact_section(system, r: Result, c, section):
    """Crossings of an undamped linear/bilinear run, exactly (to round-off)."""
    motion = _ZoneMotion(system)
    sw = r.switches
    ts, fz, tz = sw.t, sw.from_zone, sw.to_zone
    ysw = _switch_states(motion, r, ts, fz) if ts.size else np.empty((0, 4))
    if section in ("delta1", "delta2"):
        # a spring passing from compression to tension is a zone switch: the
        # solver's exact switch instants are the crossings
        i = 0 if section == "delta1" else 1
        up = ~_tension(fz, i) & _tension(tz, i)
        return _exact_polish(motion, fz[up], ts[up], ysw[up], c)
    # θ: bracket on the output instants and switches (one zone between two of them)
    tt = np.concatenate((r.t, ts))
    yy = np.concatenate((_state_array(r), ysw))
    zz = np.concatenate((r.zone.astype(np.int8), tz))
    order = np.argsort(tt, kind="stable")
    tt, yy, zz = tt[order], yy[order], zz[order]
    g = yy[:, :2] @ c
    i = np.flatnonzero((g[:-1] < 0) & (g[1:] >= 0))
    if i.size == 0:
        return np.empty(0), np.empty((0, 4))
    tau, y = _exact_roots(motion, zz[i], yy[i], tt[i + 1] - tt[i], c)
    return tt[i] + tau, y


def _solve_at(system, initial, r: Result, times, method):
    """The same run as ``r`` with output at ``times`` (sorted, in (0, t_end]): the
    trajectory, and its switch instants, are the same as ``r``'s."""
    from .simulate import simulate
    from .solvers.common import DEFAULT_RTOL
    out = simulate(system, initial, t_end=r.t_requested, t_eval=times, method=method,
                   rtol=r.stats.get("rtol", DEFAULT_RTOL))
    if len(out.switches) != len(r.switches) or out.status != r.status:
        raise RuntimeError("the re-run at the crossing instants took another path "
                           f"({len(out.switches)} switches, {out.status}) than the run "
                           f"({len(r.switches)} switches, {r.status})")
    return out


def _derivatives(system, y):
    """δ̈, δ⃛, δ⁗ (each (n, 2)) from the equations of motion at states y (n, 4),
    dampers included (δ̈ = −G (f(δ) + c δ̇))."""
    from .springs import PolynomialSpring
    g11, g12 = system.inverse_mass_delta
    d, v = y[:, :2], y[:, 2:]
    sp, form, cd = system.spring, system.formulation, system.damping

    def G(x):
        return -np.column_stack([g11 * x[:, 0] + g12 * x[:, 1], g12 * x[:, 0] + g11 * x[:, 1]])

    f = system.force(d)
    f1 = sp.tangent(d, form)
    if isinstance(sp, PolynomialSpring):
        _, p2, p3 = sp.force_poly(form)
        f2 = 2 * p2 + 6 * p3 * d
    else:
        f2 = np.zeros_like(d)
    a = G(f + cd * v)
    j = G(f1 * v + cd * a)
    s = G(f2 * v * v + f1 * a + cd * j)
    return a, j, s


def _taylor_polish(system, y, c, limit):
    """Move states y (n, 4) near a crossing onto it: the root Δ of the third-order
    Taylor polynomial of ``c · δ`` (derivatives from the equations of motion),
    then the state Taylor-advanced by Δ (positions to 4th, velocities to 3rd
    order). Δ larger than ``limit`` [s] (a graze, θ̇ ≈ 0) is not applied.
    Returns (Δ, states)."""
    a, j, s = _derivatives(system, y)
    d, v = y[:, :2], y[:, 2:]
    g0, g1, g2, g3 = d @ c, v @ c, a @ c, j @ c
    with np.errstate(all="ignore"):
        x = -g0 / g1
        for _ in range(4):
            p = g0 + x * (g1 + x * (g2 / 2 + x * g3 / 6))
            dp = g1 + x * (g2 + x * g3 / 2)
            x = x - p / dp
    x = np.where(np.isfinite(x) & (np.abs(x) <= limit), x, 0.0)
    X = x[:, None]
    out = np.empty_like(y)
    out[:, :2] = d + X * (v + X * (a / 2 + X * (j / 6 + X * s / 24)))
    out[:, 2:] = v + X * (a + X * (j / 2 + X * s / 6))
    return x, out


def _hermite_roots(t, y, c, i):
    """Roots in [t_i, t_i+1] of the cubic Hermite interpolant of ``c · δ`` (values
    and derivatives at both ends), by safeguarded Newton."""
    h = t[i + 1] - t[i]
    g0, g1 = y[i, :2] @ c, y[i + 1, :2] @ c
    d0, d1 = h * (y[i, 2:] @ c), h * (y[i + 1, 2:] @ c)
    # p(s) = g0 + d0 s + A s² + B s³
    A = 3 * (g1 - g0) - 2 * d0 - d1
    B = 2 * (g0 - g1) + d0 + d1
    lo, hi = np.zeros(i.size), np.ones(i.size)
    with np.errstate(all="ignore"):
        s = np.where(g1 > g0, -g0 / (g1 - g0), 0.5)
        for _ in range(60):
            p = g0 + s * (d0 + s * (A + s * B))
            dp = d0 + s * (2 * A + 3 * s * B)
            neg = p < 0
            lo, hi = np.where(neg, s, lo), np.where(neg, hi, s)
            sn = s - p / dp
            sn = np.where((sn > lo) & (sn < hi), sn, 0.5 * (lo + hi))
            if np.all(np.abs(sn - s) < 1e-15):
                s = sn
                break
            s = sn
    return t[i] + s * h


def _dense_section(system, initial, r: Result, c, section, method):
    """Crossings of any other run: the δ crossings are the solver's switch instants
    (DOP853: roots of its 7th-order dense output, bisected to round-off); the θ
    crossings are located on the cubic Hermite interpolant of the output. A second
    run evaluates the state there, which a Taylor step from the equations of
    motion moves onto the section."""
    sw = r.switches
    ts, fz, tz = sw.t, sw.from_zone, sw.to_zone
    if section in ("delta1", "delta2"):
        i = 0 if section == "delta1" else 1
        times = ts[~_tension(fz, i) & _tension(tz, i)]
    else:
        y = _state_array(r)
        g = y[:, :2] @ c
        i = np.flatnonzero((g[:-1] < 0) & (g[1:] >= 0))
        times = _hermite_roots(r.t, y, c, i)
    if times.size == 0:
        return np.empty(0), np.empty((0, 4))
    again = _solve_at(system, initial, r, times, method)
    n = again.t.size
    limit = r.t[1] - r.t[0] if r.t.size > 1 else math.inf
    dt, y = _taylor_polish(system, _state_array(again), c, limit)
    return times[:n] + dt, y


@dataclass(frozen=True)
class PoincareSection:
    """The state at every upward crossing of a section (`poincare`).

    Attributes
    ----------
    section : str
        ``"delta2"`` (δ2 = 0, δ̇2 > 0), ``"delta1"`` or ``"theta"`` (θ = 0, θ̇ > 0).
    times : ndarray, shape (n,)
        Crossing instants [s], t > 0, ascending.
    delta1, delta2, delta_dot1, delta_dot2 : ndarray, shape (n,)
        The full state there, in spring coordinates [m, m/s] (see `states` for
        (u, θ, u̇, θ̇)).
    coordinates : (str, str)
        The two coordinates of `points`: (δ1, δ̇1) for the δ2 and θ sections,
        (δ2, δ̇2) for the δ1 section.
    scales : (float, float)
        The motion's amplitude in each coordinate (largest magnitude over the
        run's output and the crossings) [m, m/s]: `n_distinct` is relative to it.
    method : str
        How the crossings were located (see `poincare`).
    result : Result
        The run the section was taken from.
    seconds : float
        Wall time of `poincare` [s], the run included.
    """

    section: str
    times: np.ndarray
    delta1: np.ndarray
    delta2: np.ndarray
    delta_dot1: np.ndarray
    delta_dot2: np.ndarray
    coordinates: tuple[str, str]
    scales: tuple[float, float]
    method: str
    result: Result
    seconds: float

    @property
    def system(self) -> System:
        return self.result.system

    @property
    def points(self) -> np.ndarray:
        """(n, 2): the two `coordinates` at each crossing."""
        return np.column_stack([getattr(self, c) for c in self.coordinates])

    @property
    def states(self) -> np.ndarray:
        """(n, 4): (u [m], θ [rad], u̇ [m/s], θ̇ [rad/s]) at each crossing."""
        s = self.system
        u, th = s.from_delta(self.delta1, self.delta2)
        ud, thd = s.from_delta(self.delta_dot1, self.delta_dot2)
        return np.column_stack([u, th, ud, thd])

    @property
    def n_returns(self) -> int:
        return int(self.times.size)

    def n_distinct(self, rtol: float = DISTINCT_RTOL) -> int:
        """Number of distinct points: points closer than ``rtol`` of the motion's
        amplitude in both coordinates (`scales`) are one (transitively)."""
        p = self.points / np.maximum(np.asarray(self.scales), 1e-300)
        return _count_distinct(p, float(rtol))

    def columns(self) -> dict[str, np.ndarray]:
        st = self.states
        return {"t": self.times, "u": st[:, 0], "theta": st[:, 1], "u_dot": st[:, 2],
                "theta_dot": st[:, 3], "delta1": self.delta1, "delta2": self.delta2,
                "delta_dot1": self.delta_dot1, "delta_dot2": self.delta_dot2}

    def to_csv(self, path_or_buffer) -> None:
        """Header ``t,u,theta,u_dot,theta_dot,delta1,delta2,delta_dot1,delta_dot2``,
        one row per crossing, full double precision."""
        cols = self.columns()
        np.savetxt(path_or_buffer, np.column_stack(list(cols.values())), delimiter=",",
                   header=",".join(cols), comments="", fmt="%.17g")


def _count_distinct(p: np.ndarray, tol: float) -> int:
    n = len(p)
    if n <= 1:
        return n
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree
    pairs = cKDTree(p).query_pairs(tol, p=np.inf, output_type="ndarray")
    if pairs.size == 0:
        return n
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return int(connected_components(graph, directed=False)[0])


def poincare(system: System, initial: State, t_end: float, section: str = "delta2", *,
             method: str | None = None) -> PoincareSection:
    """The state at every upward crossing of a section.

    Parameters
    ----------
    system : System
    initial : State
        Initial (u [m], θ [rad], u̇ [m/s], θ̇ [rad/s]).
    t_end : float
        Simulated time [s].
    section : {"delta2", "delta1", "theta"}
        ``δ2 = 0`` with ``δ̇2 > 0`` (spring 2 opening: the default), ``δ1 = 0`` with
        ``δ̇1 > 0``, or ``θ = 0`` with ``θ̇ > 0``. Crossings at t > 0 count.
    method : str, optional
        Passed to `flangedyn.simulate`.

    Returns
    -------
    PoincareSection
        Points (δ1, δ̇1) (for the δ1 section (δ2, δ̇2)) and the full state.

    Notes
    -----
    One run is computed on an even grid (4 points per period of the fastest
    motion, 16 for the θ section). How the crossings are then located:

    * **linear or bilinear springs without dampers** (exact solvers): spring 2
      passing from compression to tension *is* a zone switch, so the δ
      crossings are the solver's exact switch instants; the state there is the
      zone's exact modal solution advanced from the last output instant (or
      switch) before it. θ crossings: Newton on the same exact solution within
      the zone. Exact to round-off (|δ2| at the points ~1e-12 of the amplitude
      after 200 s: one ulp of t times δ̇), and no second run.
    * **polynomial springs (DOP853), or dampers**: the δ crossings are the solver's
      switch instants, i.e. the roots of its 7th-order dense output; θ crossings
      the roots of the output's cubic Hermite interpolant. A second run (the
      same trajectory) evaluates the dense output at those instants, and a
      Taylor step from the equations of motion puts each state on the section.
      As accurate as the integration (rtol 1e-12): against solve_ivp(DOP853,
      rtol 1e-13) with events, crossing instants agree to ~1e-12 s and states to
      ~1e-11 of the amplitude over 3 s (tests/test_poincare.py asserts 1e-11 s
      and 1e-9).

    Cost: one run (exact solvers) or two, plus O(n) array work.

    References: docs/model.md §10.
    """
    import time
    t0 = time.perf_counter()
    c, coords = _section(section)
    t_end = _t_end(t_end)
    n = _grid_points(system, initial, t_end, section, method)
    r = simulate(system, initial, t_end=t_end, n_points=n, method=method)
    if _exact_in_zone(system, method):
        times, y = _exact_section(system, r, c, section)
        how = "exact: the solver's switch instants, exact modal state"
        if section == "theta":
            how = "exact: Newton on the exact modal solution in each zone"
    else:
        times, y = _dense_section(system, initial, r, c, section, method)
        how = ("dense output: the solver's switch instants (roots of its interpolant), "
               "state re-evaluated there")
        if section == "theta":
            how = "dense output: Hermite-interpolated roots, re-evaluated, Taylor-polished"
    keep = times > 0
    times, y = times[keep], y[keep]
    cols = {"delta1": 0, "delta2": 1, "delta_dot1": 2, "delta_dot2": 3}
    run = _state_array(r)
    scales = tuple(float(max(np.max(np.abs(run[:, cols[k]]), initial=0.0),
                             np.max(np.abs(y[:, cols[k]]), initial=0.0))) for k in coords)
    return PoincareSection(section, times, y[:, 0].copy(), y[:, 1].copy(), y[:, 2].copy(),
                           y[:, 3].copy(), coords, scales, how, r,
                           time.perf_counter() - t0)


def poincare_cost(system: System, initial: State, t_end: float, section: str = "delta2",
                  *, method: str | None = None):
    """`flangedyn.estimate_cost` of `poincare`: one run on its grid, two unless the
    solver is exact and undamped."""
    from .simulate import estimate_cost
    _section(section)
    t_end = _t_end(t_end)
    n = _grid_points(system, initial, t_end, section, method)
    c = estimate_cost(system, t_end, n, initial, method=method)
    if _exact_in_zone(system, method):
        return c
    return c._replace(seconds=2 * c.seconds, switches=2 * c.switches, steps=2 * c.steps)


# ---------------------------------------------------------------------------
# The largest Lyapunov exponent (Benettin's two-trajectory method)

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
    from .analysis import natural_frequencies_hz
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
    try:
        n = np.asarray(direction, dtype=float)
    except (TypeError, ValueError):
        n = np.zeros(0)
    if n.shape != (4,) or not np.all(np.isfinite(n)) or not np.any(n):
        raise ValueError(f"direction must be four finite numbers, not all zero, got {direction!r}")
    n = n / np.linalg.norm(n)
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
    from .simulate import estimate_cost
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
    from .simulate import estimate_cost
    t_end = _t_end(t_end)
    max_segments = _segments(max_segments)
    c = estimate_cost(system, t_end, 2, initial, method=method)
    _, lo, _ = _tau_limits(system, t_end, max_segments)
    if tau is not None:
        lo = max(float(tau), t_end / max_segments)
    segments = min(max_segments, math.ceil(t_end / lo)) + 1
    return c._replace(seconds=2 * c.seconds + 2 * segments * _SECONDS_PER_CALL,
                      switches=2 * c.switches, steps=2 * c.steps)


# ---------------------------------------------------------------------------
# Classification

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


# ---------------------------------------------------------------------------
# Backbone: dominant frequencies against the impact energy

#: default simulated time of each backbone run [s]: ~40 periods of the article's cases
BACKBONE_T_END = 2.0
#: the most impacts one backbone sweeps
MAX_BACKBONE = 1000
#: output instants per period of the fastest motion in a backbone run: what
#: `flangedyn.analysis.resolved_frequency` needs to read the output as it is
_SAMPLES_BACKBONE = 20


@dataclass(frozen=True)
class Backbone:
    """Dominant frequencies of u and θ against the impact (`backbone`).

    Arrays of shape (k,), one entry per impact θ̇0 [rad/s]: ``f_u_hz``,
    ``f_theta_hz`` [Hz] (NaN where `flangedyn.analysis.resolved_frequency` finds
    none: no motion, too short, escaped early, too long to resolve), ``energy_J``
    [J] the initial energy;
    ``status`` and ``note`` per run; ``t_end`` [s] of each run.
    """

    theta_dot0: np.ndarray
    f_u_hz: np.ndarray
    f_theta_hz: np.ndarray
    energy_J: np.ndarray
    status: tuple[str, ...]
    note: tuple[str, ...]
    t_end: float

    def as_dict(self) -> dict:
        def lst(a):
            return [None if not math.isfinite(v) else float(v) for v in a]
        return {"theta_dot0": lst(self.theta_dot0), "f_u_hz": lst(self.f_u_hz),
                "f_theta_hz": lst(self.f_theta_hz), "energy_J": lst(self.energy_J),
                "status": list(self.status), "note": list(self.note), "t_end": self.t_end}


def _impacts(values) -> np.ndarray:
    try:
        v = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"theta_dot0 must be numbers in rad/s, got {values!r}") from None
    if v.ndim != 1 or not 1 <= v.size <= MAX_BACKBONE or not np.all(np.isfinite(v)):
        raise ValueError(f"theta_dot0 must be 1 to {MAX_BACKBONE} finite numbers in rad/s, "
                         f"got {values!r}")
    return v


def _backbone_points(system, state, t_end, method) -> int:
    from .analysis import highest_frequency_hz
    from .simulate import estimate_cost
    f = max(estimate_cost(system, t_end, 2, state, method=method).frequency_hz,
            highest_frequency_hz(system, state, method=method))
    return int(min(max(math.ceil(_SAMPLES_BACKBONE * f * t_end) + 1, 2001), MAX_SECTION_POINTS))


def backbone(system: System, initial: State, theta_dot0, *, t_end: float = BACKBONE_T_END,
             rtol: float | None = None, method: str | None = None) -> Backbone:
    """Dominant frequencies of u and θ as the impact θ̇0 (the energy) is swept.

    Parameters
    ----------
    system : System
        Any spring law.
    initial : State
        The other initial values (u0, θ0, u̇0); its θ̇0 is replaced by each value.
    theta_dot0 : sequence of float
        The impacts [rad/s].
    t_end : float
        Simulated time of each run [s] (default 2: ~40 periods of the article's
        cases).
    rtol, method
        Passed to `flangedyn.simulate`.

    Returns
    -------
    Backbone

    Notes
    -----
    Each run is sampled at 20 points per period of its fastest motion (at most
    `MAX_SECTION_POINTS`) and its dominant frequencies read by
    `flangedyn.analysis.dominant_frequencies`: from the motion up to an escape, and
    None with a note where the run is too long to be resolved. A
    bilinear (or linear) law is positively homogeneous, f(λδ) = λ f(δ): the
    motion from λ·θ̇0 is λ times the motion from θ̇0, so its backbone is flat;
    a polynomial law's frequencies move with the energy (hardening or softening).
    """
    from .analysis import dominant_frequencies
    values = _impacts(theta_dot0)
    t_end = _t_end(t_end)
    fu, fth, energy, status, note = [], [], [], [], []
    for v in values:
        st = State(initial.u, initial.theta, initial.u_dot, float(v))
        d1, d2 = system.to_delta(st.u, st.theta)
        w1, w2 = system.to_delta(st.u_dot, st.theta_dot)
        energy.append(float(system.energy(d1, d2, w1, w2)))
        if st == State():
            fu.append(math.nan)
            fth.append(math.nan)
            status.append("ok")
            note.append("no motion")
            continue
        r = simulate(system, st, t_end=t_end, n_points=_backbone_points(system, st, t_end, method),
                     rtol=rtol, method=method)
        peaks = dominant_frequencies(r)
        pu, pt = peaks["u"], peaks["theta"]
        fu.append(math.nan if pu.frequency_hz is None else pu.frequency_hz)
        fth.append(math.nan if pt.frequency_hz is None else pt.frequency_hz)
        status.append(r.status)
        why = [f"{k}: {p.reason}" for k, p in (("u", pu), ("theta", pt)) if p.reason]
        note.append("; ".join(why) if r.ok else r.message)
    return Backbone(values, np.array(fu), np.array(fth), np.array(energy), tuple(status),
                    tuple(note), t_end)


def backbone_cost(system: System, initial: State, theta_dot0, *,
                  t_end: float = BACKBONE_T_END, method: str | None = None):
    """`flangedyn.estimate_cost` of `backbone`: the sum over its runs."""
    from .simulate import estimate_cost
    values = _impacts(theta_dot0)
    t_end = _t_end(t_end)
    total = None
    for v in values:
        st = State(initial.u, initial.theta, initial.u_dot, float(v))
        c = estimate_cost(system, t_end, _backbone_points(system, st, t_end, method), st,
                          method=method)
        total = c if total is None else total._replace(
            seconds=total.seconds + c.seconds, switches=total.switches + c.switches,
            steps=total.steps + c.steps, points=total.points + c.points,
            frequency_hz=max(total.frequency_hz, c.frequency_hz))
    return total
