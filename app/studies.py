"""The "Studies" view: a one- or two-parameter sweep of the current case.

State (`StudyState`) is param only; the sweep runs in a worker thread with
flangedyn's process pool so the server stays responsive; progress and the result
come back to the session's document through next-tick callbacks. A study is drawn
by `app.bifurcation.StudyPlots` (HoloViews, linked selections, the bifurcation
diagram of the runs' Poincaré sections).
"""

from __future__ import annotations

import io
import threading
import time
from typing import NamedTuple

import numpy as np
import panel as pn
import param

from flangedyn.sweep import NUMERIC, Vary, sweep

from .bifurcation import (DERIVED, MAX_RETURNS, RETURNS, case, check_sections, expand, relabel,
                          returns_table, sections)
from .state import FlangeState

NONE = "(none)"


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
    workers = param.Integer(default=2, bounds=(1, 64))
    metric = param.Selector(default="f_theta_hz", objects=list(SHOWN),
                            doc="what the second curve and the map show")
    returns = param.Integer(default=RETURNS, bounds=(0, MAX_RETURNS),
                            doc="Poincaré returns per run for the bifurcation diagram (0: none)")
    table = param.Parameter(default=None, precedence=-1)
    #: the diagram's points (`app.bifurcation.returns_table`) and why there is none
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
                secs = sections(cases, self.returns, workers=self.workers, progress=step(n),
                                cancel=cancel)
                returns = returns_table(table.column(names[0]).astype(float), secs)
        self.param.update(returns_data=returns, note=note)
        self.table = table
        return table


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
        w = {k: (pn.widgets.Select if k.startswith(("p", "metric")) else
                 pn.widgets.IntInput if k.startswith(("count", "workers")) else
                 pn.widgets.FloatInput).from_param(self.study.param[k], css_classes=[f"fd-study-{k}"])
             for k in ("p1", "start1", "stop1", "count1", "p2", "start2", "stop2", "count2",
                       "workers", "metric", "returns")}
        w["returns"].name = "Returns per run (diagram)"
        w["metric"].name = "Show (second curve, map)"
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
        self.run_btn.on_click(lambda e: self._start())
        self.cancel_btn.on_click(lambda e: self._cancel.set())
        self.plots = None  # app.bifurcation.StudyPlots, made with the first study
        self._plots = pn.Column(sizing_mode="stretch_width")
        self.study.param.watch(lambda e: self._show(self.study.table)
                               if self.study.table is not None else None, "metric")
        self._controls = pn.Column(
            pn.pane.Markdown("**Vary** (values from start to stop inclusive)"),
            pn.Row(w["p1"], w["start1"], w["stop1"], w["count1"]),
            pn.Row(w["p2"], w["start2"], w["stop2"], w["count2"]),
            pn.Row(w["workers"], w["metric"], w["returns"], self.run_btn, self.cancel_btn,
                   self.download),
            self.progress, self.info, sizing_mode="stretch_width")
        self._layout = pn.Column(self._controls, self._plots,
                                 css_classes=["fd-studies"], sizing_mode="stretch_width")

    # ---- running ---------------------------------------------------------
    def _start(self):
        st = self.state
        base = {**st.parameters(), **st.coefficients()}
        if st.spring1_only:
            base.update(u_dot0=st.delta_dot1_0 / 2, theta_dot0=st.delta_dot1_0 / (2 * st.L))
        try:
            vary = self.study.vary(base)
        except ValueError as e:
            self.info.object = f"**{e}**"
            return
        self._cancel.clear()
        self.run_btn.disabled, self.cancel_btn.disabled = True, False
        self.progress.value, self.progress.visible = 0, True
        n = int(np.prod([len(v.values) for v in vary]))
        self.info.object = f"running {n} simulations…"
        t_end, n_points = st.t_end, int(st.n_points)

        shown = [-1, 0.0]  # last percentage sent, when

        def progress(done, total):
            # at most ~4 updates a second, and only when the percentage moves
            pct_done, now = int(100 * done / total), time.monotonic()
            if pct_done != shown[0] and (now - shown[1] >= 0.25 or done == total):
                shown[:] = [pct_done, now]
                self._later(lambda: setattr(self.progress, "value", pct_done))

        def work():
            try:
                table = self.study.run(base, t_end=t_end, n_points=n_points, progress=progress,
                                       cancel=self._cancel)
                from .dynamics_view import holoviews
                holoviews()  # the views' library: imported here (off the loop) the first time
                self._later(lambda: self._show(table))
            except Exception as e:  # a message in the page, never a traceback
                msg = f"study failed: {type(e).__name__}: {e}"
                self._later(lambda: setattr(self.info, "object", msg))
            finally:
                self._later(self._done)

        threading.Thread(target=work, daemon=True).start()

    def _later(self, fn):
        if self._doc is not None and self._doc.session_context is not None:
            self._doc.add_next_tick_callback(fn)
        else:
            fn()

    def _done(self):
        self.run_btn.disabled, self.cancel_btn.disabled = False, True
        self.progress.visible = False

    def _show(self, table):
        names = table.varied
        how = SHOWN[self.study.metric]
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
        if self.plots is None:
            from .bifurcation import StudyPlots
            self.plots = StudyPlots(load=self._load_run)
            self._plots.objects = [self.plots.layout]
        returns = self.study.returns_data if table is self.study.table else None
        self.plots.show(table, self.study.metric, how.categorical, how.label, returns, fit,
                        metric_view=how.one is not None)
        self.info.object = text

    def _load_run(self, i: int):
        """Load run ``i`` of the last study into the current case."""
        table = self.study.table
        if table is None or not 0 <= i < len(table.rows):
            return
        self.state.param.update(**case(table, i))

    def _csv(self):
        buf = io.StringIO()
        if self.study.table is not None:
            self.study.table.to_csv(buf)
        buf.seek(0)
        return buf

    def __panel__(self):
        return self._layout
