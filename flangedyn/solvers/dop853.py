"""A numba-compiled Dormand–Prince 8(5,3) integrator for polynomial springs.

The method is exactly scipy's ``DOP853`` (same Butcher tableau, taken from
``scipy.integrate._ivp.dop853_coefficients``, same 5th/3rd-order error estimate,
same step-size controller and 7th-order dense output), compiled for the 4-state
system ``m ü = −(f(δ1) + f(δ2))``, ``J θ̈ = −L (f(δ1) − f(δ2))``, ``δ1,2 = u ± Lθ``,
``f(δ) = p1 δ + p2 δ² + p3 δ³``. The state is (u, θ, u̇, θ̇): there the mass matrix
is diagonal, so the error control sees the axial and the rotational motion each
at its own scale however far apart m and J/L² are (in spring coordinates one of
them is a small difference of two large numbers). Compiling the whole
loop removes the per-step Python overhead that dominates ``solve_ivp`` on a small
system.

Zone switches are located on each step's dense output: every sign change of δ1
and δ2 the interpolant holds (a dip and return inside one step included: its
extrema are located too), each bisected to round-off. Crossings of the two
springs closer than a stated tolerance are one switch (`flangedyn.solvers` gives
the rule). The passage over a potential barrier is located the same way.

References: E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential
Equations I*, Sec. II.5 and II.6; article section 7 (its MATLAB ODE solution).
"""

from __future__ import annotations

import math

import time

import numpy as np
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _dc

from ..springs import PolynomialSpring
from .base import Solver
from .common import (grow_until_fits, limit_message, make_result, simultaneous_tolerance,
                     switch_capacity, switches)

# The tableau is data: the same arrays scipy's DOP853 uses.
_NS = _dc.N_STAGES
_A = np.ascontiguousarray(_dc.A, dtype=np.float64)
_B = np.ascontiguousarray(_dc.B, dtype=np.float64)
_C = np.ascontiguousarray(_dc.C, dtype=np.float64)
_E3 = np.ascontiguousarray(_dc.E3, dtype=np.float64)
_E5 = np.ascontiguousarray(_dc.E5, dtype=np.float64)
_D = np.ascontiguousarray(_dc.D, dtype=np.float64)

OK, ESCAPED, NON_FINITE, STEP_TOO_SMALL, TOO_MANY_STEPS, SWITCH_CAPACITY, SWITCH_LIMIT = range(7)

_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0
_ERR_EXP = -1.0 / 8.0


@njit(cache=True, nogil=True, inline="always")
def _rhs(y, out, L, inv_m, l_over_j, p1, p2, p3, damp):
    d1 = y[0] + L * y[1]
    d2 = y[0] - L * y[1]
    # spring force plus the damper in parallel, c·δ̇i
    f1 = d1 * (p1 + d1 * (p2 + d1 * p3)) + damp * (y[2] + L * y[3])
    f2 = d2 * (p1 + d2 * (p2 + d2 * p3)) + damp * (y[2] - L * y[3])
    out[0] = y[2]
    out[1] = y[3]
    out[2] = -(f1 + f2) * inv_m
    out[3] = -(f1 - f2) * l_over_j


@njit(cache=True, nogil=True, inline="always")
def _stages(K, y, h, tmp, first, last, L, inv_m, l_over_j, p1, p2, p3, damp):
    """Runge–Kutta stages ``first`` … ``last − 1`` into the rows of K."""
    for s in range(first, last):
        for c in range(4):
            acc = 0.0
            for j in range(s):
                acc += _A[s, j] * K[j, c]
            tmp[c] = y[c] + h * acc
        _rhs(tmp, K[s], L, inv_m, l_over_j, p1, p2, p3, damp)


@njit(cache=True, nogil=True)
def _dense(F, y_old, x, i):
    """Component i of the 7th-order interpolant at x in [0, 1]."""
    r = 0.0
    for m in range(6, -1, -1):
        r += F[m, i]
        if (6 - m) % 2 == 0:
            r *= x
        else:
            r *= 1.0 - x
    return r + y_old[i]


@njit(cache=True, nogil=True)
def _spring_poly(F, y_old, L, sign, c):
    """Monomial coefficients ``c[0..7]`` of δ(x) = u(x) + sign·L·θ(x) on the step's
    7th-order interpolant, x in [0, 1] (``_dense`` expanded)."""
    for j in range(8):
        c[j] = 0.0
    deg = 0
    c[0] = F[6, 0] + sign * L * F[6, 1]
    for m in range(6, -1, -1):
        if m < 6:
            c[0] += F[m, 0] + sign * L * F[m, 1]
        if (6 - m) % 2 == 0:
            # multiply by x
            for j in range(deg + 1, 0, -1):
                c[j] = c[j - 1]
            c[0] = 0.0
        else:
            # multiply by (1 − x)
            for j in range(deg + 1, 0, -1):
                c[j] = c[j] - c[j - 1]
        deg += 1
    c[0] += y_old[0] + sign * L * y_old[1]


@njit(cache=True, nogil=True, inline="always")
def _horner(c, x):
    r = c[7]
    for j in range(6, -1, -1):
        r = r * x + c[j]
    return r


@njit(cache=True, nogil=True, inline="always")
def _horner_d(c, x):
    r = 7.0 * c[7]
    for j in range(6, 0, -1):
        r = r * x + j * c[j]
    return r


@njit(cache=True, nogil=True, inline="always")
def _beyond(v, level, above):
    """Has the value left the side it is on (strictly; equality stays)?"""
    return v < level if above else v > level


@njit(cache=True, nogil=True)
def _level_crossings(c, level, above, xs, nmax):
    """Every crossing of δ(x) = level in (0, 1] by the polynomial ``c``, starting on
    the side ``above`` (δ ≥ level) at x = 0. Writes the x of each crossing (the
    first point past the level, to round-off) into ``xs``; returns their count.

    The sign changes a step's interpolant holds are all seen, including a dip and
    return inside the step: the polynomial is monotone between consecutive
    extrema, and the extrema are located as the roots of δ'(x) (sampled at 1/16 of
    the step, each sign change bisected).
    """
    # cheap exclusion: |Σ_{j≥1} c_j x^j| ≤ Σ|c_j| on [0, 1]
    tail = 0.0
    for j in range(1, 8):
        tail += abs(c[j])
    if above and c[0] - level > tail:
        return 0
    if (not above) and level - c[0] > tail:
        return 0
    n = 0
    x_prev = 0.0          # the last point looked at; δ there is on the side `above`
    da = _horner_d(c, 0.0)
    for s in range(1, 17):
        xa = (s - 1) / 16.0
        xb = s / 16.0
        db = _horner_d(c, xb)
        npts = 0
        if da != 0.0 and (da > 0.0) != (db > 0.0):
            # δ' changes sign: an extremum inside, located by bisection
            lo = xa
            hi = xb
            up = da > 0.0
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if mid <= lo or mid >= hi:
                    break
                if (_horner_d(c, mid) > 0.0) == up:
                    lo = mid
                else:
                    hi = mid
            xe = lo
            npts = 2
        else:
            xe = xb
            npts = 1
        for q in range(npts):
            xp = xe if q == 0 else xb
            if _beyond(_horner(c, xp), level, above):
                # δ is monotone on (x_prev, xp]: one crossing, bisected to the
                # first point past the level
                lo = x_prev
                hi = xp
                for _ in range(100):
                    mid = 0.5 * (lo + hi)
                    if mid <= lo or mid >= hi:
                        break
                    if _beyond(_horner(c, mid), level, above):
                        hi = mid
                    else:
                        lo = mid
                if n < nmax:
                    xs[n] = hi
                    n += 1
                above = not above
            x_prev = xp
        da = db
    return n


@njit(cache=True, nogil=True)
def integrate(y0, t_out, t_end, L, inv_m, l_over_j, p1, p2, p3, damp, rtol, atol, h0, fixed,
              esc_lo, esc_hi, bar_lo, bar_hi, tension0, same, sw_t, sw_from, sw_to,
              max_switches, max_steps, out, bar_info):
    """Integrate from ``y0 = (u, θ, u̇, θ̇)`` to ``t_end``.

    Writes the state at ``t_out`` into ``out`` (n, 4) and zone switches into the
    ``sw_*`` arrays. Every sign change of δ1, δ2 on each step's interpolant is a
    crossing; crossings of the two springs closer than ``same`` [s] are one switch
    from the zone before to the zone after (as in `modal.propagate`). The first
    passage of a spring over its potential barrier (``bar_lo`` < 0 < ``bar_hi``,
    ±inf for none) is located the same way: ``bar_info`` receives (t, spring 1/2, barrier),
    t = −1 when none. With ``fixed`` true every step has length ``h0``
    (convergence-order tests). Returns (status, n_filled, n_switches, t_stop,
    n_steps, n_rejected).
    """
    n = t_out.shape[0]
    K = np.zeros((16, 4))
    F = np.zeros((7, 4))
    y = y0.copy()
    y_new = np.empty(4)
    tmp = np.empty(4)
    f = np.empty(4)
    cpoly = np.empty(8)
    xs = np.empty(16)
    ev_t = np.empty(64)
    ev_i = np.empty(64, dtype=np.int64)
    _rhs(y, f, L, inv_m, l_over_j, p1, p2, p3, damp)
    t = 0.0
    k = 0
    while k < n and t_out[k] <= 0.0:
        for c in range(4):
            out[k, c] = y[c]
        k += 1
    tension = np.empty(2, dtype=np.bool_)
    tension[0] = tension0[0]
    tension[1] = tension0[1]
    bar_info[0] = -1.0
    bar_info[1] = 0.0
    for i in range(2):
        d = y[0] + L * y[1] if i == 0 else y[0] - L * y[1]
        if bar_info[0] < 0.0 and (d < bar_lo or d > bar_hi):
            bar_info[0] = 0.0   # starts beyond a barrier
            bar_info[1] = i + 1
            bar_info[2] = bar_lo if d < bar_lo else bar_hi
    barrier_open = bar_lo > -math.inf or bar_hi < math.inf
    nsw = 0
    nsteps = 0
    nrej = 0
    h_abs = h0
    while t < t_end:
        if nsteps >= max_steps:
            return TOO_MANY_STEPS, k, nsw, t, nsteps, nrej
        min_step = 10.0 * abs(np.nextafter(t, math.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                return STEP_TOO_SMALL, k, nsw, t, nsteps, nrej
            t_new = t + h_abs
            if t_new > t_end:
                t_new = t_end
            h = t_new - t
            # Runge–Kutta stages (K[0] = f(t, y), FSAL in K[12])
            for c in range(4):
                K[0, c] = f[c]
            _stages(K, y, h, tmp, 1, _NS, L, inv_m, l_over_j, p1, p2, p3, damp)
            for c in range(4):
                acc = 0.0
                for j in range(_NS):
                    acc += _B[j] * K[j, c]
                y_new[c] = y[c] + h * acc
            _rhs(y_new, K[_NS], L, inv_m, l_over_j, p1, p2, p3, damp)
            # error estimate (scipy's _estimate_error_norm)
            e5 = 0.0
            e3 = 0.0
            for c in range(4):
                sc = atol[c] + max(abs(y[c]), abs(y_new[c])) * rtol
                a5 = 0.0
                a3 = 0.0
                for j in range(_NS + 1):
                    a5 += _E5[j] * K[j, c]
                    a3 += _E3[j] * K[j, c]
                e5 += (a5 / sc) ** 2
                e3 += (a3 / sc) ** 2
            if e5 == 0.0 and e3 == 0.0:
                err = 0.0
            else:
                err = h * e5 / math.sqrt((e5 + 0.01 * e3) * 4.0)
            if fixed:
                break
            if err < 1.0:
                if err == 0.0:
                    factor = _MAX_FACTOR
                else:
                    factor = min(_MAX_FACTOR, _SAFETY * err ** _ERR_EXP)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            # a NaN error (overflow in a trial stage) counts as a rejection
            if err != err:
                h_abs *= _MIN_FACTOR
            else:
                h_abs *= max(_MIN_FACTOR, _SAFETY * err ** _ERR_EXP)
            rejected = True
            nrej += 1
        nsteps += 1
        finite = True
        for c in range(4):
            if not math.isfinite(y_new[c]):
                finite = False
        if not finite:
            return NON_FINITE, k, nsw, t, nsteps, nrej
        # the step's 7th-order interpolant (every step: events are found on it)
        _stages(K, y, h, tmp, _NS + 1, 16, L, inv_m, l_over_j, p1, p2, p3, damp)
        for c in range(4):
            dy = y_new[c] - y[c]
            F[0, c] = dy
            F[1, c] = h * K[0, c] - dy
            F[2, c] = 2.0 * dy - h * (K[_NS, c] + K[0, c])
            for r in range(4):
                acc = 0.0
                for j in range(16):
                    acc += _D[r, j] * K[j, c]
                F[3 + r, c] = h * acc
        # every crossing of zero by either spring in this step, in time order
        nev = 0
        for i in range(2):
            _spring_poly(F, y, L, 1.0 if i == 0 else -1.0, cpoly)
            m = _level_crossings(cpoly, 0.0, tension[i], xs, 16)
            for r in range(m):
                if nev < 64:
                    ev_t[nev] = t + xs[r] * h
                    ev_i[nev] = i
                    nev += 1
            if barrier_open and bar_info[0] < 0.0:
                # the barriers: passing outward from the well side
                for lvl in (bar_lo, bar_hi):
                    if lvl == -math.inf or lvl == math.inf:
                        continue
                    mb = _level_crossings(cpoly, lvl, lvl < 0.0, xs, 16)
                    if mb > 0:
                        tb = t + xs[0] * h
                        if bar_info[0] < 0.0 or tb < bar_info[0]:
                            bar_info[0] = tb
                            bar_info[1] = i + 1
                            bar_info[2] = lvl
        # insertion sort (a handful at most)
        for a in range(1, nev):
            tv = ev_t[a]
            iv = ev_i[a]
            b = a - 1
            while b >= 0 and ev_t[b] > tv:
                ev_t[b + 1] = ev_t[b]
                ev_i[b + 1] = ev_i[b]
                b -= 1
            ev_t[b + 1] = tv
            ev_i[b + 1] = iv
        for e in range(nev):
            i = ev_i[e]
            zf = (1 if tension[1] else 2) if tension[0] else (4 if tension[1] else 3)
            tension[i] = not tension[i]
            zt = (1 if tension[1] else 2) if tension[0] else (4 if tension[1] else 3)
            if nsw > 0 and ev_t[e] - sw_t[nsw - 1] <= same:
                # the same instant as the last switch, to round-off: one switch
                # from the zone before it to the zone after this one
                sw_to[nsw - 1] = zt
                if sw_from[nsw - 1] == zt:
                    nsw -= 1   # out and straight back: no switch at all
                continue
            if nsw >= max_switches:
                return SWITCH_LIMIT, k, nsw, ev_t[e], nsteps, nrej
            if nsw >= sw_t.shape[0]:
                return SWITCH_CAPACITY, k, nsw, t, nsteps, nrej
            sw_t[nsw] = ev_t[e]
            sw_from[nsw] = zf
            sw_to[nsw] = zt
            nsw += 1
        while k < n and t_out[k] <= t_new:
            x = (t_out[k] - t) / h
            for c in range(4):
                out[k, c] = _dense(F, y, x, c)
            k += 1
        t = t_new
        for c in range(4):
            y[c] = y_new[c]
            f[c] = K[_NS, c]
        d1 = y[0] + L * y[1]
        d2 = y[0] - L * y[1]
        if d1 < esc_lo or d2 < esc_lo or d1 > esc_hi or d2 > esc_hi:
            return ESCAPED, k, nsw, t, nsteps, nrej
    return OK, k, nsw, t, nsteps, nrej


_MESSAGES = {
    ESCAPED: ("escaped", "the state ran off toward infinity at t = {t:.6g} s"),
    NON_FINITE: ("non-finite", "the state became non-finite at t = {t:.6g} s"),
    STEP_TOO_SMALL: ("failed", "step size became too small at t = {t:.6g} s"),
}


class DOP853(Solver):
    """Any polynomial spring: compiled DOP853 with dense output (rtol, default 1e-12)."""

    name = "dop853"
    springs = (PolynomialSpring,)
    damping = True
    exact = False
    description = ("scipy's DOP853 tableau compiled with numba, state (u, θ, u̇, θ̇), "
                   "dense output, rtol 1e-12")

    def solve(self, p):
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
        out = np.empty((p.t.size, 4))
        bar_info = np.empty(3)
        tension0 = np.array([p.zone0 in (1, 2), p.zone0 in (1, 4)])
        t0 = time.perf_counter()

        def kernel(sw_t, sw_f, sw_to):
            return integrate(y0, p.t, p.t_end, L, 1.0 / s.m, L / s.J, p1, p2, p3, s.damping,
                             p.rtol, atol, h0, fixed, lo, hi, bar_lo, bar_hi, tension0, same,
                             sw_t, sw_f, sw_to, p.max_switches, p.max_steps, out, bar_info)

        (status, k, nsw, t_stop, nsteps, nrej), sw_t, sw_f, sw_to = grow_until_fits(
            kernel, switch_capacity(p, w_max), p.max_switches, SWITCH_CAPACITY)
        seconds = time.perf_counter() - t0
        done_ = out[:k]   # the rows past k were never written
        outs = (*s.to_delta(done_[:, 0], done_[:, 1]), *s.to_delta(done_[:, 2], done_[:, 3]))
        d1, d2, v1, v2 = outs
        zone = s.zone(d1, d2, v1, v2).astype(np.int8) if k else np.empty(0, np.int8)
        sw = switches(sw_t, sw_f, sw_to, nsw)
        stats = dict(steps=nsteps, rejected=nrej, rtol=p.rtol)

        def done(status_name, message, stop=None):
            return make_result(p, self.name, outs, zone, sw, status_name, message, seconds,
                               n=k, t_stop=stop, **stats)

        t_bar = float(bar_info[0])
        if t_bar >= 0.0 and status in (OK, ESCAPED):
            # passing the potential's maximum is the escape, whether or not the run
            # was long enough to see the spring run away
            i, level = int(bar_info[1]), float(bar_info[2])
            stats["t_escape"] = t_bar
            after = (f"stopped at t = {t_stop:.6g} s, far past it" if status == ESCAPED
                     else "the run ended before it ran away")
            return done("escaped", f"spring {i} passed its potential barrier (the maximum of "
                        f"V, δ = {level:.4g} m) at t = {t_bar:.6g} s: the motion runs off to "
                        f"infinity (escape; {after})", t_stop)
        if status == OK:
            return done("ok", f"DOP853, {nsteps} steps, rtol {p.rtol:g}")
        if status == TOO_MANY_STEPS:
            return done("failed", limit_message("step", p.max_steps, t_stop, "max_steps"), t_stop)
        if status == SWITCH_LIMIT:
            return done("failed", limit_message("switch", p.max_switches, t_stop,
                                                "max_switches"), t_stop)
        name, msg = _MESSAGES[status]
        return done(name, msg.format(t=t_stop), t_stop)
