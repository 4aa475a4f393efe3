"""The one entry function: `simulate(system, ..., t_end=..., n_points=...) -> Result`."""

from __future__ import annotations

import math
from numbers import Integral
from typing import NamedTuple

import numpy as np

from .limits import MAX_POINTS, MAX_STEPS, MAX_SWITCHES
from .result import Result
from .solvers import choose
from .solvers.common import DEFAULT_RTOL, make_problem
from .solvers.warmup import warmup
from .springs import PolynomialSpring
from .system import State, System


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
             u_dot0=0.0, theta_dot0=0.0, delta_dot0=None, t_end: float | None = None,
             n_points: int = 2001, t_eval=None, rtol: float | None = None, method: str | None = None,
             fixed_step: float | None = None, max_steps: int = MAX_STEPS,
             max_switches: int = MAX_SWITCHES) -> Result:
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
    t_end : float, optional
        End time [s] (> 0); default 1 s, or the last of ``t_eval``.
    n_points : int
        Number of output instants, evenly spaced from 0 to ``t_end`` inclusive.
    t_eval : array_like, optional
        The output instants [s] instead (increasing, in [0, ``t_end``], at most
        `~flangedyn.limits.MAX_POINTS`): the motion and its switches are the same
        whatever the instants (the solvers neither step to nor depend on them).
    rtol : float, optional
        Relative tolerance of the integrator (polynomial springs only); default
        1e-12. Absolute tolerances are ``rtol`` times the motion's own scales.
    method : str, optional
        A name in `flangedyn.solvers.SOLVERS` ("closed-form", "exact-modal",
        "dop853"); by default the first registered solver that accepts the system.
    fixed_step : float, optional
        With ``method="dop853"``: take fixed steps of this size [s] (for
        convergence-order studies).
    max_steps, max_switches : int
        Work budgets: a run that needs more integrator steps or zone switches stops
        with status "failed" and a message naming the keyword to raise
        (`estimate_cost` tells beforehand).

    Returns
    -------
    Result
    """
    if not isinstance(system, System):
        raise ValueError(f"system must be a System, got {system!r}")
    if initial is None:
        initial = initial_state(system, u0=u0, theta0=theta0, u_dot0=u_dot0,
                                theta_dot0=theta_dot0, delta_dot0=delta_dot0)
    times = None
    if t_eval is not None:
        times = _output_instants(t_eval)
        if t_end is None:
            t_end = times[-1]
    if t_end is None:
        t_end = 1.0
    try:
        t_end = float(t_end)
    except (TypeError, ValueError):
        raise ValueError(f"t_end must be a number in s, got {t_end!r}") from None
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end must be finite and > 0 s, got {t_end!r}")
    if times is not None and times[-1] > t_end:
        raise ValueError(f"t_eval must end by t_end = {t_end:g} s, got {times[-1]:g} s")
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
    for name, v in (("max_steps", max_steps), ("max_switches", max_switches)):
        if isinstance(v, bool) or not isinstance(v, Integral) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    solver = choose(system, method)
    _check_precision(system, initial, t_end)
    warmup()
    return solver.solve(make_problem(system, initial, t_end, int(n_points), rtol,
                                     fixed_step, int(max_steps), int(max_switches), times))


def _output_instants(t_eval) -> np.ndarray:
    """``t_eval`` as a float array, checked: finite, increasing, ≥ 0, not too many."""
    try:
        t = np.asarray(t_eval, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("t_eval must be a sequence of instants in s") from None
    if t.ndim != 1 or not (1 <= t.size <= MAX_POINTS):
        raise ValueError(f"t_eval must be 1 to {MAX_POINTS} instants, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or t[0] < 0:
        raise ValueError("t_eval must be finite instants ≥ 0 s")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise ValueError("t_eval must be strictly increasing")
    return t


#: ω·t_end beyond which the phase at t_end is known to less than ~1e-3 rad
_MAX_PHASE = 1e13


def _check_precision(s: System, initial: State, t_end: float) -> None:
    """Refuse what double precision cannot compute (ValueError, never a wrong "ok")."""
    d1, d2 = s.to_delta(initial.u, initial.theta)
    v1, v2 = s.to_delta(initial.u_dot, initial.theta_dot)
    with np.errstate(all="ignore"):
        e0 = float(s.energy(d1, d2, v1, v2))
        sp = s.spring
        k = max(abs(float(sp.tangent(0.0, s.formulation))),
                *(abs(getattr(sp, c)) for c in sp.stiff_coefficients))
        g = float(sum(abs(x) for x in s.inverse_mass_delta))
        w = math.sqrt(k * g) if math.isfinite(k * g) else math.inf
    moving = any(x != 0 for x in (initial.u, initial.theta, initial.u_dot, initial.theta_dot))
    if not math.isfinite(e0) or not all(map(math.isfinite, (d1, d2, v1, v2))):
        raise ValueError("the initial energy overflows double precision: lower the initial "
                         "speeds or displacements, or the stiffness")
    if moving and abs(e0) < 1e-290:
        raise ValueError("the motion is so small that its energy underflows double "
                         "precision: raise the initial speeds or displacements")
    if not math.isfinite(w) or w * t_end > _MAX_PHASE:
        raise ValueError(f"t_end × the highest natural frequency is {w * t_end:.3g} rad, "
                         f"beyond {_MAX_PHASE:g}: the phase of the motion at t_end would "
                         "be lost to round-off; lower t_end or the stiffness/mass ratio")


class Cost(NamedTuple):
    """What a run will cost, estimated before it starts (`estimate_cost`)."""

    solver: str
    switches: int     # zone switches expected (an upper estimate)
    steps: int        # integrator steps expected (0 for the exact solvers)
    points: int       # output instants
    seconds: float    # solve time on one core of a 2020s machine, within ~3×
    frequency_hz: float  # the highest frequency the motion can have
    #: peak bytes of the run's arrays (an upper estimate, within ~2× for the
    #: article's cases; the interpreter and its libraries are not counted)
    memory_bytes: int = 0
    #: the parts of ``memory_bytes`` that grow with the output instants and with the
    #: duration (the switch records); the rest is fixed
    point_bytes: int = 0
    switch_bytes: int = 0
    #: what the returned Result's arrays hold (its output arrays and switches)
    result_bytes: int = 0


#: per-unit costs [s] measured on the article's presets (benchmarks/bench_solvers.py)
_SECONDS_PER_STEP = 1.2e-6
_SECONDS_PER_SWITCH = 2.5e-6
_SECONDS_PER_POINT = 6e-8
#: DOP853 steps per period of the fastest motion at rtol 1e-12 (the presets: 30-60)
_STEPS_PER_PERIOD = 60

#: bytes per output instant a Result holds: ten float64 arrays (t, δ1, δ2, δ̇1, δ̇2,
#: u, θ, u̇, θ̇, energy) and the int8 zone
RESULT_BYTES_PER_POINT = 10 * 8 + 1
#: bytes per zone switch a Result holds (`Switches`: t float64, from/to int8)
RESULT_BYTES_PER_SWITCH = 8 + 1 + 1
#: peak bytes per output instant while `simulate` runs, by solver: the Result's
#: arrays, the output grid (8) and the solver's working arrays: closed-form keeps
#: its u, θ, their rates, cos/sin of both modes and the piecewise run's outputs;
#: dop853 its (n, 4) output beside the δ arrays made from it; exact-modal writes
#: the Result's δ arrays in place. Measured with tracemalloc at 10⁶ points
#: (193, 122, 161: tests/test_memory_budget.py checks the estimate against a Result).
_PEAK_BYTES_PER_POINT = {"closed-form": 24 * 8 + 1, "exact-modal": 15 * 8 + 2,
                         "dop853": 20 * 8 + 1}
#: what a run allocates whatever its size (the problem, the kernels' small arrays,
#: Python objects): ~10 kB measured
_FIXED_BYTES = 64_000
#: `flangedyn.analysis.dominant_frequency` of an output (the CLI's summary, a sweep's
#: row): an FFT zero-padded 8× to a power of two (nfft <= 16 n) needs ~24 bytes per
#: padded point (numpy's pocketfft, measured as RSS), so at most this per instant
SPECTRUM_BYTES_PER_POINT = 16 * 24


def switch_memory(n_switches: int, f_max: float, t_end: float) -> tuple[int, int]:
    """Peak bytes of the switch records of a run with ``n_switches``, as ``(fixed,
    per switch)``: the solver's arrays (`solvers.common.grow_until_fits`: a first
    guess ``cap0``, four times longer each time they fill, so at most
    ``max(cap0, 4 n)``) beside the Result's copy (n), `RESULT_BYTES_PER_SWITCH`
    each: at most ``cap0`` fixed plus five records a switch, linear in the duration
    so that a shorter run never needs more. No solver keeps per-segment or per-step
    records (only their counts)."""
    n_switches = max(int(n_switches), 0)   # (a t_end <= 0 is refused by simulate)
    cap0 = max(int(min(8 * max(t_end, 0.0) * f_max + 64, 65_536, MAX_SWITCHES + 1)), 1)
    return RESULT_BYTES_PER_SWITCH * cap0, RESULT_BYTES_PER_SWITCH * 5 * n_switches


def _reach(system, e0: float) -> tuple[float, float]:
    """The deformations (lo < 0 < hi) [m] where one spring alone would hold all of
    ``e0`` as potential energy (bounded by the escape barriers)."""
    sp, f = system.spring, system.formulation
    lo_b, hi_b = sp.escape_barriers(f)
    k0 = float(sp.tangent(0.0, f))
    out = []
    for sign, bar in ((-1.0, lo_b), (1.0, hi_b)):
        d = math.sqrt(2 * e0 / k0) if e0 > 0 else 0.0
        for _ in range(200):   # grow until V(d) >= e0 or the barrier
            if d == 0 or abs(d) >= abs(bar) or float(sp.potential(sign * d, f)) >= e0:
                break
            d *= 2
        out.append(sign * min(d, abs(bar)))
    return out[0], out[1]


def estimate_cost(system: System, t_end: float, n_points: int,
                  initial: State | None = None, *, method: str | None = None) -> Cost:
    """Estimate a run's work before starting it, from the zone frequencies.

    The highest frequency is bounded (Gershgorin) by ``√(k_max · Σ|M_δ⁻¹|)``, with
    ``k_max`` the largest tangent stiffness the motion can reach (for a polynomial
    law: over the deformations where one spring alone holds the initial energy;
    for the others the stiffer of k+ and k−). Each spring crosses zero at most about
    twice per period of that frequency. Cheap (microseconds): callers use it to
    refuse a run before it starts.

    Memory (``memory_bytes``): the output arrays (`RESULT_BYTES_PER_POINT` per
    instant, more while the solver works: `_PEAK_BYTES_PER_POINT`) and the switch
    records (`RESULT_BYTES_PER_SWITCH` each, in the Result and in the solver's
    growing arrays), from the same upper count of switches.
    """
    solver = choose(system, method)
    if initial is None:
        initial = State()
    sp, f = system.spring, system.formulation
    d1, d2 = system.to_delta(initial.u, initial.theta)
    v1, v2 = system.to_delta(initial.u_dot, initial.theta_dot)
    e0 = abs(float(system.energy(d1, d2, v1, v2)))
    lo, hi = _reach(system, e0)
    lo, hi = min(lo, d1, d2), max(hi, d1, d2)
    grid = np.linspace(lo, hi, 65) if hi > lo else np.zeros(1)
    k_max = float(np.max(np.abs(sp.tangent(grid, f))))
    if hasattr(sp, "b") and not isinstance(sp, PolynomialSpring):
        k_max = max(k_max, abs(sp.a), abs(sp.b))
    g = float(sum(abs(x) for x in system.inverse_mass_delta))
    f_max = math.sqrt(k_max * g) / (2 * math.pi)
    periods = float(t_end) * f_max
    switches = int(4 * periods) + 4
    steps = 0 if solver.exact else int(_STEPS_PER_PERIOD * periods) + 16
    seconds = (steps * _SECONDS_PER_STEP + switches * _SECONDS_PER_SWITCH
               + int(n_points) * _SECONDS_PER_POINT)
    n = int(n_points)
    per_point = _PEAK_BYTES_PER_POINT.get(solver.name, max(_PEAK_BYTES_PER_POINT.values()))
    cap_bytes, switch_bytes = switch_memory(switches, f_max, float(t_end))
    return Cost(solver.name, switches, steps, n, seconds, f_max,
                memory_bytes=_FIXED_BYTES + cap_bytes + per_point * n + switch_bytes,
                point_bytes=per_point * n, switch_bytes=switch_bytes,
                result_bytes=RESULT_BYTES_PER_POINT * n
                + RESULT_BYTES_PER_SWITCH * max(switches, 0))
