"""The mechanism: the body drawn where it is, on its two springs drawn as springs.

The picture is of the model itself: a rigid body whose centre O rises by u and which
turns by θ (counter-clockwise, spring 1 on the right at +L goes up), on spring 2 at
−L and spring 1 at +L, both standing on the ground. Motions of a few millimetres
on a metre-long body do not show, so u and θ are drawn multiplied by a stated
factor (automatic, or chosen). A spring is drawn in the tension colour when it is
stretched and in the compression colour when it is squeezed; the zone is named
and coloured above the body; at t = 0 arrows show the impact (the initial velocity
of the two spring ends).

The drawing is made in the browser, frame by frame, by the player
(app/static/player.js) from the response the server sent; the functions here are the
same geometry in Python (the zone pictures of the introduction, the tests), with
the proportions the browser reads from the ``fd-src-mech-info`` source.
"""

from __future__ import annotations

import math

import numpy as np
import panel as pn
import param
from bokeh.models import Arrow, ColumnDataSource, DataRange1d, VeeHead

from flangedyn.analysis import zone_modes
from flangedyn.system import ZONE_NAMES, ZONE_SPRINGS

from .mends.kept_stylesheets import LiveHTML
from .plotting import COMPRESSION, TENSION, ZONE_COLORS, make_figure
from .response import MAX_PLOT_POINTS
from .state import FlangeState

#: the drawing's proportions in units of L, the same picture for every L
GEOMETRY = dict(
    rest=1.0,      # height of O above the ground at rest
    half_w=1.3,    # half the body's length (the springs sit at ±1)
    body_h=0.26,   # the body's thickness
    coils=6,       # zig-zag points each side
    coil_w=0.09,   # half the zig-zag's width
    lead=0.1,      # the straight end at the ground
)
#: the exaggeration a user can choose ("auto" picks one of these per response)
FACTORS = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000)
#: how large the exaggerated motion is drawn: the largest spring deformation a
#: quarter of the spring's length, the largest turn no more than 0.3 rad (17°)
AUTO_STRETCH, AUTO_TURN = 0.25, 0.3

def nice_floor(x: float) -> float:
    """The largest 1, 2 or 5 × 10^k not above ``x`` (``x`` > 0)."""
    e = math.floor(math.log10(x))
    for m in (5, 2, 1):
        if m * 10.0**e <= x * (1 + 1e-12):
            return float(m * 10.0**e) if e < 0 else float(m * 10**e)
    return 10.0**e


def auto_factor(res) -> float:
    """The exaggeration that makes the motion visible without turning the body over."""
    g, L = GEOMETRY, res.system.L
    spring = (g["rest"] - g["body_h"] / 2) * L
    d = max(np.abs(res.delta1).max(initial=0.0), np.abs(res.delta2).max(initial=0.0))
    th = np.abs(res.theta).max(initial=0.0)
    limits = [x for x in (AUTO_STRETCH * spring / d if d > 0 else None,
                          AUTO_TURN / th if th > 0 else None) if x and math.isfinite(x)]
    return nice_floor(min(limits)) if limits else 1.0


def coarse_sampling(res) -> str:
    """A warning when the instants the page has are too few for the fastest natural
    frequency (fewer than 8 a period: the picture moves by jumps, or aliases), else ""."""
    n = min(res.t.size, MAX_PLOT_POINTS)  # what the page plots (and plays)
    if n < 2:
        return ""
    dt = (res.t[-1] - res.t[0]) / (n - 1)
    f = max(float(np.max(m.frequencies_hz)) for m in zone_modes(res.system).values())
    if not (f > 0 and dt * f > 1 / 8):
        return ""
    fix = "shorten the run" if res.t.size >= MAX_PLOT_POINTS else "add output points"
    return (f"sampled every {dt * 1e3:.3g} ms, {1 / (dt * f):.1f} instants per period of the "
            f"{f:.3g} Hz mode: too few to follow it ({fix})")


def _rotate(x, y, phi):
    c, s = math.cos(phi), math.sin(phi)
    return c * x - s * y, s * x + c * y


def pose(u: float, theta: float, L: float, factor: float):
    """O = (0, rest·L + factor·u) and the drawn angle factor·θ."""
    return 0.0, GEOMETRY["rest"] * L + factor * u, factor * theta


def body_outline(u, theta, L, factor):
    """The body's corners (x, y), counter-clockwise from the lower left."""
    ox, oy, phi = pose(u, theta, L, factor)
    hw, hh = GEOMETRY["half_w"] * L, GEOMETRY["body_h"] * L / 2
    pts = [_rotate(x, y, phi) for x, y in ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh))]
    return [ox + x for x, _ in pts], [oy + y for _, y in pts]


def spring_ends(u, theta, L, factor):
    """((ground x, y), (body x, y)) of spring 1 (at +L) and of spring 2 (at −L): the
    upper end is on the body's mid-line, hidden under it."""
    ox, oy, phi = pose(u, theta, L, factor)
    out = []
    for side in (1.0, -1.0):
        x, y = _rotate(side * L, 0.0, phi)
        out.append(((side * L, 0.0), (ox + x, oy + y)))
    return out


def zigzag(ground, top, L):
    """A spring from ``ground`` to ``top``: a straight lead at the ground, the coils,
    a straight end under the body (its half-thickness)."""
    g = GEOMETRY
    (x0, y0), (x1, y1) = ground, top
    dx, dy = x1 - x0, y1 - y0
    length = math.hypot(dx, dy) or 1e-12
    ex, ey = dx / length, dy / length
    nx, ny = -ey, ex
    a = min(g["lead"] * L, 0.3 * length)
    b = max(a, length - g["body_h"] * L / 2)  # the coils end at the body's lower edge
    n = 2 * g["coils"]
    xs, ys = [x0, x0 + a * ex], [y0, y0 + a * ey]
    for k in range(n):
        s = a + (b - a) * (k + 0.5) / n
        w = g["coil_w"] * L * (1 if k % 2 == 0 else -1)
        xs.append(x0 + s * ex + w * nx)
        ys.append(y0 + s * ey + w * ny)
    xs += [x0 + b * ex, x1]
    ys += [y0 + b * ey, y1]
    return xs, ys


def geometry(u, theta, L, factor):
    """Everything the picture draws at one instant: the body's outline and the two
    springs' polylines (spring 1 first)."""
    bx, by = body_outline(u, theta, L, factor)
    springs = [zigzag(g, t, L) for g, t in spring_ends(u, theta, L, factor)]
    return {"body_x": bx, "body_y": by, "springs": springs}


def _svg_path(xs, ys, tx, ty):
    return " ".join(f"{'M' if i == 0 else 'L'}{tx(x):.1f},{ty(y):.1f}"
                    for i, (x, y) in enumerate(zip(xs, ys)))


def zone_picture(zone: int, size: int = 150) -> str:
    """A small SVG of the body in ``zone``: I lifted, III pushed down, II and IV
    turned; each spring in its tension or compression colour, the zone's tint
    behind."""
    t1, t2 = ZONE_SPRINGS[zone]
    d1, d2 = (0.3 if t1 else -0.3), (0.3 if t2 else -0.3)  # exaggerated, in units of L
    u, theta = (d1 + d2) / 2, (d1 - d2) / 2
    L, g = 1.0, GEOMETRY
    geo = geometry(u, theta, L, 1.0)
    span = 2 * (g["half_w"] + 0.15)
    height = 1.75
    scale = size / span
    h = int(round(height * scale))
    tx = lambda x: (x + span / 2) * scale  # noqa: E731
    ty = lambda y: h - (y + 0.12) * scale  # noqa: E731
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {size} {h}" width="{size}" '
             f'height="{h}" role="img" aria-label="zone {ZONE_NAMES[zone]}">',
             f'<rect width="{size}" height="{h}" rx="6" fill="{ZONE_COLORS[zone]}" '
             'fill-opacity="0.18"/>',
             f'<line x1="{tx(-g["half_w"]):.1f}" y1="{ty(0):.1f}" x2="{tx(g["half_w"]):.1f}" '
             f'y2="{ty(0):.1f}" stroke="#333" stroke-width="2"/>']
    for (xs, ys), tension in zip(geo["springs"], (t1, t2)):
        parts.append(f'<path d="{_svg_path(xs, ys, tx, ty)}" fill="none" stroke='
                     f'"{TENSION if tension else COMPRESSION}" stroke-width="2.5" '
                     'stroke-linejoin="round"/>')
    # the body at rest (dashed) and where it is
    rx, ry = body_outline(0.0, 0.0, L, 1.0)
    parts.append(f'<path d="{_svg_path(rx, ry, tx, ty)} Z" fill="none" stroke="#999" '
                 'stroke-dasharray="4 3"/>')
    parts.append(f'<path d="{_svg_path(geo["body_x"], geo["body_y"], tx, ty)} Z" '
                 'fill="#e8e8e8" stroke="#333" stroke-width="1.5"/>')
    parts.append(f'<text x="{size / 2:.1f}" y="18" text-anchor="middle" font-size="16" '
                 f'font-weight="bold" font-family="sans-serif" fill="#222">'
                 f'{ZONE_NAMES[zone]}</text></svg>')
    return "".join(parts)


class MechanismView(pn.viewable.Viewer):
    """The body and its springs at the player's instant (``fd-mechanism``), with the
    exaggeration factor stated and adjustable."""

    state = param.ClassSelector(class_=FlangeState)
    exaggeration = param.Selector(default="auto", objects=["auto", *FACTORS],
                                  doc="u and θ are drawn multiplied by this")

    def __init__(self, **params):
        super().__init__(**params)
        self.info = ColumnDataSource(name="fd-src-mech-info", data=self._info(None))
        empty = {"x": [], "y": []}
        self.body = ColumnDataSource(name="fd-src-mech-body", data=dict(empty))
        self.springs = ColumnDataSource(name="fd-src-mech-springs",
                                        data={"xs": [], "ys": [], "color": []})
        self.text = ColumnDataSource(name="fd-src-mech-text", data={
            "x": [], "y": [], "text": [], "color": [], "bg": [], "align": []})
        self.impact = ColumnDataSource(name="fd-src-mech-impact",
                                       data={"x0": [], "y0": [], "x1": [], "y1": []})
        # each zone's name, colour and which springs are in tension (the browser
        # names and colours the zone at the instant from the zone intervals)
        zones = list(ZONE_SPRINGS)
        self.zone_table = ColumnDataSource(name="fd-src-mech-zones", data={
            "zone": [ZONE_NAMES[z] for z in zones], "color": [ZONE_COLORS[z] for z in zones],
            "s1": [ZONE_SPRINGS[z][0] for z in zones], "s2": [ZONE_SPRINGS[z][1] for z in zones]})
        # the ranges follow one invisible rectangle only (never the moving glyphs: a
        # DataRange1d that follows them would change, and repaint everything, at
        # every frame); match_aspect keeps a turn a rigid turn at any plot width
        self.frame = ColumnDataSource(data={"x": [-1.6, 1.6], "y": [-0.35, 2.05]})
        # no axes and no title in the figure (the heading is HTML above it): a frame's
        # new data makes Bokeh measure a figure's axes and title again
        p = make_figure("fd-mechanism-fig", height=352, tools="", toolbar_location=None,
                        match_aspect=True, min_border=4, x_axis_location=None,
                        y_axis_location=None)
        p.title = None
        frame = p.scatter("x", "y", source=self.frame, alpha=0)
        p.x_range = DataRange1d(renderers=[frame], range_padding=0)
        p.y_range = DataRange1d(renderers=[frame], range_padding=0)
        p.grid.visible = False
        p.outline_line_color = None
        self.ground = ColumnDataSource(data={"x": [], "y": []})
        self.hatch = ColumnDataSource(data={"xs": [], "ys": []})
        p.line("x", "y", source=self.ground, line_color="#333333", line_width=2)
        p.multi_line("xs", "ys", source=self.hatch, line_color="#333333", line_width=1)
        self.rest = ColumnDataSource(data={"x": [], "y": []})
        p.patch("x", "y", source=self.rest, fill_alpha=0, line_color="#999999",
                line_dash="dashed")
        # what moves: on the overlay layer, so that a frame repaints nothing else
        p.multi_line("xs", "ys", source=self.springs, line_color="color", line_width=3,
                     line_join="round", level="overlay")
        p.patch("x", "y", source=self.body, fill_color="#e8e8e8", line_color="#333333",
                line_width=2, level="overlay")
        p.add_layout(Arrow(source=self.impact, x_start="x0", y_start="y0", x_end="x1",
                           y_end="y1", line_width=3, line_color="#222222", level="overlay",
                           end=VeeHead(size=14, fill_color="#222222", line_color="#222222")))
        p.text("x", "y", text="text", source=self.text, text_color="color",
               text_align="align", text_baseline="middle", text_font_size="15px",
               background_fill_color="bg", background_fill_alpha=0.25, level="overlay",
               padding=3)
        p.renderers[-1].glyph.text_font_style = "bold"
        # the tables the player reads but no glyph draws: referenced here so that
        # they are in the page
        p.tags = [self.info, self.zone_table]
        self.fig = p
        # one slim row under the picture: the factor (the title states it too) and
        # what the colours mean
        self.w_factor = pn.widgets.Select.from_param(
            self.param.exaggeration, name="", width=90, height=32, sizing_mode="fixed",
            css_classes=["fd-exaggeration"], margin=(0, 4))
        self.note = LiveHTML("", css_classes=["fd-mechanism-note"],
                                 sizing_mode="stretch_width", margin=(0, 4))
        self.heading = LiveHTML("<b>mechanism</b>", css_classes=["fd-mechanism-title"],
                                    sizing_mode="stretch_width", margin=(2, 10, 0, 10),
                                    styles={"font-size": "16px", "color": "#444"})
        self._auto = 1.0
        self._res = None
        self._L = None
        self._layout = pn.Column(
            self.heading,
            pn.pane.Bokeh(p, sizing_mode="stretch_width"),
            pn.Row(pn.pane.HTML("<span style='font-size:13px;white-space:nowrap'>u, θ drawn ×"
                                "</span>", margin=(6, 0, 0, 10), sizing_mode="fixed", width=90, height=22),
                   self.w_factor, self.note, sizing_mode="stretch_width"),
            css_classes=["fd-mechanism"], name="fd-mechanism", sizing_mode="stretch_width")
        self.param.watch(lambda e: self._set_info(), "exaggeration")

    @property
    def factor(self) -> float:
        return self._auto if self.exaggeration == "auto" else float(self.exaggeration)

    def _info(self, res) -> dict:
        L = 1.0 if res is None else res.system.L
        d1 = d2 = 0.0
        impact = ""
        if res is not None:
            s, i = res.system, res.initial
            d1, d2 = s.to_delta(i.u_dot, i.theta_dot)
            bits = [f"θ̇0 = {i.theta_dot:.3g} rad/s" if i.theta_dot else "",
                    f"u̇0 = {i.u_dot:.3g} m/s" if i.u_dot else ""]
            impact = "impact " + ", ".join(b for b in bits if b) if any(bits) else ""
        return {**{k: [float(v)] for k, v in GEOMETRY.items()}, "L": [float(L)],
                "factor": [float(self.factor if res is not None else 1.0)],
                "v1": [float(d1)], "v2": [float(d2)], "impact": [impact],
                "tension": [TENSION], "compression": [COMPRESSION]}

    def _set_info(self):
        if self._res is None:
            return
        info = self._info(self._res)
        if info != dict(self.info.data):  # most slider steps change none of it
            self.info.data = info
        auto = " (auto)" if self.exaggeration == "auto" else ""
        self.heading.object = f"<b>mechanism (u and θ drawn ×{self.factor:g}{auto})</b>"
        coarse = coarse_sampling(self._res)
        self.note.object = ("<span style='font-size:13px;line-height:1.2'>"
                            f"<span style='color:{TENSION};font-weight:bold'>━ tension</span> "
                            f"<span style='color:{COMPRESSION};font-weight:bold'>━ compression"
                            "</span> · dashed: at rest"
                            + (f"<br><span class='fd-coarse' style='color:#b35900'>{coarse}</span>"
                               if coarse else "") + "</span>")

    def update(self, res, generation):
        self._res = res
        self._auto = auto_factor(res)
        self._set_info()
        L = res.system.L
        if L == self._L:  # the ground and the body at rest are drawn to L only
            return
        self._L = L
        g = GEOMETRY
        w = g["half_w"] * L
        self.frame.data = {"x": [-(g["half_w"] + 0.25) * L, (g["half_w"] + 0.25) * L],
                           "y": [-0.32 * L, (g["rest"] + 1.0) * L]}
        hatch_x = np.linspace(-w, w, 14)
        self.ground.data = {"x": [-w - 0.1 * L, w + 0.1 * L], "y": [0.0, 0.0]}
        self.hatch.data = {"xs": [[x, x - 0.08 * L] for x in hatch_x],
                           "ys": [[0.0, -0.08 * L] for _ in hatch_x]}
        self.rest.data = dict(zip(("x", "y"), body_outline(0.0, 0.0, L, 1.0)))

    def present(self, on: bool):
        self.heading.styles = {"font-size": "17px" if on else "16px", "color": "#444"}
        self.fig.height = 272 if on else 352

    def __panel__(self):
        return self._layout
