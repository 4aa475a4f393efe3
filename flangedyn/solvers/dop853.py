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

Zone switches are located on the dense output (bisection to round-off of the
interpolant) whenever a spring changes sign across a step.

References: E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential
Equations I*, Sec. II.5 and II.6; article section 7 (its MATLAB ODE solution).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _dc

# The tableau is data: the same arrays scipy's DOP853 uses.
_NS = _dc.N_STAGES
_A = np.ascontiguousarray(_dc.A, dtype=np.float64)
_B = np.ascontiguousarray(_dc.B, dtype=np.float64)
_C = np.ascontiguousarray(_dc.C, dtype=np.float64)
_E3 = np.ascontiguousarray(_dc.E3, dtype=np.float64)
_E5 = np.ascontiguousarray(_dc.E5, dtype=np.float64)
_D = np.ascontiguousarray(_dc.D, dtype=np.float64)

OK, ESCAPED, NON_FINITE, STEP_TOO_SMALL, TOO_MANY_STEPS, SWITCH_CAPACITY = range(6)

_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0
_ERR_EXP = -1.0 / 8.0


@njit(cache=True, inline="always")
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


@njit(cache=True)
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


@njit(cache=True)
def integrate(y0, t_out, t_end, L, inv_m, l_over_j, p1, p2, p3, damp, rtol, atol, h0, fixed,
              esc_lo, esc_hi, tension0, sw_t, sw_from, sw_to, max_steps, out):
    """Integrate from ``y0 = (u, θ, u̇, θ̇)`` to ``t_end``.

    Writes the state at ``t_out`` into ``out`` (n, 4) and zone switches into the
    ``sw_*`` arrays. With ``fixed`` true every step has length ``h0`` (for
    convergence-order tests). Returns (status, n_filled, n_switches, t_stop, n_steps,
    n_rejected).
    """
    n = t_out.shape[0]
    K = np.zeros((16, 4))
    F = np.zeros((7, 4))
    y = y0.copy()
    y_new = np.empty(4)
    tmp = np.empty(4)
    f = np.empty(4)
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
    nsw = 0
    nsteps = 0
    nrej = 0
    h_abs = h0
    roots = np.empty(2)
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
            for s in range(1, _NS):
                for c in range(4):
                    acc = 0.0
                    for j in range(s):
                        acc += _A[s, j] * K[j, c]
                    tmp[c] = y[c] + h * acc
                _rhs(tmp, K[s], L, inv_m, l_over_j, p1, p2, p3, damp)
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
        # does this step need the interpolant?
        n1 = y_new[0] + L * y_new[1]
        n2 = y_new[0] - L * y_new[1]
        nv1 = y_new[2] + L * y_new[3]
        nv2 = y_new[2] - L * y_new[3]
        new_t1 = n1 > 0.0 or (n1 == 0.0 and nv1 >= 0.0)
        new_t2 = n2 > 0.0 or (n2 == 0.0 and nv2 >= 0.0)
        crossing = (new_t1 != tension[0]) or (new_t2 != tension[1])
        if crossing or (k < n and t_out[k] <= t_new):
            for s in range(_NS + 1, 16):
                for c in range(4):
                    acc = 0.0
                    for j in range(s):
                        acc += _A[s, j] * K[j, c]
                    tmp[c] = y[c] + h * acc
                _rhs(tmp, K[s], L, inv_m, l_over_j, p1, p2, p3, damp)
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
        if crossing:
            # switch instants on the interpolant, in time order
            for i in range(2):
                roots[i] = math.inf
                newt = new_t1 if i == 0 else new_t2
                if newt != tension[i]:
                    lo = 0.0
                    hi = 1.0
                    side = tension[i]
                    for _ in range(100):
                        mid = 0.5 * (lo + hi)
                        if mid <= lo or mid >= hi:
                            break
                        um = _dense(F, y, mid, 0)
                        lth = L * _dense(F, y, mid, 1)
                        dm = um + lth if i == 0 else um - lth
                        if (dm >= 0.0) == side:
                            lo = mid
                        else:
                            hi = mid
                    roots[i] = t + hi * h
            first = 0 if roots[0] <= roots[1] else 1
            for r in range(2):
                i = first if r == 0 else 1 - first
                if roots[i] == math.inf:
                    continue
                if nsw >= sw_t.shape[0]:
                    return SWITCH_CAPACITY, k, nsw, t, nsteps, nrej
                zf = (1 if tension[1] else 2) if tension[0] else (4 if tension[1] else 3)
                tension[i] = not tension[i]
                zt = (1 if tension[1] else 2) if tension[0] else (4 if tension[1] else 3)
                sw_t[nsw] = roots[i]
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
