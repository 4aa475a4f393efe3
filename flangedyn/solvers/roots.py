"""The zero crossings of a sum of (damped) exponentials, exactly: the root finding
shared by the piecewise-linear kernels (`modal`, undamped; `damped`).

Inside a zone each spring's deformation is ``δ(τ) = Re Σ_k g_k e^{λ_k τ}``: for the
undamped modes λ = ±iω (``g = φ (q − i q̇/ω)`` gives ``φ (q cos ωτ + q̇/ω sin ωτ)``),
with dampers the eigenvalues of the zone's state matrix. Root isolation samples
both springs at a step ``h`` (1/32 of the fastest time scale) and also looks at
every local extremum inside a sample interval, so a spring that only grazes zero
(two roots close together) is still caught; each root is then polished by a
safeguarded Newton iteration until the bracket is a few ulps wide.

The samples cost no trigonometry: the two springs of a zone share λ, so one
running product ``E ← E·e^{λh}`` serves both (evaluated afresh every `REANCHOR`
samples), and any sample whose sign matters to a decision (within `NEAR` of the
amplitude of zero) is evaluated afresh by the exact formula. Undamped, a sample
clearly inside the zone costs a few multiplications (`_inside`); only the other
intervals are looked at closely (`_check`).
"""

# numba's on-disk cache of a kernel checks only its own file: modal.propagate and
# damped.propagate inline `segment`, `switch` and what they inline from here, so
# after an edit of this file clear their caches
# (find flangedyn -name "*.nb[ic]" -delete). `polish`, `interval_exit` and
# `first_exits` are plain calls: IR-inlining the root finders into both propagates
# took the JIT warm-up from 18 s to 98 s. The scan's small helpers are inlined into
# `first_exits`: as plain calls the kernel ran about 20 % slower, and each plain
# function adds about a second of compilation.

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
def polish(g, lam, sgn, lo, hi, on_derivative, damped, x):
    """Safeguarded Newton for the root of h in [lo, hi], h(lo) > 0 >= h(hi), where
    h = sgn·δ, or h = −sgn·δ̇ (locating a minimum of sgn·δ), from ``x`` (the
    midpoint if ``x`` is outside the bracket). Returns hi once the bracket is a few ulps
    wide."""
    if not (lo <= x <= hi):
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


@njit(cache=True, nogil=True, inline="always")
def expo(lam, tau, damped):
    """e^{λτ} (``damped`` false promises Re λ = 0: no exponential)."""
    c = math.cos(lam.imag * tau)
    s = math.sin(lam.imag * tau)
    if damped:
        e = math.exp(lam.real * tau)
        return complex(e * c, e * s)
    return complex(c, s)


@njit(cache=True, nogil=True, inline="always")
def combine(g, E, lam):
    """δ, δ̇ from the exponentials ``E[k] = e^{λ_k τ}``: ``Re Σ g E`` and
    ``Re Σ λ g E`` (the two springs of a zone share λ, so they share E)."""
    d = 0.0
    v = 0.0
    for k in range(g.shape[0]):
        z = g[k] * E[k]
        d += z.real
        v += (lam[k] * z).real
    return d, v


@njit(cache=True, nogil=True)
def interval_exit(g, lam, sgn, ta, tb, ga, gda, gb, gdb, noise, damped):
    """The first τ in (ta, tb] where h = sgn·δ becomes <= 0 (beyond round-off when
    it starts on the boundary), given h and h' at both ends, or inf."""
    if gb <= 0.0 and (ga > 0.0 or gb < -noise):
        if ga > 0.0:
            # start Newton at the chord's root
            x0 = ta + (tb - ta) * (ga / (ga - gb))
            return polish(g, lam, sgn, ta, tb, False, damped, x0)
        # started on the boundary: the motion first rises into the zone and
        # comes back inside this interval; bracket from a point where g > 0
        lo = ta
        if gda > 0.0 and gdb <= 0.0:
            # it rose into the zone: the root follows the first maximum
            tm = polish(g, lam, -sgn, ta, tb, True, damped, 0.5 * (ta + tb))
            dm, vm, am = evaluate(g, lam, tm, damped)
            if sgn * dm > 0.0:
                return polish(g, lam, sgn, tm, tb, False, damped, 0.5 * (tm + tb))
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
        return polish(g, lam, sgn, lo, tb, False, damped, 0.5 * (lo + tb))
    if gda < 0.0 and gdb > 0.0:
        # a local minimum inside: does it dip below zero (a graze)?
        tm = polish(g, lam, sgn, ta, tb, True, damped, 0.5 * (ta + tb))
        dm, vm, am = evaluate(g, lam, tm, damped)
        if sgn * dm < -noise:
            if ga > 0.0:
                return polish(g, lam, sgn, ta, tm, False, damped, 0.5 * (ta + tm))
            return tm
    return math.inf


#: the scan's samples come from a running product ``E ← E·e^{λh}`` (no
#: trigonometry), evaluated afresh every `REANCHOR` samples: the product's
#: round-off then stays below ~1e-14 of the amplitude
REANCHOR = 64
#: samples within this fraction of the amplitude of zero (δ or δ̇) are evaluated
#: afresh, so every sign the scan decides on is the exact formula's
NEAR = 1e-11


@njit(cache=True, nogil=True, inline="always")
def _check(g, i, lam, sgn, ta, tb, ga, gda, d, v, amp, ampv, acc, damped):
    """One spring's sample interval (ta, tb] looked at closely, given δ, δ̇ at tb
    from the running product: (exit τ or inf, h and h' at tb, does the spring
    stay in the scan). ``amp``, ``ampv``, ``acc``: Σ|g|, Σ|g||λ|, Σ|g||λ|², bounds
    of |δ|, |δ̇|, |δ̈| for τ >= 0 (Re λ <= 0)."""
    if abs(d) <= NEAR * amp or abs(v) <= NEAR * ampv:
        d, v, a = evaluate(g[i], lam, tb, damped)
    gb = sgn * d
    gdb = sgn * v
    # round-off level of δ: a sign change within it is not a crossing
    noise = 8.0 * EPS * amp
    if gb > 0.0 and not (gda < 0.0 and gdb > 0.0):
        r = math.inf  # no sign change, no minimum inside: no exit
    elif gb > 0.0 and min(ga, gb) > acc * (tb - ta) ** 2 / 8.0:
        # a minimum inside, but it cannot reach zero: |δ''| <= acc, so δ stays
        # within acc (tb − ta)²/8 of its chord
        r = math.inf
    else:
        r = interval_exit(g[i], lam, sgn, ta, tb, ga, gda, gb, gdb, noise, damped)
    if r < math.inf:
        return r, gb, gdb, False
    if damped:
        # with dampers: once the envelope is below round-off no crossing can be told
        env = 0.0
        for k in range(lam.shape[0]):
            env += abs(g[i, k]) * math.exp(lam[k].real * tb)
        if env < noise * 1e-3:
            return r, gb, gdb, False
    return r, gb, gdb, True


@njit(cache=True, nogil=True, inline="always")
def _inside(gda, d, v, sgn, amp, ampv):
    """Is this sample clearly inside the zone, with no minimum of h = sgn·δ since
    the last one (h' at the last sample: ``gda``)? Then the interval needs no
    closer look (`_check`)."""
    return (sgn * d > NEAR * amp and abs(v) > NEAR * ampv
            and not (gda < 0.0 and sgn * v > 0.0))


@njit(cache=True, nogil=True)
def first_exits(g, lam, sgn1, sgn2, tau_max, scale, h, same, damped, E, R):
    """First τ in (0, tau_max] where h_i = sgn_i·δ_i becomes <= 0 (beyond round-off
    when it starts on the boundary), for both springs at once (inf: none).
    ``E`` and ``R`` are work arrays, shape (len(lam),).

    Both springs are sampled at the same instants (τ = h, 2h, …) and each interval
    is checked for a sign change and for a local minimum that dips below zero (a
    graze). Once one spring's exit is found, the other is scanned only ``same``
    beyond it: a later exit of the other spring is not needed (``segment``).
    Undamped, a sample clearly inside the zone costs a few multiplications; the
    other intervals are looked at by `_check`."""
    nk = lam.shape[0]
    amp1 = amp2 = ampv1 = ampv2 = acc1 = acc2 = 0.0
    for k in range(nk):
        amp1 += abs(g[0, k])
        amp2 += abs(g[1, k])
        ampv1 += abs(g[0, k]) * abs(lam[k])
        ampv2 += abs(g[1, k]) * abs(lam[k])
        acc1 += abs(g[0, k]) * abs(lam[k]) ** 2
        acc2 += abs(g[1, k]) * abs(lam[k]) ** 2
        E[k] = 1.0
        R[k] = expo(lam[k], h, damped)
    # amplitude at round-off: that spring does not move in this zone
    act1 = amp1 > 1e-15 * scale
    act2 = amp2 > 1e-15 * scale
    tau1 = tau2 = math.inf
    d, v = combine(g[0], E, lam)
    ga1, gda1 = sgn1 * d, sgn1 * v
    d, v = combine(g[1], E, lam)
    ga2, gda2 = sgn2 * d, sgn2 * v
    limit = tau_max
    ta = 0.0
    # E is e^{λ(anchor + j h)}: the sample instant is computed from the anchor (one
    # rounding), not summed step by step, so that it stays the instant E is of
    anchor = 0.0
    j = 0
    while ta < limit and (act1 or act2):
        j += 1
        tb = anchor + j * h
        if tb >= limit or j == REANCHOR:
            tb = min(tb, limit)
            anchor = tb
            j = 0
            for k in range(nk):
                E[k] = expo(lam[k], tb, damped)
        else:
            for k in range(nk):
                E[k] *= R[k]
        d1, v1 = combine(g[0], E, lam)
        d2, v2 = combine(g[1], E, lam)
        if (not damped and (not act1 or _inside(gda1, d1, v1, sgn1, amp1, ampv1))
                and (not act2 or _inside(gda2, d2, v2, sgn2, amp2, ampv2))):
            ga1, gda1, ga2, gda2 = sgn1 * d1, sgn1 * v1, sgn2 * d2, sgn2 * v2
            ta = tb
            continue
        if act1:
            r, ga1, gda1, act1 = _check(g, 0, lam, sgn1, ta, tb, ga1, gda1, d1, v1, amp1,
                                        ampv1, acc1, damped)
            if r < math.inf:
                tau1 = r
                limit = min(limit, r + same)
        if act2:
            r, ga2, gda2, act2 = _check(g, 1, lam, sgn2, ta, tb, ga2, gda2, d2, v2, amp2,
                                        ampv2, acc2, damped)
            if r < math.inf:
                tau2 = r
                limit = min(limit, r + same)
        ta = tb
    return tau1, tau2


@njit(cache=True, nogil=True, inline="always")
def segment(g, lam, tension, z, t0, t_end, scale, h, same, t_out, k,
            out_d1, out_d2, out_v1, out_v2, out_zone, work):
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
    nk = lam.shape[0]
    E = work[0]
    tau1, tau2 = first_exits(g, lam, 1.0 if tension[0] else -1.0,
                             1.0 if tension[1] else -1.0, tau_max, scale, h, same, damped,
                             E, work[1])
    tau = min(tau1, tau2)
    t_next = t0 + tau
    while k < n and t_out[k] < t_next:
        tk = t_out[k] - t0
        for j in range(nk):
            E[j] = expo(lam[j], tk, damped)
        d1, w1 = combine(g[0], E, lam)
        d2, w2 = combine(g[1], E, lam)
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
    for j in range(nk):
        E[j] = expo(lam[j], tau, damped)
    d1, w1 = combine(g[0], E, lam)
    d2, w2 = combine(g[1], E, lam)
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
