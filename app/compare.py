"""The "Compare" view: every spring law and both formulations on the current m, J,
L and impact, overlaid, with the difference from the linear case.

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

from .plotting import MM, MODEL_COLORS, FollowRange, following, legend, make_figure, set_ticks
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


class CompareView(pn.viewable.Viewer):
    state = param.ClassSelector(class_=FlangeState)
    active = param.Boolean(default=False, doc="the tab is shown: keep it up to date")

    def __init__(self, **params):
        super().__init__(**params)
        self.keys = list(STYLE)
        cols = {"t": np.zeros(0)}
        for i in range(len(self.keys)):
            for c in ("u", "Lth", "du", "dLth"):
                cols[f"{c}{i}"] = np.zeros(0)
        self.src = ColumnDataSource(name="fd-src-compare", data=cols)
        self.f_u = make_figure("fd-compare-u", height=220, title="axial displacement u(t)")
        self.f_th = make_figure("fd-compare-theta", height=220,
                                title="rotation, drawn as L·θ(t)")
        self.f_du = make_figure(
            "fd-compare-du", height=220,
            title="difference from the linear case: u − u_linear, L·(θ − θ_linear)")
        self.f_plane = make_figure("fd-compare-plane", height=440,
                                   title="u–θ plane (drawn as u vs L·θ)")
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
        legends = {f: [] for f in (self.f_u, self.f_th, self.f_du, self.f_plane)}
        for i, key in enumerate(self.keys):
            color, dash = STYLE[key]
            kw = dict(source=self.src, color=color, line_dash=dash, line_width=1.5)
            legends[self.f_u].append((key, self.f_u.line("t", f"u{i}", **kw)))
            legends[self.f_th].append((key, self.f_th.line("t", f"Lth{i}", **kw)))
            legends[self.f_plane].append((key, self.f_plane.line(f"Lth{i}", f"u{i}", **kw)))
            if key != "linear":
                r1 = self.f_du.line("t", f"du{i}", **kw)
                r2 = self.f_du.line("t", f"dLth{i}", **{**kw, "line_width": 0.8, "alpha": 0.6})
                legends[self.f_du].append((key, [r1, r2]))
        # the legends above the frames, two entries a row: at the right they took
        # half of a phone's width from the curves
        for f, items in legends.items():
            legend(f, items, "above", label_text_font_size="9pt", ncols=2, location="top_left")
        for f in (self.f_u, self.f_th, self.f_du):
            f.xaxis.axis_label = "t [s]"
            set_ticks(f, 1.0, MM)
        set_ticks(self.f_plane, MM, MM)
        self.f_u.yaxis.axis_label = "u [mm]"
        self.f_th.yaxis.axis_label = "L·θ [mm]"
        self.f_du.yaxis.axis_label = "difference [mm] (thick: u, thin: L·θ)"
        self.f_plane.xaxis.axis_label = "L·θ [mm]"
        self.f_plane.yaxis.axis_label = "u [mm]"
        self.info = pn.pane.HTML("", css_classes=["fd-compare-info"], sizing_mode="stretch_width")
        self._layout = pn.Column(
            pn.pane.Markdown(
                "Every spring law on the current m, J, L and impact. The selected model "
                "keeps the sidebar's coefficients, the others use the article's values. "
                "Solid: paper formulation; dashed: load-curve (linear and bilinear "
                "springs are the same in both)."),
            self.info,
            *[pn.pane.Bokeh(f, sizing_mode="stretch_width")
              for f in (self.f_u, self.f_th, self.f_du)],
            pn.pane.Bokeh(self.f_plane, sizing_mode="stretch_width"),
            css_classes=["fd-compare"], sizing_mode="stretch_width")
        self.state.param.watch(self._changed, "generation")
        self.param.watch(self._changed, "active")

    def _changed(self, *_):
        if self.active:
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
            self._draw(cases)
        except Exception as e:
            self._failed(e)

    def _draw(self, cases):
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
                notes.append(f"{key}: {r.status} at t = {r.t_stop:.4g} s")
        self.src.data = data
        for r, columns in self.follow:
            r.follow(*(data[c] for c in columns))
        rows = "".join(
            f"<tr><td>{c.label}</td><td>{np.max(np.abs(c.result.u), initial=0):.3e}</td>"
            f"<td>{np.max(np.abs(c.result.theta), initial=0):.3e}</td>"
            f"<td>{np.max(np.abs(diffs[c.label]['u']), initial=0):.3e}</td>"
            f"<td>{np.max(np.abs(diffs[c.label]['theta']), initial=0):.3e}</td>"
            f"<td>{c.result.status}</td></tr>" for c in cases)
        self.info.object = (
            "<table class='fd-compare-table'><tr><th>law</th><th>max|u| [m]</th>"
            "<th>max|θ| [rad]</th><th>max|u − u_lin| [m]</th><th>max|θ − θ_lin| [rad]</th>"
            f"<th>status</th></tr>{rows}</table>"
            + (f"<p>{'; '.join(notes)}</p>" if notes else ""))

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
