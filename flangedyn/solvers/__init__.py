"""Solvers: one module per way of solving, one entry point (`simulate`).

Contract
--------
A solver is a function ``solve(problem) -> Result`` registered in `SOLVERS` under
its public name. It receives a `Problem` (validated system, initial state in
spring coordinates, output instants, tolerances) and must return a `Result` with
the state at every output instant it reached, the exact list of zone switches,
a status from `flangedyn.result.STATUSES` with a one-line message, and the wall
time of the solve alone (no JIT compilation: `warmup` is called first).

=================  ===========================================================
``closed-form``    linear springs: Eqs. 26-29, exact
``exact-modal``    bilinear springs: zone-by-zone modal propagation, exact
``dop853``         any polynomial spring: compiled adaptive DOP853 + dense output
=================  ===========================================================
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..result import Result, Switch
from ..springs import Bilinear, Linear, PolynomialSpring
from ..system import State, System
from . import damped, dop853, modal

DEFAULT_RTOL = 1e-12


@dataclass(frozen=True)
class Problem:
    system: System
    initial: State
    delta0: np.ndarray      # (δ1, δ2)
    delta_dot0: np.ndarray  # (δ̇1, δ̇2)
    zone0: int
    t: np.ndarray
    t_end: float
    rtol: float
    delta_scale: float       # amplitude scale of the springs [m]
    fixed_step: float | None = None


def _switches(t, fr, to, n) -> list[Switch]:
    return [Switch(float(t[i]), int(fr[i]), int(to[i])) for i in range(n)]


def _switch_capacity(p: Problem, omega_max: float) -> int:
    return int(8 * p.t_end * omega_max / (2 * math.pi)) + 64


def _damped_run(p: Problem, k_tension: float, k_compression: float):
    s = p.system
    lam, V, W = damped.zone_exponentials(s, k_tension, k_compression)
    n = p.t.size
    outs = [np.empty(n) for _ in range(4)]
    zone = np.empty(n, dtype=np.int8)
    y0 = np.array([p.initial.u, p.initial.theta, p.initial.u_dot, p.initial.theta_dot])
    cap = _switch_capacity(p, float(np.abs(lam).max()))
    same = simultaneous_tolerance(2 * math.pi / float(np.abs(lam).max()))
    while True:
        sw_t, sw_f, sw_to = np.empty(cap), np.empty(cap, np.int8), np.empty(cap, np.int8)
        status, nsw, nseg = damped.propagate(
            lam, V, W, s.L, y0, p.zone0 - 1, p.t, p.t_end, p.delta_scale, same, sw_t, sw_f,
            sw_to, cap, *outs, zone)
        if status != damped.SWITCH_CAPACITY:
            break
        cap *= 4
    status = {damped.OK: modal.OK, damped.SWITCH_LIMIT: modal.SWITCH_LIMIT}[status]
    return status, outs, zone, _switches(sw_t, sw_f, sw_to, nsw), nseg


def _damped_oscillator(x0, v0, w, sigma, t):
    """x'' + 2σ x' + w² x = 0 from (x0, v0): exact (under-, critically, over-damped)."""
    e = np.exp(-sigma * t)
    if sigma < w:
        wd = math.sqrt(w * w - sigma * sigma)
        c, sn = np.cos(wd * t), np.sin(wd * t)
        return (e * (x0 * c + (v0 + sigma * x0) / wd * sn),
                e * (v0 * c - (w * w * x0 + sigma * v0) / wd * sn))
    if sigma == w:
        return e * (x0 + (v0 + sigma * x0) * t), e * (v0 - sigma * (v0 + sigma * x0) * t)
    wh = math.sqrt(sigma * sigma - w * w)
    ch, sh = np.cosh(wh * t), np.sinh(wh * t)
    return (e * (x0 * ch + (v0 + sigma * x0) / wh * sh),
            e * (v0 * ch - (w * w * x0 + sigma * v0) / wh * sh))


def _modal_run(p: Problem, k_tension: float, k_compression: float):
    s = p.system
    if s.damping > 0:
        return _damped_run(p, k_tension, k_compression)
    omega, phi, proj = modal.zone_modes_delta(s, k_tension, k_compression)
    n = p.t.size
    outs = [np.empty(n) for _ in range(4)]
    zone = np.empty(n, dtype=np.int8)
    cap = _switch_capacity(p, omega.max())
    same = simultaneous_tolerance(2 * math.pi / float(omega.max()))
    while True:
        sw_t, sw_f, sw_to = np.empty(cap), np.empty(cap, np.int8), np.empty(cap, np.int8)
        status, nsw, nseg = modal.propagate(
            omega, phi, proj, p.delta0, p.delta_dot0, p.zone0 - 1, p.t, p.t_end,
            p.delta_scale, same, sw_t, sw_f, sw_to, cap, *outs, zone)
        if status != modal.SWITCH_CAPACITY:
            break
        cap *= 4
    return status, outs, zone, _switches(sw_t, sw_f, sw_to, nsw), nseg


def _result(p, solver, outs, zone, switches, status, message, seconds, n=None,
            t_stop=None, **stats):
    n = p.t.size if n is None else n
    return Result(system=p.system, initial=p.initial, t=p.t[:n].copy(),
                  delta1=outs[0][:n], delta2=outs[1][:n], delta_dot1=outs[2][:n],
                  delta_dot2=outs[3][:n], zone=zone[:n], switches=switches,
                  initial_zone=p.zone0, status=status, message=message,
                  solver=solver, solve_seconds=seconds, t_requested=p.t_end,
                  t_stop=t_stop, stats=stats)


def solve_closed_form(p: Problem) -> Result:
    """Linear springs: u and θ are independent harmonic motions (Eqs. 26-29)."""
    s = p.system
    a = s.spring.a
    t0 = time.perf_counter()
    w1 = math.sqrt(2 * a / s.m)
    w2 = math.sqrt(2 * a * s.L**2 / s.J)
    i = p.initial
    u0, th0, ud0, thd0 = i.u, i.theta, i.u_dot, i.theta_dot
    t = p.t
    if s.damping > 0:  # m ü + 2c u̇ + 2a u = 0,  J θ̈ + 2cL² θ̇ + 2aL² θ = 0
        u, ud = _damped_oscillator(u0, ud0, w1, s.damping / s.m, t)
        th, thd = _damped_oscillator(th0, thd0, w2, s.damping * s.L**2 / s.J, t)
    else:
        c1, s1 = np.cos(w1 * t), np.sin(w1 * t)
        c2, s2 = np.cos(w2 * t), np.sin(w2 * t)
        u = u0 * c1 + ud0 / w1 * s1
        ud = -u0 * w1 * s1 + ud0 * c1
        th = th0 * c2 + thd0 / w2 * s2
        thd = -th0 * w2 * s2 + thd0 * c2
    d1, d2 = s.to_delta(u, th)
    v1, v2 = s.to_delta(ud, thd)
    # The switch instants are the sign changes of δi(t) = u(t) ± Lθ(t): the same
    # root finder as the bilinear solver, with k+ = k−.
    status, _, zone, switches, _ = _modal_run(p, a, a)
    seconds = time.perf_counter() - t0
    what = "with viscous damping" if s.damping > 0 else "(Eqs. 26-29)"
    return _result(p, "closed-form", (d1, d2, v1, v2), zone, switches, "ok",
                   f"closed-form solution {what}", seconds)


def solve_exact_modal(p: Problem) -> Result:
    """Bilinear springs: exact zone-by-zone modal propagation (model.md §4)."""
    spring = p.system.spring
    t0 = time.perf_counter()
    if isinstance(spring, Linear):
        kt = kc = spring.a
    else:
        kt, kc = spring.a, spring.b
    status, outs, zone, switches, nseg = _modal_run(p, kt, kc)
    seconds = time.perf_counter() - t0
    if status == modal.SWITCH_LIMIT:
        n = int(np.searchsorted(p.t, switches[-1].t, side="right")) if switches else 0
        return _result(p, "exact-modal", outs, zone, switches, "failed",
                       f"stopped after {len(switches)} zone switches", seconds, n=n,
                       t_stop=switches[-1].t if switches else 0.0, segments=nseg)
    how = "exact damped solution (matrix exponential)" if p.system.damping > 0 else \
        "exact modal solution"
    return _result(p, "exact-modal", outs, zone, switches, "ok",
                   f"{how}, {nseg} zone segments", seconds, segments=nseg)


_DOP_MESSAGES = {
    dop853.ESCAPED: ("escaped", "the state ran off toward infinity at t = {t:.6g} s"),
    dop853.NON_FINITE: ("non-finite", "the state became non-finite at t = {t:.6g} s"),
    dop853.STEP_TOO_SMALL: ("failed", "step size became too small at t = {t:.6g} s"),
    dop853.TOO_MANY_STEPS: ("failed", "step limit reached at t = {t:.6g} s"),
}


def simultaneous_tolerance(period_min: float, rtol: float = 0.0) -> float:
    """Crossings of the two springs closer than this [s] are one switch, from the
    zone before the first to the zone after the second (every solver's rule).

    ``SIMULTANEOUS`` of the shortest natural period, or ``SIMULTANEOUS_RTOL × rtol``
    of it for an integrator whose crossing instants are only as accurate as its
    tolerance: both far below any sampling of the motion, far above the round-off
    of a crossing that is simultaneous in exact arithmetic (a motion through the
    origin of the δ1–δ2 plane).
    """
    return max(SIMULTANEOUS, SIMULTANEOUS_RTOL * rtol) * period_min


#: see `simultaneous_tolerance`
SIMULTANEOUS = 1e-12
SIMULTANEOUS_RTOL = 1e3


def solve_dop853(p: Problem) -> Result:
    """Any polynomial spring: compiled DOP853 with dense output."""
    s = p.system
    p1, p2, p3 = s.spring.force_poly(s.formulation)
    g11, g12 = s.inverse_mass_delta
    lo, hi = s.spring.escape_limits(s.formulation)
    bar_lo, bar_hi = s.spring.escape_barriers(s.formulation)
    y0 = np.array([p.initial.u, p.initial.theta, p.initial.u_dot, p.initial.theta_dot],
                  dtype=float)
    L = s.L
    # each coordinate at the amplitude its share of the energy allows (small-motion
    # stiffness k0: V = k0 u² for u alone, k0 L² θ² for θ alone), or its start
    e0 = abs(float(s.energy(*p.delta0, *p.delta_dot0)))
    k0 = float(s.spring.tangent(0.0, s.formulation))
    reach = np.array([math.sqrt(e0 / k0), math.sqrt(e0 / k0) / L,
                      math.sqrt(2 * e0 / s.m), math.sqrt(2 * e0 / s.J)])
    atol = p.rtol * np.maximum(np.maximum(reach, np.abs(y0)), 1e-300)
    w_max = math.sqrt(abs(p1) * (abs(g11) + abs(g12)))
    fixed = p.fixed_step is not None
    h0 = p.fixed_step if fixed else 2 * math.pi / w_max / 100
    same = simultaneous_tolerance(2 * math.pi / w_max, p.rtol)
    n = p.t.size
    out = np.empty((n, 4))
    bar_info = np.empty(3)
    tension0 = np.array([p.zone0 in (1, 2), p.zone0 in (1, 4)])
    cap = _switch_capacity(p, w_max)
    t0 = time.perf_counter()
    while True:
        sw_t, sw_f, sw_to = np.empty(cap), np.empty(cap, np.int8), np.empty(cap, np.int8)
        status, k, nsw, t_stop, nsteps, nrej = dop853.integrate(
            y0, p.t, p.t_end, L, 1.0 / s.m, L / s.J, p1, p2, p3, s.damping, p.rtol, atol, h0,
            fixed, lo, hi, bar_lo, bar_hi, tension0, same, sw_t, sw_f, sw_to, 20_000_000,
            out, bar_info)
        if status != dop853.SWITCH_CAPACITY:
            break
        cap *= 4
    seconds = time.perf_counter() - t0
    outs = (*s.to_delta(out[:, 0], out[:, 1]), *s.to_delta(out[:, 2], out[:, 3]))
    d1, d2, v1, v2 = (o[:k] for o in outs)
    zone = s.zone(d1, d2, v1, v2).astype(np.int8) if k else np.empty(0, np.int8)
    switches = _switches(sw_t, sw_f, sw_to, nsw)
    stats = dict(steps=nsteps, rejected=nrej, rtol=p.rtol)
    t_bar = float(bar_info[0])
    if t_bar >= 0.0 and status in (dop853.OK, dop853.ESCAPED):
        # passing the potential's maximum is the escape, whether or not the run
        # was long enough to see the spring run away
        i, level = int(bar_info[1]), float(bar_info[2])
        stats["t_escape"] = t_bar
        after = ("stopped at t = {:.6g} s, far past it".format(t_stop)
                 if status == dop853.ESCAPED else "the run ended before it ran away")
        msg = (f"spring {i} passed its potential barrier (the maximum of V, δ = "
               f"{level:.4g} m) at t = {t_bar:.6g} s: the motion runs off to infinity "
               f"(escape; {after})")
        return _result(p, "dop853", outs, zone, switches, "escaped", msg, seconds, n=k,
                       t_stop=t_stop, **stats)
    if status == dop853.OK:
        return _result(p, "dop853", outs, zone, switches, "ok",
                       f"DOP853, {nsteps} steps, rtol {p.rtol:g}", seconds, n=k, **stats)
    name, msg = _DOP_MESSAGES[status]
    return _result(p, "dop853", outs, zone, switches, name, msg.format(t=t_stop),
                   seconds, n=k, t_stop=t_stop, **stats)


#: public solver name -> function
SOLVERS = {
    "closed-form": solve_closed_form,
    "exact-modal": solve_exact_modal,
    "dop853": solve_dop853,
}


def default_solver(system: System) -> str:
    if isinstance(system.spring, Linear):
        return "closed-form"
    if isinstance(system.spring, Bilinear):
        return "exact-modal"
    if isinstance(system.spring, PolynomialSpring):
        return "dop853"
    raise ValueError(f"no solver for spring {system.spring!r}")


_compile_seconds: float | None = None


def warmup() -> float:
    """Compile (or load from numba's on-disk cache) every kernel; returns seconds.

    Called once per process by `simulate` before it times anything.
    """
    global _compile_seconds
    if _compile_seconds is None:
        from ..springs import make_spring
        t0 = time.perf_counter()
        for model, c in (("bilinear", 0.0), ("cubic", 0.0), ("bilinear", 0.1)):
            sys_ = System(1.0, 1.0, 1.0, make_spring(model), damping=c)
            _solve(sys_, State(theta_dot=1e-3), 0.01, 3, DEFAULT_RTOL, None, None)
        _compile_seconds = time.perf_counter() - t0
    return _compile_seconds


def _solve(system, initial, t_end, n_points, rtol, method, fixed_step):
    s = system
    d0 = np.array(s.to_delta(initial.u, initial.theta), dtype=float)
    v0 = np.array(s.to_delta(initial.u_dot, initial.theta_dot), dtype=float)
    zone0 = int(s.zone(d0[0], d0[1], v0[0], v0[1]))
    e0 = float(s.energy(d0[0], d0[1], v0[0], v0[1]))
    k0 = float(s.spring.tangent(0.0, s.formulation))
    delta_scale = max(np.abs(d0).max(), math.sqrt(2 * abs(e0) / k0), 1e-300)
    t = np.linspace(0.0, t_end, n_points)
    p = Problem(s, initial, d0, v0, zone0, t, float(t_end), rtol, delta_scale, fixed_step)
    method = method or default_solver(s)
    if method not in SOLVERS:
        raise ValueError(f"method must be one of {', '.join(SOLVERS)}, got {method!r}")
    if method == "exact-modal" and not isinstance(s.spring, (Linear, Bilinear)):
        raise ValueError("method 'exact-modal' needs a linear or bilinear spring")
    if method == "closed-form" and not isinstance(s.spring, Linear):
        raise ValueError("method 'closed-form' needs a linear spring")
    if method == "dop853" and not isinstance(s.spring, PolynomialSpring):
        raise ValueError("method 'dop853' needs a polynomial spring "
                         "(linear, quadratic or cubic)")
    return SOLVERS[method](p)
