"""The solver registry, the work budgets and the cost estimate."""


import numpy as np
import pytest

import flangedyn as fd
from flangedyn import solvers
from flangedyn.presets import PRESETS
from flangedyn.solvers.common import make_result
from flangedyn.springs import Linear

from helpers import article_system


class Frozen(solvers.Solver):
    """A toy solver: the system never moves (linear springs only, no damping)."""

    name = "frozen"
    springs = (Linear,)
    damping = False
    exact = False

    def solve(self, p):
        n = p.t.size
        zeros = [np.zeros(n) for _ in range(4)]
        return make_result(p, self.name, zeros, np.full(n, p.zone0, np.int8), [], "ok",
                           "frozen", 0.0)


@pytest.fixture
def frozen():
    solver = solvers.register(Frozen())
    yield solver
    del solvers.SOLVERS["frozen"]


def test_a_registered_solver_is_chosen_by_name_and_its_declaration_is_checked(frozen):
    r = fd.simulate(article_system("linear"), theta_dot0=1.0, method="frozen")
    assert r.solver == "frozen" and np.all(r.delta1 == 0)
    # its declaration refuses what it does not take, with the reason
    with pytest.raises(ValueError, match="'frozen' needs a linear spring, got cubic"):
        fd.simulate(article_system("cubic"), method="frozen")
    damped = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("linear"), damping=10.0)
    with pytest.raises(ValueError, match="does not handle damping"):
        fd.simulate(damped, method="frozen")
    # registered after the others, it is not the default for linear springs
    assert fd.simulate(article_system("linear")).solver == "closed-form"


@pytest.mark.parametrize("model, expected", [
    ("linear", "closed-form"), ("bilinear", "exact-modal"), ("quadratic", "dop853"),
    ("cubic", "dop853")])
def test_the_default_solver_comes_from_the_declarations(model, expected):
    s = article_system(model)
    chosen = solvers.choose(s)
    assert chosen.name == expected
    # the first registered solver whose declaration accepts it
    first = next(v for v in solvers.SOLVERS.values() if isinstance(s.spring, v.springs))
    assert chosen is first


def test_step_budget_names_the_knob():
    r = fd.simulate(PRESETS["fig26"].system(), theta_dot0=1.0, t_end=1.0, max_steps=100)
    assert r.status == "failed"
    assert r.message.startswith("step limit 100 reached at t = ")
    assert "pass max_steps to raise it" in r.message
    assert r.stats["steps"] == 100 and 0 < r.t_stop < 1.0
    assert r.t.size < 2001 and r.t[-1] <= r.t_stop


@pytest.mark.parametrize("model", ["bilinear", "cubic", "linear"])
def test_switch_budget_names_the_knob(model):
    full = fd.simulate(article_system(model), theta_dot0=1.0, t_end=1.0)
    assert len(full.switches) > 20
    r = fd.simulate(article_system(model), theta_dot0=1.0, t_end=1.0, max_switches=10)
    assert r.status == "failed" and "pass max_switches to raise it" in r.message
    assert len(r.switches) == 10 and r.switches == full.switches[:10]


@pytest.mark.parametrize("bad", [0, -5, 2.5, True])
def test_budgets_must_be_positive_integers(bad):
    with pytest.raises(ValueError, match="max_steps must be a positive integer"):
        fd.simulate(article_system("cubic"), max_steps=bad)


def _solves_nothing(*a, **k):
    raise AssertionError("the cost estimate ran a solver")


@pytest.mark.parametrize("name", list(PRESETS))
@pytest.mark.parametrize("t_end", [0.2, 2.0])
def test_the_cost_estimate_bounds_the_work_of_every_preset(name, t_end, monkeypatch):
    from flangedyn.solvers.base import SOLVERS
    p = PRESETS[name]
    s, st = p.system(), p.initial()
    # cheap enough to ask before every run: the estimate solves nothing
    for solver in SOLVERS.values():
        monkeypatch.setattr(solver, "solve", _solves_nothing)
    cost = fd.estimate_cost(s, t_end, 2001, st)
    monkeypatch.undo()
    r = fd.simulate(s, st, t_end=t_end, n_points=2001)
    assert cost.solver == r.solver
    # an upper estimate, and not a wild one
    assert len(r.switches) <= cost.switches <= 4 * len(r.switches) + 8
    if r.solver == "dop853":
        assert r.stats["steps"] <= cost.steps <= 6 * r.stats["steps"]
    else:
        assert cost.steps == 0


def test_the_cost_estimate_grows_with_the_impact_of_a_hardening_law():
    s = article_system("cubic", J=1000.0)
    slow = fd.estimate_cost(s, 1.0, 2001, fd.State(theta_dot=0.1))
    fast = fd.estimate_cost(s, 1.0, 2001, fd.State(theta_dot=10.0))
    r = fd.simulate(s, theta_dot0=10.0)
    assert fast.frequency_hz > slow.frequency_hz
    assert r.stats["steps"] <= fast.steps and len(r.switches) <= fast.switches


def test_every_kernel_releases_the_gil():
    """Two sessions' solves run on two cores (the server solves off its event loop
    in a thread pool)."""
    import inspect

    from numba.core.registry import CPUDispatcher

    from flangedyn.solvers import damped, dop853, modal, roots
    kernels = [obj for mod in (damped, dop853, modal, roots)
               for _, obj in inspect.getmembers(mod) if isinstance(obj, CPUDispatcher)
               and obj.__module__ == mod.__name__]
    assert len(kernels) >= 8
    assert all(k.targetoptions.get("nogil") for k in kernels), [
        k.__name__ for k in kernels if not k.targetoptions.get("nogil")]


@pytest.mark.parametrize("kw, msg", [
    (dict(theta_dot0=1e200), "initial energy overflows"),
    (dict(u_dot0=1e-200), "energy underflows"),
    (dict(t_end=1e15), "phase of the motion at t_end would be lost"),
])
def test_what_double_precision_cannot_compute_is_refused(kw, msg):
    for model in fd.SPRING_MODELS:
        with pytest.raises(ValueError, match=msg):
            fd.simulate(article_system(model), **kw)


def test_a_huge_but_computable_impact_is_exact_and_scaled():
    # bilinear laws are positively homogeneous: a 1e150 impact is the 1 rad/s motion
    # scaled by 1e150, switches at the same instants
    s = article_system("bilinear")
    big, one = fd.simulate(s, theta_dot0=1e150), fd.simulate(s, theta_dot0=1.0)
    assert big.ok and len(big.switches) == len(one.switches) > 50
    np.testing.assert_allclose(big.delta1 / 1e150, one.delta1, rtol=0, atol=1e-12)
