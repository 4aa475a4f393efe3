"""Piecewise-linear springs (linear, bilinear), exactly: the Python side of the
`modal` (undamped) and `damped` kernels."""

from __future__ import annotations

import math
import time

import numpy as np

from ..springs import Bilinear, Linear
from . import damped, modal
from .base import Solver
from .common import (grow_until_fits, limit_message, make_result, simultaneous_tolerance,
                     switch_capacity, switches)


def run(p, k_tension: float, k_compression: float):
    """Propagate ``p`` with the zone stiffnesses; returns (status, outs, zone,
    switches, segments), status one of `modal.OK`, `modal.SWITCH_LIMIT`."""
    s = p.system
    n = p.t.size
    outs = [np.empty(n) for _ in range(4)]
    zone = np.empty(n, dtype=np.int8)
    if s.damping > 0:
        lam, V, W = damped.zone_exponentials(s, k_tension, k_compression)
        w_max = float(np.abs(lam).max())
        y0 = np.array([p.initial.u, p.initial.theta, p.initial.u_dot, p.initial.theta_dot])

        def kernel(sw_t, sw_f, sw_to):
            return damped.propagate(lam, V, W, s.L, y0, p.zone0 - 1, p.t, p.t_end,
                                    p.delta_scale, same, sw_t, sw_f, sw_to,
                                    sw_t.shape[0], p.max_switches, *outs, zone)
    else:
        omega, phi, proj = modal.zone_modes_delta(s, k_tension, k_compression)
        w_max = float(omega.max())

        def kernel(sw_t, sw_f, sw_to):
            return modal.propagate(omega, phi, proj, p.delta0, p.delta_dot0, p.zone0 - 1,
                                   p.t, p.t_end, p.delta_scale, same, sw_t, sw_f, sw_to,
                                   sw_t.shape[0], p.max_switches, *outs, zone)
    same = simultaneous_tolerance(2 * math.pi / w_max)
    (status, nsw, nseg), sw_t, sw_f, sw_to = grow_until_fits(
        kernel, switch_capacity(p, w_max), p.max_switches, modal.SWITCH_CAPACITY)
    return status, outs, zone, switches(sw_t, sw_f, sw_to, nsw), nseg


class ExactModal(Solver):
    """Bilinear (and linear) springs: exact zone-by-zone modal propagation
    (model.md §4); with dampers, each zone's matrix exponential."""

    name = "exact-modal"
    springs = (Linear, Bilinear)
    damping = True
    exact = True
    description = "each zone's two normal modes propagated analytically to the exact switch"

    def solve(self, p):
        spring = p.system.spring
        t0 = time.perf_counter()
        kt, kc = (spring.a, spring.a) if isinstance(spring, Linear) else (spring.a, spring.b)
        status, outs, zone, sw, nseg = run(p, kt, kc)
        seconds = time.perf_counter() - t0
        if status == modal.SWITCH_LIMIT:
            t_stop = sw[-1].t if sw else 0.0
            n = int(np.searchsorted(p.t, t_stop, side="right"))
            return make_result(p, self.name, outs, zone, sw, "failed",
                               limit_message("switch", p.max_switches, t_stop, "max_switches"),
                               seconds, n=n, t_stop=t_stop, segments=nseg)
        how = ("exact damped solution (matrix exponential)" if p.system.damping > 0
               else "exact modal solution")
        return make_result(p, self.name, outs, zone, sw, "ok", f"{how}, {nseg} zone segments",
                           seconds, segments=nseg)
