"""One place that turns flat parameters into ``(System, State)``.

The command line, the dashboard's state and a sweep's rows all describe a run as a
flat mapping of SI values; this is the only function that reads one.
"""

from __future__ import annotations

from collections.abc import Mapping

from .limits import check_parameters
from .simulate import initial_state
from .springs import SPRING_MODELS, make_spring
from .system import State, System

#: the article's standard case (its Fig. 22 bilinear joint under a 1 rad/s impact)
DEFAULTS = {"model": "bilinear", "m": 1000.0, "J": 2500.0, "L": 1.0, "u0": 0.0,
            "theta0": 0.0, "u_dot0": 0.0, "theta_dot0": 1.0, "formulation": "paper",
            "t_end": 1.0, "damping": 0.0}


def build(params: Mapping, *, plausible: bool = True) -> tuple[System, State]:
    """System and initial state from ``params``.

    Keys: ``model`` and the coefficients its law takes (``a``, ``b``, ``c``; absent
    ones take the law's defaults, ones it does not take are ignored), ``m`` [kg],
    ``J`` [kg·m²], ``L`` [m], ``formulation``, ``damping`` [N·s/m] (default 0),
    ``u0`` [m], ``theta0`` [rad], and the initial speeds: ``u_dot0`` [m/s] and
    ``theta_dot0`` [rad/s], or ``delta_dot0 = (δ̇1, δ̇2)`` [m/s] instead. Missing
    keys take `DEFAULTS`. ValueError names a bad one; with ``plausible`` (what a
    person sets: the page, a URL, the command line, a sweep) values outside
    `flangedyn.limits.RANGES` too.
    """
    p = {**DEFAULTS, **{k: v for k, v in params.items() if v is not None}}
    if plausible:
        check_parameters(p)
    model = p["model"]
    if model not in SPRING_MODELS:
        raise ValueError(f"model must be one of {', '.join(SPRING_MODELS)}, got {model!r}")
    coeffs = {k: p[k] for k in SPRING_MODELS[model].coefficient_info if k in p}
    system = System(p["m"], p["J"], p["L"], make_spring(model, **coeffs), p["formulation"],
                    damping=p.get("damping") or 0.0)
    state = initial_state(system, u0=p["u0"], theta0=p["theta0"], u_dot0=p["u_dot0"],
                          theta_dot0=p["theta_dot0"], delta_dot0=p.get("delta_dot0"))
    return system, state
