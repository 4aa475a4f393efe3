"""The "Compare" view: every spring law and both formulations on the current m, J,
L and impact, with the difference from the linear case. The laws overlaid are
chosen (the linear reference and the current law first: two or three curves read
from the back of a room, six do not); the table lists them all, in mm and mrad,
and the linear reference's stiffness is stated with how it was chosen.

The current model keeps the coefficients set in the sidebar; the other laws use
the article's values. Recomputed when the tab is shown and, while it is shown,
whenever a control changes. A comparison refused (over the page's budget) or failed
says so in the info line (a failure's traceback goes to the server's log).
"""

from __future__ import annotations

import html
import logging
from functools import partial

import numpy as np
import panel as pn
import param
from bokeh.models import ColumnDataSource

from flangedyn import FORMULATIONS, SPRING_MODELS, System, estimate_cost, make_spring
from flangedyn.compare import compare_laws, difference_from_linear
from flangedyn.limits import PAGE_MEMORY, PAGE_SECONDS, check_budget

from .numbers import MM, MRAD, eng, fixed
from .plotting import (MODEL_COLORS, FollowRange, following, legend, make_figure, presented,
                       set_fonts, set_ticks)
from .state import FlangeState
from .work import beside_the_loop

log = logging.getLogger("flangedyn.app")

#: label -> (colour, dash): one hue per law, dashed for load-curve
STYLE = {
    "linear": (MODEL_COLORS["linear"], "solid"),
    "bilinear": (MODEL_COLORS["bilinear"], "solid"),
    "quadratic (paper)": (MODEL_COLORS["quadratic"], "solid"),
    "quadratic (load-curve)": (MODEL_COLORS["quadratic"], "dashed"),
    "cubic (paper)": (MODEL_COLORS["cubic"], "solid"),
    "cubic (load-curve)": (MODEL_COLORS["cubic"], "dashed"),
}
MAX_POINTS = 4001  # per case: six cases share one transfer


#: the table's and the plots' look: readable headers, numbers never broken in two (a
#: phone scrolls the table inside its box), larger type in presentation mode
TABLE_CSS = """
.fd-compare-scroll { overflow-x: auto; max-width: 100%; }
table.fd-compare-table { border-collapse: collapse; font-size: 14px; }
.fd-compare-table th, .fd-compare-table td { padding: 3px 10px; text-align: right;
  white-space: nowrap; border-bottom: 1px solid #e5e5e5; font-variant-numeric: tabular-nums; }
.fd-compare-table th { border-bottom: 2px solid #999; vertical-align: bottom; }
.fd-compare-table th:first-child, .fd-compare-table td:first-child { text-align: left; }
.fd-compare-table tr.fd-shown td:first-child { font-weight: bold; }
.fd-compare-reference { margin: 4px 0 8px 0; font-size: 14px; }
:host-context(body.fd-present) table.fd-compare-table,
:host-context(body.fd-present) .fd-compare-reference { font-size: 20px; }
"""
#: the figures' heights: frames of about 195 px under a legend strip, readable from
#: the back of a room
PLOT_HEIGHT = 290


def law_label(model: str, formulation: str) -> str:
    """The Compare label of a model in a formulation ("bilinear", "cubic (paper)")."""
    return model if model in ("linear", "bilinear") else f"{model} ({formulation})"


def default_laws(model: str, formulation: str) -> list[str]:
    """What is overlaid first: the linear reference and the current law (with
    bilinear when the current law is the linear one: the lesson of the article)."""
    current = law_label(model, formulation)
    return ["linear", "bilinear" if current == "linear" else current]


class CompareView(pn.viewable.Viewer):
    state = param.ClassSelector(class_=FlangeState)
    active = param.Boolean(default=False, doc="the tab is shown: keep it up to date")

    def __init__(self, **params):
        super().__init__(**params)
        self._doc = pn.state.curdoc  # the page's: its presentation mode (`presented`)
        self.keys = list(STYLE)
        cols = {"t": np.zeros(0)}
        for i in range(len(self.keys)):
            for c in ("u", "Lth", "du", "dLth"):
                cols[f"{c}{i}"] = np.zeros(0)
        self.src = ColumnDataSource(name="fd-src-compare", data=cols)
        h = PLOT_HEIGHT
        self.f_u = make_figure("fd-compare-u", height=h, title="axial displacement u(t)")
        self.f_th = make_figure("fd-compare-theta", height=h,
                                title="rotation, drawn as L·θ(t)")
        self.f_du = make_figure(
            "fd-compare-du", height=h,
            title="difference from the linear case (thick: u − u_lin, thin: L·(θ − θ_lin))")
        self.f_plane = make_figure("fd-compare-plane", height=440,
                                   title="u–θ plane (drawn as u vs L·θ)")
        self.figures = (self.f_u, self.f_th, self.f_du, self.f_plane)
        t_range = FollowRange(padding=0.0)

        def cols(*kinds):
            return [f"{k}{i}" for k in kinds for i in range(len(self.keys))]
        #: (range, the columns it follows)
        self.follow = [(t_range, ["t"])]
        for f, kinds in ((self.f_u, ("u",)), (self.f_th, ("Lth",)),
                         (self.f_du, ("du", "dLth"))):
            self.follow.append((following(f, x=t_range)[1], cols(*kinds)))
        plane_x, plane_y = following(self.f_plane)
        self.follow += [(plane_x, cols("Lth")), (plane_y, cols("u"))]
        legends = {f: [] for f in self.figures}
        #: law -> its renderers on every figure (shown or hidden with the law)
        self.renderers = {key: [] for key in self.keys}
        for i, key in enumerate(self.keys):
            color, dash = STYLE[key]
            kw = dict(source=self.src, color=color, line_dash=dash, line_width=2)
            for f, x, y in ((self.f_u, "t", f"u{i}"), (self.f_th, "t", f"Lth{i}"),
                            (self.f_plane, f"Lth{i}", f"u{i}")):
                r = f.line(x, y, **kw)
                self.renderers[key].append(r)
                legends[f].append((key, r))
            if key != "linear":
                r1 = self.f_du.line("t", f"du{i}", **kw)
                r2 = self.f_du.line("t", f"dLth{i}", **{**kw, "line_width": 1, "alpha": 0.6})
                self.renderers[key] += [r1, r2]
                legends[self.f_du].append((key, [r1, r2]))
        # the legends above the frames, never over the curves (as Response's): only
        # the laws shown are listed, on one line
        self.legends = {}
        for f, items in legends.items():
            leg = legend(f, items, place="above", location="top_left",
                         orientation="horizontal", label_text_font_size="11pt")
            self.legends[f] = leg
        for f in (self.f_u, self.f_th, self.f_du):
            f.xaxis.axis_label = "t [s]"
            set_ticks(f, 1.0, MM)
        set_ticks(self.f_plane, MM, MM)
        self.f_u.yaxis.axis_label = "u [mm]"
        self.f_th.yaxis.axis_label = "L·θ [mm]"
        self.f_du.yaxis.axis_label = "difference [mm]"
        self.f_plane.xaxis.axis_label = "L·θ [mm]"
        self.f_plane.yaxis.axis_label = "u [mm]"
        for f in self.figures:
            f.min_border_left = 70  # the y-label in view, whatever the ticks' width
        self.w_laws = pn.widgets.CheckButtonGroup(
            name="Laws to overlay", options=self.keys,
            value=default_laws(self.state.model, self.state.formulation),
            button_type="primary", button_style="outline", css_classes=["fd-compare-laws"],
            sizing_mode="stretch_width", stylesheets=[
                # six laws wrap onto two rows on a phone rather than widen the page
                ".bk-btn-group { flex-wrap: wrap; } .bk-btn { flex: 1 0 auto; }",
                ":host-context(body.fd-present) .bk-btn { font-size: 18px; }"])
        self.w_laws.param.watch(self._show_laws, "value")
        self.reference = pn.pane.HTML("", css_classes=["fd-compare-reference-pane"],
                                      sizing_mode="stretch_width", stylesheets=[TABLE_CSS])
        self.info = pn.pane.HTML("", css_classes=["fd-compare-info"], sizing_mode="stretch_width",
                                 stylesheets=[TABLE_CSS])
        self._layout = pn.Column(
            pn.pane.Markdown(
                "Every spring law on the current m, J, L and impact; choose the laws to "
                "overlay (the table lists them all). The selected model keeps the "
                "sidebar's coefficients, the others use the article's values. Solid: "
                "paper formulation; dashed: load-curve (linear and bilinear springs are "
                "the same in both).", css_classes=["fd-compare-about"],
                stylesheets=[":host-context(body.fd-present) p { font-size: 18px; }"]),
            self.w_laws, self.reference, self.info,
            *[pn.pane.Bokeh(f, sizing_mode="stretch_width") for f in self.figures],
            css_classes=["fd-compare"], sizing_mode="stretch_width")
        self._show_laws()
        self._show_reference()
        self.state.param.watch(self._changed, "generation")
        self.state.param.watch(self._law_changed, ["model", "formulation"])
        self.param.watch(self._changed, "active")

    def _law_changed(self, *_):
        """A new current law: it replaces the former one beside the linear reference."""
        self.w_laws.value = default_laws(self.state.model, self.state.formulation)
        self._show_reference()

    def _show_laws(self, *_):
        shown = set(self.w_laws.value)
        for key, rs in self.renderers.items():
            for r in rs:
                r.visible = key in shown
        for leg in self.legends.values():
            for item in leg.items:
                on = item.label.value in shown
                item.visible = on
                for r in item.renderers:  # the stand-in, which hides the curves with it
                    r.visible = on

    def _show_reference(self):
        st = self.state
        if st.model == "linear":
            k, how = st.a, "the sidebar's a (the current law is the linear one)"
        else:
            k = SPRING_MODELS["linear"]().coefficients["a"]
            how = ("the article's linear spring (its Fig. 12 case, §6.1), not fitted to the "
                   "current law; choose the linear model in the sidebar to compare with "
                   "another stiffness")
        self.reference.object = (
            f"<p class='fd-compare-reference'><b>Linear reference:</b> k = "
            f"<span class='fd-compare-k'>{html.escape(eng(k, 'N/m'))}</span> per spring, "
            f"in tension and compression alike: {html.escape(how)}.</p>")

    def _changed(self, *_):
        if self.active:
            self._show_reference()
            self.refresh()
    def refresh(self):
        """Compare the laws on the current case: checked against the page's budget
        (all the cases together) here, computed on the server's solve threads, drawn
        when done unless the controls changed meanwhile."""
        st = self.state
        self._ticket = ticket = getattr(self, "_ticket", 0) + 1
        try:
            system, initial = st.build()
            n_points = min(int(st.n_points), MAX_POINTS)
            coefficients = {st.model: st.coefficients()}
            check_budget(compare_cost(system, initial, st.t_end, n_points, coefficients),
                         st.t_end, seconds=PAGE_SECONDS, memory=PAGE_MEMORY)
        except ValueError as e:
            self._cannot(str(e))
            return
        except Exception as e:  # a bug: said here, never raised into the state's watchers
            self._failed(e)
            return
        run = partial(compare_laws, system.m, system.J, system.L, initial, t_end=st.t_end,
                      n_points=n_points, coefficients=coefficients)
        beside_the_loop(pn.state.curdoc, run, then=partial(self._computed, ticket))

    def _cannot(self, message: str):
        self.info.object = f"<b class='fd-compare-error'>cannot compare:</b> {html.escape(message)}"

    def _failed(self, e: Exception):
        """(In an ``except`` block) the comparison failed with ``e``, a bug: the
        traceback to the log, the error to the info line."""
        log.exception("compare failed")
        self.info.object = (f"<b class='fd-compare-error'>compare failed:</b> "
                            f"{html.escape(type(e).__name__)}: {html.escape(str(e)[:300])}")

    def _computed(self, ticket, future):
        if ticket != self._ticket:  # the controls changed meanwhile: a newer one is coming
            return
        try:
            cases = future.result()
        except ValueError as e:
            self._cannot(str(e))
            return
        except Exception as e:  # a bug, not a value
            self._failed(e)
            return
        try:
            self._draw(cases)  # held: one message (app/work.py, on_the_loop)
        except Exception as e:
            self._failed(e)

    def _draw(self, cases):
        # the projector's type if the page is presented, whenever the figures are
        # drawn: the tab may have been opened before the page's mode reached it
        present = presented(self._doc)
        for f in self.figures:
            set_fonts(f, present)
        diffs = difference_from_linear(cases)
        by_label = {c.label: c for c in cases}
        t = by_label["linear"].result.t
        n = t.size
        f = np.float32
        data = {"t": t.astype(f)}
        notes = []
        for i, key in enumerate(self.keys):
            c = by_label[key]
            r, d = c.result, diffs[key]
            L = r.system.L

            def pad(a):
                out = np.full(n, np.nan, dtype=f)
                out[:a.size] = a
                return out
            data[f"u{i}"] = pad(r.u)
            data[f"Lth{i}"] = pad(L * r.theta)
            data[f"du{i}"] = pad(d["u"])
            data[f"dLth{i}"] = pad(L * d["theta"])
            if not r.ok:
                notes.append(f"{key}: {r.status} at t = {fixed(r.t_stop, 4)} s")
        self.src.data = data
        for r, columns in self.follow:
            r.follow(*(data[c] for c in columns))
        shown = set(self.w_laws.value)

        def peak(a):
            return np.max(np.abs(a), initial=0)
        rows = "".join(
            f"<tr class='{'fd-shown' if c.label in shown else ''}'>"
            f"<td>{html.escape(c.label)}</td><td>{fixed(peak(c.result.u) * MM, 3)}</td>"
            f"<td>{fixed(peak(c.result.theta) * MRAD, 3)}</td>"
            f"<td>{fixed(peak(diffs[c.label]['u']) * MM, 3)}</td>"
            f"<td>{fixed(peak(diffs[c.label]['theta']) * MRAD, 3)}</td>"
            f"<td>{html.escape(c.result.status)}</td></tr>" for c in cases)
        self.info.object = (
            "<div class='fd-compare-scroll'><table class='fd-compare-table'><tr>"
            "<th>law</th><th>max |u|<br>[mm]</th><th>max |θ|<br>[mrad]</th>"
            "<th>max |u − u<sub>lin</sub>|<br>[mm]</th>"
            "<th>max |θ − θ<sub>lin</sub>|<br>[mrad]</th><th>status</th></tr>"
            f"{rows}</table></div>"
            + (f"<p>{html.escape('; '.join(notes))}</p>" if notes else ""))

    def __panel__(self):
        return self._layout


def compare_cost(system, initial, t_end: float, n_points: int, coefficients: dict):
    """The estimated work of `compare_laws` on this case: every law in both
    formulations (an upper bound), as one `flangedyn.estimate_cost` Cost."""
    costs = [estimate_cost(System(system.m, system.J, system.L,
                                  make_spring(m, **coefficients.get(m, {})), f),
                           t_end, n_points, initial)
             for m in SPRING_MODELS for f in FORMULATIONS]
    dearest = max(costs, key=lambda c: c.seconds)
    return dearest._replace(seconds=sum(c.seconds for c in costs),
                            switches=sum(c.switches for c in costs),
                            steps=sum(c.steps for c in costs))
