"""What every solver shares: the problem it is given (and how it is made), the
result it builds, the rule for simultaneous crossings, and growing the switch
arrays until they fit."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..result import Result, Switches
from ..system import State, System

DEFAULT_RTOL = 1e-12

#: see `simultaneous_tolerance`
SIMULTANEOUS = 1e-12
SIMULTANEOUS_RTOL = 1e3


@dataclass(frozen=True)
class Problem:
    """A validated run: what `simulate` hands a solver."""

    system: System
    initial: State
    delta0: np.ndarray      # (δ1, δ2) [m]
    delta_dot0: np.ndarray  # (δ̇1, δ̇2) [m/s]
    zone0: int              # 1-4, the zone the motion enters at t = 0
    t: np.ndarray           # output instants [s], 0 … t_end
    t_end: float
    rtol: float
    delta_scale: float      # amplitude scale of the springs [m]
    max_steps: int
    max_switches: int
    fixed_step: float | None = None


def make_problem(s: System, initial: State, t_end: float, n_points: int, rtol: float,
                 fixed_step: float | None, max_steps: int, max_switches: int,
                 times: np.ndarray | None = None) -> Problem:
    """The `Problem` of a run whose arguments `simulate` has validated: the initial
    state in spring coordinates, its zone, the amplitude scale, the output instants
    (``times``, or ``n_points`` evenly spaced from 0 to ``t_end``)."""
    d0 = np.array(s.to_delta(initial.u, initial.theta), dtype=float)
    v0 = np.array(s.to_delta(initial.u_dot, initial.theta_dot), dtype=float)
    zone0 = int(s.zone(d0[0], d0[1], v0[0], v0[1]))
    e0 = float(s.energy(d0[0], d0[1], v0[0], v0[1]))
    k0 = float(s.spring.tangent(0.0, s.formulation))
    delta_scale = max(np.abs(d0).max(), math.sqrt(2 * abs(e0) / k0), 1e-300)
    t = np.linspace(0.0, t_end, n_points) if times is None else times
    return Problem(s, initial, d0, v0, zone0, t, float(t_end),
                   rtol, delta_scale, max_steps, max_switches, fixed_step)


def simultaneous_tolerance(period_min: float, rtol: float = 0.0) -> float:
    """Crossings of the two springs closer than this [s] are one switch, from the
    zone before the first to the zone after the second (every solver's rule).

    ``SIMULTANEOUS`` of the shortest natural period, or ``SIMULTANEOUS_RTOL × rtol``
    of it for an integrator whose crossing instants are only as accurate as its
    tolerance: both far below any sampling of the motion, far above the round-off
    of a crossing that is simultaneous in exact arithmetic (a motion through the
    origin of the δ1–δ2 plane).
    """
    return max(SIMULTANEOUS, SIMULTANEOUS_RTOL * rtol) * period_min


def switch_capacity(p: Problem, omega_max: float) -> int:
    """A first guess of the switch arrays' length (8 per shortest period, at most
    65 536 to start: `grow_until_fits` grows them when the motion needs more)."""
    guess = 8 * p.t_end * omega_max / (2 * math.pi) + 64
    return int(min(guess, 65_536, p.max_switches + 1))


def grow_until_fits(run, capacity: int, limit: int, full_status):
    """Call ``run(sw_t, sw_from, sw_to)`` with switch arrays of ``capacity``, four
    times longer each time it returns ``full_status`` first (arrays full), up to
    ``limit + 1`` entries. Returns ``(run's return value, sw_t, sw_from, sw_to)``."""
    while True:
        sw_t, sw_f, sw_to = (np.empty(capacity), np.empty(capacity, np.int8),
                             np.empty(capacity, np.int8))
        out = run(sw_t, sw_f, sw_to)
        if out[0] != full_status or capacity > limit:
            return out, sw_t, sw_f, sw_to
        capacity = min(capacity * 4, limit + 1)


def switches(t, fr, to, n) -> Switches:
    return Switches(t[:n].copy(), fr[:n].copy(), to[:n].copy())


def make_result(p: Problem, solver, outs, zone, sw, status, message, seconds, n=None,
                t_stop=None, **stats) -> Result:
    """A `Result` from the output arrays ``outs = (δ1, δ2, δ̇1, δ̇2)`` (first ``n``)."""
    n = p.t.size if n is None else n
    return Result(system=p.system, initial=p.initial, t=p.t[:n].copy(),
                  delta1=outs[0][:n], delta2=outs[1][:n], delta_dot1=outs[2][:n],
                  delta_dot2=outs[3][:n], zone=zone[:n], switches=Switches.of(sw),
                  initial_zone=p.zone0, status=status, message=message,
                  solver=solver, solve_seconds=seconds, t_requested=p.t_end,
                  t_stop=t_stop, stats=stats)


def limit_message(what: str, limit: int, t: float, knob: str) -> str:
    return f"{what} limit {limit:.3g} reached at t = {t:.6g} s; pass {knob} to raise it"
