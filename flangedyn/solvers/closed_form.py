"""Linear springs in closed form (article Eqs. 26-29), with or without dampers."""

from __future__ import annotations

import math
import time

import numpy as np

from ..springs import Linear
from . import modal, piecewise
from .base import Solver
from .common import limit_message, make_result


def damped_oscillator(x0, v0, w, sigma, t):
    """x'' + 2σ x' + w² x = 0 from (x0, v0): exact (under-, critically, over-damped).
    Returns x(t), x'(t)."""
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


class ClosedForm(Solver):
    """Linear springs: u and θ are independent harmonic motions (Eqs. 26-29)."""

    name = "closed-form"
    springs = (Linear,)
    damping = True
    exact = True
    description = "Eqs. 26-29"

    def solve(self, p):
        s = p.system
        a = s.spring.a
        t0 = time.perf_counter()
        w1 = math.sqrt(2 * a / s.m)
        w2 = math.sqrt(2 * a * s.L**2 / s.J)
        i = p.initial
        t = p.t
        if s.damping > 0:  # m ü + 2c u̇ + 2a u = 0,  J θ̈ + 2cL² θ̇ + 2aL² θ = 0
            u, ud = damped_oscillator(i.u, i.u_dot, w1, s.damping / s.m, t)
            th, thd = damped_oscillator(i.theta, i.theta_dot, w2, s.damping * s.L**2 / s.J, t)
        else:
            c1, s1 = np.cos(w1 * t), np.sin(w1 * t)
            c2, s2 = np.cos(w2 * t), np.sin(w2 * t)
            u = i.u * c1 + i.u_dot / w1 * s1
            ud = -i.u * w1 * s1 + i.u_dot * c1
            th = i.theta * c2 + i.theta_dot / w2 * s2
            thd = -i.theta * w2 * s2 + i.theta_dot * c2
        d1, d2 = s.to_delta(u, th)
        v1, v2 = s.to_delta(ud, thd)
        # The switch instants are the sign changes of δi(t) = u(t) ± Lθ(t): the same
        # root finder as the bilinear solver, with k+ = k−.
        status, _, zone, sw, _ = piecewise.run(p, a, a)
        seconds = time.perf_counter() - t0
        if status == modal.SWITCH_LIMIT:   # the switch list would be incomplete
            t_stop = sw[-1].t if sw else 0.0
            n = int(np.searchsorted(p.t, t_stop, side="right"))
            return make_result(p, self.name, (d1, d2, v1, v2), zone, sw, "failed",
                               limit_message("switch", p.max_switches, t_stop, "max_switches"),
                               seconds, n=n, t_stop=t_stop)
        what = "with viscous damping" if s.damping > 0 else "(Eqs. 26-29)"
        return make_result(p, self.name, (d1, d2, v1, v2), zone, sw, "ok",
                           f"closed-form solution {what}", seconds)
