"""An independent reference: ``scipy.integrate.solve_ivp`` on the (u, θ) equations.

Deliberately shares nothing with flangedyn's solvers but the spring law's force:
other coordinates (u, θ instead of δ1, δ2), scipy's own stepper, and, for the
bilinear spring, scipy's event location with a restart at every zone switch.
Used by the tests (accuracy) and the benchmarks (the baseline).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .springs import Bilinear
from .system import State, System


def reference_solution(system: System, initial: State, t_eval: np.ndarray, *,
                       rtol: float = 1e-13, atol_scale: float | None = None,
                       method: str = "DOP853"):
    """Return (u, θ, u̇, θ̇) at ``t_eval`` and the list of event times.

    ``atol_scale``: absolute tolerance on u, θ·L, u̇, θ̇·L; default ``rtol`` times
    a rough amplitude of the motion.
    """
    s = system
    m, J, L = s.m, s.J, s.L

    def rhs(t, y):
        u, th, ud, thd = y
        f1 = s.force(u + L * th) + s.damping * (ud + L * thd)
        f2 = s.force(u - L * th) + s.damping * (ud - L * thd)
        return [ud, thd, -(f1 + f2) / m, -L * (f1 - f2) / J]

    y0 = np.array([initial.u, initial.theta, initial.u_dot, initial.theta_dot], float)
    if atol_scale is None:
        v = max(abs(y0[2]), abs(y0[3]) * L, 1e-300)
        k0 = float(s.spring.tangent(0.0, s.formulation))
        w = np.sqrt(2 * k0 * max(1 / m, L * L / J))
        amp = max(abs(y0[0]), abs(y0[1]) * L, v / w)
        atol_scale = rtol * min(amp, v)
    atol = np.array([atol_scale, atol_scale / L, atol_scale, atol_scale / L])
    t_end = float(t_eval[-1])
    if not isinstance(s.spring, Bilinear):
        sol = solve_ivp(rhs, (0.0, t_end), y0, method=method, t_eval=t_eval,
                        rtol=rtol, atol=atol)
        return sol.y, []

    # Bilinear: the stiffness jumps where a spring changes sign; stop there and
    # restart so that every step sees one smooth right-hand side.
    def ev1(t, y):
        return y[0] + L * y[1]

    def ev2(t, y):
        return y[0] - L * y[1]

    ev1.terminal = ev2.terminal = True
    # With a diagonal mass matrix in spring coordinates (mL² = J) a spring that
    # starts at rest at zero never moves; watching its round-off noise for sign
    # changes would only find spurious events.
    d0 = s.to_delta(y0[0], y0[1])
    v0 = s.to_delta(y0[2], y0[3])
    watch = [ev for ev, d, v in zip((ev1, ev2), d0, v0)
             if not (s.inverse_mass_delta[1] == 0 and d == 0 and v == 0)]
    out = np.full((4, t_eval.size), np.nan)
    events = []
    t0, y = 0.0, y0
    while t0 < t_end:
        mask = t_eval >= t0
        te = t_eval[mask]
        sol = solve_ivp(rhs, (t0, t_end), y, method=method, t_eval=te, rtol=rtol,
                        atol=atol, events=watch, dense_output=False)
        ys = np.asarray(sol.y, dtype=float).reshape(4, -1)
        out[:, np.flatnonzero(mask)[: ys.shape[1]]] = ys
        if sol.status != 1:
            break
        i = min((j for j, e in enumerate(sol.t_events) if len(e)),
                key=lambda j: sol.t_events[j][0])
        t_ev, y = sol.t_events[i][0], sol.y_events[i][0]
        events.append(t_ev)
        # step just past the switch so the event is not found again at once
        dt = 1e-12 * max(1.0, t_ev)
        y = y + dt * np.asarray(rhs(t_ev, y))
        t0 = t_ev + dt
    return out, events
