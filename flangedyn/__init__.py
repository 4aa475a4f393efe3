"""flangedyn: nonlinear vibration of a bolted flange joint on two axial springs."""

from .result import CSV_COLUMNS, STATUSES, Result, Switch
from .simulate import estimate_cost, initial_state, simulate
from .solvers import SOLVERS, warmup
from .springs import (FORMULATIONS, SPRING_MODELS, Bilinear, Cubic, Linear, Quadratic,
                      SpringLaw, make_spring)
from .system import ZONE_NAMES, State, System

__all__ = [
    "estimate_cost",
    "CSV_COLUMNS", "STATUSES", "Result", "Switch", "initial_state", "simulate", "SOLVERS",
    "warmup", "FORMULATIONS", "SPRING_MODELS", "Bilinear", "Cubic", "Linear", "Quadratic",
    "SpringLaw", "make_spring", "ZONE_NAMES", "State", "System",
]
__version__ = "0.1.0"
