"""The Response tab: the time histories, the two phase planes and the summary.

One ColumnDataSource of the response feeds the time histories and both planes (one
transfer per update); every view updates its sources in place, so the figures are
built once and keep the user's zoom.
"""

from __future__ import annotations

import html
import math

import numpy as np
import panel as pn
import param
from bokeh.models import (ColumnDataSource, HoverTool, LabelSet, Legend, LegendItem, Range1d,
                          Slope)

from flangedyn.analysis import zone_modes
from flangedyn.system import ZONE_NAMES, ZONE_SPRINGS

from .measured import MeasuredOverlay
from .numbers import angle, eng, fixed, frequency, length, order, ratio
from .mends.kept_stylesheets import LiveHTML
from .plotting import (FIRST, MM, MRAD, SECOND, SWITCH_T_FORMAT, T_FORMAT, THIRD,
                       ZONE_COLORS, FollowRange, cursor_dot, cursor_span, following, lean, legend,
                       make_figure, nan_row, scaled_hover, set_fonts, set_ticks, swatch)
from .state import FlangeState

MAX_PLOT_POINTS = 4000
#: each zone as the signs of (δ1, δ2) in it
ZONE_SIGNS = {z: tuple(1 if tension else -1 for tension in springs)
              for z, springs in ZONE_SPRINGS.items()}


def response_source() -> ColumnDataSource:
    """The one data source of the response, shared by the time histories, the
    u–θ plane and the δ1–δ2 plane."""
    cols = ("t", "u", "theta", "Ltheta", "u_dot", "Ltheta_dot", "delta1", "delta2")
    return ColumnDataSource(name="fd-src-time", data={k: np.zeros(0) for k in cols})


def update_response(src: ColumnDataSource, res, generation: int) -> None:
    # float32 halves the transfer; plots need no more than 7 digits (the CSV and
    # JSON downloads come from the full-precision result on the server)
    k = max(1, math.ceil(res.t.size / MAX_PLOT_POINTS))
    L = res.system.L
    f = np.float32
    src.data = {"t": res.t[::k].astype(f), "u": res.u[::k].astype(f),
                "theta": res.theta[::k].astype(f), "Ltheta": (L * res.theta[::k]).astype(f),
                "u_dot": res.u_dot[::k].astype(f),
                "Ltheta_dot": (L * res.theta_dot[::k]).astype(f),
                "delta1": res.delta1[::k].astype(f), "delta2": res.delta2[::k].astype(f)}
    src.tags = [generation]


#: the time histories: name, the two curves (column, label, colour), y label, title,
#: the scale the axis prints (the data stay SI: lengths are shown in mm)
TIME_PLOTS = [
    ("displacement", [("u", "u [mm]", FIRST), ("Ltheta", "L·θ [mm]", SECOND)], "u, L·θ [mm]",
     "displacement u and L·θ (one scale)", MM),
    ("velocity", [("u_dot", "u̇ [m/s]", FIRST), ("Ltheta_dot", "L·θ̇ [m/s]", SECOND)],
     "u̇, L·θ̇ [m/s]", "velocity u̇ and L·θ̇ (one scale)", 1.0),
    ("springs", [("delta1", "δ1 [mm]", SECOND), ("delta2", "δ2 [mm]", THIRD)],
     "δ1, δ2 [mm]", "springs δ1, δ2 (+ = tension), zone strip", MM),
]


class TimeView(pn.viewable.Viewer):
    """u, θ / u̇, θ̇ / δ1, δ2 on one shared time axis, the zones shaded behind them and
    as a strip along the springs plot; a measured record over them."""

    state = param.ClassSelector(class_=FlangeState)
    source = param.ClassSelector(class_=ColumnDataSource)

    def __init__(self, **params):
        super().__init__(**params)
        self.zone_src = ColumnDataSource(name="fd-src-zones", data=dict(
            left=[], right=[], color=[], zone=[]))
        self.x_follow = FollowRange(padding=0.0)
        self.y_follow = []  # (FollowRange, columns it follows)
        self.figures = [self._plot(*spec) for spec in TIME_PLOTS]
        self._zone_strip(self.figures[2])
        for p in self.figures:
            p.xaxis.axis_label = "t [s]"
            lean(p)
        self.measured = MeasuredOverlay(figure=self.figures[0], x_range=self.x_follow.range,
                                        state=self.state)
        self._layout = pn.Column(*[pn.pane.Bokeh(f, sizing_mode="stretch_width")
                                   for f in self.figures], self.measured,
                                 css_classes=["fd-time"], sizing_mode="stretch_width")

    def _plot(self, name, curves, ylabel, title, scale):
        p = make_figure(f"fd-time-{name}", height=250 if name == "springs" else 210,
                        x_range=self.x_follow.range, title=title)
        p.extra_y_ranges = {"band": Range1d(0, 1)}
        p.quad(left="left", right="right", bottom=0, top=1, color="color", alpha=0.12,
               source=self.zone_src, y_range_name="band")
        lines = [p.line("t", col, source=self.source, color=color, line_width=1.0)
                 for col, _, color in curves]
        # the y range follows the curves only, not the zone band behind them
        follow = FollowRange()
        p.y_range = follow.range
        self.y_follow.append((follow, [col for col, _, _ in curves]))
        # the legend above the frame, never over the curves
        legend(p, [(label, r) for (_, label, _), r in zip(curves, lines)], place="above",
               location="top_left", orientation="horizontal")
        p.yaxis.axis_label = ylabel
        set_ticks(p, 1.0, scale)
        hover = scaled_hover(scale)
        p.add_tools(HoverTool(tooltips=[("t", f"@t{T_FORMAT} s"),
                                        *[(label, f"@{col}{{custom}}") for col, label, _ in curves]],
                              formatters={f"@{col}": hover for col, _, _ in curves},
                              mode="vline", renderers=lines[:1]))
        # the instant the player shows
        cursor_span(p, f"fd-cursor-{name}")
        return p

    def _zone_strip(self, p):
        """The zone along the time axis: a strip at the foot of ``p`` in the zone
        colours, its edges the exact switch instants (hover for them); the legend
        names all four zones, as the planes show them."""
        strip = p.quad(left="left", right="right", bottom=0, top=0.07, color="color",
                       source=self.zone_src, y_range_name="band", line_alpha=0)
        row = nan_row()
        swatches = [LegendItem(label=ZONE_NAMES[z], renderers=[swatch(p, c, source=row)])
                    for z, c in ZONE_COLORS.items()]
        # below the frame: a legend inside it covered the curves
        p.add_layout(Legend(items=swatches, location="top_left", orientation="horizontal",
                            title="zone", title_location="left", margin=0, padding=2,
                            border_line_alpha=0), "below")
        p.add_tools(HoverTool(renderers=[strip], tooltips=[
            ("zone", "@zone"), ("from", f"@left{SWITCH_T_FORMAT} s"),
            ("to", f"@right{SWITCH_T_FORMAT} s")]))

    def present(self, on: bool):
        """Presentation mode's larger type (or the standard back)."""
        for p in self.figures:
            set_fonts(p, on)

    def update(self, res, generation):
        update_response(self.source, res, generation)
        data = self.source.data
        self.x_follow.follow(data["t"])
        for follow, cols in self.y_follow:
            follow.follow(*(data[c] for c in cols))
        self.measured.update(res)
        edges = [0.0] + [sw.t for sw in res.switches] + [float(res.t[-1]) if res.t.size else 0.0]
        zones = [res.initial_zone] + [sw.to_zone for sw in res.switches]
        self.zone_src.data = {"left": edges[:-1], "right": edges[1:],
                              "color": [ZONE_COLORS[z] for z in zones],
                              "zone": [ZONE_NAMES[z] for z in zones]}
        self.zone_src.tags = [generation]

    def __panel__(self):
        return self._layout


class PhaseView(pn.viewable.Viewer):
    """A plane of two response columns with the four zones shaded and labelled.

    ``plane(system, δ1, δ2)`` gives the plane's (x, y) of spring deformations: the
    zones, quadrants in (δ1, δ2), are drawn through it, and so are the boundaries
    δ1 = 0 and δ2 = 0 when ``boundaries`` is set."""

    state = param.ClassSelector(class_=FlangeState)
    source = param.ClassSelector(class_=ColumnDataSource)
    x = param.Tuple(default=("x", "x", ""), length=3,
                    doc="column (of the source and the Result), symbol, unit: horizontal")
    y = param.Tuple(default=("y", "y", ""), length=3, doc="the same, vertical")
    plane = param.Callable(doc="(system, δ1, δ2) -> (x, y)")
    title = param.String()
    axis_labels = param.Tuple(default=("", ""), length=2)
    css = param.String(doc="the css class and the figure's name: fd-{css}, fd-{css}-fig")
    boundaries = param.Boolean(default=False, doc="draw δ1 = 0 and δ2 = 0 as dashed lines")
    start_marker = param.Boolean(default=False, doc="mark the initial state")
    scales = param.Tuple(default=(1.0, 1.0), length=2,
                         doc="what the axes and tooltips print per unit of the (SI) data")
    cursor = param.Boolean(default=False,
                           doc="the player's instant (app/player.py): a dot on the curve")

    def __init__(self, **params):
        super().__init__(**params)
        self.zones = ColumnDataSource(data=dict(xs=[], ys=[], color=[]))
        self.labels = ColumnDataSource(data=dict(x=[], y=[], text=[]))
        p = make_figure(f"fd-{self.css}-fig", height=416, title=self.title)
        p.patches("xs", "ys", color="color", alpha=0.18, source=self.zones, line_alpha=0)
        # the boundaries as lines across the visible frame only, however far the
        # user zooms out (a dashed segment drawn to "far away" is slow to paint)
        self.lines = [Slope(gradient=0.0, y_intercept=0.0, line_color="#444444",
                            line_dash="dashed", name=f"fd-boundary-{k}")
                      for k in ("delta1", "delta2")] if self.boundaries else []
        for line in self.lines:
            p.add_layout(line)
        (xc, xs, xu), (yc, ys, yu) = self.x, self.y
        r = p.line(xc, yc, source=self.source, color=FIRST, line_width=1.0)
        # the start and the player's instant, named in the title (a legend in the
        # frame would cover the curve)
        marks = []
        if self.start_marker:
            self.start = ColumnDataSource(data={xc: [0.0], yc: [0.0]})
            p.scatter(xc, yc, source=self.start, size=9, color=SECOND)
            marks.append("● start")
        if self.cursor:
            cursor_dot(p, f"fd-cursor-dot-{self.css}")
            marks.append("○ now")
        if marks:
            p.title.text = f"{self.title}  {'  '.join(marks)}"
        p.add_layout(LabelSet(x="x", y="y", text="text", source=self.labels,
                              text_font_size="16pt", text_font_style="bold",
                              text_align="center", text_baseline="middle"))
        self.x_follow, self.y_follow = following(p, padding=0.15)
        p.xaxis.axis_label, p.yaxis.axis_label = self.axis_labels
        set_ticks(p, *self.scales)
        p.add_tools(HoverTool(tooltips=[(xs, f"@{xc}{{custom}} {xu}"),
                                        (ys, f"@{yc}{{custom}} {yu}")],
                              formatters={f"@{xc}": scaled_hover(self.scales[0]),
                                          f"@{yc}": scaled_hover(self.scales[1])},
                              renderers=[r]))
        self.fig = lean(p)
        self._layout = pn.Column(pn.pane.Bokeh(p, sizing_mode="stretch_width"),
                                 css_classes=[f"fd-{self.css}"], sizing_mode="stretch_width")

    def update(self, res, generation):
        s = res.system
        xs, ys = getattr(res, self.x[0]), getattr(res, self.y[0])
        amp = max(np.abs(res.delta1).max(initial=0.0), np.abs(res.delta2).max(initial=0.0),
                  1e-12)
        # each axis spans at least a third of what the motion's spring deformations
        # give it through the plane: a motion flat on one axis (linear springs, pure
        # rotation: u = 0) gets an axis that shows the zones, not one of ±1e-12 m
        box = [self.plane(s, a * amp, b * amp) for a in (-1, 1) for b in (-1, 1)]
        gx = max(abs(float(x)) for x, _ in box) / 3
        gy = max(abs(float(y)) for _, y in box) / 3
        if self.start_marker:
            x0, y0 = getattr(res.initial, self.x[0]), getattr(res.initial, self.y[0])
            self.start.data = {self.x[0]: [x0], self.y[0]: [y0]}
            self.x_follow.follow(xs, [x0], [-gx, gx])
            self.y_follow.follow(ys, [y0], [-gy, gy])
        else:
            self.x_follow.follow(xs, [-gx, gx])
            self.y_follow.follow(ys, [-gy, gy])
        # each zone's quadrant of (δ1, δ2), far beyond the motion, through the plane
        big = 1e3 * amp
        corners = [(0, 0), (1, 0), (1, 1), (0, 1)]
        shapes = [self.plane(s, np.array([big * s1 * a for a, _ in corners]),
                             np.array([big * s2 * b for _, b in corners]))
                  for s1, s2 in ZONE_SIGNS.values()]
        self.zones.data = {"xs": [list(px) for px, _ in shapes],
                           "ys": [list(py) for _, py in shapes],
                           "color": [ZONE_COLORS[z] for z in ZONE_SIGNS]}
        for line, along in zip(self.lines, ((0.0, 1.0), (1.0, 0.0))):  # δ1 = 0, δ2 = 0
            dx, dy = self.plane(s, *along)
            line.gradient = dy / dx  # a plane with boundaries has no vertical one
        # a label inside each zone and inside the visible frame: the centre of the
        # part of the zone the frame shows (the frame holds the origin, where the
        # four zones meet, so each zone has a part in it)
        xr, yr = self.x_follow.range, self.y_follow.range
        frame = (xr.start, xr.end, yr.start, yr.end)
        where = [_centre(_clip(list(zip(px, py)), frame)) for px, py in shapes]
        self.labels.data = {"x": [float(x) for x, _ in where], "y": [float(y) for _, y in where],
                            "text": [ZONE_NAMES[z] for z in ZONE_SIGNS]}

    def present(self, on: bool):
        set_fonts(self.fig, on)
        self.fig.height = 336 if on else 416  # the mechanism's picture and its row below

    def __panel__(self):
        return self._layout


def _clip(poly, frame):
    """The convex polygon ``poly`` [(x, y)] cut to the rectangle (x0, x1, y0, y1)
    (Sutherland–Hodgman)."""
    x0, x1, y0, y1 = frame
    edges = [(lambda p: p[0] >= x0, lambda a, b: _cut(a, b, 0, x0)),
             (lambda p: p[0] <= x1, lambda a, b: _cut(a, b, 0, x1)),
             (lambda p: p[1] >= y0, lambda a, b: _cut(a, b, 1, y0)),
             (lambda p: p[1] <= y1, lambda a, b: _cut(a, b, 1, y1))]
    out = [(float(x), float(y)) for x, y in poly]
    for inside, cut in edges:
        pts, out = out, []
        for k, b in enumerate(pts):
            a = pts[k - 1]
            if inside(b):
                if not inside(a):
                    out.append(cut(a, b))
                out.append(b)
            elif inside(a):
                out.append(cut(a, b))
    return out


def _cut(a, b, axis, v):
    w = (v - a[axis]) / (b[axis] - a[axis])
    return (a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]))


def _centre(poly):
    """The centroid of a polygon [(x, y)] (its mean point if it has no area)."""
    if not poly:
        return (0.0, 0.0)
    x, y = np.array(poly).T
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    area = cross.sum() / 2
    if abs(area) < 1e-300:
        return (float(x.mean()), float(y.mean()))
    return (float(((x + np.roll(x, -1)) * cross).sum() / (6 * area)),
            float(((y + np.roll(y, -1)) * cross).sum() / (6 * area)))


def _u_theta(system, delta1, delta2):
    u, theta = system.from_delta(delta1, delta2)
    return theta, u


#: the two phase planes: one PhaseView each
PLANES = {
    "u-theta": dict(x=("theta", "θ", "mrad"), y=("u", "u", "mm"), plane=_u_theta,
                    title="u–θ plane (zones I–IV)", axis_labels=("θ [mrad]", "u [mm]"),
                    css="u-theta", boundaries=True, start_marker=True, scales=(MRAD, MM)),
    "delta": dict(x=("delta1", "δ1", "mm"), y=("delta2", "δ2", "mm"),
                  plane=lambda system, d1, d2: (d1, d2),
                  title="δ1–δ2 plane (quadrants = zones)",
                  axis_labels=("δ1 [mm] (spring 1, + = tension)",
                               "δ2 [mm] (spring 2, + = tension)"),
                  css="delta", scales=(MM, MM)),
}


def _hz(f) -> str:
    """A frequency with two decimals, as in the mode table ("—" when there is none)."""
    return "—" if f is None or not math.isfinite(f) else frequency(f)


def _predictability(info: dict) -> str:
    """The summary's predictability line, when the library reports a horizon (absent
    or None: not computed, or never lost within the run)."""
    h = info.get("predictability_horizon_s")
    if not isinstance(h, (int, float)) or not math.isfinite(h):
        return ""
    return (f"<br><b>Predictability:</b> <span class='fd-predictability'>predictable for "
            f"~{h:.2g} s; after that only statistically meaningful</span>")


class SummaryView(pn.viewable.Viewer):
    """Status, solver, zones, switches, frequencies, modes, energy, amplitudes."""

    state = param.ClassSelector(class_=FlangeState)
    details_shown = param.Boolean(default=False, doc="the Details card is unfolded: its "
                                  "text follows each result (folded, it is left as it was)")
    compact = param.Boolean(default=False, doc="presentation mode: the zones, frequencies and "
                            "amplitudes only; the solver details and the mode table folded away")

    def __init__(self, **params):
        super().__init__(**params)
        # the details fold away in compact mode (a class on the pane, no new HTML)
        self.pane = LiveHTML("", css_classes=["fd-summary"], sizing_mode="stretch_width",
                             stylesheets=[":host(.fd-compact) .fd-summary-body "
                                          "{font-size: 17px !important}"])
        # the zones' modes depend on m, J, L and the springs only: a step of the
        # impact leaves this HTML unchanged, and an unchanged string is not re-sent
        self.modes = LiveHTML("", css_classes=["fd-modes-pane"], sizing_mode="stretch_width")
        # how it was computed and checked: the solver, the energy formula, the switch
        # instants (app/dashboard.py folds it in a card under the summary)
        self.details = LiveHTML("", css_classes=["fd-details"], sizing_mode="stretch_width")
        self._layout = pn.Column(self.pane, self.details, self.modes, sizing_mode="stretch_width")
        self._shown = None  # the (result, generation) on show
        self._details = None  # the Details card's text of the last result
        # refused values: the status line says the result shown is stale (until a
        # new result is drawn). A pending request changes nothing here: the badge
        # above says "computing" if it takes long (app/dashboard.py)
        self.state.param.watch(self._freshness_changed, "freshness")

    def _freshness_changed(self, event):
        if self._shown and event.new == "stale":
            self.update(*self._shown)

    def update(self, res, generation):
        self._shown = (res, generation)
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
            # fixed decimals, never "−0.000" (app/numbers.py)
            shapes = "; ".join(f"(u, Lθ) = ({fixed(mo.shapes[0, j])}, "
                               f"{fixed(s.L * mo.shapes[1, j])})" for j in range(2))
            rows.append(f"<tr><td style='color:{ZONE_COLORS[z]};font-weight:bold'>{ZONE_NAMES[z]}"
                        f"</td><td>{eng(mo.k1, 'N/m')}</td><td>{eng(mo.k2, 'N/m')}</td>"
                        f"<td>{fixed(mo.frequencies_hz[0], 2)}</td>"
                        f"<td>{fixed(mo.frequencies_hz[1], 2)}</td>"
                        f"<td>{shapes}</td></tr>")
        lin = " (linearised at δ = 0)" if any(m.linearised for m in modes.values()) else ""
        mx = info["max_abs"]
        status_color = {"ok": "#1a7f37"}.get(res.status, "#b35900")
        status = res.status
        if self.state.freshness == "stale":  # never "ok" for values that were not run
            status, status_color = "stale: not run", "#6e4b00"
        coupled = "uncoupled (J = mL²)" if info["uncoupled"] else "inertially coupled"
        # plain words first (what a class reads off the screen); how it was computed
        # and checked in the Details card below it
        if s.damping > 0:
            energy = (f"damped: {eng(info['damper_work_J'], 'J')} of the impact's "
                      f"{eng(info['energy0_J'], 'J')} taken by the dampers")
            check = (f"<b>Energy balance:</b> damped, c = {eng(s.damping, 'N·s/m')} per "
                     f"spring; E + W − E0 within {info['energy_balance_error']:.1e} "
                     f"(quadrature of the output)")
        else:
            energy = f"conserved to {order(info['energy_drift'])}"
            check = (f"<b>Energy drift:</b> max|E−E0| / E_scale = {info['energy_drift']:.2e} "
                     f"(E0 = {eng(info['energy0_J'], 'J')}, E_scale = "
                     f"{eng(info['energy_scale_J'], 'J')}: the size of the energy in play)")
        why = "" if res.status == "ok" else f" — {html.escape(res.message)}"
        self.pane.object = f"""
<div class="fd-summary-body" data-generation="{generation}" style="font-size:14px">
<p><b>Zones visited:</b> <span class="fd-zones">{' → '.join(info['zones_visited'])}</span>,
 {len(sw)} switch{'' if len(sw) == 1 else 'es'} between them<br>
<b>Frequencies:</b> axial u {_hz(fd_['u'])}, transverse θ {_hz(fd_['theta'])}<br>
<b>Largest amplitudes:</b> |u| {length(mx['u'])}, |θ| {angle(mx['theta'])},
 |δ1| {length(mx['delta1'])}, |δ2| {length(mx['delta2'])}<br>
<b>Energy:</b> <span class="fd-energy">{energy}</span>{_predictability(info)}<br>
<b>Result:</b> <span class="fd-status" style="color:{status_color}">{html.escape(status)}</span>{why}</p>
</div>"""
        freq_notes = "".join(f"<br>{label}: {html.escape(notes[k])}" for k, label in
                             (("u", "axial u"), ("theta", "transverse θ")) if notes.get(k))
        self._details = f"""
<div class="fd-details-body" style="font-size:14px">
<p><b>Solver:</b> {html.escape(res.solver)}, solve time {res.solve_seconds * 1e3:.3f} ms —
 {html.escape(res.message)}<br>
{check}<br>
<b>mL²/J</b> = {ratio(info['coupling_mL2_over_J'])}: {coupled}<br>
<b>Switches:</b> {sw_text or 'none'}<br>
<b>Frequencies</b> (the dominant peak of each spectrum){freq_notes}</p>
</div>"""
        if self.details_shown:  # folded: sent when unfolded (a step changes one pane less)
            self.details.object = self._details
        self.modes.object = f"""
<table class="fd-modes" style="border-collapse:collapse;font-size:14px" border="1" cellpadding="4">
<tr><th>zone</th><th>k1</th><th>k2</th><th>f1 [Hz]</th><th>f2 [Hz]</th>
<th>mode shapes{lin}</th></tr>
{''.join(rows)}
</table>"""

    @param.depends("details_shown", watch=True)
    def _details_unfolded(self):
        if self.details_shown and self._details is not None:
            self.details.object = self._details

    @param.depends("compact", watch=True)
    def _compact(self):
        self.pane.css_classes = ["fd-summary", *(["fd-compact"] if self.compact else [])]
        self.modes.visible = not self.compact

    def present(self, on: bool):
        self.compact = on

    def __panel__(self):
        return self._layout
