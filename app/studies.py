"""The "Studies" view: a one- or two-parameter sweep of the current case.

State (`StudyState`) is param only; the sweep runs in a worker thread with
flangedyn's process pool so the server stays responsive; progress and the result
come back to the session's document through next-tick callbacks.
"""

from __future__ import annotations

import io
import threading
import time

import numpy as np
import panel as pn
import param
from bokeh.models import (CategoricalColorMapper, ColorBar, ColumnDataSource, FactorRange,
                          Legend,
                          LegendItem, LinearColorMapper)
from bokeh.palettes import Viridis256
from bokeh.plotting import figure

from flangedyn.sweep import NUMERIC, UNITS, Vary, sweep

from .state import FlangeState

NONE = "(none)"
#: what a curve or a map can show: metric -> (label with unit, numeric?)
SHOWN = {
    "f_theta_hz": ("transverse dominant frequency f_θ [Hz]", True),
    "f_u_hz": ("axial dominant frequency f_u [Hz]", True),
    "axial_ratio": ("axial-to-transverse ratio max|u| / max|Lθ| [-]", True),
    "switches": ("number of zone switches [-]", True),
    "energy_drift": ("energy drift [-]", True),
    "zones_visited": ("zones visited, in order", False),
}
#: colours of the categorical zones map (Okabe–Ito, then greys)
CATEGORY_COLORS = ["#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00",
                   "#F0E442", "#000000", "#999999", "#666666", "#BBBBBB", "#333333"]


class StudyState(param.Parameterized):
    """What to vary, and the last study's table."""

    p1 = param.Selector(default="L", objects=list(NUMERIC))
    start1 = param.Number(default=0.4)
    stop1 = param.Number(default=4.0)
    count1 = param.Integer(default=10, bounds=(1, 200))
    p2 = param.Selector(default=NONE, objects=[NONE, *NUMERIC])
    start2 = param.Number(default=0.5)
    stop2 = param.Number(default=5.0)
    count2 = param.Integer(default=10, bounds=(1, 200))
    workers = param.Integer(default=2, bounds=(1, 64))
    metric = param.Selector(default="f_theta_hz", objects=list(SHOWN),
                            doc="what the second curve and the map show")
    table = param.Parameter(default=None, precedence=-1)
    message = param.String(default="", precedence=-1)

    def vary(self) -> list[Vary]:
        out = [Vary(self.p1, tuple(np.linspace(self.start1, self.stop1, self.count1)))]
        if self.p2 != NONE:
            if self.p2 == self.p1:
                raise ValueError("choose two different parameters")
            out.append(Vary(self.p2, tuple(np.linspace(self.start2, self.stop2, self.count2))))
        return out

    def run(self, base: dict, *, t_end: float, n_points: int, progress=None, cancel=None):
        table = sweep(base, self.vary(), t_end=t_end, n_points=n_points, workers=self.workers,
                      progress=progress, cancel=cancel, nice=10)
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
                       "workers", "metric")}
        w["metric"].name = "Show (second curve, map)"
        w["metric"].options = {label: k for k, (label, _) in SHOWN.items()}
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
        self.src = ColumnDataSource(name="fd-src-study", data=dict(x=[], y=[], fu=[], ft=[]))
        self.curves = figure(height=320, sizing_mode="stretch_width", tools="pan,wheel_zoom,box_zoom,reset,save,tap",
                             title="dominant frequencies (click a point to load that case)")
        self.curves.scatter("x", "fu", source=self.src, size=7, color="#000000", legend_label="axial f_u")
        self.curves.scatter("x", "ft", source=self.src, size=7, color="#D55E00", legend_label="transverse f_θ")
        self.fit_src = ColumnDataSource(data=dict(x=[], y=[]))
        self.curves.line("x", "y", source=self.fit_src, color="#D55E00", line_dash="dashed",
                         legend_label="fit f_θ = s·L")
        self.curves.yaxis.axis_label = "frequency [Hz]"
        # the chosen metric against the varied parameter (zones: one row per set)
        self.metric_src = ColumnDataSource(name="fd-src-study-metric", data=dict(x=[], v=[]))
        self.metric_fig = figure(height=260, sizing_mode="stretch_width",
                                 tools="pan,wheel_zoom,box_zoom,reset,save,tap", title="")
        self.metric_fig.scatter("x", "v", source=self.metric_src, size=7, color="#0072B2")
        self.zone_seq_src = ColumnDataSource(name="fd-src-study-zone-seq", data=dict(x=[], v=[]))
        self.zone_seq_fig = figure(height=260, sizing_mode="stretch_width",
                                   tools="pan,wheel_zoom,box_zoom,reset,save,tap",
                                   title="zones visited, in order (click a point to load that case)",
                                   y_range=FactorRange(factors=["-"]))
        self.zone_seq_fig.scatter("x", "v", source=self.zone_seq_src, size=8, color="#CC79A7")
        self.zone_seq_fig.yaxis.axis_label = "zones visited"
        self.metric_fig.visible = self.zone_seq_fig.visible = False
        self.mapper = LinearColorMapper(palette=Viridis256)
        self.map_src = ColumnDataSource(name="fd-src-study-map",
                                        data=dict(x=[], y=[], v=[], w=[], h=[]))
        self.heat = figure(height=380, sizing_mode="stretch_width",
                           tools="pan,wheel_zoom,box_zoom,reset,save,tap,hover",
                           tooltips=[("value", "@v")], title="(click to load)")
        self.heat.rect("x", "y", "w", "h", source=self.map_src,
                       fill_color={"field": "v", "transform": self.mapper}, line_color=None)
        self.colorbar = ColorBar(color_mapper=self.mapper, title="")
        self.heat.add_layout(self.colorbar, "right")
        # zones visited: a categorical map with a legend of the zone sequences
        self.cat_src = ColumnDataSource(name="fd-src-study-zones",
                                        data=dict(x=[], y=[], v=[], w=[], h=[]))
        self.cat_mapper = CategoricalColorMapper(factors=["-"], palette=CATEGORY_COLORS[:1])
        self.zones_map = figure(height=380, sizing_mode="stretch_width",
                                tools="pan,wheel_zoom,box_zoom,reset,save,tap,hover",
                                tooltips=[("zones visited", "@v")],
                                title="zones visited, in order (click to load)")
        self.cat_renderer = self.zones_map.rect(
            "x", "y", "w", "h", source=self.cat_src, line_color=None,
            fill_color={"field": "v", "transform": self.cat_mapper})
        self.zones_legend = Legend(items=[], title="zones visited")
        self.zones_map.add_layout(self.zones_legend, "right")
        for s in (self.src, self.map_src, self.cat_src, self.metric_src, self.zone_seq_src):
            s.selected.on_change("indices", self._load_point)
        self.heat.visible = self.zones_map.visible = False
        self.study.param.watch(lambda e: self._show(self.study.table)
                               if self.study.table is not None else None, "metric")
        self._controls = pn.Column(
            pn.pane.Markdown("**Vary** (values from start to stop inclusive)"),
            pn.Row(w["p1"], w["start1"], w["stop1"], w["count1"]),
            pn.Row(w["p2"], w["start2"], w["stop2"], w["count2"]),
            pn.Row(w["workers"], w["metric"], self.run_btn, self.cancel_btn, self.download),
            self.progress, self.info, sizing_mode="stretch_width")
        self._layout = pn.Column(self._controls, self.curves, self.metric_fig,
                                 self.zone_seq_fig, self.heat,
                                 self.zones_map,
                                 css_classes=["fd-studies"], sizing_mode="stretch_width")
        self._rows_x = []

    # ---- running ---------------------------------------------------------
    def _start(self):
        try:
            vary = self.study.vary()
        except ValueError as e:
            self.info.object = f"**{e}**"
            return
        st = self.state
        base = {**st.parameters(), **st.coefficients()}
        if st.spring1_only:
            base.update(u_dot0=st.delta_dot1_0 / 2, theta_dot0=st.delta_dot1_0 / (2 * st.L))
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
        metric = self.study.metric
        label, numeric = SHOWN[metric]
        x = table.column(names[0]).astype(float)
        fu, ft = table.column("f_u_hz"), table.column("f_theta_hz")
        values = table.column(metric)
        values = values.astype(float) if numeric else [str(v) or "(none)" for v in values]
        cancelled = sum(r["status"] == "cancelled" for r in table.rows)
        bad = sum(r["status"] not in ("ok", "cancelled") for r in table.rows)
        unit = UNITS.get(names[0], "")
        xlabel = f"{names[0]} [{unit}]"
        text = f"{len(table.rows) - cancelled} runs, {bad} not ok."
        if cancelled:
            text = f"cancelled: {cancelled} of {len(table.rows)} runs not done. " + text
        if len(names) == 1:
            self.curves.visible, self.heat.visible, self.zones_map.visible = True, False, False
            self.src.data = dict(x=x, y=ft, fu=fu, ft=ft)
            self.curves.xaxis.axis_label = xlabel
            if names[0] == "L":
                s, r2 = proportional_fit(x, ft)
                self.fit_src.data = dict(x=[0, float(np.nanmax(x))], y=[0, s * float(np.nanmax(x))])
                text += f" Fit f_θ = s·L: s = {s:.4g} Hz/m, R² = {r2:.5f} (the article's Fig. 25 claim)."
            else:
                self.fit_src.data = dict(x=[], y=[])
            show_metric = metric not in ("f_u_hz", "f_theta_hz")
            self.metric_fig.visible = show_metric and numeric
            self.zone_seq_fig.visible = not numeric
            if not numeric:  # a categorical axis of the zone sequences met
                self.zone_seq_fig.y_range.factors = sorted(set(values), key=lambda v: (len(v), v))
                self.zone_seq_src.data = dict(x=x, v=values)
                self.zone_seq_fig.xaxis.axis_label = xlabel
            elif show_metric:
                self.metric_src.data = dict(x=x, v=values)
                self.metric_fig.title.text = f"{label} (click a point to load that case)"
                self.metric_fig.xaxis.axis_label = xlabel
                self.metric_fig.yaxis.axis_label = label
        else:
            y = table.column(names[1]).astype(float)
            ux, uy = np.unique(x), np.unique(y)
            wx = float(np.diff(ux).min()) if ux.size > 1 else 1.0
            wy = float(np.diff(uy).min()) if uy.size > 1 else 1.0
            cells = dict(x=x, y=y, v=values, w=[wx] * x.size, h=[wy] * x.size)
            ylabel = f"{names[1]} [{UNITS.get(names[1], '')}]"
            self.curves.visible = self.metric_fig.visible = self.zone_seq_fig.visible = False
            self.heat.visible, self.zones_map.visible = numeric, not numeric
            fig = self.heat if numeric else self.zones_map
            if numeric:
                finite = np.isfinite(values)
                lo = float(np.min(values[finite])) if finite.any() else 0.0
                hi = float(np.max(values[finite])) if finite.any() else 1.0
                self.mapper.low, self.mapper.high = lo, hi if hi > lo else lo + 1.0
                self.colorbar.title = label
                self.heat.title.text = f"{label} (click a cell to load that case)"
                self.map_src.data = cells
            else:
                factors = sorted(set(values), key=lambda v: (len(v), v))
                palette = [CATEGORY_COLORS[i % len(CATEGORY_COLORS)] for i in range(len(factors))]
                self.cat_mapper.factors, self.cat_mapper.palette = factors, palette
                self.cat_src.data = cells
                self.zones_legend.items = [
                    LegendItem(label=f, renderers=[self.cat_renderer], index=values.index(f))
                    for f in factors]
            fig.xaxis.axis_label = xlabel
            fig.yaxis.axis_label = ylabel
        self.info.object = text

    def _load_point(self, attr, old, new):
        table = self.study.table
        if not new or table is None:
            return
        row = table.rows[new[0]]
        self.state.param.update(**{n: row[n] for n in table.varied})

    def _csv(self):
        buf = io.StringIO()
        if self.study.table is not None:
            self.study.table.to_csv(buf)
        buf.seek(0)
        return buf

    def __panel__(self):
        return self._layout
