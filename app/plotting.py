"""The plotting kit every tab draws with: the figure factory, ranges that follow the
data until the user zooms, legend stand-ins, the one palette and the hover formats.

Figures are built once per session and updated in place (their sources' data, the
ranges' ends), so the user's zoom and the legend's state survive each update.
"""

from __future__ import annotations

import weakref

import numpy as np
from bokeh.core.properties import value
from bokeh.models import (ColumnDataSource, CustomJSHover, CustomJSTickFormatter, GlyphRenderer,
                          Label, Legend, LegendItem, Range1d, Span)
from bokeh.plotting import figure

from flangedyn.palette import FIRST, OKABE_ITO, SECOND, THIRD, ZONE_COLORS  # noqa: F401

#: the palette (Okabe–Ito) and the zones' and curves' colours: the library's, one for
#: the dashboard and the article's figures
C = OKABE_ITO
#: one hue per spring law, wherever laws are drawn side by side
MODEL_COLORS = {"linear": C["black"], "bilinear": C["blue"], "quadratic": C["orange"],
                "cubic": C["green"]}
MEASURED = C["sky"]
#: a spring drawn in tension / in compression (the mechanism, the zone pictures)
TENSION, COMPRESSION = C["vermillion"], C["sky"]
#: the instant being shown: the cursor line in the time plots, the dot on the planes
CURSOR = "#333333"
#: categories without a meaning of their own (e.g. zone sequences): Okabe–Ito, then greys
CATEGORY_COLORS = [C[k] for k in ("blue", "orange", "green", "purple", "sky", "vermillion",
                                  "yellow", "black")] + ["#999999", "#666666", "#BBBBBB",
                                                         "#333333"]

#: hover formats: times on a curve to 0.1 ms, switch instants (exact) to 1 µs
T_FORMAT = "{0.0000}"
SWITCH_T_FORMAT = "{0.000000}"

TOOLS = "pan,wheel_zoom,box_zoom,reset,save"

#: display units: the data stay SI (the browser's sources, the CSV and the JSON); an
#: axis or a tooltip shows a length in mm and an angle in mrad by scaling what it prints
MM = MRAD = 1e3

#: one tick format for every axis: the decimals the tick spacing needs (all ticks of
#: an axis with the same number of them), a true minus sign, exponent notation only
#: for numbers too large or small to read (|x| >= 1e5 or < 1e-3)
_TICK_JS = """
const k = scale;
const step = ticks.length > 1 ? Math.abs(ticks[1] - ticks[0]) * k : Math.abs(tick * k) || 1;
const big = Math.max(...ticks.map((v) => Math.abs(v * k)));
let v = tick * k;
if (Math.abs(v) < step * 1e-6) v = 0;
let s;
if (big >= 1e5 || (big > 0 && big < 1e-3)) {
  const d = Math.max(0, Math.min(6, Math.ceil(Math.log10(big / step) - 1e-9)));
  s = v === 0 ? "0" : v.toExponential(d);
} else {
  s = v.toFixed(Math.max(0, Math.min(9, -Math.floor(Math.log10(step) + 1e-9))));
}
return s.replace("-", "\u2212");
"""


def ticks(scale: float = 1.0) -> CustomJSTickFormatter:
    """The house tick format, printing ``scale`` × the data value (MM, MRAD)."""
    return CustomJSTickFormatter(args={"scale": scale}, code=_TICK_JS)


def scaled_hover(scale: float = 1.0, digits: int = 4) -> CustomJSHover:
    """A tooltip value printed as ``scale`` × the data value, ``digits`` significant."""
    return CustomJSHover(args={"scale": scale, "digits": digits},
                         code="return Number((value * scale).toPrecision(digits)).toString()"
                              ".replace('-', '\u2212')")


def cursor_span(p, name: str) -> Span:
    """The vertical line at the instant shown (``fd-cursor-…``): the player moves it in
    the browser, on the overlay layer, so that a frame repaints no curve."""
    span = Span(location=0.0, dimension="height", line_color=CURSOR, line_width=1.5,
                line_alpha=0.9, level="overlay", name=name)
    p.add_layout(span)
    return span


def cursor_dot(p, name: str) -> Label:
    """The dot at the instant shown on a plane (``fd-cursor-dot-…``): an annotation,
    moved by the player in the browser on the overlay layer. (A glyph would do, but
    a glyph's new data makes Bokeh measure the plot's axes again at every frame.)"""
    dot = Label(x=0.0, y=0.0, text="\u25cf", text_color="#ffffff", text_outline_color=CURSOR,
                text_outline_width=2.5, text_font_size="20px", text_align="center",
                text_baseline="middle", level="overlay", name=name)
    p.add_layout(dot)
    return dot


#: font sizes: the standard ones and, for a projector, presentation mode's
FONTS = {False: dict(ticks="11px", axis="13px", title="12pt", legend="12px"),
         True: dict(ticks="16px", axis="17px", title="17px", legend="16px")}


def set_fonts(p, present: bool) -> None:
    """The figure's tick, axis label, title and legend fonts for ``present`` mode."""
    f = FONTS[bool(present)]
    for ax in (*p.xaxis, *p.yaxis):
        ax.major_label_text_font_size = f["ticks"]
        ax.axis_label_text_font_size = f["axis"]
    if p.title is not None:
        p.title.text_font_size = f["title"]
    for leg in p.legend:
        leg.label_text_font_size = f["legend"]
        leg.title_text_font_size = f["legend"]


def make_figure(name: str, **kw):
    """A figure in the house style: the standard tools, full width, no logo."""
    kw.setdefault("tools", TOOLS)
    kw.setdefault("sizing_mode", "stretch_width")
    p = figure(name=name, **kw)
    p.toolbar.logo = None
    p.title.text_font_size = FONTS[False]["title"]
    return p


def set_ticks(p, x: float = 1.0, y: float = 1.0):
    """The house tick format on ``p``'s axes, printing x × and y × the data (MM, MRAD)."""
    p.xaxis.formatter = ticks(x)
    p.yaxis.formatter = ticks(y)
    return p


def lean(p):
    """No selection or mute styles on ``p``'s renderers (for plots without selection
    tools): two glyph models fewer per renderer, for every session."""
    for r in p.renderers:
        if isinstance(r, GlyphRenderer):
            r.nonselection_glyph = None
            r.muted_glyph = None
    return p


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


def following(p, x: FollowRange | None = None, y: FollowRange | None = None,
              padding: float = 0.1) -> tuple[FollowRange, FollowRange]:
    """Give ``p`` following x and y ranges (new ones unless given); returns them."""
    x = x or FollowRange(padding)
    y = y or FollowRange(padding)
    p.x_range, p.y_range = x.range, y.range
    return x, y


# ---- legends ------------------------------------------------------------------
# A Bokeh legend redraws itself whenever anything its renderers reference changes,
# the data source included, so a legend pointing at the real curves is rebuilt at
# every update. Its entries point at stand-ins instead: the same look, one NaN row
# of data (nothing drawn) that never changes. Hiding a stand-in (a legend click)
# hides the real renderers.

def nan_row() -> ColumnDataSource:
    """One NaN point: nothing drawn, but a row for a legend swatch."""
    return ColumnDataSource(data={"x": [np.nan], "y": [np.nan]})


def stand_in(p, renderer, *also, source: ColumnDataSource | None = None):
    """A renderer that looks like ``renderer`` (a line or a marker), draws nothing,
    and hides ``renderer`` and ``also`` with itself."""
    g = renderer.glyph
    src = source or nan_row()
    if g.__view_model__ == "Line":
        proxy = p.line("x", "y", source=src, line_color=g.line_color,
                       line_width=g.line_width, line_dash=g.line_dash,
                       line_alpha=g.line_alpha)
    else:
        proxy = p.scatter("x", "y", source=src, marker=g.marker, size=g.size,
                          fill_color=g.fill_color, line_color=g.line_color)
    for r in (renderer, *also):
        proxy.js_link("visible", r, "visible")
    return proxy


def swatch(p, color, *, marker: str = "square", size: int = 11, source=None):
    """A legend marker of one colour for something that is not a renderer (a zone)."""
    return p.scatter("x", "y", source=source or nan_row(), marker=marker, size=size,
                     color=color)


def legend(p, items, place: str | None = None, **kw) -> Legend:
    """A legend of ``(label, renderer or [renderers])`` items on stand-ins; clicking an
    entry hides its curves. ``place``: "right" etc. for a legend outside the frame."""
    shared = nan_row()
    entries = []
    for label, rs in items:
        rs = rs if isinstance(rs, (list, tuple)) else [rs]
        # value(): a label is text, never a column of the stand-ins' source
        entries.append(LegendItem(label=value(label) if isinstance(label, str) else label,
                                  renderers=[stand_in(p, *rs, source=shared)]))
    kw.setdefault("click_policy", "hide")
    if place is not None:  # outside the frame: a slim strip, no box
        kw.setdefault("margin", 0)
        kw.setdefault("padding", 2)
        kw.setdefault("border_line_alpha", 0)
        kw.setdefault("background_fill_alpha", 0)
    leg = Legend(items=entries, **kw)
    if place is None:
        p.add_layout(leg)
    else:
        p.add_layout(leg, place)
    return leg


def present_document(doc, on: bool) -> None:
    """Every figure of ``doc`` (a tab's, a study's HoloViews plot) in ``on``
    presentation mode's fonts: the projector's type wherever a figure is shown."""
    from bokeh.models import Plot
    if doc is None:
        return
    # walked from the roots, not the document's index: Panel freezes that index
    # while it builds, so a tab's new figures are not in it yet
    for root in list(doc.roots):
        for p in root.select({"type": Plot}):
            set_fonts(p, on)


#: document -> whether its page is in presentation mode (`keep_presented`)
_PRESENTED: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def keep_presented(doc, mode) -> None:
    """Say that ``doc``'s page is in presentation mode while ``mode.present`` is
    true: figures drawn anew later (a study's, the Dynamics tab's HoloViews plots)
    take its fonts from `presented` in their hook. (``mode`` is held weakly: the
    page's objects hold its document, which must be free to go with the session.)"""
    if doc is not None:
        _PRESENTED[doc] = weakref.ref(mode)


def presented(doc) -> bool:
    """Whether ``doc``'s page is in presentation mode (False if nobody said)."""
    ref = _PRESENTED.get(doc) if doc is not None else None
    mode = ref() if ref is not None else None
    return bool(mode is not None and mode.present)
