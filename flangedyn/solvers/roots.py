"""The zero crossings of a sum of (damped) exponentials, exactly: the root finding
shared by the piecewise-linear kernels (`modal`, undamped; `damped`).

Inside a zone each spring's deformation is ``δ(τ) = Re Σ_k g_k e^{λ_k τ}``: for the
undamped modes λ = ±iω (``g = φ (q − i q̇/ω)`` gives ``φ (q cos ωτ + q̇/ω sin ωτ)``),
with dampers the eigenvalues of the zone's state matrix. Root isolation samples δ
at a step ``h`` (1/32 of the fastest time scale) and also looks at every local
extremum inside a sample interval, so a spring that only grazes zero (two roots
close together) is still caught; each root is then polished by a safeguarded
Newton iteration until the bracket is a few ulps wide.
"""

# numba's on-disk cache of a kernel checks only its own file: modal.propagate and
# damped.propagate inline `evaluate`, `segment` and `switch` from here, so after an
# edit of this file clear their caches (find flangedyn -name "*.nb[ic]" -delete).
# `polish` and `first_exit` are plain calls: IR-inlining them into both propagates
# took the JIT warm-up from 18 s to 98 s.

from __future__ import annotations

import math

from numba import njit

EPS = 2.220446049250313e-16
#: sampling step of the root isolation, as a fraction of the fastest time scale
SAMPLES_PER_PERIOD = 32.0


@njit(cache=True, nogil=True, inline="always")
def evaluate(g, lam, tau, damped):
    """δ, δ̇, δ̈ at τ: ``Re Σ g e^{λτ}`` and its first two derivatives (real
    arithmetic: with λ = σ + iω, g e^{λτ} = e^{στ} (x + iy)). ``damped`` false
    promises σ = 0 for every term (the exponential is skipped: half the cost)."""
    d = 0.0
    v = 0.0
    a = 0.0
    for k in range(g.shape[0]):
        sig = lam[k].real
        om = lam[k].imag
        c = math.cos(om * tau)
        s = math.sin(om * tau)
        gr = g[k].real
        gi = g[k].imag
        x = gr * c - gi * s
        y = gr * s + gi * c
        if damped:
            e = math.exp(sig * tau)
            x *= e
            y *= e
        d += x
        v += sig * x - om * y
        a += (sig * sig - om * om) * x - 2.0 * sig * om * y
    return d, v, a


@njit(cache=True, nogil=True)
def polish(g, lam, sgn, lo, hi, on_derivative, damped):
    """Safeguarded Newton for the root of h in [lo, hi], h(lo) > 0 >= h(hi), where
    h = sgn·δ, or h = −sgn·δ̇ (locating a minimum of sgn·δ). Returns hi once the
    bracket is a few ulps wide."""
    x = 0.5 * (lo + hi)
    for _ in range(200):
        d, v, a = evaluate(g, lam, x, damped)
        if on_derivative:
            gx, gd = -sgn * v, -sgn * a
        else:
            gx, gd = sgn * d, sgn * v
        if gx > 0.0:
            lo = x
        else:
            hi = x
        if hi - lo <= 4.0 * EPS * max(abs(hi), 1e-300):
            break
        xn = x - gx / gd if gd != 0.0 else 0.5 * (lo + hi)
        if not (lo <= xn <= hi):
            xn = 0.5 * (lo + hi)
        elif abs(xn - x) <= 4.0 * EPS * abs(x):
            return xn  # Newton has converged to round-off
        x = xn
    return hi


@njit(cache=True, nogil=True)
def first_exit(g, lam, sgn, tau_max, scale, h, damped):
    """First τ in (0, tau_max] where g = sgn·δ becomes <= 0 (beyond round-off when
    it starts on the boundary), or inf."""
    amp = 0.0
    for k in range(g.shape[0]):
        amp += abs(g[k])
    if amp <= 1e-15 * scale:
        return math.inf  # this spring does not move in this zone
    # round-off level of δ: a sign change within it is not a crossing
    noise = 8.0 * EPS * amp
    ta = 0.0
    d, v, a = evaluate(g, lam, 0.0, damped)
    ga, gda = sgn * d, sgn * v
    while ta < tau_max:
        tb = min(ta + h, tau_max)
        d, v, a = evaluate(g, lam, tb, damped)
        gb, gdb = sgn * d, sgn * v
        if gb <= 0.0 and (ga > 0.0 or gb < -noise):
            if ga > 0.0:
                return polish(g, lam, sgn, ta, tb, False, damped)
            # started on the boundary: the motion first rises into the zone and
            # comes back inside this interval; bracket from a point where g > 0
            lo = ta
            if gda > 0.0 and gdb <= 0.0:
                # it rose into the zone: the root follows the first maximum
                tm = polish(g, lam, -sgn, ta, tb, True, damped)
                dm, vm, am = evaluate(g, lam, tm, damped)
                if sgn * dm > 0.0:
                    return polish(g, lam, sgn, tm, tb, False, damped)
            for j in range(1, 65):
                x = ta + (tb - ta) * j / 65.0
                dx, vx, ax = evaluate(g, lam, x, damped)
                if sgn * dx > 0.0:
                    lo = x
                    break
            if lo == ta:
                # g <= 0 throughout: the spring sat on the boundary with a state at
                # round-off level (e.g. δ ~ t³ after a switch) and leaves the zone
                # at once. Switch back now, not at the end of the interval.
                return ta + (tb - ta) * 2.0 ** -40
            return polish(g, lam, sgn, lo, tb, False, damped)
        if gda < 0.0 and gdb > 0.0:
            # a local minimum inside: does it dip below zero (a graze)?
            tm = polish(g, lam, sgn, ta, tb, True, damped)
            dm, vm, am = evaluate(g, lam, tm, damped)
            if sgn * dm < -noise:
                if ga > 0.0:
                    return polish(g, lam, sgn, ta, tm, False, damped)
                return tm
        if damped:
            # with dampers: once the envelope is below round-off no crossing can be told
            env = 0.0
            for k in range(g.shape[0]):
                env += abs(g[k]) * math.exp(lam[k].real * tb)
            if env < noise * 1e-3:
                return math.inf
        ta, ga, gda = tb, gb, gdb
    return math.inf


@njit(cache=True, nogil=True, inline="always")
def segment(g, lam, tension, z, t0, t_end, scale, h, same, t_out, k,
            out_d1, out_d2, out_v1, out_v2, out_zone):
    """One zone segment of a piecewise-linear motion, ``δi(τ) = Re Σ g[i] e^{λτ}``
    from ``t0``: writes the outputs before the first crossing of either spring and
    returns ``(tau, flip1, flip2, k, d1, v1, d2, v2)`` — the segment's length
    (inf: no crossing before ``t_end``), which springs cross (both when their
    crossings are closer than ``same`` [s]), the next output index, and the
    springs' state at the crossing (a crossing spring exactly at 0)."""
    n = t_out.shape[0]
    damped = False
    for j in range(lam.shape[0]):
        if lam[j].real != 0.0:
            damped = True
    tau_max = t_end - t0
    tau1 = first_exit(g[0], lam, 1.0 if tension[0] else -1.0, tau_max, scale, h, damped)
    tau2 = first_exit(g[1], lam, 1.0 if tension[1] else -1.0, tau_max, scale, h, damped)
    tau = min(tau1, tau2)
    t_next = t0 + tau
    while k < n and t_out[k] < t_next:
        tk = t_out[k] - t0
        d1, w1, a1 = evaluate(g[0], lam, tk, damped)
        d2, w2, a2 = evaluate(g[1], lam, tk, damped)
        out_d1[k] = d1
        out_d2[k] = d2
        out_v1[k] = w1
        out_v2[k] = w2
        out_zone[k] = z + 1
        k += 1
    if tau == math.inf:
        return tau, False, False, k, 0.0, 0.0, 0.0, 0.0
    flip1 = tau1 - tau <= same
    flip2 = tau2 - tau <= same
    d1, w1, a1 = evaluate(g[0], lam, tau, damped)
    d2, w2, a2 = evaluate(g[1], lam, tau, damped)
    return tau, flip1, flip2, k, 0.0 if flip1 else d1, w1, 0.0 if flip2 else d2, w2


@njit(cache=True, nogil=True, inline="always")
def switch(tension, flip1, flip2, z, t, sw_t, sw_from, sw_to, nsw):
    """Flip the crossing springs, record the switch from zone ``z`` (0-3) at ``t``;
    returns the new zone (0-3)."""
    if flip1:
        tension[0] = not tension[0]
    if flip2:
        tension[1] = not tension[1]
    if tension[0]:
        znew = 0 if tension[1] else 1
    else:
        znew = 3 if tension[1] else 2
    sw_t[nsw] = t
    sw_from[nsw] = z + 1
    sw_to[nsw] = znew + 1
    return znew
