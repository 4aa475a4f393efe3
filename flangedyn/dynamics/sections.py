"""Poincaré sections (docs/model.md §10): `poincare` returns the state at every
upward crossing of a section (δ2 = 0 by default), exactly in-zone for linear and
bilinear springs, by dense output and polishing for the others."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..result import Result
from ..simulate import simulate
from ..system import State, System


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
    from ..solvers import choose
    from ..springs import Bilinear, Linear
    return (system.damping == 0 and isinstance(system.spring, (Linear, Bilinear))
            and choose(system, method).exact)


def _grid_points(system, initial, t_end, section, method) -> int:
    """Output instants of the run a section is taken from (see `_SAMPLES_*`)."""
    from ..simulate import estimate_cost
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
        from ..solvers.modal import zone_modes_delta
        from ..springs import Bilinear
        sp = system.spring
        kt, kc = (sp.a, sp.b) if isinstance(sp, Bilinear) else (sp.a, sp.a)
        self.omega, self.phi, self.proj = zone_modes_delta(system, kt, kc)

    def __call__(self, zone, y, tau):
        from ..solvers.modal import advance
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
    from ..simulate import simulate
    from ..solvers.common import DEFAULT_RTOL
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
    from ..springs import PolynomialSpring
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
    from ..simulate import estimate_cost
    _section(section)
    t_end = _t_end(t_end)
    n = _grid_points(system, initial, t_end, section, method)
    c = estimate_cost(system, t_end, n, initial, method=method)
    if _exact_in_zone(system, method):
        return c
    return c._replace(seconds=2 * c.seconds, switches=2 * c.switches, steps=2 * c.steps)
