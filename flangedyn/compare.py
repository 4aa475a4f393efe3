"""Every spring law, and both force formulations, on one body and one impact.

`compare_laws` runs the same m, J, L and initial state with each model of the
registry (`SPRING_MODELS`) — its article coefficients unless given — and with each
formulation where the two differ (for linear and bilinear springs they coincide,
so those run once). The differences from the linear case show what the
nonlinearity does to the response.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .result import Result
from .simulate import simulate
from .springs import FORMULATIONS, SPRING_MODELS, make_spring
from .system import State, System


@dataclass(frozen=True)
class Case:
    model: str
    formulation: str
    result: Result

    @property
    def label(self) -> str:
        return self.model if self.formulation == "-" else f"{self.model} ({self.formulation})"


def _formulations_differ(spring) -> bool:
    if not hasattr(spring, "force_poly"):
        return False  # bilinear: ½kδ² and ∫F coincide for a piecewise-constant k
    return len({spring.force_poly(f) for f in FORMULATIONS}) > 1


def compare_laws(m: float, J: float, L: float, initial: State, *, t_end: float,
                 n_points: int, coefficients: dict[str, dict] | None = None) -> list[Case]:
    """One `Case` per model × distinct formulation, linear first.

    ``coefficients`` maps a model name to its coefficients (default: the
    article's values). Raises ValueError for invalid m, J, L or coefficients.
    """
    coefficients = coefficients or {}
    cases = []
    for model in SPRING_MODELS:
        spring = make_spring(model, **coefficients.get(model, {}))
        forms = FORMULATIONS if _formulations_differ(spring) else ("paper",)
        for f in forms:
            res = simulate(System(m, J, L, spring, f), initial, t_end=t_end, n_points=n_points)
            cases.append(Case(model, f if len(forms) > 1 else "-", res))
    return cases


def difference_from_linear(cases: list[Case]) -> dict[str, dict[str, np.ndarray]]:
    """``u − u_linear`` and ``θ − θ_linear`` [m, rad] at the common instants, per case
    (escaped runs are compared up to their last instant)."""
    lin = next(c.result for c in cases if c.model == "linear")
    out = {}
    for c in cases:
        n = min(c.result.t.size, lin.t.size)
        out[c.label] = {"t": c.result.t[:n], "u": c.result.u[:n] - lin.u[:n],
                        "theta": c.result.theta[:n] - lin.theta[:n]}
    return out
