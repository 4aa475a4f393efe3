"""The "Dynamics" tab: what kind of motion the current case is.

Four views of the current case, each a HoloViews object (bokeh backend) that
redraws once per run: the Poincaré section (δ1, δ̇1 at each upward crossing of
δ2 = 0, coloured by return number, rasterized by datashader when dense), the
largest Lyapunov exponent's running estimate against the bound a regular motion
can show, with the predictability horizon and the classification, the backbone of
the current law (dominant frequencies against the impact energy; a click loads
that impact) and the amplitude spectrum with the zones' natural frequencies.

Everything is computed by `flangedyn.dynamics` and `flangedyn.analysis`; this
module only draws. The tab is built when first opened and computes only while it
is shown, in a thread (never on the server's event loop), one view after the
other with a progress line; each computation is bounded before it starts
(`flangedyn.limits.check_budget` on its ``*_cost`` estimate, `DYNAMICS_SECONDS`) and a
refused one says why in its place, a failed one its error (and the server's log its
traceback), the other views computed all the same. HoloViews (bokeh backend) is
imported by that thread the first time (a session that never opens the tab never
pays for it); any view can be saved as PNG or SVG by `hv.save` with the matplotlib
backend (no browser), imported at the first export: without matplotlib the live
views work and an export says what to install. A download sends the file or shows
why not, never an empty file.
"""

from __future__ import annotations

import asyncio
import io
import logging
import math
import threading
import time

import numpy as np
import panel as pn
import param

from flangedyn.analysis import spectrum
from flangedyn.dynamics import (backbone, backbone_cost, classify, lyapunov, lyapunov_cost,
                                poincare, poincare_cost, predictability_horizon, regular_bound)
from flangedyn.limits import PAGE_MEMORY, check_budget
from flangedyn.simulate import estimate_cost
from flangedyn.system import State

from .plotting import FIRST, MM, SECOND, THIRD, ZONE_COLORS, presented, set_fonts, ticks
from .state import SOLVE_POOL, FlangeState
from .layout import WRAPPED_LABEL, wrapping_row
from .work import later

log = logging.getLogger("flangedyn.app")

#: the Dynamics tab's budget of estimated solver seconds for each of its computations
#: (a section, an exponent, a horizon, a backbone look at the motion for longer than
#: one run of the Response tab, whose budget is `flangedyn.limits.PAGE_SECONDS`)
DYNAMICS_SECONDS = 2.0
#: the section, the exponent and the horizon look this long at the motion by default [s]
SECTION_SECONDS = 20.0
#: impacts on the backbone, from 5 % to 200 % of the current one
BACKBONE_POINTS = 24
BACKBONE_SPAN = (0.05, 2.0)
#: from this many returns on, the section is rasterized (datashader) instead of a
#: glyph per point: 10⁵–10⁶ points stay fluid
RASTER_MIN = 20_000
#: the views, in the order they are computed (cheapest first)
VIEWS = ("spectrum", "section", "lyapunov", "backbone")
TITLES = {"section": "Poincaré section (δ2 = 0, δ̇2 > 0)",
          "lyapunov": "largest Lyapunov exponent, running estimate",
          "backbone": "backbone: frequencies against impact energy (click to load)",
          "spectrum": "amplitude spectrum, the zones' natural frequencies marked"}
HEIGHT = 330

_HV = {}           # the holoviews modules, once imported (per server process)
_HV_LOCK = threading.Lock()
_MPL = []          # [True] once HoloViews' matplotlib backend is imported
#: what an export says when HoloViews' matplotlib backend cannot be imported
NEEDS_MATPLOTLIB = "PNG/SVG export needs matplotlib: pip install 'flangedyn[app]'"


class DownloadFailed(RuntimeError):
    """A download that cannot be made; its message is for the page. Raised by a
    `pn.widgets.FileDownload` callback it makes Panel (1.9) send nothing: the
    widget's ``data`` and transfer count are set only after the callback returns a
    file (one returning None, or an empty file, would not do: the first makes Panel
    raise a misleading error of its own, the second downloads an empty file)."""


def holoviews():
    """holoviews (bokeh backend current), rasterize and datashader, imported once per
    process; datashader's kernels compiled on a tiny cloud here (in the caller's
    thread), not on the first real one. The matplotlib backend is not imported here
    (the live views draw with bokeh): `matplotlib_backend` does, for an export."""
    with _HV_LOCK:
        if not _HV:
            import datashader
            import holoviews as hv
            import holoviews.plotting.bokeh  # noqa: F401
            from holoviews.operation.datashader import rasterize
            hv.Store.set_current_backend("bokeh")
            pts = hv.Points((np.random.default_rng(0).normal(size=(256, 2)).T.tolist()
                             + [list(range(256))]), ["x", "y"], ["k"])
            for agg in (datashader.mean("k"), datashader.count()):
                rasterize(pts, aggregator=agg, dynamic=False, width=32, height=32)
            _HV.update(hv=hv, rasterize=rasterize, ds=datashader)
    return _HV


def matplotlib_backend():
    """`holoviews` with its matplotlib backend loaded too (for `hv.save` to PNG/SVG),
    the current backend left bokeh; `DownloadFailed` saying what to install if
    matplotlib (or HoloViews' backend for it) cannot be imported."""
    mods = holoviews()
    with _HV_LOCK:
        if not _MPL:
            hv = mods["hv"]
            try:
                import holoviews.plotting.mpl as _mpl  # noqa: F401  (hv.save to PNG/SVG)
            except ImportError as e:
                log.warning("PNG/SVG export unavailable: %s: %s", type(e).__name__, e)
                raise DownloadFailed(NEEDS_MATPLOTLIB) from e
            finally:
                hv.Store.set_current_backend("bokeh")  # the live views' backend
            _MPL.append(True)
    return mods


# ---- the builders: library objects -> HoloViews objects (no Panel, no session) ----

def _house(name, xscale=1.0, yscale=1.0):
    """A bokeh hook: the figure's name (``fd-dyn-…``), no logo, the house tick format."""
    def hook(plot, element):
        fig = plot.state
        fig.name = name
        fig.toolbar.logo = None
        for leg in fig.legend:  # no "Element" heading over a selection's layers
            leg.title = None
        set_fonts(fig, presented(pn.state.curdoc))  # a projector's type if presenting
        for axes, scale in ((fig.xaxis, xscale), (fig.yaxis, yscale)):
            for ax in axes:
                if getattr(ax.formatter, "args", {}).get("scale") != scale:
                    ax.formatter = ticks(scale)
    return hook


#: bokeh option -> matplotlib option; options only bokeh has are dropped for matplotlib
_MPL_NAMES = {"line_width": "linewidth", "line_dash": "linestyle", "size": "s"}
_BOKEH_ONLY = {"responsive", "height", "tools", "hooks", "framewise", "active_tools"}
_DASH = {"dashed": "--", "dotted": ":", "solid": "-"}


def _opts(obj, backend, name=None, xscale=1.0, yscale=1.0, **kw):
    """``obj.opts(**kw)`` for ``backend``: the names translated for matplotlib, the
    scale of an axis (MM) by the house formatter (bokeh) or a matplotlib one."""
    if backend == "bokeh":
        if name is not None:
            kw["hooks"] = [_house(name, xscale, yscale)]
        # each new run's data sets the axes (inside an overlay too)
        kw.setdefault("framewise", True)
        return obj.opts(backend="bokeh", **kw)
    out = {}
    for k, v in kw.items():
        if k in _BOKEH_ONLY:
            continue
        if k == "line_dash":
            v = _DASH.get(v, v)
        out[_MPL_NAMES.get(k, k)] = v
    if name is not None:
        from matplotlib.ticker import FuncFormatter
        for axis, scale in (("xformatter", xscale), ("yformatter", yscale)):
            if scale != 1.0:
                out[axis] = FuncFormatter(lambda v, _, s=scale: f"{v * s:.6g}")
    return obj.opts(backend="matplotlib", **out)


def page_theme():
    """The theme of the page being built, for its HoloViews panes: given it, HoloViews
    leaves the page's theme as it is. Without, its renderer sets a theme of its own on
    the page's document at its first plot, and Bokeh applies it to every model: every
    title of the page restyled and sent to the browser again."""
    doc = pn.state.curdoc
    return doc.theme if doc is not None else None


def tap_layer(hv, kdims):
    """An empty layer to put a `Tap` stream on (`hv.streams.Tap(source=layer)`): overlaid
    on a DynamicMap whose callback returns an Overlay, where a stream on the map
    itself is never attached to the figure (HoloViews 1.23)."""
    return hv.DynamicMap(lambda: hv.Points([], kdims))


def section_columns(sec) -> dict[str, np.ndarray]:
    """A section's points as the view's columns (SI): the two `coordinates`, the
    return number ``n_return`` (from 1) and the instant ``t``."""
    x, y = sec.coordinates
    return {x: np.asarray(getattr(sec, x), dtype=float), y: np.asarray(getattr(sec, y), dtype=float),
            "n_return": np.arange(1, sec.n_returns + 1), "t": np.asarray(sec.times, dtype=float)}


_LABELS = {"delta1": "δ1 [mm]", "delta2": "δ2 [mm]", "delta_dot1": "δ̇1 [m/s]",
           "delta_dot2": "δ̇2 [m/s]"}


def section_points(sec, hv=None):
    """hv.Points of a `PoincareSection` (None: an empty δ1–δ̇1 section), with the
    return number and instant as value dimensions."""
    hv = hv or holoviews()["hv"]
    if sec is None:
        cols = {"delta1": [], "delta_dot1": [], "n_return": [], "t": []}
        coords = ("delta1", "delta_dot1")
    else:
        cols, coords = section_columns(sec), sec.coordinates
    kd = [hv.Dimension(c, label=_LABELS[c]) for c in coords]
    return hv.Points(cols, kd, [hv.Dimension("n_return", label="return number"),
                                hv.Dimension("t", label="t [s]")])


def live_section(pipe, mods):
    """The tab's section, fed by ``pipe`` (a `PoincareSection` or None): a datashader
    raster of the mean return number per pixel, re-aggregated on the server at each
    zoom or pan (10⁵–10⁶ returns stay fluid), under a glyph per return (with its
    number and instant on hover) while there are fewer than `RASTER_MIN`."""
    hv = mods["hv"]
    every = hv.DynamicMap(lambda data: section_points(data, hv), streams=[pipe])
    raster = mods["rasterize"](every, aggregator=mods["ds"].mean("n_return")).opts(
        cmap="viridis", colorbar=True, clabel="return number (mean per pixel)",
        tools=["hover"], responsive=True, height=HEIGHT, hooks=[_house("fd-dyn-section", MM)],
        show_grid=True)

    def few(data):
        small = data if data is not None and data.n_returns < RASTER_MIN else None
        return _opts(section_points(small, hv), "bokeh", color="n_return", cmap="viridis",
                     size=4, tools=["hover"], colorbar=False, name="fd-dyn-section",
                     xscale=MM)
    glyphs = hv.DynamicMap(few, streams=[pipe])
    return (raster * glyphs).opts(hv.opts.Overlay(
        responsive=True, height=HEIGHT, title=TITLES["section"], show_grid=True,
        hooks=[_house("fd-dyn-section", MM)]))


def section_view(sec, hv=None, rasterize=None, ds=None, backend="bokeh"):
    """The section as drawn: a glyph per point coloured by return number, or (from
    `RASTER_MIN` returns on) a datashader raster of the mean return number per pixel."""
    mods = holoviews() if hv is None else {"hv": hv, "rasterize": rasterize, "ds": ds}
    pts = section_points(sec, mods["hv"])
    n = len(pts)
    title = TITLES["section"] + (f": {n} returns" if sec is not None else "")
    common = dict(responsive=True, height=HEIGHT, title=title, framewise=True,
                  show_grid=True, name="fd-dyn-section", xscale=MM, colorbar=True,
                  cmap="viridis")
    if n >= RASTER_MIN:
        img = mods["rasterize"](pts, aggregator=mods["ds"].mean("n_return"), dynamic=False,
                                width=800, height=HEIGHT)
        return _opts(img, backend, clabel="mean return number", tools=["hover"], **common)
    return _opts(pts, backend, color="n_return", clabel="return number", size=4,
                 tools=["hover"], **common)


def _overlay(hv, parts, backend, **kw):
    out = hv.Overlay(parts)
    if backend == "bokeh":
        kw.pop("name", None)
        name, xs, ys = kw.pop("fig"), kw.pop("xscale", 1.0), kw.pop("yscale", 1.0)
        kw["hooks"] = [_house(name, xs, ys)]
        return out.opts(hv.opts.Overlay(backend="bokeh", **kw))
    kw.pop("fig", None)
    out = _opts(out, backend, **{k: v for k, v in kw.items()
                                 if k not in ("xscale", "yscale")})
    if kw.get("xscale", 1.0) != 1.0 or kw.get("yscale", 1.0) != 1.0:
        from matplotlib.ticker import FuncFormatter
        for axis, scale in (("xformatter", kw.get("xscale", 1.0)),
                            ("yformatter", kw.get("yscale", 1.0))):
            if scale != 1.0:
                fmt = FuncFormatter(lambda v, _, s=scale: f"{v * s:.6g}")
                out = out.map(lambda el, a=axis, f=fmt: el.opts(backend="matplotlib", **{a: f}),
                              [hv.Curve, hv.Scatter])
    return out


def lyapunov_view(lyap, horizon=None, hv=None, backend="bokeh"):
    """The running estimate λ(t) of a `Lyapunov`, the finite-time exponent a regular
    motion can show (`flangedyn.dynamics.regular_bound`) and, if any, the
    predictability horizon [s]."""
    hv = hv or holoviews()["hv"]
    t = np.zeros(0) if lyap is None else np.asarray(lyap.t, dtype=float)
    run = np.zeros(0) if lyap is None else np.asarray(lyap.running, dtype=float)
    bound = (np.array([regular_bound(lyap.frequency_hz, x) for x in t]) if lyap is not None
             else np.zeros(0))
    kt, kl = hv.Dimension("t", label="t [s]"), hv.Dimension("lambda", label="λ [1/s]")
    parts = [_opts(hv.Curve((t, run), kt, kl, label="λ(t), running estimate"), backend,
                   color=FIRST, line_width=2),
             _opts(hv.Curve((t, bound), kt, kl, label="regular motion's bound ln(1+2πft)/t"),
                   backend, color=THIRD, line_dash="dashed")]
    if horizon is not None:
        parts.append(_opts(hv.VLines([float(horizon)], kdims=[kt],
                                     label="predictability horizon"), backend,
                           color=SECOND, line_width=2))
    title = TITLES["lyapunov"]
    if lyap is not None and math.isfinite(lyap.lambda_per_s):
        title += f": λ = {lyap.lambda_per_s:.3g} 1/s"
    return _overlay(hv, parts, backend, responsive=True, height=HEIGHT, title=title,
                    framewise=True, legend_position="top_right", fig="fd-dyn-lyapunov",
                    show_grid=True, xlabel="t [s]", ylabel="λ [1/s]")


def backbone_view(bb, current_energy=None, hv=None, backend="bokeh"):
    """The dominant frequencies of u and θ of a `Backbone` against the initial energy
    [J], the current impact's energy marked."""
    hv = hv or holoviews()["hv"]
    e = np.zeros(0) if bb is None else np.asarray(bb.energy_J, dtype=float)
    th = np.zeros(0) if bb is None else np.asarray(bb.theta_dot0, dtype=float)
    fu = np.zeros(0) if bb is None else np.asarray(bb.f_u_hz, dtype=float)
    ft = np.zeros(0) if bb is None else np.asarray(bb.f_theta_hz, dtype=float)
    ke = hv.Dimension("energy_J", label="impact energy E0 [J]")
    kf = hv.Dimension("f_hz", label="dominant frequency [Hz]")
    kth = hv.Dimension("theta_dot0", label="θ̇0 [rad/s]")
    parts = []
    for f, lab, color in ((fu, "axial f_u", FIRST), (ft, "transverse f_θ", SECOND)):
        data = {"energy_J": e, "f_hz": f, "theta_dot0": th}
        parts.append(_opts(hv.Curve(data, ke, [kf, kth], label=lab), backend, color=color))
        parts.append(_opts(hv.Scatter(data, ke, [kf, kth], label=lab), backend, color=color,
                           size=6, tools=["hover", "tap"]))
    if current_energy is not None:
        parts.append(_opts(hv.VLines([float(current_energy)], kdims=[ke],
                                     label="the current impact"), backend,
                           color="#777777", line_dash="dotted"))
    return _overlay(hv, parts, backend, responsive=True, height=HEIGHT,
                    title=TITLES["backbone"], framewise=True, legend_position="bottom_right",
                    fig="fd-dyn-backbone", show_grid=True, xlabel=ke.label, ylabel=kf.label)


def spectrum_view(spec, L=1.0, hv=None, backend="bokeh"):
    """The amplitude spectra of u and L·θ [m] of an `analysis.Spectrum` and each zone's
    natural frequencies (a vertical line each, in the zone's colour)."""
    hv = hv or holoviews()["hv"]
    f = np.zeros(0) if spec is None else np.asarray(spec.frequency_hz, dtype=float)
    au = np.zeros(0) if spec is None else np.asarray(spec.u_m, dtype=float)
    at = np.zeros(0) if spec is None else L * np.asarray(spec.theta_rad, dtype=float)
    kf = hv.Dimension("f_hz", label="frequency [Hz]")
    ka = hv.Dimension("amplitude", label="amplitude [mm]")
    parts = [_opts(hv.Curve((f, au), kf, ka, label="u"), backend, color=FIRST),
             _opts(hv.Curve((f, at), kf, ka, label="L·θ"), backend, color=SECOND)]
    natural = {} if spec is None else spec.natural_frequencies_hz
    top = 0.0
    for zone, fs in natural.items():
        fs = [v for v in fs if v > 0]
        top = max([top, *fs])
        z = {"I": 1, "II": 2, "III": 3, "IV": 4}.get(zone)
        parts.append(_opts(hv.VLines(fs, kdims=[kf], label=f"zone {zone}"), backend,
                           color=ZONE_COLORS.get(z, "#777777"), line_dash="dashed", alpha=0.8))
    opts = dict(responsive=True, height=HEIGHT, title=TITLES["spectrum"], framewise=True,
                legend_position="right", fig="fd-dyn-spectrum", yscale=MM, show_grid=True,
                xlabel=kf.label, ylabel=ka.label)
    if top > 0 and f.size:
        opts["xlim"] = (0.0, float(min(f[-1], 2.5 * top)))
    return _overlay(hv, parts, backend, **opts)


#: one export drawn at a time in the server (they run on the solve threads)
_EXPORT_LOCK = threading.Lock()


def export(kind: str, data, fmt: str = "png") -> bytes:
    """One view (``kind`` of `VIEWS`, ``data`` what its builder takes) as PNG or SVG
    bytes, drawn by matplotlib through `hv.save` (no browser); HoloViews' matplotlib
    backend is imported here the first time (`DownloadFailed` without it)."""
    if fmt not in ("png", "svg"):
        raise ValueError(f"format must be png or svg, got {fmt!r}")
    if kind not in VIEWS:
        raise ValueError(f"kind must be one of {', '.join(VIEWS)}, got {kind!r}")
    mods = matplotlib_backend()
    hv = mods["hv"]
    mpl = "matplotlib"
    if kind == "section":
        obj = section_view(data, **mods, backend=mpl)
    elif kind == "lyapunov":
        obj = lyapunov_view(*data, hv=hv, backend=mpl)
    elif kind == "backbone":
        obj = backbone_view(*data, hv=hv, backend=mpl)
    elif kind == "spectrum":
        obj = spectrum_view(*data, hv=hv, backend=mpl)
    else:
        raise ValueError(f"kind must be one of {', '.join(VIEWS)}, got {kind!r}")
    obj = obj.opts(backend=mpl, fig_inches=(9, 4.5), aspect=2, title=_title(kind, data))
    buf = io.BytesIO()
    with _EXPORT_LOCK:  # matplotlib draws one figure at a time (it is not thread-safe)
        hv.save(obj, buf, fmt=fmt, backend=mpl)
    out = buf.getvalue()
    if not out:  # never an empty file
        raise RuntimeError(f"hv.save gave no {fmt.upper()} bytes")
    return out


def _title(kind, data) -> str:
    t = TITLES[kind].split(" (click")[0]
    if kind == "section" and data is not None:
        t += f": {data.n_returns} returns"
    return t


# ---- the tab ----------------------------------------------------------------------

class DynamicsView(pn.viewable.Viewer):
    """The tab: four HoloViews panes fed by `hv.streams.Pipe`s (a new run replaces
    the data of the same plot), a duration control, progress, one message per view
    and a download of any view as PNG or SVG (disabled, saying why, while that view
    has nothing to draw)."""

    state = param.ClassSelector(class_=FlangeState)
    active = param.Boolean(default=False, doc="the tab is shown: keep it up to date")
    t_section = param.Number(default=SECTION_SECONDS, bounds=(0.01, 1e5),
                             doc="How long the section, the exponent and the horizon look at "
                                 "the motion [s].")

    def __init__(self, **params):
        super().__init__(**params)
        self._doc = pn.state.curdoc
        self._token = 0
        self._done_key = None
        self._running = False
        self.data = dict.fromkeys(VIEWS)   # the library objects each view shows
        #: why a view has no data, for the download's label (None: it has data)
        self.missing = dict.fromkeys(VIEWS, "not computed yet")
        self._error = None   # the token of a run whose error the status line shows
        self._no_export = False  # matplotlib is missing: no PNG/SVG this session
        self.pipes = {}
        self.panes = {}
        self.progress = pn.indicators.Progress(value=-1, active=True, visible=False,
                                               css_classes=["fd-dyn-progress"],
                                               sizing_mode="stretch_width", height=12)
        self.status = pn.pane.Markdown("", css_classes=["fd-dyn-status"], margin=(0, 10))
        self.notes = {k: pn.pane.Markdown("", css_classes=[f"fd-dyn-{k}-note"], margin=(0, 10))
                      for k in VIEWS}
        self.holders = {k: pn.Column(self.notes[k], css_classes=[f"fd-dyn-{k}"],
                                     sizing_mode="stretch_width") for k in VIEWS}
        self.w_t = pn.widgets.FloatInput.from_param(
            self.param.t_section, name="Section and exponent over [s]", max_width=240,
            css_classes=["fd-dyn-t"], start=None, end=None, stylesheets=[WRAPPED_LABEL])
        self.w_kind = pn.widgets.Select(label="View", options=list(VIEWS), value="section",
                                        max_width=180, css_classes=["fd-dyn-export-kind"])
        self.w_fmt = pn.widgets.Select(label="Format", options=["png", "svg"], value="png",
                                       max_width=150, css_classes=["fd-dyn-export-fmt"])
        self.download = pn.widgets.FileDownload(
            callback=self._export, filename="flangedyn-section.png", label="Download view",
            css_classes=["fd-dyn-download"], max_width=240, margin=(22, 10, 5, 10))
        #: why the last download sent nothing ("" once one is sent or the choice changes)
        self.export_note = pn.pane.Markdown("", css_classes=["fd-dyn-export-note"],
                                            margin=(28, 10, 0, 10))
        for w in (self.w_kind, self.w_fmt):
            w.param.watch(self._filename, "value")
        self._downloadable()
        tile = dict(styles={"flex": "1 1 520px", "min-width": "0"}, sizing_mode="stretch_width")
        self._layout = pn.Column(
            pn.pane.Markdown(
                "What kind of motion the current case is: periodic (the section's returns "
                "fall on a few points), quasi-periodic (closed curves, zero exponent) or "
                "chaotic (a cloud, a positive exponent, a short predictability horizon); how "
                "its frequencies move with the impact energy, and its spectrum. Computed "
                "while this tab is shown; each computation is refused beforehand if it "
                f"would need more than {DYNAMICS_SECONDS:g} s."),
            wrapping_row(self.w_t, self.w_kind, self.w_fmt, self.download, self.export_note),
            self.progress, self.status,
            pn.FlexBox(*[pn.Column(self.holders[k], **tile)
                         for k in ("section", "lyapunov", "backbone", "spectrum")],
                       flex_wrap="wrap", sizing_mode="stretch_width"),
            css_classes=["fd-dynamics"], sizing_mode="stretch_width")
        self.state.param.watch(self._changed, "generation")
        self.param.watch(self._changed, ["active", "t_section"])

    # ---- running ------------------------------------------------------------
    def _key(self):
        return (self.state.generation, float(self.t_section))

    def _changed(self, *_):
        if self.active and self._key() != self._done_key:
            self.refresh()

    def refresh(self):
        """Start computing the current case (a computation still running is dropped
        when it next looks)."""
        st = self.state
        self._token += 1
        token, key = self._token, self._key()
        self._error = None
        try:
            system, initial = st.build()
        except ValueError as e:
            self.status.object = f"**cannot compute:** {e}"
            return
        except Exception as e:  # a bug: said here, never raised into the state's watchers
            log.exception("dynamics: the case could not be built")
            self._error = token
            self.status.object = f"**Dynamics failed:** {type(e).__name__}: {e}"
            return
        result, T = st.result, float(self.t_section)
        self._done_key = key
        self.progress.visible = True
        self.status.object = "starting…"
        threading.Thread(target=self._work, args=(token, system, initial, result, T),
                         daemon=True, name="fd-dynamics").start()

    def _later(self, fn):
        later(self._doc, fn)

    def _say(self, token, text):
        self._later(lambda: token == self._token and self._error != token
                    and setattr(self.status, "object", text))

    def _fail(self, token, text):
        """The run's error in the status line, which `_finish` then leaves."""
        if token != self._token:
            return
        self._error = token
        self._done_key = None  # shown again, the tab tries again
        self.status.object = text

    def _work(self, token, system, initial, result, T):
        try:
            if not _HV:
                self._say(token, "loading the plotting library (once per server)…")
            mods = holoviews()
            if not self.pipes:
                self._later(lambda: self._build(token, mods))
            tasks = self._tasks(system, initial, result, T)
            for i, (kind, cost, t_end, run) in enumerate(tasks, 1):
                if token != self._token:
                    return
                try:
                    if cost is not None:
                        c = cost()
                        if kind == "backbone" and c.seconds > DYNAMICS_SECONDS:
                            raise ValueError(
                                f"its {BACKBONE_POINTS} runs of {t_end:g} s need about "
                                f"{c.seconds:.2g} s of solver work (motion up to "
                                f"{c.frequency_hz:.3g} Hz), over this limit of "
                                f"{DYNAMICS_SECONDS:g} s: a smaller impact or a softer law")
                        # the duration this tab looks over is the field above
                        check_budget(c, t_end, seconds=DYNAMICS_SECONDS, memory=PAGE_MEMORY,
                                     duration="the duration above")
                except ValueError as e:
                    self._later(lambda k=kind, m=str(e): self._refused(token, k, m))
                    continue
                except Exception as e:  # a bug in the estimate: this view's, not the tab's
                    self._view_failed(token, kind, e)
                    continue
                self._say(token, f"computing {i} of {len(tasks)}: the {kind}…")
                t0 = time.perf_counter()
                try:
                    data = run()
                except ValueError as e:
                    self._later(lambda k=kind, m=str(e): self._refused(token, k, m))
                    continue
                except Exception as e:  # this view fails in its place; the next ones go on
                    self._view_failed(token, kind, e)
                    continue
                dt = time.perf_counter() - t0
                self._later(lambda k=kind, d=data, s=dt: self._apply(token, k, d, s))
        except Exception as e:  # before the views (the plotting library, the case)
            log.exception("dynamics failed")
            msg = f"**Dynamics failed:** {type(e).__name__}: {e}"
            self._later(lambda: self._fail(token, msg))
        finally:
            self._later(lambda: self._finish(token))

    def _view_failed(self, token, kind, e):
        """(In the computing thread) ``kind``'s computation raised ``e``: its
        traceback to the log, its error to its note."""
        log.exception("dynamics: the %s failed", kind)
        msg = f"**{kind} failed:** {type(e).__name__}: {e}"
        self._later(lambda: self._failed(token, kind, msg))

    def _tasks(self, system, initial, result, T):
        """(view, its cost estimate or None, the time it covers, the computation)."""
        th_c = initial.theta_dot if initial.theta_dot != 0 else 1.0
        impacts = np.linspace(*BACKBONE_SPAN, BACKBONE_POINTS) * abs(th_c)
        d1, d2 = system.to_delta(initial.u, initial.theta)
        w1, w2 = system.to_delta(initial.u_dot, initial.theta_dot)
        energy = float(system.energy(d1, d2, w1, w2))
        box = {}

        def section():
            box["section"] = poincare(system, initial, T)
            return box["section"]

        def exponent():
            lyap = lyapunov(system, initial, T)
            horizon = predictability_horizon(system, initial, T)
            sec = box.get("section")
            kind = classify(sec, lyap) if sec is not None else None
            return (lyap, horizon, kind)

        def lyap_cost():
            c = lyapunov_cost(system, initial, T)
            h = estimate_cost(system, T, 2001, initial)
            return c._replace(seconds=c.seconds + 2 * h.seconds)
        base = State(initial.u, initial.theta, initial.u_dot, 0.0)
        return [
            ("spectrum", None, 0.0, lambda: (spectrum(result), system.L)),
            ("section", lambda: poincare_cost(system, initial, T), T, section),
            ("lyapunov", lyap_cost, T, exponent),
            ("backbone", lambda: backbone_cost(system, base, impacts), 2.0,
             lambda: (backbone(system, base, impacts), energy)),
        ]

    # ---- applying (on the session's loop) --------------------------------------
    def _build(self, token, mods):
        """The four panes, made once (all or none: a failure leaves no pipe, and the
        next run tries again), or the error in the status line."""
        if self.pipes:  # made meanwhile, for an earlier run
            return
        try:
            pipes, panes = self._make(mods)
        except Exception as e:
            log.exception("dynamics: the views could not be made")
            self._fail(token, f"**Dynamics failed:** the views could not be made: "
                              f"{type(e).__name__}: {e}")
            return
        self.pipes.update(pipes)
        self.panes.update(panes)
        for k in VIEWS:  # one message for the four (held: app/work.py, on_the_loop)
            self.holders[k].objects = [self.notes[k], self.panes[k]]

    def _make(self, mods):
        hv = mods["hv"]
        pipes, panes = {}, {}
        makers = {"section": None,
                  "lyapunov": lambda data: lyapunov_view(*(data or (None, None)), hv=hv),
                  "backbone": lambda data: backbone_view(*(data or (None, None)), hv=hv),
                  "spectrum": lambda data: spectrum_view(*(data or (None, 1.0)), hv=hv)}
        for k, make in makers.items():
            pipe = hv.streams.Pipe(data=self._plotted(k))
            obj = (live_section(pipe, mods) if k == "section"
                   else hv.DynamicMap(make, streams=[pipe]))
            pipes[k] = pipe
            if k == "backbone":
                layer = tap_layer(hv, ["energy_J", "f_hz"])
                self.tap = hv.streams.Tap(source=layer)
                self.tap.add_subscriber(self._tapped)
                obj = (obj * layer).opts(hv.opts.Overlay(
                    responsive=True, height=HEIGHT, title=TITLES["backbone"],
                    legend_position="bottom_right", hooks=[_house("fd-dyn-backbone")],
                    show_grid=True))
            panes[k] = pn.pane.HoloViews(obj, backend="bokeh", sizing_mode="stretch_width",
                                         height=HEIGHT + 10, theme=page_theme())
        return pipes, panes

    def _plotted(self, kind, d=None):
        """What the view's builder takes, from what the tab keeps (or ``d``)."""
        d = self.data[kind] if d is None else d
        if kind == "lyapunov" and d is not None:
            return (d[0], d[1])
        return d

    def _apply(self, token, kind, data, seconds):
        if token != self._token:
            return
        try:
            note = self._note(kind, data)
            if kind in self.pipes:
                self.pipes[kind].send(self._plotted(kind, data))
        except Exception as e:  # drawing it failed: this view's error, in its place
            log.exception("dynamics: the %s could not be drawn", kind)
            self._failed(token, kind, f"**{kind} failed:** {type(e).__name__}: {e}")
            return
        self.data[kind] = data
        self.missing[kind] = None
        self.notes[kind].object = note
        self._downloadable()

    @staticmethod
    def _note(kind, data) -> str:
        note = ""
        if kind == "lyapunov":
            lyap, horizon, cls = data
            hz = ("none within the run (the runs stay together)" if horizon is None
                  else f"{horizon:.4g} s")
            note = (f"λ = {lyap.lambda_per_s:.4g} 1/s (spread {lyap.spread_per_s:.2g}) "
                    f"over {lyap.t_reached:g} s, against {lyap.regular_bound_per_s:.2g} "
                    f"1/s for a regular motion; predictability horizon: {hz}.")
            if cls is not None:
                # the exponent said once: a classification by it states it already
                said = f"exponent {lyap.lambda_per_s:.3g} 1/s" in cls.reason
                note = f"**{cls.kind}**: {cls.reason}" + (
                    f"; predictability horizon: {hz}." if said else ". " + note)
            if lyap.message:
                note += f" ({lyap.message})"
        elif kind == "section":
            note = f"{data.n_returns} returns over {data.result.t[-1]:g} s ({data.method})."
            if not data.result.ok:
                note += f" The run ended {data.result.status}: {data.result.message}."
        elif kind == "backbone":
            bb = data[0]
            bad = [f"θ̇0 = {v:g}: {s}" for v, s in zip(bb.theta_dot0, bb.status) if s != "ok"]
            note = f"{bb.theta_dot0.size} impacts, each run over {bb.t_end:g} s."
            if bad:
                note += " Not ok: " + "; ".join(bad[:3]) + ("…" if len(bad) > 3 else "")
        elif kind == "spectrum":
            note = f"resolution {data[0].resolution_hz:.3g} Hz (the Response tab's run)."
        return note

    def _refused(self, token, kind, message):
        self._nothing(token, kind, f"**{kind} not computed:** {message}", "not computed")

    def _failed(self, token, kind, message):
        self._nothing(token, kind, message, "failed")

    def _nothing(self, token, kind, note, why):
        """``kind`` has no data this run: ``note`` in its place, its plot emptied."""
        if token != self._token:
            return
        self.data[kind] = None
        self.missing[kind] = why
        self.notes[kind].object = note
        self._downloadable()
        if kind in self.pipes:
            try:
                self.pipes[kind].send(None)
            except Exception:  # the note says what went wrong already
                log.exception("dynamics: the %s could not be emptied", kind)

    def _finish(self, token):
        if token != self._token:
            return
        self.progress.visible = False
        if self._error != token:  # an error stays until the next run
            self.status.object = ""

    def _tapped(self, **_):
        """A click on the backbone loads the nearest impact into the current case."""
        bb = self.data["backbone"]
        x = self.tap.x
        if bb is None or x is None:
            return
        e = np.asarray(bb[0].energy_J, dtype=float)
        ok = np.isfinite(e)
        if not ok.any():
            return
        i = int(np.flatnonzero(ok)[np.argmin(np.abs(e[ok] - x))])
        v = float(f"{bb[0].theta_dot0[i]:.12g}")
        changes = {"theta_dot0": v}
        if self.state.spring1_only:
            changes["spring1_only"] = False
        self.state.param.update(**changes)

    # ---- export -------------------------------------------------------------------
    def _filename(self, *_):
        self.download.filename = f"flangedyn-{self.w_kind.value}.{self.w_fmt.value}"
        if not self._no_export:  # (that message stays)
            self.export_note.object = ""
        self._downloadable()

    def _downloadable(self):
        """The download enabled while the chosen view has data; else disabled, its
        label saying why."""
        why = "needs matplotlib" if self._no_export else self.missing[self.w_kind.value]
        self.download.param.update(disabled=why is not None,
                                   label="Download view" + (f" ({why})" if why else ""))

    async def _export(self):
        """The chosen view's file, or `DownloadFailed` (Panel then sends nothing) with
        the reason in `export_note`. Drawn on the solve threads, not on the event
        loop (a first export imports matplotlib: about a second)."""
        kind, fmt = self.w_kind.value, self.w_fmt.value
        data = self._plotted(kind)
        try:
            if data is None:  # (the button is disabled meanwhile)
                raise DownloadFailed(f"nothing to download: the {kind} has no data "
                                     f"({self.missing[kind] or 'not computed'})")
            out = io.BytesIO(await asyncio.wrap_future(SOLVE_POOL.submit(export, kind, data,
                                                                         fmt)))
        except DownloadFailed as e:
            self.export_note.object = f"**no download:** {e}"
            if str(e) == NEEDS_MATPLOTLIB:  # no use trying again: disabled, saying why
                self._no_export = True
                self._downloadable()
            raise
        except Exception as e:
            log.exception("dynamics: the %s export as %s failed", kind, fmt)
            msg = f"{kind} export failed: {type(e).__name__}: {e}"
            self.export_note.object = f"**no download:** {msg}"
            raise DownloadFailed(msg) from None
        self.export_note.object = ""
        return out

    def __panel__(self):
        return self._layout
