"""The "Studies" view: a one- or two-parameter sweep of the current case.

State (`StudyState`) is param only; the sweep runs in a worker thread with
flangedyn's process pool so the server stays responsive; progress and the result
come back to the session's document through next-tick callbacks.

Bounded for the whole server: the study workers are one pool of at most the
machine's cores (`QUEUE`), shared by every session; a study waits its turn for the
workers it asks for (capped at that size) and the page shows its place in line; a
session runs one study at a time; a study whose estimated work is over
`STUDY_SECONDS` is refused before it starts, saying what to lower. A study is drawn
by `app.bifurcation.StudyPlots` (HoloViews, linked selections, the bifurcation
diagram of the runs' Poincaré sections). A study that fails shows its error in the
place of its figures (the server's log has the traceback); a diagram that fails
alone leaves the study drawn and says why it is missing. The CSV download is
enabled once there is a study to download.
"""

from __future__ import annotations

import io
import itertools
import logging
import os
import threading
import time
from contextlib import contextmanager
from typing import NamedTuple

import numpy as np
import panel as pn
import param

from flangedyn.params import build
from flangedyn.simulate import estimate_cost
from flangedyn.bifurcation import MAX_RETURNS, RETURNS, check_sections, returns_table, sections
from flangedyn.sweep import DERIVED, NUMERIC, UNITS, Vary, case, expand, relabel, sweep

from . import shutdown
from .dynamics_view import DownloadFailed
from .state import FlangeState
from .layout import wrapping_row
from .work import on_the_loop

log = logging.getLogger("flangedyn.app")

NONE = "(none)"
#: the server's study workers, all sessions together: the machine's cores
STUDY_WORKERS = os.cpu_count() or 1
#: estimated solver seconds of one study (all its runs): it holds workers every other
#: session's studies wait for
STUDY_SECONDS = 300.0


class Cancelled(Exception):
    """A study cancelled while it waited for workers."""


class StudyQueue:
    """The study workers of the server, shared by every session: at most ``size``
    worker processes in all; studies take the workers they ask for in turn (first
    come, first served) and give them back when done."""

    def __init__(self, size: int):
        self.size = size
        self.free = size
        self.waiting: list[object] = []
        self._cv = threading.Condition()

    @contextmanager
    def workers(self, n: int, *, cancel=None, waiting=None):
        """Hold ``n`` workers (at most ``size``) while the block runs. Blocks the
        calling thread until it is this study's turn; meanwhile ``waiting(place,
        ahead)`` hears its place in line (1: next) and the studies running or
        waiting before it, each time they change. `Cancelled` if ``cancel`` is set
        while waiting."""
        n = max(1, min(int(n), self.size))
        ticket = object()
        with self._cv:
            self.waiting.append(ticket)
            told = None
            try:
                while not (self.waiting[0] is ticket and self.free >= n):
                    if cancel is not None and cancel.is_set():
                        raise Cancelled
                    place = self.waiting.index(ticket) + 1
                    if waiting is not None and place != told:
                        told = place
                        waiting(place)
                    self._cv.wait(0.2)
            finally:
                self.waiting.remove(ticket)
                self._cv.notify_all()
            self.free -= n
        try:
            yield n
        finally:
            with self._cv:
                self.free += n
                self._cv.notify_all()


#: the one study queue of this server process (this module is imported once)
QUEUE = StudyQueue(STUDY_WORKERS)


def study_seconds(base: dict, vary, *, t_end: float, n_points: int) -> tuple[float, float]:
    """(all runs, the dearest run) estimated solver seconds of a study: each run
    costed as the dearest corner of the grid (the cost grows monotonically with
    each parameter's size); a corner that is no valid run costs nothing (it is a
    row marked invalid)."""
    runs = int(np.prod([len(v.values) for v in vary]))
    dearest = 0.0
    for corner in itertools.product(*[(v.values[0], v.values[-1]) for v in vary]):
        params = {**base, **{v.name: x for v, x in zip(vary, corner)}}
        try:
            system, state = build(params)
            dearest = max(dearest, estimate_cost(system, t_end, n_points, state).seconds)
        except (ValueError, ArithmeticError):
            continue
    return runs * dearest, dearest


class Shown(NamedTuple):
    """How a study shows a metric: its label, whether it is a category, and the plot
    that draws it against one varied parameter (besides the frequency curves, which
    are always drawn; None: they show it) and against two."""

    label: str
    categorical: bool
    one: str | None
    two: str


#: what a study can show: metric -> how (plots: "scatter", "sequence", "heat", "zone map")
SHOWN = {
    "f_theta_hz": Shown("transverse dominant frequency f_θ [Hz]", False, None, "heat"),
    "f_u_hz": Shown("axial dominant frequency f_u [Hz]", False, None, "heat"),
    "axial_ratio": Shown("axial-to-transverse ratio max|u| / max|Lθ| [-]", False, "scatter",
                         "heat"),
    "switches": Shown("number of zone switches [-]", False, "scatter", "heat"),
    "energy_drift": Shown("energy drift [-]", False, "scatter", "heat"),
    "zones_visited": Shown("zones visited, in order", True, "sequence", "zone map"),
}


class StudyState(param.Parameterized):
    """What to vary, and the last study's table."""

    p1 = param.Selector(default="L", objects=[*NUMERIC, *DERIVED])
    start1 = param.Number(default=0.4)
    stop1 = param.Number(default=4.0)
    count1 = param.Integer(default=10, bounds=(1, 200))
    p2 = param.Selector(default=NONE, objects=[NONE, *NUMERIC, *DERIVED])
    start2 = param.Number(default=0.5)
    stop2 = param.Number(default=5.0)
    count2 = param.Integer(default=10, bounds=(1, 200))
    workers = param.Integer(default=min(2, STUDY_WORKERS), bounds=(1, STUDY_WORKERS),
                            doc="worker processes of the study (at most the server's cores)")
    metric = param.Selector(default="f_theta_hz", objects=list(SHOWN),
                            doc="what the second curve and the map show")
    returns = param.Integer(default=RETURNS, bounds=(0, MAX_RETURNS),
                            doc="Poincaré returns per run for the bifurcation diagram (0: none)")
    table = param.Parameter(default=None, precedence=-1)
    #: the diagram's points (`flangedyn.bifurcation.returns_table`) and why there is none
    returns_data = param.Parameter(default=None, precedence=-1)
    note = param.String(default="", precedence=-1)

    def swept(self) -> tuple[list[str], list[np.ndarray]]:
        """The swept names (parameters or `DERIVED` ratios) and their values."""
        names = [self.p1]
        values = [np.linspace(self.start1, self.stop1, self.count1)]
        if self.p2 != NONE:
            if self.p2 == self.p1:
                raise ValueError("choose two different parameters")
            names.append(self.p2)
            values.append(np.linspace(self.start2, self.stop2, self.count2))
        return names, values

    def vary(self, base: dict | None = None) -> list[Vary]:
        """What the sweep varies (a ratio as the parameter it sets on ``base``)."""
        return expand(*self.swept(), base or {})

    def run(self, base: dict, *, t_end: float, n_points: int, progress=None, cancel=None):
        """The sweep, then (``returns`` > 0) each run's Poincaré section for the
        bifurcation diagram, refused beforehand when over its budget."""
        names, values = self.swept()
        vary = expand(names, values, base)
        n = int(np.prod([len(v.values) for v in vary]))
        total = 2 * n if self.returns > 0 else n

        def step(offset):
            return None if progress is None else (lambda done, _: progress(offset + done, total))
        table = sweep(base, vary, t_end=t_end, n_points=n_points, workers=self.workers,
                      progress=step(0), cancel=cancel, nice=10)
        table = relabel(table, names, values)
        returns, note = None, ""
        if self.returns > 0 and not (cancel is not None and cancel.is_set()):
            cases = [{**base, **case(table, i)} for i in range(len(table.rows))]
            try:
                check_sections(cases, self.returns)
            except ValueError as e:
                note = f"No bifurcation diagram: {e}."
            else:
                t0 = time.perf_counter()
                try:
                    secs = sections(cases, self.returns, workers=self.workers,
                                    progress=step(n), cancel=cancel)
                    returns = returns_table(table.column(names[0]).astype(float), secs)
                except Exception as e:  # the diagram's failure, not the study's
                    log.exception("study: the bifurcation diagram failed")
                    returns = None
                    note = f"No bifurcation diagram: it failed: {type(e).__name__}: {e}."
                else:
                    note = (f"Bifurcation diagram: {n} runs × {self.returns} returns in "
                            f"{time.perf_counter() - t0:.1f} s on {self.workers} workers.")
        self.param.update(returns_data=returns, note=note)
        self.table = table
        return table


def bounded_int(study: param.Parameterized, name: str) -> pn.widgets.IntInput:
    """An entry for the integer ``study.name`` that brings what is typed within the
    parameter's bounds (the browser lets any number through: 64 workers become the
    server's cores, not an error)."""
    lo, hi = study.param[name].bounds
    w = pn.widgets.IntInput(name=study.param[name].label, value=getattr(study, name),
                            start=lo, end=hi, css_classes=[f"fd-study-{name}"])

    def typed(event):
        v = lo if event.new is None else min(max(int(event.new), lo), hi)
        if v != event.new:
            # shown as it is taken (this watcher runs again with it), once the
            # browser's change is handled: Panel sends no value back meanwhile
            doc = pn.state.curdoc
            if doc is not None and doc.session_context is not None:
                doc.add_next_tick_callback(lambda: setattr(w, "value", v))
            else:
                w.value = v
            return
        setattr(study, name, v)
    w.param.watch(typed, "value")
    study.param.watch(lambda e: setattr(w, "value", e.new), name)
    return w


def proportional_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Slope s of y = s·x through the origin and its R²."""
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size < 2:
        return float("nan"), float("nan")
    s = float(x @ y / (x @ x))
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1 - float(np.sum((y - s * x) ** 2)) / ss if ss > 0 else float("nan")
    return s, r2


class StudiesView(pn.viewable.Viewer):
    state = param.ClassSelector(class_=FlangeState)

    def __init__(self, **params):
        super().__init__(**params)
        self.study = StudyState()
        self._doc = pn.state.curdoc
        self._cancel = threading.Event()
        shutdown.CANCELS.add(self._cancel)  # the server stops: the study too
        self._running = False  # one study per session (this view is the session's)
        if self._doc is not None and self._doc.session_context is not None:
            # a closed page's study gives its workers back to the others' at once
            self._doc.on_session_destroyed(lambda ctx: self._cancel.set())
        w = {k: bounded_int(self.study, k) if k.startswith(("count", "workers", "returns"))
             else (pn.widgets.Select if k.startswith(("p", "metric")) else
                   pn.widgets.FloatInput).from_param(self.study.param[k],
                                                     css_classes=[f"fd-study-{k}"])
             for k in ("p1", "start1", "stop1", "count1", "p2", "start2", "stop2", "count2",
                       "workers", "metric", "returns")}
        w["returns"].name = "Returns per run (diagram)"
        w["metric"].name = "Show (second curve, map)"
        # the whole label of a metric in view (the menu is as wide as its longest)
        w["metric"].min_width, w["metric"].width = 320, 320
        self._w = w
        self.study.param.watch(self._name_controls, ["p1", "p2"])
        self._name_controls()
        w["metric"].options = {how.label: k for k, how in SHOWN.items()}
        self.run_btn = pn.widgets.Button(name="Run study", button_type="primary",
                                         css_classes=["fd-study-run"])
        self.cancel_btn = pn.widgets.Button(name="Cancel", disabled=True,
                                            css_classes=["fd-study-cancel"])
        self.progress = pn.indicators.Progress(value=0, max=100, visible=False,
                                               css_classes=["fd-study-progress"],
                                               sizing_mode="stretch_width")
        self.info = pn.pane.Markdown("", css_classes=["fd-study-info"])
        self.download = pn.widgets.FileDownload(callback=self._csv, filename="flangedyn-study.csv",
                                                label="Download study (CSV)",
                                                css_classes=["fd-study-download"])
        self._downloadable()
        self.run_btn.on_click(lambda e: self._start())
        self.cancel_btn.on_click(lambda e: self._cancel.set())
        self.plots = None  # app.bifurcation.StudyPlots, made with the first study
        self._plots = pn.Column(sizing_mode="stretch_width")
        self.study.param.watch(lambda e: self._show(self.study.table)
                               if self.study.table is not None else None, "metric")
        self._controls = pn.Column(
            pn.pane.Markdown("**Vary** (values from start to stop inclusive)"),
            wrapping_row(w["p1"], w["start1"], w["stop1"], w["count1"]),
            wrapping_row(w["p2"], w["start2"], w["stop2"], w["count2"]),
            # the buttons on a row of their own: the metric menu's whole label in
            # view cut the last button off when they shared one
            wrapping_row(w["workers"], w["metric"], w["returns"]),
            wrapping_row(self.run_btn, self.cancel_btn, self.download),
            self.progress, self.info, sizing_mode="stretch_width")
        self._layout = pn.Column(self._controls, self._plots,
                                 css_classes=["fd-studies"], sizing_mode="stretch_width")

    def _name_controls(self, *_):
        """The controls named as what they are, the range's with the unit of the
        parameter chosen ("from [m]")."""
        w = self._w
        for i, which in ((1, "first"), (2, "second")):
            p = getattr(self.study, f"p{i}")
            unit = ("-" if p in DERIVED else UNITS.get(p, "")) if p != NONE else ""
            w[f"p{i}"].name = f"{which} parameter" + (" (optional)" if i == 2 else "")
            w[f"start{i}"].name = f"from [{unit}]" if unit else "from"
            w[f"stop{i}"].name = f"to [{unit}]" if unit else "to"
            w[f"count{i}"].name = "runs"

    # ---- running ---------------------------------------------------------
    def _start(self):
        if self._running:  # a click the disabled button should not have sent
            return
        st = self.state
        base = {**st.parameters(), **st.coefficients()}
        if st.spring1_only:
            base.update(u_dot0=st.delta_dot1_0 / 2, theta_dot0=st.delta_dot1_0 / (2 * st.L))
        t_end, n_points = st.t_end, int(st.n_points)
        try:
            st.prepare()  # the case itself: valid and within the page's budget
            vary = self.study.vary(base)
            total, dearest = study_seconds(base, vary, t_end=t_end, n_points=n_points)
            if total > STUDY_SECONDS:
                raise ValueError(
                    f"this study needs about {total:.2g} s of solver work (up to "
                    f"{dearest:.2g} s for each run), over this limit of {STUDY_SECONDS:g} s: "
                    "fewer values, a shorter t_end or fewer output points")
        except ValueError as e:
            self.info.object = f"**{e}**"
            return
        except Exception as e:  # a bug, not a refusal: said here, the traceback logged
            log.exception("study: could not start")
            self.info.object = f"**study failed:** {type(e).__name__}: {e}"
            return
        self._running = True
        self._cancel.clear()
        self.run_btn.disabled, self.cancel_btn.disabled = True, False
        self.progress.value, self.progress.visible = 0, True
        n = int(np.prod([len(v.values) for v in vary]))
        self.info.object = f"running {n} simulations…"

        def queued(place):
            text = (f"waiting for the server's study workers: {place}. in line "
                    f"({STUDY_WORKERS} workers shared by every visitor)")
            self._later(lambda: setattr(self.info, "object", text))

        shown = [-1, 0.0]  # last percentage sent, when

        def progress(done, total):
            # at most ~4 updates a second, and only when the percentage moves
            pct_done, now = int(100 * done / total), time.monotonic()
            if pct_done != shown[0] and (now - shown[1] >= 0.25 or done == total):
                shown[:] = [pct_done, now]
                self._later(lambda: setattr(self.progress, "value", pct_done))

        def work():
            try:
                with QUEUE.workers(self.study.workers, cancel=self._cancel, waiting=queued):
                    self._later(lambda: setattr(self.info, "object",
                                                f"running {n} simulations…"))
                    table = self.study.run(base, t_end=t_end, n_points=n_points,
                                           progress=progress, cancel=self._cancel)
                from .dynamics_view import holoviews
                holoviews()  # the views' library: imported here (off the loop) the first time
                self._later(lambda: self._show(table))
            except Cancelled:
                self._later(lambda: setattr(self.info, "object",
                                            "cancelled before it started"))
            except Exception as e:  # a message in the page; the traceback in the log
                log.exception("study failed")
                msg = f"study failed: {type(e).__name__}: {e}"
                self._later(lambda: self._failed(msg, forget=True))
            finally:
                self._later(self._done)

        threading.Thread(target=work, daemon=True).start()

    def _later(self, fn):
        if self._doc is not None and self._doc.session_context is not None:
            on_the_loop(self._doc, fn)
        else:
            fn()

    def _done(self):
        self._running = False
        self.run_btn.disabled, self.cancel_btn.disabled = False, True
        self.progress.visible = False
        self._downloadable()

    def _failed(self, message: str, forget: bool = False):
        """``message`` in the info line and in the place of the figures (the last
        study's, which no longer stand for what was asked); ``forget``: its table too
        (the study did not finish: nothing to load or download)."""
        if forget:
            self.study.param.update(table=None, returns_data=None, note="")
        self.info.object = f"**{message}**"
        self._plots.objects = [pn.pane.Markdown(f"**{message}**",
                                                css_classes=["fd-study-error"])]
        self._downloadable()

    def _show(self, table):
        """Say what ``table`` holds, then draw it (or say in the figures' place why it
        cannot be). The text is sent before the plots are drawn, which takes seconds
        for a large study: the plots come in a callback of their own, and the text
        is written to the page in between."""
        try:
            fit = self._summarize(table)
        except Exception as e:
            log.exception("study: the figures could not be drawn")
            self._failed(f"the study's figures could not be drawn: {type(e).__name__}: {e}")
            return
        self._later(lambda: self._show_plots(table, fit))

    def _show_plots(self, table, fit):
        try:
            self._draw_plots(table, fit)  # held: one message (app/work.py, on_the_loop)
        except Exception as e:
            log.exception("study: the figures could not be drawn")
            self._failed(f"the study's figures could not be drawn: {type(e).__name__}: {e}")

    def _summarize(self, table):
        """The info line for ``table``; the fit line of an L study (or None)."""
        names = table.varied
        cancelled = sum(r["status"] == "cancelled" for r in table.rows)
        bad = sum(r["status"] not in ("ok", "cancelled") for r in table.rows)
        text = f"{len(table.rows) - cancelled} runs, {bad} not ok."
        if cancelled:
            text = f"cancelled: {cancelled} of {len(table.rows)} runs not done. " + text
        fit = None
        if names == ("L",):
            x, ft = table.column("L").astype(float), table.column("f_theta_hz").astype(float)
            s, r2 = proportional_fit(x, ft)
            xmax = float(np.nanmax(x))
            fit = (np.array([0.0, xmax]), np.array([0.0, s * xmax]))
            text += (f" Fit f_θ = s·L: s = {s:.4g} Hz/m, R² = {r2:.5f} "
                     "(the article's Fig. 25 claim).")
        if self.study.note:
            text += " " + self.study.note
        self.info.object = text
        return fit

    def _draw_plots(self, table, fit):
        how = SHOWN[self.study.metric]
        if self.plots is None:
            from .bifurcation import StudyPlots
            self.plots = StudyPlots(load=self._load_run)
        returns = self.study.returns_data if table is self.study.table else None
        self.plots.show(table, self.study.metric, how.categorical, how.label, returns, fit,
                        metric_view=how.one is not None)
        self._plots.objects = [self.plots.layout]  # (in place of an error shown before)

    def _load_run(self, i: int):
        """Load run ``i`` of the last study into the current case."""
        table = self.study.table
        if table is None or not 0 <= i < len(table.rows):
            return
        self.state.param.update(**case(table, i))

    def _downloadable(self):
        """The CSV download enabled while there is a study; else disabled, saying so."""
        none = self.study.table is None
        self.download.param.update(
            disabled=none, label="Download study (CSV" + (", no study yet)" if none else ")"))

    def _csv(self):
        """The last study's table as CSV, or `DownloadFailed` (Panel then sends
        nothing; never an empty file) with the reason in the info line."""
        table = self.study.table
        try:
            if table is None:  # (the button is disabled meanwhile)
                raise DownloadFailed("nothing to download: no study yet")
            buf = io.StringIO()
            table.to_csv(buf)
            if not buf.tell():
                raise RuntimeError("the table wrote no CSV")
        except DownloadFailed as e:
            self.info.object = f"**no download:** {e}"
            raise
        except Exception as e:
            log.exception("study: the CSV download failed")
            msg = f"the CSV download failed: {type(e).__name__}: {e}"
            self.info.object = f"**no download:** {msg}"
            raise DownloadFailed(msg) from None
        buf.seek(0)
        return buf

    def __panel__(self):
        return self._layout
