"""The one entry function: `simulate(system, ..., t_end=..., n_points=...) -> Result`."""

from __future__ import annotations

import math
from numbers import Integral

from .result import Result
from .solvers import DEFAULT_RTOL, _solve, warmup
from .system import State, System

MAX_POINTS = 10_000_000


def initial_state(system: System, *, u0=0.0, theta0=0.0, u_dot0=0.0, theta_dot0=0.0,
                  delta_dot0=None) -> State:
    """The initial state; ``delta_dot0=(δ̇1, δ̇2)`` [m/s], when given, replaces
    ``u_dot0`` and ``theta_dot0`` (δ̇1 = u̇ + Lθ̇, δ̇2 = u̇ − Lθ̇)."""
    if delta_dot0 is not None:
        try:
            v1, v2 = (float(x) for x in delta_dot0)
        except (TypeError, ValueError):
            raise ValueError(f"delta_dot0 must be two numbers in m/s, got {delta_dot0!r}") from None
        for name, v in (("delta_dot1_0", v1), ("delta_dot2_0", v2)):
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite (m/s), got {v!r}")
        u_dot0, theta_dot0 = system.from_delta(v1, v2)
    return State(u0, theta0, u_dot0, theta_dot0)


def simulate(system: System, initial: State | None = None, *, u0=0.0, theta0=0.0,
             u_dot0=0.0, theta_dot0=0.0, delta_dot0=None, t_end: float = 1.0,
             n_points: int = 2001, rtol: float | None = None, method: str | None = None,
             fixed_step: float | None = None) -> Result:
    """Compute the free motion of ``system`` from an initial state.

    Parameters
    ----------
    system : System
    initial : State, optional
        Initial (u [m], θ [rad], u̇ [m/s], θ̇ [rad/s]); otherwise built from the
        keyword values. The transverse impact of the article (Eq. 53) is
        ``theta_dot0=θ̇0`` with everything else zero.
    delta_dot0 : (float, float), optional
        Initial spring velocities (δ̇1, δ̇2) [m/s] instead of u_dot0, theta_dot0.
    t_end : float
        End time [s] (> 0).
    n_points : int
        Number of output instants, evenly spaced from 0 to ``t_end`` inclusive.
    rtol : float, optional
        Relative tolerance of the integrator (polynomial springs only); default
        1e-12. Absolute tolerances are ``rtol`` times the motion's own scales.
    method : {"closed-form", "exact-modal", "dop853"}, optional
        Override the solver chosen for the spring law.
    fixed_step : float, optional
        With ``method="dop853"``: take fixed steps of this size [s] (for
        convergence-order studies).

    Returns
    -------
    Result
    """
    if not isinstance(system, System):
        raise ValueError(f"system must be a System, got {system!r}")
    if initial is None:
        initial = initial_state(system, u0=u0, theta0=theta0, u_dot0=u_dot0,
                                theta_dot0=theta_dot0, delta_dot0=delta_dot0)
    try:
        t_end = float(t_end)
    except (TypeError, ValueError):
        raise ValueError(f"t_end must be a number in s, got {t_end!r}") from None
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end must be finite and > 0 s, got {t_end!r}")
    if isinstance(n_points, bool) or not isinstance(n_points, Integral) or not (
            2 <= n_points <= MAX_POINTS):
        raise ValueError(f"n_points must be an integer from 2 to {MAX_POINTS}, got {n_points!r}")
    rtol = DEFAULT_RTOL if rtol is None else rtol
    try:
        rtol = float(rtol)
    except (TypeError, ValueError):
        raise ValueError(f"rtol must be a number, got {rtol!r}") from None
    if not (1e-15 <= rtol < 1):
        raise ValueError(f"rtol must be in [1e-15, 1), got {rtol!r}")
    if fixed_step is not None:
        fixed_step = float(fixed_step)
        if not (math.isfinite(fixed_step) and 0 < fixed_step <= t_end):
            raise ValueError(f"fixed_step must be in (0, t_end] s, got {fixed_step!r}")
        if method != "dop853":
            raise ValueError("fixed_step needs method='dop853'")
    warmup()
    return _solve(system, initial, t_end, int(n_points), rtol, method, fixed_step)
