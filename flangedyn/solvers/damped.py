"""Exact zone-by-zone propagation for piecewise-linear springs with viscous dampers.

Inside a zone the motion is linear, ``y' = A_z y`` with y = (u, θ, u̇, θ̇) and

    A_z = [[0, I], [−M⁻¹K_z, −M⁻¹C]],   C = diag(2c, 2cL²)

so ``y(τ) = V e^{Λτ} V⁻¹ y0`` from the eigen-decomposition of A_z (the matrix
exponential, evaluated exactly at any τ). Each spring's deformation is then a
sum of (damped) complex exponentials, ``δi(τ) = Re Σ_k g_ik e^{λ_k τ}``; its
sign changes are found by `roots.first_exits`, the same root finding as the
undamped solver's (sampling at 1/32 of the fastest time scale |λ|, extremum
checks for grazes, Newton polished to a few ulps), the stiffness is switched and the next
segment starts there. No time stepping.

A (numerically) defective A_z — exactly critical damping of a mode — makes V
ill-conditioned; `zone_exponentials` refuses it with a message rather than
return a wrong answer.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .roots import SAMPLES_PER_PERIOD, segment, switch

OK, SWITCH_CAPACITY, SWITCH_LIMIT = 0, 1, 2


def zone_exponentials(system, k_tension: float, k_compression: float):
    """Per zone (0-3 for I-IV): eigenvalues λ (4,), V (4, 4), V⁻¹ (4, 4), complex."""
    m, J, L, c = system.m, system.J, system.L, system.damping
    lam = np.empty((4, 4), complex)
    V = np.empty((4, 4, 4), complex)
    W = np.empty((4, 4, 4), complex)
    for z, (t1, t2) in enumerate(((True, True), (True, False), (False, False), (False, True))):
        k1 = k_tension if t1 else k_compression
        k2 = k_tension if t2 else k_compression
        K = system.stiffness_matrix(k1, k2)
        A = np.zeros((4, 4))
        A[0, 2] = A[1, 3] = 1.0
        A[2, :2] = -K[0] / m
        A[3, :2] = -K[1] / J
        A[2, 2] = -2 * c / m
        A[3, 3] = -2 * c * L * L / J
        w, v = np.linalg.eig(A)
        if np.linalg.cond(v) > 1e10:
            raise ValueError("the damping makes a mode exactly critical (a defective "
                             "system matrix); change the damping slightly")
        lam[z], V[z], W[z] = w, v, np.linalg.inv(v)
    return lam, V, W


@njit(cache=True, nogil=True)
def propagate(lam, V, W, L, y0, zone0, t_out, t_end, scale, same, sw_t, sw_from, sw_to,
              capacity, max_switches, out_d1, out_d2, out_v1, out_v2, out_zone):
    """Propagate y0 = (u, θ, u̇, θ̇) from zone ``zone0`` (0-3) to ``t_end``; fills the
    outputs (spring deformations and velocities) and the switch arrays. Crossings
    of the two springs closer than ``same`` [s] are one switch. Returns (status, switches, segments)."""
    y = y0.copy()
    z = zone0
    t0 = 0.0
    k = 0
    nsw = 0
    nseg = 0
    tension = np.empty(2, dtype=np.bool_)
    work = np.empty((2, 4), dtype=np.complex128)  # the root scan's exponentials
    tension[0] = z == 0 or z == 1
    tension[1] = z == 0 or z == 3
    g = np.empty((2, 4), dtype=np.complex128)
    same_scale = 0.0
    for zz in range(4):
        for j in range(4):
            same_scale = max(same_scale, abs(lam[zz, j]))
    h = 2.0 * math.pi / same_scale / SAMPLES_PER_PERIOD
    while True:
        nseg += 1
        q = W[z] @ (y + 0j)
        for i in range(2):
            s = 1.0 if i == 0 else -1.0
            for j in range(4):
                g[i, j] = (V[z, 0, j] + s * L * V[z, 1, j]) * q[j]
        tau, flip1, flip2, k, d1, w1, d2, w2 = segment(
            g, lam[z], tension, z, t0, t_end, scale, h, same, t_out, k,
            out_d1, out_d2, out_v1, out_v2, out_zone, work)
        if tau == math.inf:
            return OK, nsw, nseg
        if nsw >= max_switches:
            return SWITCH_LIMIT, nsw, nseg
        if nsw >= capacity:
            return SWITCH_CAPACITY, nsw, nseg
        y[0] = 0.5 * (d1 + d2)
        y[1] = 0.5 * (d1 - d2) / L
        y[2] = 0.5 * (w1 + w2)
        y[3] = 0.5 * (w1 - w2) / L
        z = switch(tension, flip1, flip2, z, t0 + tau, sw_t, sw_from, sw_to, nsw)
        nsw += 1
        t0 = t0 + tau
