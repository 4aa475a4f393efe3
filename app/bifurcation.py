"""The Studies tab's linked HoloViews views, the bifurcation-style diagram among them.

The diagram's points, δ1 at each upward crossing of δ2 = 0 of each run, are
computed by the library (`flangedyn.bifurcation`, on the same workers as a sweep);
they are drawn here against the swept value.

`StudyPlots` draws a study as HoloViews objects: one `hv.Dataset` of the sweep
table (a ``run`` column numbering the rows) feeds the map or the metric curves,
and the diagram's points carry the same ``run``; `hv.link_selections` (in
``index_cols=["run"]`` mode) selects the same runs in every view, and a `Tap`
stream on any of them loads that run's case. HoloViews is imported only when a
study is first drawn (never at module import: a session that never opens the
Studies tab never pays for it).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from flangedyn.sweep import swept_label

# the plotting helpers only: holoviews itself is imported by `holoviews()`, on first use
from .dynamics_view import _house, holoviews, page_theme, tap_layer

# ---- the linked views (HoloViews) ------------------------------------------------

#: the views a study can show, in their order on the page
PLOTS = ("map", "curves", "metric", "bifurcation")
#: the colour of what is not selected (the selected keeps its own)
UNSELECTED = "#c8c8c8"
HEIGHTS = {"map": 380, "curves": 300, "metric": 260, "bifurcation": 380}
#: a two-parameter study of more runs is drawn as one image (a glyph per cell and
#: per frequency point would take seconds to draw), without the frequency curves and
#: without linked selections (a click still loads a cell's case)
LINK_MAX = 2500


def study_columns(table, metric: str, categorical: bool) -> dict[str, np.ndarray]:
    """The sweep ``table`` as the views' columns: ``run`` (the row), ``x`` (and ``y``
    for two parameters) the swept values, ``f_u_hz``, ``f_theta_hz``, ``v`` the
    shown metric (text for a category), ``zones_visited``, ``status``."""
    names = table.varied
    cols = {"run": np.arange(len(table.rows), dtype=np.int32),
            "x": table.column(names[0]).astype(float)}
    if len(names) > 1:
        cols["y"] = table.column(names[1]).astype(float)
    cols["f_u_hz"] = table.column("f_u_hz").astype(float)
    cols["f_theta_hz"] = table.column("f_theta_hz").astype(float)
    v = table.column(metric)
    cols["v"] = (np.array([str(s) or "(none)" for s in v], dtype=object) if categorical
                 else v.astype(float))
    cols["zones_visited"] = np.array([str(s) for s in table.column("zones_visited")],
                                     dtype=object)
    cols["status"] = np.array([str(s) for s in table.column("status")], dtype=object)
    return cols


def _cells(x, y):
    """Each run's cell of a two-parameter map: as wide and high as the grid's
    smallest steps."""
    ux, uy = np.unique(x), np.unique(y)
    wx = float(np.diff(ux).min()) if ux.size > 1 else 1.0
    wy = float(np.diff(uy).min()) if uy.size > 1 else 1.0
    return x - wx / 2, y - wy / 2, x + wx / 2, y + wy / 2


def nearest_run(cols: dict, x, y=None, kind: str = "curves") -> int | None:
    """The run a click at (x, y) on view ``kind`` means: the cell it falls in (the
    map), else the nearest swept value (and, among runs at it, the nearest second)."""
    if x is None or cols["run"].size == 0:
        return None
    xs = cols["x"]
    if "y" in cols and y is not None and kind == "map":
        x0, y0, x1, y1 = _cells(xs, cols["y"])
        inside = np.flatnonzero((x0 <= x) & (x <= x1) & (y0 <= y) & (y <= y1))
        if inside.size:
            return int(inside[0])
        span = [max(float(np.ptp(a)), 1e-300) for a in (xs, cols["y"])]
        d = ((xs - x) / span[0]) ** 2 + ((cols["y"] - y) / span[1]) ** 2
        return int(np.argmin(d))
    d = np.abs(xs - x)
    best = np.flatnonzero(d == d.min())
    return int(best[0])


def _hook(name: str, yscale: float = 1.0):
    return _house(name, 1.0, yscale)


class StudyPlots:
    """A study drawn as HoloViews objects: the map (two parameters), the frequency
    curves, the metric against the first parameter (one parameter) and the
    bifurcation diagram, every one linked by `hv.link_selections` on the ``run``
    column (a box or lasso in one selects the same runs in all) and each with a
    `Tap` stream: a click loads that run's case (``load(run)``).

    Built on the first study (HoloViews is imported then); `show` makes the views
    anew for each study (they redraw once per study)."""

    def __init__(self, load: Callable[[int], None]):
        import panel as pn

        self.mods = holoviews()
        self.load = load
        self.cols: dict | None = None
        self.views: dict = {}
        self.taps: dict = {}
        self.selection = None
        self.layout = pn.Column(sizing_mode="stretch_width", css_classes=["fd-study-plots"])

    def elements(self, table, metric: str, categorical: bool, label: str,
                 returns: dict | None = None, metric_view: bool = True) -> dict:
        """The views' HoloViews elements (not linked yet) for ``table``: a dict of
        `PLOTS` names present for this study."""
        hv = self.mods["hv"]
        cols = self.cols = study_columns(table, metric, categorical)
        names = table.varied
        kx = hv.Dimension("x", label=swept_label(names[0]))
        krun = hv.Dimension("run", label="run")
        ds = hv.Dataset(cols, [krun], [kx, *(["y"] if "y" in cols else []), "f_u_hz",
                                       "f_theta_hz", "v", "zones_visited", "status"])
        out = {}
        tips = ["hover", "tap", "box_select", "lasso_select"]
        kv = hv.Dimension("v", label=label)
        self.unlinked = set()
        big = len(names) > 1 and cols["run"].size > LINK_MAX
        if big:
            out["map"] = self._image(cols, kx, hv.Dimension("y", label=swept_label(names[1])),
                                     kv, label, categorical)
            self.unlinked.add("map")
        elif len(names) > 1:
            ky = hv.Dimension("y", label=swept_label(names[1]))
            x0, y0, x1, y1 = _cells(cols["x"], cols["y"])
            rect = hv.Rectangles({"x0": x0, "y0": y0, "x1": x1, "y1": y1, "v": cols["v"],
                                  "run": cols["run"], "zones_visited": cols["zones_visited"]},
                                 [hv.Dimension("x0", label=kx.label), hv.Dimension("y0", label=ky.label),
                                  "x1", "y1"], [kv, krun, "zones_visited"])
            opts = dict(color="v", line_alpha=0, tools=tips, colorbar=not categorical,
                        responsive=True, height=HEIGHTS["map"], hooks=[_hook("fd-study-map")],
                        title=f"{label} (click a cell to load that case)",
                        xlabel=kx.label, ylabel=ky.label)
            if categorical:
                from .plotting import CATEGORY_COLORS
                factors = sorted(set(cols["v"]), key=lambda v: (len(v), v))
                opts.update(cmap={f: CATEGORY_COLORS[i % len(CATEGORY_COLORS)]
                                  for i, f in enumerate(factors)}, show_legend=True,
                            legend_position="right")
            else:
                opts.update(cmap="viridis", clabel=label)
            out["map"] = rect.opts(**opts)
        from .plotting import FIRST, SECOND, THIRD
        kf = hv.Dimension("f_hz", label="frequency [Hz]")
        curve = dict(size=7, tools=tips, hooks=[_hook("fd-study-curves")],
                     title="dominant frequencies (click a point to load that case)",
                     ylabel=kf.label)
        fu = hv.Scatter(ds, kx, [hv.Dimension("f_u_hz", label="f_u [Hz]"), krun],
                        label="axial f_u").opts(color=FIRST, **curve)
        ft = hv.Scatter(ds, kx, [hv.Dimension("f_theta_hz", label="f_θ [Hz]"), krun],
                        label="transverse f_θ").opts(color=SECOND, **curve)
        if not big:
            out["curves"] = (fu * ft).opts(
                responsive=True, height=HEIGHTS["curves"],
                title="dominant frequencies (click a point to load that case)",
                ylabel=kf.label, legend_position="right")
        if len(names) == 1 and metric_view:
            vd = [kv, krun]
            if categorical:
                factors = sorted(set(cols["v"]), key=lambda v: (len(v), v))
                el = hv.Scatter(ds, kx, vd).opts(color="#CC79A7", size=8, tools=tips)
                el = el.redim.values(v=factors)
            else:
                el = hv.Scatter(ds, kx, vd).opts(color=THIRD, size=7, tools=tips)
            out["metric"] = el.opts(responsive=True, height=HEIGHTS["metric"],
                                    hooks=[_hook("fd-study-metric")],
                                    title=f"{label} (click a point to load that case)")
        if returns is not None and returns["run"].size:
            from .plotting import MM
            pts = self.points = hv.Points(returns, [kx, hv.Dimension("delta1", label="δ1 [mm]")],
                                          [krun, hv.Dimension("k", label="return number")])
            # a column a quarter of the values' spacing wide: a run stays visible
            # however few they are (a pixel column each would vanish)
            ux = np.unique(returns["x"])
            step = float(np.diff(ux).min()) if ux.size > 1 else 1.0
            # the range half a column beyond the ends: each value in a column's middle
            pts = pts.redim.range(x=(float(ux[0] - step / 8), float(ux[-1] + step / 8)))
            img = self.mods["rasterize"](pts, aggregator=self.mods["ds"].count(),
                                         x_sampling=step / 4)
            out["bifurcation"] = img.opts(
                cmap=["#a6cee3", "#0072B2", "#00324f"], cnorm="eq_hist", responsive=True,
                height=HEIGHTS["bifurcation"], tools=["box_select", "lasso_select", "tap"],
                hooks=[_hook("fd-study-bifurcation", MM)],
                title=("bifurcation diagram: δ1 at each upward crossing of δ2 = 0 "
                       f"({int(returns['k'].max())} returns per run; click to load that case)"))
        return out

    def _image(self, cols, kx, ky, kv, label, categorical):
        """A large two-parameter map as one hv.Image on the swept grid (a category as
        its index in the sequences met, with a legend of them on the colour bar)."""
        hv = self.mods["hv"]
        ux, uy = np.unique(cols["x"]), np.unique(cols["y"])
        grid = np.full((uy.size, ux.size), np.nan)
        ix, iy = np.searchsorted(ux, cols["x"]), np.searchsorted(uy, cols["y"])
        opts = dict(responsive=True, height=HEIGHTS["map"], hooks=[_hook("fd-study-map")],
                    tools=["hover", "tap"], colorbar=True, xlabel=kx.label, ylabel=ky.label,
                    title=f"{label} (click a cell to load that case)")
        if categorical:
            from bokeh.models import FixedTicker

            from .plotting import CATEGORY_COLORS
            factors = sorted(set(cols["v"]), key=lambda v: (len(v), v))
            code = {f: i for i, f in enumerate(factors)}
            grid[iy, ix] = [code[v] for v in cols["v"]]
            opts.update(cmap=[CATEGORY_COLORS[i % len(CATEGORY_COLORS)]
                              for i in range(len(factors))],
                        clim=(-0.5, len(factors) - 0.5), clabel="zones visited",
                        colorbar_opts={"ticker": FixedTicker(ticks=list(range(len(factors)))),
                                       "major_label_overrides": dict(enumerate(factors))})
        else:
            grid[iy, ix] = cols["v"]
            opts.update(cmap="viridis", clabel=label)
        dx = float(np.diff(ux).min()) if ux.size > 1 else 1.0
        dy = float(np.diff(uy).min()) if uy.size > 1 else 1.0
        bounds = (ux[0] - dx / 2, uy[0] - dy / 2, ux[-1] + dx / 2, uy[-1] + dy / 2)
        # an Image's first row is its top (the largest y)
        return hv.Image(grid[::-1], kdims=[kx, ky], vdims=[kv], bounds=bounds).opts(**opts)

    def show(self, table, metric: str, categorical: bool, label: str,
             returns: dict | None = None, fit: tuple | None = None, metric_view: bool = True):
        """Draw ``table`` (and the diagram's ``returns``, see `returns_table`; the fit
        line ``(x, y)`` over the frequency curves; the metric against the first
        parameter unless ``metric_view`` is False: the curves show it), linked."""
        import panel as pn
        hv = self.mods["hv"]
        els = self.elements(table, metric, categorical, label, returns, metric_view)
        self.selection = hv.link_selections.instance(
            index_cols=["run"], selected_color=None, unselected_color=UNSELECTED,
            unselected_alpha=0.6)
        panes = []
        self.views, self.taps = {}, {}
        for name in PLOTS:
            if name not in els:
                continue
            obj = els[name] if name in self.unlinked else self.selection(els[name])
            if name == "curves" and fit is not None:
                from .plotting import SECOND
                obj = obj * hv.Curve(fit, "x", "f_theta_hz", label="fit f_θ = s·L").opts(
                    color=SECOND, line_dash="dashed")
            layer = tap_layer(hv, ["x", "y"])
            tap = hv.streams.Tap(source=layer)
            tap.add_subscriber(lambda n=name, t=tap, **_: self._tapped(n, t))
            legend = {"legend_position": "right"} if name == "curves" else {}
            obj = (obj * layer).opts(hv.opts.Overlay(responsive=True, height=HEIGHTS[name],
                                                     **legend))
            self.views[name], self.taps[name] = obj, tap
            panes.append(pn.pane.HoloViews(obj, backend="bokeh", sizing_mode="stretch_width",
                                           height=HEIGHTS[name] + 10, theme=page_theme(),
                                           css_classes=[f"fd-study-{name}"]))
        self.layout.objects = panes

    def _tapped(self, name, tap):
        i = nearest_run(self.cols, tap.x, tap.y, name) if self.cols is not None else None
        if i is not None:
            self.load(i)

    def selected_runs(self) -> np.ndarray:
        """The runs the current selection holds (all when nothing is selected)."""
        expr = None if self.selection is None else self.selection.selection_expr
        runs = self.cols["run"] if self.cols is not None else np.zeros(0, dtype=int)
        if expr is None:
            return runs
        hv = self.mods["hv"]
        ds = hv.Dataset({"run": runs}, ["run"])
        return runs[np.asarray(expr.apply(ds), dtype=bool)]
