"""Solvers: the registry, in order of preference (`base` holds the contract).

=================  ===========================================================
``closed-form``    linear springs: Eqs. 26-29, exact
``exact-modal``    bilinear springs: zone-by-zone modal propagation, exact
``dop853``         any polynomial spring: compiled adaptive DOP853 + dense output
=================  ===========================================================

A new solver is one class (`base.Solver`, whose docstring is the contract) and one
`register` line here (see tests/test_registry.py).
"""

from __future__ import annotations

from .base import SOLVERS, Solver, choose, register
from .closed_form import ClosedForm
from .dop853 import DOP853
from .piecewise import ExactModal
from .warmup import warmup

register(ClosedForm())
register(ExactModal())
register(DOP853())

__all__ = ["SOLVERS", "Solver", "choose", "register", "warmup"]
