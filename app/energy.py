"""Energy: the kinetic energy and each spring's potential energy over time, their sum,
and the same four at the player's instant as bars.

T = ½ (m u̇² + J θ̇²) and V(δi) are computed on the server from the full-precision
result (V with ``system.spring.potential(δ, system.formulation)``); the browser
gets them, like the response, as float32 at the plotted instants.
"""

from __future__ import annotations

import math

import numpy as np
import panel as pn
import param
from bokeh.models import BoxAnnotation, ColumnDataSource, FixedTicker, HoverTool, Range1d

from .mends.kept_stylesheets import LiveHTML
from .plotting import (FIRST, SECOND, THIRD, T_FORMAT, FollowRange, cursor_span, lean, legend,
                       make_figure, set_fonts, set_ticks, ticks)
from .state import FlangeState

MAX_PLOT_POINTS = 4000
TOTAL = "#777777"
#: the bars, left to right: label, source column, colour
BARS = [("T", "T", FIRST), ("V(δ1)", "V1", SECOND), ("V(δ2)", "V2", THIRD),
        ("E", "E", TOTAL)]


def energies(res) -> dict[str, np.ndarray]:
    """T, V(δ1), V(δ2) and E = T + V1 + V2 [J] at the result's instants; for a damped
    system also E + W, W the dampers' work (constant: the energy balance)."""
    s = res.system
    T = s.kinetic_energy(res.u_dot, res.theta_dot)
    V1, V2 = s.potential(res.delta1), s.potential(res.delta2)
    out = {"T": T, "V1": V1, "V2": V2, "E": T + V1 + V2}
    if s.damping > 0:
        out["EW"] = out["E"] + res.damper_work
    return out


class EnergyView(pn.viewable.Viewer):
    """``fd-time-energy``: T, V(δ1), V(δ2) and E over time on the time plots' axis;
    ``fd-energy-bars``: the four at the player's instant."""

    state = param.ClassSelector(class_=FlangeState)
    x_range = param.Parameter(doc="the time plots' shared x range")

    def __init__(self, **params):
        super().__init__(**params)
        self.source = ColumnDataSource(name="fd-src-energy", data={
            k: np.zeros(0, np.float32) for k in ("t", "T", "V1", "V2", "E")})
        # E + W of a damped run: its own source, sent only for a damped run
        self.balance_src = ColumnDataSource(data={"t": [], "EW": []})
        p = make_figure("fd-time-energy", height=230, x_range=self.x_range or Range1d(0, 1),
                        title="energy (E = T + V(δ1) + V(δ2))")
        self.y_follow = FollowRange()
        p.y_range = self.y_follow.range
        lines = [p.line("t", col, source=self.source, color=color, line_width=1.2)
                 for _, col, color in BARS[:3]]
        total = p.line("t", "E", source=self.source, color=TOTAL, line_width=2.5,
                       line_dash="dashed")
        self.balance = p.line("t", "EW", source=self.balance_src, color=TOTAL, line_width=1.5,
                              line_dash="dotted", visible=False)
        legend(p, [("T (kinetic)", lines[0]), ("V(δ1)", lines[1]), ("V(δ2)", lines[2]),
                   ("E", total)], place="above", orientation="horizontal",
               location="top_left")
        p.add_tools(HoverTool(tooltips=[("t", f"@t{T_FORMAT} s"), ("T", "@T J"),
                                        ("V(δ1)", "@V1 J"), ("V(δ2)", "@V2 J"),
                                        ("E", "@E J")], mode="vline", renderers=[total]))
        p.xaxis.axis_label, p.yaxis.axis_label = "t [s]", "energy [J]"
        set_ticks(p)
        self.cursor = cursor_span(p, "fd-cursor-energy")
        self.fig = lean(p)
        # the bars at the player's instant: box annotations (fd-energy-bar-T, …) whose
        # tops the player sets in the browser (a glyph's new data would make Bokeh
        # measure the axes again at every frame)
        b = make_figure("fd-energy-bars", height=230, x_range=Range1d(0, len(BARS)),
                        y_range=Range1d(0, 1), tools="", toolbar_location=None,
                        title="at the cursor", sizing_mode="fixed", width=230)
        self.boxes = []
        for k, (label, col, color) in enumerate(BARS):
            box = BoxAnnotation(left=k + 0.15, right=k + 0.85, bottom=0.0, top=0.0,
                                fill_color=color, fill_alpha=0.85, line_alpha=0,
                                level="overlay", name=f"fd-energy-bar-{col}")
            b.add_layout(box)
            self.boxes.append(box)
        b.xaxis.ticker = FixedTicker(ticks=[k + 0.5 for k in range(len(BARS))])
        b.xaxis.major_label_overrides = {k + 0.5: label for k, (label, _, _) in enumerate(BARS)}
        b.xaxis.minor_tick_line_color = None
        b.yaxis.axis_label = "energy [J]"
        b.yaxis.formatter = ticks()
        b.xgrid.visible = False
        self.bar_fig = b
        self.note = LiveHTML("", css_classes=["fd-energy-note"], sizing_mode="stretch_width",
                                 margin=(0, 10))
        self._layout = pn.Column(
            pn.FlexBox(pn.pane.Bokeh(p, sizing_mode="stretch_width",
                                     styles={"flex": "1 1 420px", "min-width": "300px"}),
                       pn.pane.Bokeh(b, styles={"flex": "0 0 auto"}),
                       flex_wrap="wrap", sizing_mode="stretch_width"),
            self.note, css_classes=["fd-energy"], sizing_mode="stretch_width")

    def update(self, res, generation):
        k = max(1, math.ceil(res.t.size / MAX_PLOT_POINTS))
        e = energies(res)
        f = np.float32
        t = res.t[::k].astype(f)
        self.source.data = {"t": t, **{c: e[c][::k].astype(f) for c in ("T", "V1", "V2", "E")}}
        self.source.tags = [generation]
        if "EW" in e:
            self.balance_src.data = {"t": t, "EW": e["EW"][::k].astype(f)}
        elif len(self.balance_src.data["t"]):
            self.balance_src.data = {"t": [], "EW": []}
        self.balance.visible = "EW" in e
        cols = [e[c] for c in ("T", "V1", "V2", "E")] + ([e["EW"]] if "EW" in e else [])
        self.y_follow.follow(*cols, [0.0])
        lo = min(0.0, *(float(np.nanmin(c)) for c in cols if c.size))
        hi = max(1e-300, *(float(np.nanmax(c)) for c in cols if c.size))
        hi = hi if math.isfinite(hi) else 1.0
        self.bar_fig.y_range.update(start=lo * 1.05, end=hi * 1.05)
        drift = res.energy_drift
        if res.system.damping > 0:
            text = (f"damped: E falls by the dampers' work W; E + W (dotted) stays at E0 within "
                    f"{res.energy_balance_error:.1e} of the energy scale")
        elif math.isfinite(drift):
            text = (f"E stays flat: max |E − E0| / E_scale = {drift:.1e} (the summary's energy "
                    f"drift; E0 = {res.energy0:.4g} J)")
        else:
            text = ""
        self.note.object = f"<span style='font-size:13px'>{text}</span>"

    def present(self, on: bool):
        set_fonts(self.fig, on)
        set_fonts(self.bar_fig, on)

    def __panel__(self):
        return self._layout
