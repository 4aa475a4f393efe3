"""Exact zone-by-zone modal propagation for piecewise-linear springs (model.md §4).

Inside a zone the motion is linear, ``M_δ δ̈ + diag(k1, k2) δ = 0``, and is the sum
of its two normal modes. Each segment is propagated analytically up to the exact
instant where δ1 or δ2 changes sign (a root of a sum of two sinusoids), the
stiffness is switched and the next segment starts from that state. No time
stepping: the cost grows with the number of switches, and the result is exact to
round-off.

Root isolation samples each spring's deformation at 1/32 of the zone's shortest
period and also looks at every local extremum inside a sample interval, so a
spring that only grazes zero (two roots close together) is still caught; each
root is then polished by a safeguarded Newton iteration until the bracket is a
few ulps wide.

References: article Eqs. 22, 33-50 (the zone solutions) and Fig. 21 (the
time-stepping algorithm this replaces).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# kernel status codes
OK, SWITCH_CAPACITY, SWITCH_LIMIT = 0, 1, 2
_SAMPLES_PER_PERIOD = 32.0


def zone_modes_delta(system, k_tension: float, k_compression: float):
    """Per-zone ω [rad/s] (2,), mode shapes Φ_δ (2, 2) in (δ1, δ2), and the
    projection P with ``q = P · (s, d)``, ``s = (δ1 + δ2)/2 = u``,
    ``d = (δ1 − δ2)/2 = Lθ``. Zones are indexed 0-3 for I-IV.

    The modes are solved in (u, θ), where M = diag(m, J) is perfectly conditioned
    (`System.modes`), and only then mapped to spring coordinates: building M_δ
    first would lose m against J/L² (or the reverse) when they differ by decades.
    """
    L = system.L
    omega = np.empty((4, 2))
    phi = np.empty((4, 2, 2))
    proj = np.empty((4, 2, 2))
    for z, (t1, t2) in enumerate(((True, True), (True, False), (False, False), (False, True))):
        k1 = k_tension if t1 else k_compression
        k2 = k_tension if t2 else k_compression
        if system.mass_matrix_delta[0, 1] == 0.0:
            # uncoupled (mL² = J exactly): each spring is its own mode; keep the
            # shapes exactly diagonal so an idle spring stays exactly at 0
            md = system.mass_matrix_delta[0, 0]
            omega[z] = np.sqrt(np.array([k1, k2]) / md)
            phi[z] = np.diag([1.0, 1.0]) / math.sqrt(md)
            proj[z] = math.sqrt(md) * np.array([[1.0, 1.0], [1.0, -1.0]])
            continue
        w2, vec = system.modes(k1, k2)
        omega[z] = np.sqrt(w2)
        phi[z, 0] = vec[0] + L * vec[1]      # δ1 = u + Lθ
        phi[z, 1] = vec[0] - L * vec[1]      # δ2 = u − Lθ
        proj[z, :, 0] = system.m * vec[0]    # q = Φᵀ M (u, θ)
        proj[z, :, 1] = system.J * vec[1] / L
    return omega, phi, proj


@njit(cache=True)
def _eval(phi, om, q, qd, i, tau):
    """δ_i, δ̇_i, δ̈_i at local time τ of the current segment."""
    d = 0.0
    v = 0.0
    a = 0.0
    for j in range(2):
        c = math.cos(om[j] * tau)
        s = math.sin(om[j] * tau)
        x = q[j] * c + qd[j] / om[j] * s
        d += phi[i, j] * x
        v += phi[i, j] * (-q[j] * om[j] * s + qd[j] * c)
        a -= phi[i, j] * om[j] * om[j] * x
    return d, v, a


@njit(cache=True)
def _polish(phi, om, q, qd, i, sgn, lo, hi, on_derivative):
    """Safeguarded Newton for the root of h in [lo, hi], h(lo) > 0 >= h(hi), where
    h = sgn·δ_i, or h = −sgn·δ̇_i (locating a minimum of sgn·δ_i). Returns hi once
    the bracket is a few ulps wide."""
    x = 0.5 * (lo + hi)
    for _ in range(200):
        d, v, a = _eval(phi, om, q, qd, i, x)
        if on_derivative:
            g, gd = -sgn * v, -sgn * a
        else:
            g, gd = sgn * d, sgn * v
        if g > 0.0:
            lo = x
        else:
            hi = x
        if hi - lo <= 4.0 * 2.220446049250313e-16 * max(abs(hi), 1e-300):
            break
        xn = x - g / gd if gd != 0.0 else 0.5 * (lo + hi)
        if not (lo <= xn <= hi):
            xn = 0.5 * (lo + hi)
        elif abs(xn - x) <= 4.0 * 2.220446049250313e-16 * abs(x):
            return xn  # Newton has converged to round-off
        x = xn
    return hi


@njit(cache=True)
def _first_exit(phi, om, q, qd, i, sgn, tau_max, scale):
    """First τ in (0, tau_max] where g = sgn·δ_i becomes <= 0, or inf."""
    amp = 0.0
    for j in range(2):
        amp += abs(phi[i, j]) * math.hypot(q[j], qd[j] / om[j])
    if amp <= 1e-15 * scale:
        return math.inf  # this spring does not move in this zone
    # round-off level of δ_i: a sign change of g within it is not a crossing
    noise = 8.0 * 2.220446049250313e-16 * amp
    h = 2.0 * math.pi / max(om[0], om[1]) / _SAMPLES_PER_PERIOD
    ta = 0.0
    d, v, a = _eval(phi, om, q, qd, i, 0.0)
    ga, gda = sgn * d, sgn * v
    while ta < tau_max:
        tb = min(ta + h, tau_max)
        d, v, a = _eval(phi, om, q, qd, i, tb)
        gb, gdb = sgn * d, sgn * v
        if gb <= 0.0 and (ga > 0.0 or gb < -noise):
            if ga > 0.0:
                return _polish(phi, om, q, qd, i, sgn, ta, tb, False)
            # started on the boundary: the motion first rises into the zone and
            # comes back inside this interval; bracket from a point where g > 0
            lo = ta
            if gda > 0.0 and gdb <= 0.0:
                # it rose into the zone: the root follows the first maximum
                tm = _polish(phi, om, q, qd, i, -sgn, ta, tb, True)
                dm, vm, am = _eval(phi, om, q, qd, i, tm)
                if sgn * dm > 0.0:
                    return _polish(phi, om, q, qd, i, sgn, tm, tb, False)
            for k in range(1, 65):
                x = ta + (tb - ta) * k / 65.0
                dx, vx, ax = _eval(phi, om, q, qd, i, x)
                if sgn * dx > 0.0:
                    lo = x
                    break
            if lo == ta:
                # g <= 0 throughout: the spring sat on the boundary with a state at
                # round-off level (e.g. δ ~ t³ after a switch) and leaves the zone
                # at once. Switch back now, not at the end of the interval.
                return ta + (tb - ta) * 2.0 ** -40
            return _polish(phi, om, q, qd, i, sgn, lo, tb, False)
        if gda < 0.0 and gdb > 0.0:
            # a local minimum inside: does it dip below zero (a graze)?
            tm = _polish(phi, om, q, qd, i, sgn, ta, tb, True)
            dm, vm, am = _eval(phi, om, q, qd, i, tm)
            if sgn * dm < -noise:
                if ga > 0.0:
                    return _polish(phi, om, q, qd, i, sgn, ta, tm, False)
                return tm
        ta, ga, gda = tb, gb, gdb
    return math.inf


@njit(cache=True)
def propagate(omega, phi, proj, y0, v0, zone0, t_out, t_end, scale, same,
              sw_t, sw_from, sw_to, capacity, max_switches,
              out_d1, out_d2, out_v1, out_v2, out_zone):
    """Propagate from (y0, v0) in zone ``zone0`` (0-3) to ``t_end``.

    Fills the output arrays at the instants ``t_out`` and the switch arrays.
    Crossings of the two springs closer than ``same`` [s] are one switch
    (`flangedyn.solvers.simultaneous_tolerance`).
    Returns (status, number of switches, number of segments).
    """
    n = t_out.shape[0]
    y = y0.copy()
    v = v0.copy()
    z = zone0
    t0 = 0.0
    k = 0
    nsw = 0
    nseg = 0
    q = np.empty(2)
    qd = np.empty(2)
    tension = np.empty(2, dtype=np.bool_)
    tension[0] = z == 0 or z == 1
    tension[1] = z == 0 or z == 3
    while True:
        nseg += 1
        P = proj[z]
        F = phi[z]
        om = omega[z]
        su = 0.5 * (y[0] + y[1])
        sd = 0.5 * (y[0] - y[1])
        vu = 0.5 * (v[0] + v[1])
        vd = 0.5 * (v[0] - v[1])
        for j in range(2):
            q[j] = P[j, 0] * su + P[j, 1] * sd
            qd[j] = P[j, 0] * vu + P[j, 1] * vd
        tau_max = t_end - t0
        tau1 = _first_exit(F, om, q, qd, 0, 1.0 if tension[0] else -1.0, tau_max, scale)
        tau2 = _first_exit(F, om, q, qd, 1, 1.0 if tension[1] else -1.0, tau_max, scale)
        tau = min(tau1, tau2)
        t_next = t0 + tau
        while k < n and t_out[k] < t_next:
            tau_k = t_out[k] - t0
            d1, w1, a1 = _eval(F, om, q, qd, 0, tau_k)
            d2, w2, a2 = _eval(F, om, q, qd, 1, tau_k)
            out_d1[k] = d1
            out_d2[k] = d2
            out_v1[k] = w1
            out_v2[k] = w2
            out_zone[k] = z + 1
            k += 1
        if tau == math.inf:
            return OK, nsw, nseg
        if nsw >= max_switches:
            return SWITCH_LIMIT, nsw, nseg
        if nsw >= capacity:
            return SWITCH_CAPACITY, nsw, nseg
        flip1 = tau1 - tau <= same
        flip2 = tau2 - tau <= same
        d1, w1, a1 = _eval(F, om, q, qd, 0, tau)
        d2, w2, a2 = _eval(F, om, q, qd, 1, tau)
        y[0] = 0.0 if flip1 else d1
        y[1] = 0.0 if flip2 else d2
        v[0] = w1
        v[1] = w2
        if flip1:
            tension[0] = not tension[0]
        if flip2:
            tension[1] = not tension[1]
        if tension[0]:
            znew = 0 if tension[1] else 1
        else:
            znew = 3 if tension[1] else 2
        sw_t[nsw] = t_next
        sw_from[nsw] = z + 1
        sw_to[nsw] = znew + 1
        nsw += 1
        z = znew
        t0 = t_next
