"""The contract every way of solving fulfils, and the registry it is entered in.

Contract
--------
A solver is a `Solver` subclass registered in `SOLVERS` under its public name. It
declares what it accepts, as data that `simulate` reads (no if-chain):

``springs``
    the spring-law classes it solves (subclasses included);
``damping``
    whether it handles the viscous dampers (``System.damping > 0``);
``exact``
    whether its answer is exact to round-off (no tolerance applies).

`simulate` takes the first registered solver that accepts the system, or the one
named by ``method=``, and calls ``solve(problem)`` with a `common.Problem`
(`common.make_problem`: validated system, initial state in spring coordinates,
output instants, tolerance, work budgets). ``solve`` must return a `flangedyn.result.Result` with the
state at every output instant it reached, the exact list of zone switches
(crossings closer than `common.simultaneous_tolerance` merged into one), a status
from `flangedyn.result.STATUSES` with a one-line message (a budget reached names
the keyword that raises it), and the wall time of the solve alone (no JIT
compilation: `warmup` runs first).

The solvers are registered, in order of preference, in `flangedyn.solvers`: a new
solver is one subclass and one `register` line there (see tests/test_registry.py).
"""

from __future__ import annotations

from typing import ClassVar

from ..springs import SpringLaw
from ..system import System


class Solver:
    """Base class of the solvers; see the module docstring for the contract."""

    name: ClassVar[str]
    springs: ClassVar[tuple[type[SpringLaw], ...]]
    damping: ClassVar[bool] = False
    exact: ClassVar[bool] = False
    description: ClassVar[str] = ""

    def refusal(self, system: System) -> str | None:
        """Why this solver cannot take ``system``, or None when it can."""
        if not isinstance(system.spring, self.springs):
            laws = " or ".join(c.__name__.lower() for c in self.springs)
            return f"method {self.name!r} needs a {laws} spring, got {system.spring.name}"
        if system.damping > 0 and not self.damping:
            return f"method {self.name!r} does not handle damping"
        return None

    def solve(self, problem):  # pragma: no cover - the contract
        raise NotImplementedError


#: public name -> solver, in order of preference
SOLVERS: dict[str, Solver] = {}


def register(solver: Solver) -> Solver:
    """Add ``solver`` to `SOLVERS` (after those already there)."""
    SOLVERS[solver.name] = solver
    return solver


def choose(system: System, method: str | None = None) -> Solver:
    """The solver named ``method``, or the first registered that accepts ``system``;
    ValueError saying why when none does."""
    if method is not None:
        if method not in SOLVERS:
            raise ValueError(f"method must be one of {', '.join(SOLVERS)}, got {method!r}")
        why = SOLVERS[method].refusal(system)
        if why:
            raise ValueError(why)
        return SOLVERS[method]
    for solver in SOLVERS.values():
        if solver.refusal(system) is None:
            return solver
    raise ValueError(f"no solver for spring {system.spring!r}")
