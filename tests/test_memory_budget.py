"""A run's memory is in its budget: `estimate_cost` says how much its arrays need,
checked here against what a real Result holds (its arrays' nbytes) and against the
peak tracemalloc sees while `simulate` runs."""

import gc
import tracemalloc

import pytest

import flangedyn as fd
from flangedyn.limits import check_budget
from flangedyn.params import DEFAULTS, build

#: one case per solver (and the damped kernel)
CASES = {"closed-form": {"model": "linear"}, "exact-modal": {},
         "damped": {"damping": 500.0}, "dop853": {"model": "cubic"}}


def _held(r) -> int:
    """Bytes of the Result's arrays, counted from the Result itself."""
    names = ("t", "delta1", "delta2", "delta_dot1", "delta_dot2", "zone", "u", "theta",
             "u_dot", "theta_dot", "energy")
    sw = r.switches
    return (sum(getattr(r, a).nbytes for a in names)
            + sw.t.nbytes + sw.from_zone.nbytes + sw.to_zone.nbytes)


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("n, t_end", [(20_001, 2.0),    # the points dominate
                                      (2001, 300.0)])   # the switches dominate
def test_the_estimate_is_within_a_factor_of_the_result_arrays(case, n, t_end):
    s, st = build({**DEFAULTS, **CASES[case], "t_end": t_end})
    cost = fd.estimate_cost(s, t_end, n, st)
    r = fd.simulate(s, st, t_end=t_end, n_points=n)
    assert r.ok
    held = _held(r)
    # what the Result keeps: an upper estimate (the switch count is one), within 3x
    assert held <= cost.result_bytes <= 3 * held
    # the run's peak holds at least the Result
    assert held <= cost.memory_bytes


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("n, t_end, factor", [(200_001, 1.0, 2),    # the points dominate
                                              (2001, 300.0, 5)])    # the switches do
def test_the_peak_estimate_covers_what_simulate_allocates(case, n, t_end, factor):
    s, st = build({**DEFAULTS, **CASES[case], "t_end": t_end})
    fd.simulate(s, st, t_end=1.0, n_points=11)   # kernels compiled outside the trace
    cost = fd.estimate_cost(s, t_end, n, st)
    gc.collect()
    tracemalloc.start()
    try:
        r = fd.simulate(s, st, t_end=t_end, n_points=n)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert r.ok
    # an upper estimate; the switch count's is up to ~3x (a damped motion stops
    # switching), the solver's switch arrays' up to 2x
    assert peak <= cost.memory_bytes <= factor * peak


def test_check_budget_refuses_memory_naming_the_knobs():
    s, st = build({**DEFAULTS, "t_end": 1000.0})
    cost = fd.estimate_cost(s, 1000.0, 2001, st)
    limit = cost.memory_bytes / 2
    with pytest.raises(ValueError, match=r"of memory .* over this limit of .*: lower t_end "
                       r"to about .* s, or raise MEM$"):
        check_budget(cost, 1000.0, seconds=1e9, memory=limit, memory_knob="MEM")
    check_budget(cost, 1000.0, seconds=1e9, memory=2 * cost.memory_bytes)
    check_budget(cost, 1000.0, seconds=1e9, memory=None)
    # the existing keywords alone still work, with the command line's default budget
    check_budget(cost, 1000.0, seconds=1e9)
    many = fd.estimate_cost(s, 1.0, 5_000_000, st)
    with pytest.raises(ValueError, match="lower n_points to about"):
        check_budget(many, 1.0, seconds=1e9, memory=many.memory_bytes / 4)


@pytest.mark.parametrize("t_end, n", [(300.0, 2001),   # switches, and the re-run that
                                      (2.0, 200_001)])  # reads the frequencies; points
def test_the_command_line_estimate_covers_what_simulate_allocates(t_end, n):
    import contextlib
    import io

    from flangedyn.cli import main, simulate_cost
    with contextlib.redirect_stdout(io.StringIO()):
        main(["simulate", "--t-end", "1", "--json"])   # compiled outside the trace
    s, st = build({**DEFAULTS, "t_end": t_end})
    est = simulate_cost(fd.estimate_cost(s, t_end, n, st), t_end, json_out=True)
    gc.collect()
    tracemalloc.start()
    try:
        with contextlib.redirect_stdout(io.StringIO()) as out:
            assert main(["simulate", "--t-end", repr(t_end), "--points", str(n),
                         "--json"]) == 0
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert '"status": "ok"' in out.getvalue()
    # the summary (spectra, the predictability run, the frequencies' re-run, the
    # switches as dicts and JSON) included: an upper estimate, within 4x
    assert peak <= est.memory_bytes <= 4 * peak
