"""The Studies tab's bifurcation-style diagram and its linked HoloViews views.

The diagram: for each run of a one-parameter study, δ1 at each upward crossing of
δ2 = 0 (the Poincaré section of `flangedyn.dynamics.poincare`), drawn against the
swept value, so that a periodic motion is a few dots above its value, a
quasi-periodic one a line and a chaotic one a smear. The sections are computed on
local worker processes like a sweep (`flangedyn.sweep`'s warm, niced workers, the
same cancel and progress), each run bounded before it starts.

`StudyPlots` draws a study as HoloViews objects: one `hv.Dataset` of the sweep
table (a ``run`` column numbering the rows) feeds the map or the metric curves,
and the diagram's points carry the same ``run``; `hv.link_selections` (in
``index_cols=["run"]`` mode) selects the same runs in every view, and a `Tap`
stream on any of them loads that run's case. HoloViews is imported only when a
study is first drawn (never at module import: a session that never opens the
Studies tab never pays for it).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import NamedTuple

import numpy as np

from flangedyn.analysis import natural_frequencies_hz
from flangedyn.dynamics import poincare, poincare_cost
from flangedyn.params import build
from flangedyn.sweep import UNITS, Vary
from flangedyn.system import State

# the plotting helpers only: holoviews itself is imported by `holoviews()`, on first use
from .dynamics_view import _house, holoviews, tap_layer

#: Poincaré returns per run of the diagram by default, and the most allowed
RETURNS = 500
MAX_RETURNS = 5000
#: the most points of one diagram (runs × returns)
MAX_DIAGRAM_POINTS = 1_000_000
#: estimated solver seconds (`flangedyn.dynamics.poincare_cost`, summed over the runs)
#: above which a diagram is refused before it starts
BUDGET_SECONDS = 120.0
#: a run looks for its returns over at most this many periods of its slowest mode
#: per return (a motion that stops crossing, e.g. a damped one, ends there)
_LOOK_PERIODS = 4.0
#: at most this many continuations of one run to collect its returns
_MAX_PIECES = 8


class Derived(NamedTuple):
    """A swept ratio that is not a parameter itself: the parameter it sets, how
    (``to(value, base)``), and the parameters it depends on (which cannot vary
    beside it)."""

    label: str
    sets: str
    to: Callable[[float, dict], float]
    depends: tuple[str, ...]


#: the ratios a study can sweep besides `flangedyn.sweep.NUMERIC`
DERIVED = {
    "b/a": Derived("k−/k+ = b/a (compression over tension stiffness) [-]", "b",
                   lambda r, p: r * float(p["a"]), ("a", "b")),
    "mL²/J": Derived("mL²/J (1: uncoupled) [-]", "J",
                     lambda r, p: float(p["m"]) * float(p["L"]) ** 2 / r, ("m", "L", "J")),
}


def swept_label(name: str) -> str:
    """The axis label of a swept quantity."""
    if name in DERIVED:
        return DERIVED[name].label
    return f"{name} [{UNITS.get(name, '')}]"


def expand(names: Sequence[str], values: Sequence[Sequence[float]], base: dict) -> list[Vary]:
    """The `Vary` list a sweep runs for the swept ``names`` (ratios of `DERIVED`
    become the parameter they set). ValueError for a ratio beside what it depends on,
    or one that sets a non-positive parameter."""
    out = []
    for name, vals in zip(names, values):
        d = DERIVED.get(name)
        if d is None:
            out.append(Vary(name, tuple(vals)))
            continue
        others = [n for n in names if n != name]
        clash = [n for n in others
                 if n in d.depends or (n in DERIVED and DERIVED[n].sets in d.depends)]
        if clash:
            raise ValueError(f"{name} cannot be varied together with {clash[0]}")
        if d.sets == "b" and base.get("model") != "bilinear":
            raise ValueError("b/a is the bilinear law's stiffness ratio: choose the bilinear "
                             f"model (the current one is {base.get('model')})")
        if any(not (math.isfinite(v) and v > 0) for v in vals):
            raise ValueError(f"{name} must be > 0, got {min(vals):g}")
        out.append(Vary(d.sets, tuple(d.to(float(v), base) for v in vals)))
    return out


def relabel(table, names: Sequence[str], values: Sequence[Sequence[float]]):
    """The sweep ``table`` with each derived ratio as its varied column (the row keeps
    the parameter the ratio set, for `case`)."""
    if not any(n in DERIVED for n in names):
        return table
    grids = [np.asarray(v, dtype=float) for v in values]
    # the first parameter varies slowest (flangedyn.sweep's order)
    idx = np.indices([g.size for g in grids]).reshape(len(grids), -1)
    for k, row in enumerate(table.rows):
        for j, n in enumerate(names):
            if n in DERIVED:
                row[n] = float(grids[j][idx[j, k]])
    table.varied = tuple(names)
    return table


def case(table, i: int) -> dict:
    """The control values that load run ``i`` of ``table`` (a ratio as the parameter
    it set)."""
    row = table.rows[i]
    out = {}
    for n in table.varied:
        d = DERIVED.get(n)
        out[d.sets if d else n] = row[d.sets if d else n]
    return out


# ---- the sections ---------------------------------------------------------------

def _frequencies(system) -> tuple[float, float]:
    f = [v for fs in natural_frequencies_hz(system).values() for v in fs if v > 0]
    return (min(f), max(f)) if f else (1.0, 1.0)


def look_time(system, n_returns: int) -> float:
    """How long [s] a run is looked at for ``n_returns`` returns at most."""
    lo, _ = _frequencies(system)
    return _LOOK_PERIODS * n_returns / lo


def section_cost(params: dict, n_returns: int):
    """`poincare_cost` of one run's returns (over the time ``n_returns`` slow periods
    take: about what `section_returns` needs, the returns coming at least that often)."""
    system, state = build(params)
    lo, _ = _frequencies(system)
    return poincare_cost(system, state, 1.1 * n_returns / lo)


def section_returns(params: dict, n_returns: int = RETURNS) -> dict:
    """The first ``n_returns`` upward crossings of δ2 = 0 of one run.

    The run is computed in pieces: the first as long as ``n_returns`` periods of its
    fastest mode (the returns come at most about that often), each next one from the
    last one's end state (the motion is autonomous) as long as the rate seen so far
    says the missing returns need; at most `_MAX_PIECES` pieces and `look_time`.

    Returns a dict: ``t`` [s] and ``delta1`` [m] at the returns, ``status`` ("ok" or
    the run's), ``t_end`` [s] the time looked at.
    """
    system, state = build(params)
    lo, hi = _frequencies(system)
    limit = look_time(system, n_returns)
    times, d1 = [], []
    t0, remaining, status = 0.0, int(n_returns), "ok"
    piece = min(limit, 1.05 * n_returns / hi)
    for _ in range(_MAX_PIECES):
        sec = poincare(system, state, piece)
        take = min(remaining, sec.n_returns)
        times.append(sec.times[:take] + t0)
        d1.append(sec.delta1[:take])
        remaining -= take
        r = sec.result
        if not r.ok:
            status = r.status
            t0 += float(r.t[-1]) if r.t.size else 0.0
            break
        t0 += piece
        if remaining <= 0 or t0 >= limit * (1 - 1e-9):
            break
        rate = (n_returns - remaining) / t0
        state = State(float(r.u[-1]), float(r.theta[-1]), float(r.u_dot[-1]),
                      float(r.theta_dot[-1]))
        need = 1.1 * remaining / rate + 2.0 / lo if rate > 0 else limit
        piece = min(limit - t0, max(need, 2.0 / lo))
    return {"t": np.concatenate(times), "delta1": np.concatenate(d1), "status": status,
            "t_end": t0}


def _sections_chunk(cases, n_returns):
    out = []
    for c in cases:
        try:
            out.append(section_returns(c, n_returns))
        except ValueError as e:  # an invalid case is a run without points, never the end
            out.append({"t": np.zeros(0), "delta1": np.zeros(0), "status": f"invalid: {e}",
                        "t_end": 0.0})
    return out


def check_sections(cases: Sequence[dict], n_returns: int, workers: int = 1) -> float:
    """Refuse (ValueError, saying what to lower) a diagram whose estimated solver work
    is over `BUDGET_SECONDS`; returns the estimate [s]."""
    if not 1 <= int(n_returns) <= MAX_RETURNS:
        raise ValueError(f"returns per run must be from 1 to {MAX_RETURNS}, got {n_returns}")
    if len(cases) * int(n_returns) > MAX_DIAGRAM_POINTS:
        raise ValueError(f"{len(cases)} runs × {n_returns} returns is over the diagram's "
                         f"{MAX_DIAGRAM_POINTS:.0e} points: fewer values or returns per run")
    # a large study: the cost of an even sample of its runs, scaled
    step = max(1, len(cases) // 64)
    total = 0.0
    for c in cases[::step]:
        try:
            total += section_cost(c, n_returns).seconds * step
        except ValueError:
            pass  # the sweep reports an invalid case in its row
    if total > BUDGET_SECONDS:
        raise ValueError(
            f"the bifurcation diagram needs about {total:.3g} s of solver work "
            f"({len(cases)} runs × {n_returns} returns), over its limit of "
            f"{BUDGET_SECONDS:g} s: fewer values or returns per run")
    return total


def sections(cases: Sequence[dict], n_returns: int = RETURNS, *, workers: int = 2,
             progress: Callable[[int, int], None] | None = None,
             cancel: threading.Event | None = None, nice: int = 10) -> list[dict | None]:
    """`section_returns` of every case, in order, on ``workers`` local processes
    (flangedyn.sweep's warm, niced workers; 0 or 1: in this process). A case not
    done when ``cancel`` is set is None."""
    from flangedyn.sweep import _warm  # the sweep's worker set-up: kernels warm, niced
    cases = list(cases)
    total = len(cases)
    size = max(1, min(50, total // max(1, 4 * max(workers, 1))))
    chunks = [list(range(i, min(total, i + size))) for i in range(0, total, size)]
    out: list[dict | None] = [None] * total
    done = 0

    def record(idx, rows):
        nonlocal done
        for i, r in zip(idx, rows):
            out[i] = r
        done += len(idx)
        if progress:
            progress(done, total)

    if workers <= 1:
        for idx in chunks:
            if cancel is not None and cancel.is_set():
                break
            record(idx, _sections_chunk([cases[i] for i in idx], n_returns))
        return out
    # from a fork server, not forked from the server: a forked worker would inherit
    # its listening socket (and keep the port after a killed server) and fork a
    # multi-threaded process
    with ProcessPoolExecutor(max_workers=min(workers, os.cpu_count() or workers),
                             mp_context=multiprocessing.get_context("forkserver"),
                             initializer=_warm, initargs=(nice,)) as ex:
        pending = {ex.submit(_sections_chunk, [cases[i] for i in idx], n_returns): idx
                   for idx in chunks}
        try:
            while pending:
                finished, _ = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for f in finished:
                    record(pending.pop(f), f.result())
                if cancel is not None and cancel.is_set():
                    for f in pending:
                        f.cancel()
                    break
        finally:
            ex.shutdown(wait=True, cancel_futures=True)
    return out


def returns_table(x: np.ndarray, secs: Sequence[dict | None]) -> dict[str, np.ndarray]:
    """The diagram's points as columns: ``run`` (the sweep table's row), ``x`` (its
    swept value), ``delta1`` [m], ``k`` (the return's number, from 1)."""
    runs, xs, d1, k = [], [], [], []
    for i, s in enumerate(secs):
        if s is None or s["delta1"].size == 0:
            continue
        n = s["delta1"].size
        runs.append(np.full(n, i, dtype=np.int32))
        xs.append(np.full(n, float(x[i])))
        d1.append(np.asarray(s["delta1"], dtype=float))
        k.append(np.arange(1, n + 1, dtype=np.int32))
    cat = (lambda parts, dt: np.concatenate(parts) if parts else np.zeros(0, dtype=dt))
    return {"run": cat(runs, np.int32), "x": cat(xs, float), "delta1": cat(d1, float),
            "k": cat(k, np.int32)}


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
                                           height=HEIGHTS[name] + 10,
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
