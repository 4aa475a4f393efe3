"""The "Studies" view: a one- or two-parameter sweep of the current case.

State (`StudyState`) is param only; the sweep runs in a worker thread with
flangedyn's process pool so the server stays responsive; progress and the result
come back to the session's document through next-tick callbacks.
"""

from __future__ import annotations

import io
import threading
import time
from typing import NamedTuple

import numpy as np
import panel as pn
import param
from bokeh.models import (CategoricalColorMapper, ColorBar, ColumnDataSource, FactorRange,
                          Legend, LegendItem, LinearColorMapper)
from bokeh.palettes import Viridis256

from flangedyn.sweep import NUMERIC, UNITS, Vary, sweep

from .plotting import (CATEGORY_COLORS, FIRST, OKABE_ITO, SECOND, THIRD, TOOLS, FollowRange,
                       following, legend, make_figure)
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
STUDY_TOOLS = TOOLS + ",tap"


def _sequences(values) -> list[str]:
    """The distinct zone sequences, shortest first."""
    return sorted(set(values), key=lambda v: (len(v), v))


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
        self._build_plots()
        self.study.param.watch(lambda e: self._show(self.study.table)
                               if self.study.table is not None else None, "metric")
        self._controls = pn.Column(
            pn.pane.Markdown("**Vary** (values from start to stop inclusive)"),
            pn.Row(w["p1"], w["start1"], w["stop1"], w["count1"]),
            pn.Row(w["p2"], w["start2"], w["stop2"], w["count2"]),
            pn.Row(w["workers"], w["metric"], self.run_btn, self.cancel_btn, self.download),
            self.progress, self.info, sizing_mode="stretch_width")
        self._layout = pn.Column(self._controls, *self.plots.values(),
                                 css_classes=["fd-studies"], sizing_mode="stretch_width")

    # ---- the plots ---------------------------------------------------------
    def _build_plots(self):
        """The frequency curves, and one plot per way of showing a metric (`Shown`);
        a click on a point or a cell loads that case."""
        self.src = ColumnDataSource(name="fd-src-study", data=dict(x=[], fu=[], ft=[]))
        self.curves = make_figure("fd-study-curves", height=320, tools=STUDY_TOOLS,
                                  title="dominant frequencies (click a point to load that case)")
        fu = self.curves.scatter("x", "fu", source=self.src, size=7, color=FIRST)
        ft = self.curves.scatter("x", "ft", source=self.src, size=7, color=SECOND)
        self.fit_src = ColumnDataSource(data=dict(x=[], y=[]))
        fit = self.curves.line("x", "y", source=self.fit_src, color=SECOND, line_dash="dashed")
        legend(self.curves, [("axial f_u", fu), ("transverse f_θ", ft), ("fit f_θ = s·L", fit)])
        self.curves.yaxis.axis_label = "frequency [Hz]"
        self.curves_range = following(self.curves)
        # a numeric metric against the varied parameter
        self.metric_src = ColumnDataSource(name="fd-src-study-metric", data=dict(x=[], v=[]))
        self.metric_fig = make_figure("fd-study-metric", height=260, tools=STUDY_TOOLS, title="")
        self.metric_fig.scatter("x", "v", source=self.metric_src, size=7, color=THIRD)
        self.metric_range = following(self.metric_fig)
        # the zone sequences met, on a categorical axis
        self.zone_seq_src = ColumnDataSource(name="fd-src-study-zone-seq", data=dict(x=[], v=[]))
        self.zone_seq_fig = make_figure(
            "fd-study-zone-seq", height=260, tools=STUDY_TOOLS, y_range=FactorRange(factors=["-"]),
            title="zones visited, in order (click a point to load that case)")
        self.zone_seq_fig.scatter("x", "v", source=self.zone_seq_src, size=8,
                                  color=OKABE_ITO["purple"])
        self.zone_seq_fig.yaxis.axis_label = "zones visited"
        self.zone_seq_x = FollowRange()
        self.zone_seq_fig.x_range = self.zone_seq_x.range
        # two parameters: a heatmap of a number
        self.mapper = LinearColorMapper(palette=Viridis256)
        self.map_src = ColumnDataSource(name="fd-src-study-map",
                                        data=dict(x=[], y=[], v=[], w=[], h=[]))
        self.heat = make_figure("fd-study-heat", height=380, tools=STUDY_TOOLS + ",hover",
                                tooltips=[("value", "@v")], title="(click to load)")
        self.heat.rect("x", "y", "w", "h", source=self.map_src,
                       fill_color={"field": "v", "transform": self.mapper}, line_color=None)
        self.colorbar = ColorBar(color_mapper=self.mapper, title="")
        self.heat.add_layout(self.colorbar, "right")
        self.heat_range = following(self.heat, padding=0.0)
        # ... or a map of the zone sequences, with a legend of them
        self.cat_src = ColumnDataSource(name="fd-src-study-zones",
                                        data=dict(x=[], y=[], v=[], w=[], h=[]))
        self.cat_mapper = CategoricalColorMapper(factors=["-"], palette=CATEGORY_COLORS[:1])
        self.zones_map = make_figure("fd-study-zones", height=380, tools=STUDY_TOOLS + ",hover",
                                     tooltips=[("zones visited", "@v")],
                                     title="zones visited, in order (click to load)")
        self.zones_map.rect("x", "y", "w", "h", source=self.cat_src, line_color=None,
                            fill_color={"field": "v", "transform": self.cat_mapper})
        # the legend's swatches: one NaN row per sequence, coloured by the same mapper
        # (a legend on the map's own renderer would be rebuilt with its data)
        self.zone_keys = ColumnDataSource(data=dict(x=[], y=[], v=[]))
        self.zone_keys_renderer = self.zones_map.scatter(
            "x", "y", source=self.zone_keys, marker="square", size=11, line_color=None,
            fill_color={"field": "v", "transform": self.cat_mapper})
        self.zones_legend = Legend(items=[], title="zones visited")
        self.zones_map.add_layout(self.zones_legend, "right")
        self.zones_range = following(self.zones_map, padding=0.0)
        for src in (self.src, self.map_src, self.cat_src, self.metric_src, self.zone_seq_src):
            src.selected.on_change("indices", self._load_point)
        #: each plot by the name `Shown` gives it
        self.plots = {"curves": self.curves, "scatter": self.metric_fig,
                      "sequence": self.zone_seq_fig, "heat": self.heat,
                      "zone map": self.zones_map}
        for f in self.plots.values():
            f.visible = f is self.curves
        #: how each plot is drawn: (x, values, label, x label) for one varied
        #: parameter, (x, y, values, label, x label, y label) for two
        self._draw = {"scatter": self._draw_scatter, "sequence": self._draw_sequence,
                      "heat": self._draw_heat, "zone map": self._draw_zone_map}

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
        how = SHOWN[self.study.metric]
        col = table.column(self.study.metric)
        values = [str(v) or NONE for v in col] if how.categorical else col.astype(float)
        x = table.column(names[0]).astype(float)
        labels = [f"{n} [{UNITS.get(n, '')}]" for n in names]
        cancelled = sum(r["status"] == "cancelled" for r in table.rows)
        bad = sum(r["status"] not in ("ok", "cancelled") for r in table.rows)
        text = f"{len(table.rows) - cancelled} runs, {bad} not ok."
        if cancelled:
            text = f"cancelled: {cancelled} of {len(table.rows)} runs not done. " + text
        shown = ["curves", how.one] if len(names) == 1 else [how.two]
        for name, f in self.plots.items():
            f.visible = name in shown
        if len(names) == 1:
            text += self._draw_curves(table, x, labels[0])
            if how.one is not None:
                self._draw[how.one](x, values, how.label, labels[0])
        else:
            y = table.column(names[1]).astype(float)
            self._draw[how.two](x, y, values, how.label, *labels)
        self.info.object = text

    def _draw_curves(self, table, x, xlabel) -> str:
        """The dominant frequencies; for L, the fit f_θ = s·L. Returns a note on the fit."""
        fu, ft = table.column("f_u_hz"), table.column("f_theta_hz")
        self.src.data = dict(x=x, fu=fu, ft=ft)
        self.curves.xaxis.axis_label = xlabel
        note = ""
        if table.varied[0] == "L":
            s, r2 = proportional_fit(x, ft)
            xmax = float(np.nanmax(x))
            self.fit_src.data = dict(x=[0, xmax], y=[0, s * xmax])
            note = (f" Fit f_θ = s·L: s = {s:.4g} Hz/m, R² = {r2:.5f} "
                    "(the article's Fig. 25 claim).")
        else:
            self.fit_src.data = dict(x=[], y=[])
        cx, cy = self.curves_range
        cx.follow(x, self.fit_src.data["x"])
        cy.follow(fu, ft, self.fit_src.data["y"])
        return note

    def _draw_scatter(self, x, values, label, xlabel):
        self.metric_src.data = dict(x=x, v=values)
        f = self.metric_fig
        f.title.text = f"{label} (click a point to load that case)"
        f.xaxis.axis_label, f.yaxis.axis_label = xlabel, label
        mx, my = self.metric_range
        mx.follow(x)
        my.follow(values)

    def _draw_sequence(self, x, values, label, xlabel):
        self.zone_seq_fig.y_range.factors = _sequences(values)
        self.zone_seq_src.data = dict(x=x, v=values)
        self.zone_seq_fig.xaxis.axis_label = xlabel
        self.zone_seq_x.follow(x)

    @staticmethod
    def _cells(x, y, values, fig, ranges, xlabel, ylabel):
        """The map's cells (one per run, as wide as the grid's smallest step)."""
        ux, uy = np.unique(x), np.unique(y)
        wx = float(np.diff(ux).min()) if ux.size > 1 else 1.0
        wy = float(np.diff(uy).min()) if uy.size > 1 else 1.0
        fig.xaxis.axis_label, fig.yaxis.axis_label = xlabel, ylabel
        rx, ry = ranges
        rx.follow(x - wx / 2, x + wx / 2)
        ry.follow(y - wy / 2, y + wy / 2)
        return dict(x=x, y=y, v=values, w=[wx] * x.size, h=[wy] * x.size)

    def _draw_heat(self, x, y, values, label, xlabel, ylabel):
        finite = np.isfinite(values)
        lo = float(np.min(values[finite])) if finite.any() else 0.0
        hi = float(np.max(values[finite])) if finite.any() else 1.0
        self.mapper.low, self.mapper.high = lo, hi if hi > lo else lo + 1.0
        self.colorbar.title = label
        self.heat.title.text = f"{label} (click a cell to load that case)"
        self.map_src.data = self._cells(x, y, values, self.heat, self.heat_range, xlabel, ylabel)

    def _draw_zone_map(self, x, y, values, label, xlabel, ylabel):
        factors = _sequences(values)
        self.cat_mapper.factors = factors
        self.cat_mapper.palette = [CATEGORY_COLORS[i % len(CATEGORY_COLORS)]
                                   for i in range(len(factors))]
        self.cat_src.data = self._cells(x, y, values, self.zones_map, self.zones_range,
                                        xlabel, ylabel)
        self.zone_keys.data = dict(x=[np.nan] * len(factors), y=[np.nan] * len(factors),
                                   v=factors)
        self.zones_legend.items = [LegendItem(label=f, renderers=[self.zone_keys_renderer],
                                              index=i) for i, f in enumerate(factors)]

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
