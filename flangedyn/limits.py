"""Plausible ranges and work budgets, in one place.

Every loop a user can start has a limit and says which knob raises it
(diffrax's ``max_steps`` is the model): the solvers stop with status "failed" and a
message naming the keyword, never run for ever.
"""

from __future__ import annotations

import math

#: output instants of one run (`simulate(n_points=...)`)
MAX_POINTS = 10_000_000
#: DOP853 steps of one run (`simulate(max_steps=...)`); no article case needs 1e6
MAX_STEPS = 20_000_000
#: zone switches of one run (`simulate(max_switches=...)`); no article case needs 1e5
MAX_SWITCHES = 10_000_000
#: data rows of an uploaded or read CSV (fit, measured response)
MAX_ROWS = 100_000
#: bytes of such a file, checked before parsing (100 000 rows of two numbers fit in 5 MB)
MAX_BYTES = 8_000_000

#: plausible ranges (SI) of what a user sets from the page, a URL or the command line
#: (`check_parameters`); the library itself takes any finite positive values
RANGES = {
    "m": (1e-3, 1e7, "kg"),
    "J": (1e-6, 1e9, "kg·m²"),
    "L": (1e-3, 1e2, "m"),
    "stiffness": (1.0, 1e13, "N/m"),      # a linear/bilinear coefficient, or k(0)
    "coefficient": (0.0, 1e20, "SI"),     # |a|, |b| of the δ², δ³ terms
    "displacement": (0.0, 1.0, "m"),      # |u0|, |L θ0|
    "speed": (0.0, 1e3, "m/s"),           # |u̇0|, |L θ̇0|
    "t_end": (1e-6, 1e5, "s"),
    "damping": (0.0, 1e9, "N·s/m"),
}

#: the page's budget: estimated solver seconds and plotted points of one run
PAGE_SECONDS = 1.0
PAGE_POINTS = 100_000
#: the page's budget of one identification (`flangedyn.identify`'s estimate, a few
#: hundred runs: an explicit action, so more than one run's, still bounded)
PAGE_IDENTIFY_SECONDS = 20.0
#: the command line's default budget (``--max-seconds`` raises it)
CLI_SECONDS = 60.0
#: estimated peak memory [bytes] of a run's data (`estimate_cost`'s ``memory_bytes``;
#: the interpreter and its libraries, ~200 MB, are not counted): the command line's
#: default (``--max-memory-mb`` raises it) and the page's, smaller (many sessions
#: share one server; at `PAGE_SECONDS` and `PAGE_POINTS` a run's own arrays stay
#: under ~40 MB)
CLI_MEMORY = 500e6
PAGE_MEMORY = 64e6
#: runs of one sweep (the product of its value counts), checked before any is built
MAX_SWEEP_RUNS = 100_000


def _check(name: str, value: float, key: str, label: str | None = None) -> None:
    lo, hi, unit = RANGES[key]
    label = label or name
    if not (lo <= value <= hi):
        raise ValueError(f"{label} must be from {lo:g} to {hi:g} {unit} here, got {value:g}")


def check_parameters(params) -> None:
    """Refuse flat parameters (`flangedyn.params.build`'s) outside `RANGES`, with the
    range (ValueError). Checked on the numbers themselves, before any product of
    them can overflow."""
    from .springs import SPRING_MODELS

    def num(name):
        v = params.get(name)
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number, got {v!r}") from None
        if v != v or v in (float("inf"), float("-inf")):
            raise ValueError(f"{name} must be finite, got {v!r}")
        return v

    for name in ("m", "J", "L", "t_end"):
        # a value <= 0 is refused where it is used, as not positive
        if name in params and num(name) > 0:
            _check(name, num(name), name)
    if params.get("damping"):
        _check("damping", num("damping"), "damping")
    L = num("L") if "L" in params else 1.0
    cls = SPRING_MODELS.get(params.get("model"))
    if cls is not None:
        for name, (unit, _doc) in cls.coefficient_info.items():
            if params.get(name) is None:
                continue
            v = num(name)
            if name in cls.stiff_coefficients:
                _check(name, v, "stiffness")
            elif abs(v) > RANGES["coefficient"][1]:
                raise ValueError(f"|{name}| must be at most {RANGES['coefficient'][1]:g} "
                                 f"{unit} here, got {v:g}")
    for name, key, label, scale in (("u0", "displacement", "|u0|", 1.0),
                                    ("theta0", "displacement", "|L·θ0|", L),
                                    ("u_dot0", "speed", "|u̇0|", 1.0),
                                    ("theta_dot0", "speed", "|L·θ̇0|", L)):
        if params.get(name) is not None:
            _check(name, abs(num(name)) * scale, key, label)
    if params.get("delta_dot0") is not None:
        for v in params["delta_dot0"]:
            _check("delta_dot0", abs(float(v)), "speed", "|δ̇0|")


def _down(x: float) -> float:
    """``x`` rounded down to 3 significant digits (advice that still fits)."""
    if not (x > 0 and math.isfinite(x)):
        return x
    scale = 10.0 ** (math.floor(math.log10(x)) - 2)
    return math.floor(x / scale * (1 + 1e-12)) * scale


def _size(n_bytes: float) -> str:
    return f"{n_bytes / 1e9:.3g} GB" if n_bytes >= 1e9 else f"{n_bytes / 1e6:.3g} MB"


def check_budget(cost, t_end: float, *, seconds: float, points: int | None = None,
                 knob: str = "", duration: str = "t_end", memory: float | None = CLI_MEMORY,
                 memory_knob: str = "", points_name: str = "n_points") -> None:
    """Refuse a run whose `estimate_cost` is over the budget, saying what to lower
    (ValueError). ``knob`` names how the caller raises the time budget, if it can;
    ``duration``, what the caller calls the run's duration. ``memory`` [bytes] is the
    budget of the run's ``memory_bytes`` (None: unchecked), ``memory_knob`` how the
    caller raises it; ``points_name``, what the caller calls the output instants.
    The advice scales ``point_bytes`` with the points and ``switch_bytes`` with the
    duration, the rest being fixed."""
    raise_it = f", or raise {knob}" if knob else ""
    if points is not None and cost.points > points:
        raise ValueError(f"{cost.points} output points is over this limit of {points}: "
                         f"lower {points_name}{raise_it}")
    if cost.seconds > seconds:
        fixed = cost.points * 6e-8
        t_ok = t_end * max(seconds - fixed, 0.0) / max(cost.seconds - fixed, 1e-300)
        work = f"{cost.switches:.2g} zone switches"
        if cost.steps:
            work += f", {cost.steps:.2g} integrator steps"
        raise ValueError(
            f"this run needs about {cost.seconds:.2g} s of solver work ({work}; motion up "
            f"to {cost.frequency_hz:.3g} Hz over {t_end:g} s), over this limit of "
            f"{seconds:g} s: lower {duration} to about {t_ok:.3g} s, or the stiffness or "
            f"impact{raise_it}")
    need = getattr(cost, "memory_bytes", 0)
    if memory is not None and need > memory:
        by_points = getattr(cost, "point_bytes", 0)
        by_switches = getattr(cost, "switch_bytes", 0)
        fixed = need - by_points - by_switches
        room = memory * (1 - 1e-3)   # what the counts' rounding may add
        lower = []
        if by_switches > 0 and room > fixed + by_points:
            t_ok = _down(t_end * (room - fixed - by_points) / by_switches)
            lower.append(f"{duration} to about {t_ok:.3g} s")
        if points_name and by_points > 0 and room > fixed + by_switches:
            n_ok = int(_down(int(cost.points * (room - fixed - by_switches) / by_points)))
            if n_ok >= 2:
                lower.append(f"{points_name} to about {n_ok}")
        advice = " or ".join(lower) if lower else " and ".join(filter(None, (duration,
                                                                            points_name)))
        raise_mem = f", or raise {memory_knob}" if memory_knob else ""
        raise ValueError(
            f"this run needs about {_size(need)} of memory ({cost.points} output points, "
            f"{cost.switches:.2g} zone switches over {t_end:g} s), over this limit of "
            f"{_size(memory)}: lower {advice}{raise_mem}")
