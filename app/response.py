"""One Viewer per figure group. Each draws from FlangeState and updates its
ColumnDataSources in place (figures are built once, so the user's zoom stays)."""

from __future__ import annotations

import html
import math

import numpy as np
import panel as pn
import param
from bokeh.core.properties import value
from bokeh.models import (ColumnDataSource, GlyphRenderer, HoverTool, LabelSet,
                          Legend, LegendItem, Range1d, Slope)
from bokeh.plotting import figure

from flangedyn.analysis import zone_modes
from flangedyn.measured import estimate_damping_ratio, parse_measured_csv
from flangedyn.system import ZONE_NAMES

from .state import FlangeState

#: Okabe–Ito, colour-blind safe: zone I, II, III, IV
ZONE_COLORS = {1: "#0072B2", 2: "#E69F00", 3: "#009E73", 4: "#CC79A7"}
MAX_PLOT_POINTS = 4000
_TOOLS = "pan,wheel_zoom,box_zoom,reset,save"


def _stride(n: int) -> int:
    return max(1, math.ceil(n / MAX_PLOT_POINTS))


def response_source() -> ColumnDataSource:
    """The one data source of the response, shared by the time histories, the
    u–θ plane and the δ1–δ2 plane: one transfer per update."""
    cols = ("t", "u", "theta", "Ltheta", "u_dot", "Ltheta_dot", "delta1", "delta2")
    return ColumnDataSource(name="fd-src-time", data={k: np.zeros(0) for k in cols})


def update_response(src: ColumnDataSource, res, generation: int) -> None:
    # float32 halves the transfer; plots need no more than 7 digits (the CSV and
    # JSON downloads come from the full-precision result on the server)
    k = _stride(res.t.size)
    L = res.system.L
    f = np.float32
    src.data = {"t": res.t[::k].astype(f), "u": res.u[::k].astype(f),
                "theta": res.theta[::k].astype(f), "Ltheta": (L * res.theta[::k]).astype(f),
                "u_dot": res.u_dot[::k].astype(f),
                "Ltheta_dot": (L * res.theta_dot[::k]).astype(f),
                "delta1": res.delta1[::k].astype(f), "delta2": res.delta2[::k].astype(f)}
    src.tags = [generation]


class FollowRange:
    """A Range1d that the server sets to the data's extent at each update, until the
    user zooms or pans it; the reset tool brings it back to the current extent
    (reset_start/reset_end always hold it) and from then on it follows again.

    Server-set, rather than a DataRange1d computed in the browser: a DataRange1d
    changes while the plot paints and so makes every plot paint twice per update."""

    def __init__(self, padding: float = 0.1):
        self.padding = padding
        self.range = Range1d(start=-1.0, end=1.0, reset_start=-1.0, reset_end=1.0)
        self._set = (-1.0, 1.0)  # what the server last put there

    @property
    def user_moved(self) -> bool:
        r = self.range
        return (r.start, r.end) != self._set

    def follow(self, *arrays) -> None:
        lo = hi = None
        for a in arrays:
            a = np.asarray(a, dtype=float)
            a = a[np.isfinite(a)]
            if a.size:
                lo = a.min() if lo is None else min(lo, a.min())
                hi = a.max() if hi is None else max(hi, a.max())
        if lo is None:  # nothing finite to show: leave the view as it is
            return
        span = hi - lo
        pad = self.padding * span if span > 0 else max(abs(lo), 1e-12)
        start, end = float(lo - pad), float(hi + pad)
        moved = self.user_moved
        self.range.update(reset_start=start, reset_end=end)
        if not moved:
            self.range.update(start=start, end=end)
        self._set = (start, end)


def _lean(p):
    """No selection or mute styles on the response plots (they have no selection
    tools): two glyph models fewer per renderer, for every session."""
    for r in p.renderers:
        if isinstance(r, GlyphRenderer):
            r.nonselection_glyph = None
            r.muted_glyph = None
    return p


def _nan_row() -> ColumnDataSource:
    """One NaN point: nothing drawn in the plot, but a row for a legend swatch."""
    return ColumnDataSource(data={"x": [np.nan], "y": [np.nan]})


def _line_proxy(p, renderer, source=None):
    """A stand-in for a line ``renderer`` in a legend: the same look, no data.

    A Bokeh legend redraws itself whenever anything its renderers reference changes,
    the data source included, so a legend pointing at the real line would be rebuilt
    at every step; this one never changes. Hiding it (click) hides the real line."""
    g = renderer.glyph
    proxy = p.line("x", "y", source=source or _nan_row(),
                   line_color=g.line_color, line_width=g.line_width, line_dash=g.line_dash)
    proxy.js_link("visible", renderer, "visible")
    return proxy


def _fig(name, **kw):
    kw.setdefault("tools", _TOOLS)
    kw.setdefault("sizing_mode", "stretch_width")
    p = figure(name=name, **kw)
    p.toolbar.logo = None
    p.title.text_font_size = "12pt"
    return p


class TimeView(pn.viewable.Viewer):
    """u, θ / u̇, θ̇ / δ1, δ2 on one shared time axis, the zones shaded behind them and
    as a strip along the springs plot."""

    state = param.ClassSelector(class_=FlangeState)
    source = param.ClassSelector(class_=ColumnDataSource)

    def __init__(self, **params):
        super().__init__(**params)
        self.src = self.source
        self.zone_src = ColumnDataSource(name="fd-src-zones", data=dict(
            left=[], right=[], color=[], zone=[]))
        self.x_follow = FollowRange(padding=0.0)
        self.x_range = self.x_follow.range
        self.y_follow = []
        figs = []
        specs = [
            ("displacement", ("u", "u [m]", "#000000"), ("Ltheta", "L·θ [m]", "#D55E00"),
             "u, L·θ [m]"),
            ("velocity", ("u_dot", "u̇ [m/s]", "#000000"), ("Ltheta_dot", "L·θ̇ [m/s]", "#D55E00"),
             "u̇, L·θ̇ [m/s]"),
            ("springs", ("delta1", "δ1 [m]", "#D55E00"), ("delta2", "δ2 [m]", "#0072B2"),
             "δ1, δ2 [m]"),
        ]
        for title, s1, s2, ylabel in specs:
            p = _fig(f"fd-time-{title}", height=230 if title == "springs" else 190,
                     x_range=self.x_range,
                     title=f"{title} (θ drawn as L·θ so both share a scale)"
                     if title != "springs" else
                     "spring deformations (+ = tension); strip: the zone, edges at the switches")
            p.extra_y_ranges = {"band": Range1d(0, 1)}
            p.quad(left="left", right="right", bottom=0, top=1, color="color", alpha=0.12,
                   source=self.zone_src, y_range_name="band")
            lines = [p.line("t", col, source=self.src, color=color, line_width=1.0)
                     for col, _, color in (s1, s2)]
            # the y range follows the curves only, not the zone band behind them
            follow = FollowRange()
            p.y_range = follow.range
            self.y_follow.append((follow, (s1[0], s2[0])))
            nan_row = _nan_row()
            p.add_layout(Legend(items=[(label, [_line_proxy(p, r, nan_row)])
                                       for (_, label, _), r in zip((s1, s2), lines)],
                                location="top_right", click_policy="hide"))
            p.yaxis.axis_label = ylabel
            p.add_tools(HoverTool(tooltips=[("t", "@t{0.0000} s"), (s1[1], f"@{s1[0]}"),
                                            (s2[1], f"@{s2[0]}")],
                                  mode="vline", renderers=lines[:1]))
            figs.append(p)
        # the zone along the time axis: a strip at the foot of the springs plot, in
        # the zone colours, its edges the exact switch instants (hover for them)
        springs = figs[2]
        strip = springs.quad(left="left", right="right", bottom=0, top=0.07, color="color",
                             source=self.zone_src, y_range_name="band", line_alpha=0)
        # the legend names all four zones (as the planes show them), with stand-ins
        # that never change (see _line_proxy)
        nan_row = _nan_row()
        swatches = [LegendItem(label=ZONE_NAMES[z], renderers=[springs.scatter(
            "x", "y", source=nan_row, marker="square", size=11, color=ZONE_COLORS[z])])
            for z in (1, 2, 3, 4)]
        springs.add_layout(Legend(items=swatches, location="bottom_left", orientation="horizontal",
                                  title="zone", background_fill_alpha=0.7))
        springs.add_tools(HoverTool(renderers=[strip], tooltips=[
            ("zone", "@zone"), ("from", "@left{0.000000} s"), ("to", "@right{0.000000} s")]))
        for p in figs:
            p.xaxis.axis_label = "t [s]"
        # a measured record overlaid: displacement (u, or θ drawn as L·θ) on the first
        # plot; an acceleration on a plot of its own beside the model's
        self.measured = None  # (quantity, t, values)
        self.meas_src = ColumnDataSource(name="fd-src-measured", data=dict(t=[], y=[]))
        self.meas_renderer = figs[0].line("t", "y", source=self.meas_src, color="#56B4E9",
                                          line_width=1.4, line_dash="dashed", visible=False)
        self.acc_src = ColumnDataSource(name="fd-src-accel", data=dict(t=[], sim=[], meas=[]))
        self.acc_fig = None  # built with the first measured acceleration
        self.upload = pn.widgets.FileInput(accept=".csv", css_classes=["fd-measured-upload"])
        self.upload.param.watch(self._uploaded, "value")
        self.meas_info = pn.pane.HTML(
            "Overlay a measured response: a CSV with the header <code>t</code> and one of "
            "<code>u</code> [m], <code>theta</code> [rad], <code>u_ddot</code> [m/s²], "
            "<code>theta_ddot</code> [rad/s²].", css_classes=["fd-measured-info"],
            sizing_mode="stretch_width")
        self.figures = [_lean(p) for p in figs]
        self._layout = pn.Column(*[pn.pane.Bokeh(f, sizing_mode="stretch_width") for f in self.figures],
                                 pn.Row(self.upload, self.meas_info, sizing_mode="stretch_width"),
                                 css_classes=["fd-time"], sizing_mode="stretch_width")
        self._last = None

    def _accel_figure(self):
        if self.acc_fig is None:
            f = _fig("fd-time-accel", height=190, x_range=self.x_range,
                     title="acceleration: measured vs model")
            ra = f.line("t", "sim", source=self.acc_src, color="#000000")
            rb = f.line("t", "meas", source=self.acc_src, color="#56B4E9", line_dash="dashed")
            f.add_layout(Legend(items=[("model", [ra]), ("measured", [rb])], click_policy="hide"))
            f.xaxis.axis_label = "t [s]"
            self.acc_fig = f
            self._layout.insert(len(self.figures), pn.pane.Bokeh(f, sizing_mode="stretch_width"))
        return self.acc_fig

    def _uploaded(self, event):
        if not event.new:
            return
        try:
            self.measured = parse_measured_csv(event.new)
        except ValueError as e:
            self.meas_info.object = f"<b class='fd-measured-error'>upload: {html.escape(str(e))}</b>"
            return
        if self._last is not None:
            self._overlay(self._last)

    def _overlay(self, res):
        if self.measured is None:
            return
        q, t, x = self.measured
        s = res.system
        est = estimate_damping_ratio(t, x)
        if q in ("u", "theta"):
            self.meas_src.data = {"t": t, "y": x if q == "u" else s.L * x}
            if self.acc_fig is not None:
                self.acc_fig.visible = False
            if not self.meas_renderer.visible:  # its legend entry appears with it
                self.meas_renderer.visible = True
                legend = self.figures[0].legend[0]
                legend.items = [*legend.items, LegendItem(
                    label=value(f"measured {'u' if q == 'u' else 'L·θ'}"),
                    renderers=[_line_proxy(self.figures[0], self.meas_renderer)])]
        else:
            f1 = s.force(res.delta1) + s.damping * res.delta_dot1
            f2 = s.force(res.delta2) + s.damping * res.delta_dot2
            sim = -(f1 + f2) / s.m if q == "u_ddot" else -s.L * (f1 - f2) / s.J
            n = res.t.size
            acc = self._accel_figure()
            self.acc_src.data = {"t": np.concatenate([res.t, t]),
                                 "sim": np.concatenate([sim, np.full(t.size, np.nan)]),
                                 "meas": np.concatenate([np.full(n, np.nan), x])}
            acc.title.text = (f"acceleration {'ü [m/s²]' if q == 'u_ddot' else 'θ̈ [rad/s²]'}"
                                       ": measured vs model")
            acc.yaxis.axis_label = "ü [m/s²]" if q == "u_ddot" else "θ̈ [rad/s²]"
            acc.visible = True
        if est["zeta"] is None:
            zeta = f"no damping estimate: {html.escape(est['reason'])}"
        else:
            try:
                c = s.damping_for_ratio(max(est["zeta"], 0.0))
                ctext = f" (for these springs: c ≈ {c:.4g} N·s/m)"
            except ValueError:
                ctext = ""
            zeta = (f"damping ratio from the decay of {est['peaks']} peaks: "
                    f"<b class='fd-measured-zeta'>ζ ≈ {est['zeta']:.4g}</b>, at "
                    f"{est['f_d_hz']:.4g} Hz{ctext}")
        self.meas_info.object = (f"measured <b>{q}</b>, {t.size} points, "
                                 f"{t[0]:.4g} … {t[-1]:.4g} s; {zeta}")

    def update(self, res, generation):
        self._last = res
        update_response(self.src, res, generation)
        data = self.src.data
        self.x_follow.follow(data["t"])
        for follow, cols in self.y_follow:
            follow.follow(*(data[c] for c in cols))
        if self.measured is not None:
            self._overlay(res)
        edges = [0.0] + [sw.t for sw in res.switches] + [float(res.t[-1]) if res.t.size else 0.0]
        zones = [res.initial_zone] + [sw.to_zone for sw in res.switches]
        self.zone_src.data = {"left": edges[:-1], "right": edges[1:],
                              "color": [ZONE_COLORS[z] for z in zones],
                              "zone": [ZONE_NAMES[z] for z in zones]}
        self.zone_src.tags = [generation]

    def __panel__(self):
        return self._layout


class UThetaView(pn.viewable.Viewer):
    """The u–θ plane: zones shaded, boundaries u = ±Lθ, the trajectory and its start."""

    state = param.ClassSelector(class_=FlangeState)

    source = param.ClassSelector(class_=ColumnDataSource)

    def __init__(self, **params):
        super().__init__(**params)
        self.traj = self.source
        self.start = ColumnDataSource(data=dict(theta=[0.0], u=[0.0]))
        self.wedges = ColumnDataSource(data=dict(xs=[], ys=[], color=[], zone=[]))
        self.labels = ColumnDataSource(data=dict(x=[], y=[], text=[]))
        p = _fig("fd-u-theta-fig", height=380, title="u–θ plane (zones I–IV)",
                 match_aspect=False)
        p.patches("xs", "ys", color="color", alpha=0.18, source=self.wedges, line_alpha=0)
        # the boundaries δ2 = 0 (u = Lθ) and δ1 = 0 (u = −Lθ): lines drawn across
        # the visible frame only, however far the user zooms out (a dashed segment
        # drawn to "far away" costs the browser tens of ms per redraw)
        self.boundaries = [Slope(gradient=g, y_intercept=0.0, line_color="#444444",
                                 line_dash="dashed", name=f"fd-boundary-{k}")
                           for k, g in (("delta2", 1.0), ("delta1", -1.0))]
        for b_ in self.boundaries:
            p.add_layout(b_)
        r = p.line("theta", "u", source=self.traj, color="#000000", line_width=1.0)
        p.scatter("theta", "u", source=self.start, size=9, color="#D55E00")
        p.add_layout(Legend(items=[("start", [p.scatter("x", "y", source=_nan_row(), size=9,
                                                         color="#D55E00")])]))
        p.add_layout(LabelSet(x="x", y="y", text="text", source=self.labels,
                              text_font_size="16pt", text_font_style="bold",
                              text_align="center", text_baseline="middle"))
        self.x_follow, self.y_follow = FollowRange(0.15), FollowRange(0.15)
        p.x_range, p.y_range = self.x_follow.range, self.y_follow.range
        p.xaxis.axis_label = "θ [rad]"
        p.yaxis.axis_label = "u [m]"
        p.legend.location = "bottom_right"
        p.add_tools(HoverTool(tooltips=[("θ", "@theta rad"), ("u", "@u m")], renderers=[r]))
        self.fig = _lean(p)
        self._layout = pn.Column(pn.pane.Bokeh(p, sizing_mode="stretch_width"),
                                 css_classes=["fd-u-theta"], sizing_mode="stretch_width")

    def update(self, res, generation):
        L = res.system.L
        th, u = res.theta, res.u
        self.start.data = {"theta": [res.initial.theta], "u": [res.initial.u]}
        self.x_follow.follow(th, [res.initial.theta])
        self.y_follow.follow(u, [res.initial.u])
        amp = max(np.abs(u).max(initial=0.0), L * np.abs(th).max(initial=0.0), 1e-12)
        big = 1e3 * amp
        b = big / L
        self.wedges.data = {
            "xs": [[0, b, -b], [0, b, b], [0, b, -b], [0, -b, -b]],
            "ys": [[0, big, big], [0, big, -big], [0, -big, -big], [0, -big, big]],
            "color": [ZONE_COLORS[z] for z in (1, 2, 3, 4)], "zone": ["I", "II", "III", "IV"]}
        self.boundaries[0].gradient, self.boundaries[1].gradient = L, -L
        # labels inside each wedge, at the scale of the motion
        tu = max(np.abs(u).max(initial=0.0), 1e-3 * amp)
        tt = max(np.abs(th).max(initial=0.0), 1e-3 * amp / L)
        self.labels.data = {"x": [0, 0.8 * tt, 0, -0.8 * tt], "y": [0.8 * tu, 0, -0.8 * tu, 0],
                            "text": ["I", "II", "III", "IV"]}

    def __panel__(self):
        return self._layout


class DeltaView(pn.viewable.Viewer):
    """The δ1–δ2 plane: quadrants in the zone colours, the trajectory."""

    state = param.ClassSelector(class_=FlangeState)

    source = param.ClassSelector(class_=ColumnDataSource)

    def __init__(self, **params):
        super().__init__(**params)
        self.traj = self.source
        self.quads = ColumnDataSource(data=dict(left=[], right=[], bottom=[], top=[], color=[]))
        self.labels = ColumnDataSource(data=dict(x=[], y=[], text=[]))
        p = _fig("fd-delta-fig", height=380, title="δ1–δ2 plane (quadrants = zones)")
        p.quad(left="left", right="right", bottom="bottom", top="top", color="color",
               alpha=0.18, line_alpha=0, source=self.quads)
        r = p.line("delta1", "delta2", source=self.traj, color="#000000", line_width=1.0)
        p.add_layout(LabelSet(x="x", y="y", text="text", source=self.labels,
                              text_font_size="16pt", text_font_style="bold",
                              text_align="center", text_baseline="middle"))
        self.x_follow, self.y_follow = FollowRange(0.15), FollowRange(0.15)
        p.x_range, p.y_range = self.x_follow.range, self.y_follow.range
        p.xaxis.axis_label = "δ1 [m] (spring 1, + = tension)"
        p.yaxis.axis_label = "δ2 [m] (spring 2, + = tension)"
        p.add_tools(HoverTool(tooltips=[("δ1", "@delta1 m"), ("δ2", "@delta2 m")],
                              renderers=[r]))
        self.fig = _lean(p)
        self._layout = pn.Column(pn.pane.Bokeh(p, sizing_mode="stretch_width"),
                                 css_classes=["fd-delta"], sizing_mode="stretch_width")

    def update(self, res, generation):
        d1, d2 = res.delta1, res.delta2
        self.x_follow.follow(d1)
        self.y_follow.follow(d2)
        amp = max(np.abs(d1).max(initial=0.0), np.abs(d2).max(initial=0.0), 1e-12)
        big = 1e3 * amp
        self.quads.data = {"left": [0, 0, -big, -big], "right": [big, big, 0, 0],
                           "bottom": [0, -big, -big, 0], "top": [big, 0, 0, big],
                           "color": [ZONE_COLORS[z] for z in (1, 2, 3, 4)]}
        a = 0.8 * amp
        self.labels.data = {"x": [a, a, -a, -a], "y": [a, -a, -a, a],
                            "text": ["I", "II", "III", "IV"]}

    def __panel__(self):
        return self._layout


def _fmt(x, unit="", digits=4):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.{digits}g}{(' ' + unit) if unit else ''}"


class SummaryView(pn.viewable.Viewer):
    """Status, solver, zones, switches, frequencies, modes, energy, amplitudes."""

    state = param.ClassSelector(class_=FlangeState)

    def __init__(self, **params):
        super().__init__(**params)
        self.pane = pn.pane.HTML("", css_classes=["fd-summary"], sizing_mode="stretch_width")
        # the zones' modes depend on m, J, L and the springs only: a step of the
        # impact leaves this HTML unchanged, and an unchanged string is not re-sent
        self.modes = pn.pane.HTML("", css_classes=["fd-modes-pane"], sizing_mode="stretch_width")
        self._layout = pn.Column(self.pane, self.modes, sizing_mode="stretch_width")

    def update(self, res, generation):
        info = self.state.info
        s = res.system
        sw = info["switches"]
        sw_text = ", ".join(f"{d['from']}→{d['to']} at {d['t']:.6f} s" for d in sw[:6])
        if len(sw) > 6:
            sw_text += f", … ({len(sw)} in all)"
        fd_ = info["dominant_frequency_hz"]
        notes = info["dominant_frequency_note"]
        rows = []
        modes = zone_modes(s)
        for z, mo in modes.items():
            shapes = "; ".join(f"(u, Lθ) = ({mo.shapes[0, j]:+.3f}, {s.L * mo.shapes[1, j]:+.3f})"
                               for j in range(2))
            rows.append(f"<tr><td style='color:{ZONE_COLORS[z]};font-weight:bold'>{ZONE_NAMES[z]}"
                        f"</td><td>{mo.k1:.4g}</td><td>{mo.k2:.4g}</td>"
                        f"<td>{mo.frequencies_hz[0]:.4g}</td><td>{mo.frequencies_hz[1]:.4g}</td>"
                        f"<td>{shapes}</td></tr>")
        lin = " (linearised at δ = 0)" if any(m.linearised for m in modes.values()) else ""
        mx = info["max_abs"]
        status_color = {"ok": "#1a7f37"}.get(res.status, "#b35900")
        coupled = "uncoupled (J = mL²)" if info["uncoupled"] else "inertially coupled"
        if s.damping > 0:
            energy = (f"<b>damped</b>, c = {s.damping:.4g} N·s/m per spring: "
                      f"{info['damper_work_J']:.4g} J of E0 = {info['energy0_J']:.4g} J "
                      f"dissipated; energy balance E + W − E0 within "
                      f"{info['energy_balance_error']:.1e} (quadrature of the output)")
        else:
            energy = (f"<b>energy drift</b> max|E−E0| / E_scale = {info['energy_drift']:.2e} "
                      f"(E0 = {info['energy0_J']:.4g} J, E_scale = {info['energy_scale_J']:.4g}"
                      " J: the size of the energy in play)")
        self.pane.object = f"""
<div class="fd-summary-body" data-generation="{generation}" style="font-size:14px">
<p><b>Status:</b> <span class="fd-status" style="color:{status_color}">{html.escape(res.status)}</span>
 — {html.escape(res.message)}<br>
<b>Solver:</b> {html.escape(res.solver)}, solve time {res.solve_seconds * 1e3:.3f} ms;
 {energy}<br>
<b>mL²/J</b> = {info['coupling_mL2_over_J']:.4g}: {coupled}<br>
<b>Zones visited:</b> <span class="fd-zones">{' → '.join(info['zones_visited'])}</span>;
 {len(sw)} switches{': ' + sw_text if sw else ''}<br>
<b>Dominant frequency:</b> axial u {_fmt(fd_['u'], 'Hz')} {html.escape(notes['u'])},
 transverse θ {_fmt(fd_['theta'], 'Hz')} {html.escape(notes['theta'])}<br>
<b>Max amplitudes:</b> |u| {_fmt(mx['u'], 'm')}, |θ| {_fmt(mx['theta'], 'rad')},
 |δ1| {_fmt(mx['delta1'], 'm')}, |δ2| {_fmt(mx['delta2'], 'm')}</p>
</div>"""
        self.modes.object = f"""
<table class="fd-modes" style="border-collapse:collapse;font-size:14px" border="1" cellpadding="4">
<tr><th>zone</th><th>k1 [N/m]</th><th>k2 [N/m]</th><th>f1 [Hz]</th><th>f2 [Hz]</th>
<th>mode shapes{lin}</th></tr>
{''.join(rows)}
</table>"""

    def __panel__(self):
        return self._layout
