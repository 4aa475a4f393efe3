"""Shared test helpers: the list of all models kept in one place."""

import gc
import sys

import numpy as np

import flangedyn as fd
from flangedyn.reference import reference_solution

#: (model, J) pairs covering every law, coupled (J = 2500) and uncoupled (J = 1000)
ALL_MODELS = [(m, J) for m in fd.SPRING_MODELS for J in (1000.0, 2500.0)]


def article_system(model, J=2500.0, L=1.0, formulation="paper", m=1000.0, **coeffs):
    return fd.System(m, J, L, fd.make_spring(model, **coeffs), formulation)


def relative_error_vs_reference(result, rtol=1e-13):
    """max|Δδi| / max|δi| against the independent scipy integration."""
    y, events = reference_solution(result.system, result.initial, result.t, rtol=rtol)
    d1, d2 = result.system.to_delta(y[0], y[1])
    scale = max(np.abs(result.delta1).max(), np.abs(result.delta2).max())
    err = max(np.abs(d1 - result.delta1).max(), np.abs(d2 - result.delta2).max()) / scale
    return err, events


def run_cli(*args):
    """``flangedyn ARGS`` in this process (no interpreter start-up, the JIT already
    warm): a CompletedProcess-like object with returncode, stdout and stderr. One
    test keeps a real subprocess (tests/test_cli.py) for what only it can show."""
    import contextlib
    import io
    import subprocess

    from flangedyn.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as e:
            code = e.code
    return subprocess.CompletedProcess(list(args), code or 0, out.getvalue(), err.getvalue())


def objects_where(keep) -> list:
    """The live objects ``o`` for which ``keep(o)`` (a plain test: no I/O, no
    waiting), listed while no other thread runs.

    ``gc.get_objects()`` holds a reference to every object, one still being made on
    another thread among them (a server's page, built on its build thread), and a
    CPython tuple made from a generator fails to grow while another reference to it
    exists ("SystemError: bad argument to internal function"): that page was never
    built (seen on CI runs of tests/ui/test_sessions.py). So the interpreter stays
    with this thread until every reference is given back."""
    gc.collect()
    interval = sys.getswitchinterval()
    sys.setswitchinterval(60.0)
    try:
        objects = gc.get_objects()
        kept = [o for o in objects if keep(o)]
        del objects
    finally:
        sys.setswitchinterval(interval)
    return kept
