"""The Compare, Flange and Article views when their computation fails (a bug, not a
refused value): the error where the result would be, the traceback in the server's
log (no browser; Dynamics and Studies: tests/test_dynamics_view.py,
tests/test_app_state.py)."""

from __future__ import annotations

import logging
import time

import pytest

from flangedyn_app.state import FlangeState


def _broken(message):
    def broken(*a, **k):
        raise RuntimeError(message)
    return broken


def _traceback_logged(caplog, needle):
    return [r for r in caplog.records if needle in r.getMessage() and r.exc_info]


@pytest.fixture
def errors(caplog):
    with caplog.at_level(logging.ERROR, logger="flangedyn.app"):
        yield caplog


def test_a_failed_comparison_says_so_and_is_logged(monkeypatch, errors):
    from flangedyn_app import compare
    monkeypatch.setattr(compare, "compare_laws", _broken("no laws <today>"))
    view = compare.CompareView(state=FlangeState())
    view.active = True
    assert "compare failed:</b> RuntimeError: no laws &lt;today&gt;" in view.info.object
    assert _traceback_logged(errors, "compare failed")
    # a failure before the solve (here the cost estimate) too, never raised into the
    # state's watchers: the next control change still reaches every view
    monkeypatch.setattr(compare, "compare_cost", _broken("no estimate"))
    view.state.L = 1.5
    assert "compare failed:</b> RuntimeError: no estimate" in view.info.object
    assert view.state.result.system.L == 1.5


def test_a_failed_load_curve_says_so_instead_of_the_last_table(monkeypatch, errors):
    from flangedyn_app import flange_view
    view = flange_view.FlangeView(state=FlangeState())
    assert "fd-fit-table" in view.info.object and view.fits
    monkeypatch.setattr(flange_view, "fit_laws", _broken("no fit"))
    view.F_max = 15e3
    info = view.info.object
    assert "fd-flange-error" in info and "fd-fit-table" not in info
    assert "could not be fitted or drawn: RuntimeError: no fit" in info
    assert view.fits == {}  # nothing stale to simulate with
    assert _traceback_logged(errors, "flange")
    # the view is built even when the first curve fails
    view = flange_view.FlangeView(state=FlangeState())
    assert "RuntimeError: no fit" in view.info.object


def test_a_failed_upload_logs_its_traceback_but_never_the_files_data(monkeypatch, errors):
    from flangedyn_app import flange_view
    view = flange_view.FlangeView(state=FlangeState())
    monkeypatch.setattr(flange_view, "read_curve", _broken("row 3: 0.00012,secret"))
    view._uploaded("x.csv", "displacement_m,load_N\n0.00012,secret\n")
    assert "the file could not be read (RuntimeError)" in view.info.object
    (rec,) = [r for r in errors.records if "upload failed" in r.getMessage()]
    text = rec.getMessage()
    assert "in _read" in text and "in broken" in text  # the traceback's frames
    assert text.startswith("load curve upload failed: RuntimeError")
    assert "secret" not in text and rec.exc_info is None


def _wait(cond, seconds=30.0):
    end = time.monotonic() + seconds
    while not cond() and time.monotonic() < end:
        time.sleep(0.02)
    assert cond()


def test_claims_that_cannot_be_computed_or_shown_say_so(monkeypatch, errors):
    from flangedyn import reproduce
    from flangedyn_app import article_view as av
    monkeypatch.setattr(reproduce, "claims", _broken("no claims"))
    view = av.ArticleView(state=FlangeState())
    _wait(lambda: not view.progress.visible and "RuntimeError" in view.status.object)
    assert "the claims could not be computed:** RuntimeError: no claims" in view.status.object
    assert _traceback_logged(errors, "claims could not be computed")
    # computed, but a claim the table cannot show (no verdict)
    monkeypatch.setattr(reproduce, "claims", lambda quick=False: [{"id": "x"}])
    view = av.ArticleView(state=FlangeState())
    _wait(lambda: not view.progress.visible and "KeyError" in view.status.object)
    assert "the claims could not be shown:** KeyError" in view.status.object
    assert view.claims is None and _traceback_logged(errors, "claims could not be shown")
