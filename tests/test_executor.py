"""The studies' one runner (flangedyn/executor.py), the diagram's sections in the
library (flangedyn/bifurcation.py), and what the dashboard takes from `System` and
the library instead of computing it (issue 24, item 4)."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest

import flangedyn as fd
from flangedyn import bifurcation, executor, sweep
from flangedyn.presets import PRESETS


def _square_chunk(items, offset):
    return [(x * x + offset, os.getpid(), os.getppid()) for x in items]


def test_run_chunks_gives_one_result_per_case_in_order_however_it_runs():
    serial = executor.run_chunks(_square_chunk, range(7), 3, 1, workers=1, warm_here=False)
    pooled = executor.run_chunks(_square_chunk, range(7), 2, 1, workers=2)
    assert [r[0] for r in serial] == [r[0] for r in pooled] == [x * x + 1 for x in range(7)]
    assert {r[1] for r in serial} == {os.getpid()}
    # the pool's workers are not this process, nor forked from it (a fork server's)
    assert os.getpid() not in {r[1] for r in pooled} | {r[2] for r in pooled}


def test_run_chunks_reports_progress_and_stops_when_cancelled():
    seen, cancel = [], threading.Event()

    def progress(done, total):
        seen.append((done, total))
        if done >= 4:
            cancel.set()
    out = executor.run_chunks(_square_chunk, range(10), 2, 0, workers=1, warm_here=False,
                              progress=progress, cancel=cancel)
    assert seen == [(2, 10), (4, 10)]
    assert [r is None for r in out] == [False] * 4 + [True] * 6


def test_sweep_and_the_diagram_run_on_the_one_executor(monkeypatch):
    calls = []
    real = executor.run_chunks

    def spy(fn, cases, chunk_size, *args, **kw):
        calls.append((fn.__module__, kw["workers"], kw["client"]))
        return real(fn, cases, chunk_size, *args, **kw)
    monkeypatch.setattr(sweep, "run_chunks", spy)
    monkeypatch.setattr(bifurcation, "run_chunks", spy)
    base = PRESETS["fig22"].parameters()
    sweep.sweep(base, [sweep.Vary("L", (0.5, 1.0))], t_end=0.1, n_points=101, workers=1)
    secs = bifurcation.sections([{**base, "L": 1.0}], 5, workers=1)
    assert [c[0] for c in calls] == ["flangedyn.sweep", "flangedyn.bifurcation"]
    assert secs[0]["delta1"].size == 5


def test_the_app_keeps_no_runner_and_no_sections_of_its_own():
    from flangedyn_app import bifurcation as drawn

    for name in ("sections", "section_returns", "check_sections", "ProcessPoolExecutor",
                 "expand", "DERIVED"):
        assert not hasattr(drawn, name), name


def test_kinetic_energy_and_the_uncoupled_inertia_come_from_system():
    s = fd.System(m=1000.0, J=2500.0, L=2.0, spring=fd.make_spring("linear"))
    ud, thd = np.array([0.1, -0.3]), np.array([0.02, 0.5])
    d1, d2 = s.to_delta(np.zeros(2), np.zeros(2))
    dd1, dd2 = s.to_delta(ud, thd)
    np.testing.assert_allclose(s.kinetic_energy(ud, thd), s.energy(d1, d2, dd1, dd2))
    np.testing.assert_allclose(s.kinetic_energy(ud, thd), 0.5 * (1000 * ud**2 + 2500 * thd**2))
    J = fd.System.uncoupled_inertia(1000.0, 2.0)
    assert fd.System(m=1000.0, J=J, L=2.0).is_uncoupled
    with pytest.raises(ValueError, match="L must be"):
        fd.System.uncoupled_inertia(1000.0, -1.0)


def test_the_dashboards_coupling_and_energies_are_the_systems():
    from flangedyn_app.energy import energies
    from flangedyn_app.state import FlangeState

    st = FlangeState()
    system = fd.System(m=st.m, J=st.J, L=st.L)
    assert st.coupling == system.coupling and st.uncoupled == system.is_uncoupled
    st.make_uncoupled()
    assert st.uncoupled is True and st.coupling == pytest.approx(1.0, rel=1e-12)
    res = fd.simulate(fd.System(m=1000.0, J=2500.0, L=2.0), fd.State(theta_dot=0.2),
                      t_end=0.05, n_points=51)
    e = energies(res)
    np.testing.assert_array_equal(e["T"], res.system.kinetic_energy(res.u_dot, res.theta_dot))


def test_one_palette():
    from flangedyn import palette
    from flangedyn_app import plotting

    assert plotting.ZONE_COLORS is palette.ZONE_COLORS
    assert (plotting.FIRST, plotting.SECOND, plotting.THIRD) == (
        palette.FIRST, palette.SECOND, palette.THIRD)


def _slow_chunk(items, marker_dir):
    """Say it started, compute "for a minute", then say it finished."""
    import pathlib
    import time
    d = pathlib.Path(marker_dir)
    (d / f"started-{os.getpid()}").write_text("")
    time.sleep(60)
    (d / f"finished-{os.getpid()}").write_text("")
    return list(items)


def test_a_cancelled_run_stops_its_workers_mid_chunk(tmp_path):
    """Cancel stops the workers computing a chunk instead of waiting for it to end:
    no chunk finishes, no worker is left running, and the cases not done are None."""
    import time
    cancel = threading.Event()

    def cancel_once_a_chunk_started():
        while not list(tmp_path.glob("started-*")):
            time.sleep(0.05)
        cancel.set()
    threading.Thread(target=cancel_once_a_chunk_started, daemon=True).start()
    out = executor.run_chunks(_slow_chunk, range(4), 2, str(tmp_path), workers=2,
                              cancel=cancel)
    assert cancel.is_set() and out == [None] * 4
    assert list(tmp_path.glob("finished-*")) == []
    pids = [int(m.name.split("-")[1]) for m in tmp_path.glob("started-*")]
    assert pids
    for pid in pids:  # gone (or a zombie nobody waits for)
        assert not os.path.exists(f"/proc/{pid}") or \
            open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] == "Z", pid
