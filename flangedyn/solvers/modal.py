"""Exact zone-by-zone modal propagation for piecewise-linear springs (model.md §4).

Inside a zone the motion is linear, ``M_δ δ̈ + diag(k1, k2) δ = 0``, and is the sum
of its two normal modes. Each segment is propagated analytically up to the exact
instant where δ1 or δ2 changes sign (a root of a sum of two sinusoids), the
stiffness is switched and the next segment starts from that state. No time
stepping: the cost grows with the number of switches, and the result is exact to
round-off.

Each spring's deformation in a zone is written as ``Re Σ g e^{iωτ}`` and its first
crossing found by `roots.first_exits` (the root finding shared with the damped
solver: sampling at 1/32 of the shortest period, extremum checks for grazes,
Newton polished to a few ulps).

References: article Eqs. 22, 33-50 (the zone solutions) and Fig. 21 (the
time-stepping algorithm this replaces).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .roots import SAMPLES_PER_PERIOD, segment, switch

# kernel status codes
OK, SWITCH_CAPACITY, SWITCH_LIMIT = 0, 1, 2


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


@njit(cache=True, nogil=True)
def propagate(omega, phi, proj, y0, v0, zone0, t_out, t_end, scale, same,
              sw_t, sw_from, sw_to, capacity, max_switches,
              out_d1, out_d2, out_v1, out_v2, out_zone):
    """Propagate from (y0, v0) in zone ``zone0`` (0-3) to ``t_end``.

    Fills the output arrays at the instants ``t_out`` and the switch arrays.
    Crossings of the two springs closer than ``same`` [s] are one switch
    (`flangedyn.solvers.simultaneous_tolerance`).
    Returns (status, number of switches, number of segments).
    """
    y = y0.copy()
    v = v0.copy()
    z = zone0
    t0 = 0.0
    k = 0
    nsw = 0
    nseg = 0
    q = np.empty(2)
    qd = np.empty(2)
    g = np.empty((2, 2), dtype=np.complex128)
    lam = np.empty(2, dtype=np.complex128)
    tension = np.empty(2, dtype=np.bool_)
    work = np.empty((2, 2), dtype=np.complex128)  # the root scan's exponentials
    tension[0] = z == 0 or z == 1
    tension[1] = z == 0 or z == 3
    while True:
        nseg += 1
        P = proj[z]
        F = phi[z]
        om = omega[z]
        h = 2.0 * math.pi / max(om[0], om[1]) / SAMPLES_PER_PERIOD
        su = 0.5 * (y[0] + y[1])
        sd = 0.5 * (y[0] - y[1])
        vu = 0.5 * (v[0] + v[1])
        vd = 0.5 * (v[0] - v[1])
        for j in range(2):
            q[j] = P[j, 0] * su + P[j, 1] * sd
            qd[j] = P[j, 0] * vu + P[j, 1] * vd
            lam[j] = complex(0.0, om[j])
            for i in range(2):
                # φ (q cos ωτ + q̇/ω sin ωτ) = Re φ (q − i q̇/ω) e^{iωτ}
                g[i, j] = F[i, j] * complex(q[j], -qd[j] / om[j])
        tau, flip1, flip2, k, d1, w1, d2, w2 = segment(
            g, lam, tension, z, t0, t_end, scale, h, same, t_out, k,
            out_d1, out_d2, out_v1, out_v2, out_zone, work)
        if tau == math.inf:
            return OK, nsw, nseg
        if nsw >= max_switches:
            return SWITCH_LIMIT, nsw, nseg
        if nsw >= capacity:
            return SWITCH_CAPACITY, nsw, nseg
        y[0] = d1
        y[1] = d2
        v[0] = w1
        v[1] = w2
        z = switch(tension, flip1, flip2, z, t0 + tau, sw_t, sw_from, sw_to, nsw)
        nsw += 1
        t0 = t0 + tau


@njit(cache=True, nogil=True)
def advance(omega, phi, proj, zone, y, tau):
    """States (δ1, δ2, δ̇1, δ̇2) ``tau[n]`` after ``y[n]``, inside zone ``zone[n]``
    (0-3), by the zone's two normal modes (no switch in between)."""
    n = zone.shape[0]
    out = np.empty((n, 4))
    for r in range(n):
        z = zone[r]
        P = proj[z]
        F = phi[z]
        su = 0.5 * (y[r, 0] + y[r, 1])
        sd = 0.5 * (y[r, 0] - y[r, 1])
        vu = 0.5 * (y[r, 2] + y[r, 3])
        vd = 0.5 * (y[r, 2] - y[r, 3])
        d1 = d2 = v1 = v2 = 0.0
        for j in range(2):
            w = omega[z, j]
            q = P[j, 0] * su + P[j, 1] * sd
            qd = P[j, 0] * vu + P[j, 1] * vd
            c = math.cos(w * tau[r])
            s = math.sin(w * tau[r])
            a = q * c + qd / w * s
            ad = qd * c - q * w * s
            d1 += F[0, j] * a
            d2 += F[1, j] * a
            v1 += F[0, j] * ad
            v2 += F[1, j] * ad
        out[r, 0] = d1
        out[r, 1] = d2
        out[r, 2] = v1
        out[r, 3] = v2
    return out
