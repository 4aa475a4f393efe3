"""The *Identify* action beside an uploaded measured response: which joint reproduces
the record? The identification is `flangedyn.identify`'s; this component starts it
off the event loop (on the solve threads, `app.work.beside_the_loop`), after its
estimated work was checked against the page's budget, shows its progress with a
Cancel button, then the estimates with their intervals and warnings, the identified
response over the record, and a button that loads the identified joint into the
sidebar's controls. Its errors are shown where its result would be.
"""

from __future__ import annotations

import html
import logging
import threading

import panel as pn
import param
from bokeh.models import ColumnDataSource

from flangedyn.identify import Cancelled, identify
from flangedyn.limits import PAGE_IDENTIFY_SECONDS
from flangedyn.record import Record

from .plotting import FIRST, MEASURED, following, legend, make_figure
from .state import CUSTOM
from .work import beside_the_loop, later

log = logging.getLogger("flangedyn.app")

#: progress is redrawn every this many simulations (not each: a few hundred messages)
PROGRESS_EVERY = 10


def free_parameters(coefficients) -> tuple:
    """What the page fits: the law's coefficients, the damping, the impact and its
    instant on the record's clock; the body (m, J, L) is the sidebar's."""
    return (*coefficients, "damping", "theta_dot0", "t0")


class IdentifyPanel(pn.viewable.Viewer):
    """Identify the joint from ``record`` (a `flangedyn.record.Record`) given the
    known joint ``system`` (m, J, L, formulation, law: the current simulation's).
    ``state``: the dashboard's `FlangeState`, where *Load into the sidebar* writes
    (without one the button stays hidden)."""

    state = param.Parameter(default=None, doc="the FlangeState the result is loaded into")

    def __init__(self, **params):
        super().__init__(**params)
        self._doc = pn.state.curdoc
        self.record = None
        self.system = None
        self.result = None
        self._cancel = None
        self.model = pn.widgets.Select(name="law", options=["as simulated", "auto"],
                                       value="as simulated", width=140,
                                       css_classes=["fd-identify-model"])
        self.go = pn.widgets.Button(name="Identify", button_type="primary",
                                    css_classes=["fd-identify-go"], disabled=True)
        self.stop = pn.widgets.Button(name="Cancel", css_classes=["fd-identify-cancel"],
                                      visible=False)
        self.load = pn.widgets.Button(name="Load into the sidebar", button_type="success",
                                      css_classes=["fd-identify-load"], visible=False)
        self.progress = pn.indicators.Progress(value=0, max=1, visible=False, width=200,
                                               css_classes=["fd-identify-progress"])
        self.info = pn.pane.HTML("", css_classes=["fd-identify-info"],
                                 sizing_mode="stretch_width")
        self.go.on_click(lambda e: self.start())
        self.stop.on_click(lambda e: self.cancel())
        self.load.on_click(lambda e: self.load_into_state())
        self.src = ColumnDataSource(name="fd-src-identify", data=dict(t=[], meas=[], fit=[]))
        self.fig = make_figure("fd-identify-fig", height=200,
                               title="identified response over the record")
        meas = self.fig.line("t", "meas", source=self.src, color=MEASURED, line_dash="dashed")
        fit = self.fig.line("t", "fit", source=self.src, color=FIRST)
        legend(self.fig, [("record", meas), ("identified", fit)])
        self.fig.xaxis.axis_label = "t [s]"
        # server-set ranges, as every plot of the page (a DataRange1d of a plot shown
        # later stayed empty)
        self.x_follow, self.y_follow = following(self.fig)
        # shown and hidden on the figure, not the pane: a pane's `visible` makes Panel
        # re-sync the figure's properties, which fails on its stylesheets (Panel 1.9)
        self.fig.visible = False
        self.fig_pane = pn.pane.Bokeh(self.fig, sizing_mode="stretch_width")
        self._layout = pn.Column(
            pn.Row(self.model, self.go, self.stop, self.progress, self.load),
            self.info, self.fig_pane, css_classes=["fd-identify"],
            sizing_mode="stretch_width")

    # ---- inputs -------------------------------------------------------------
    def set_record(self, record: Record | None, system=None) -> None:
        """A new record (or none) and the known joint; a shown result is of an older
        record, so it goes (and a running identification's will be dropped)."""
        self.cancel()
        self.record = record
        if system is not None:
            self.system = system
        self.result = None
        self.load.visible = False
        self.fig.visible = False
        self.go.disabled = record is None or self.system is None or self._cancel is not None
        if self._cancel is None:
            self.info.object = ""

    def set_system(self, system) -> None:
        """The known joint (the current simulation's): its body, formulation, law."""
        self.system = system
        self.go.disabled = self.record is None or self._cancel is not None

    # ---- the run --------------------------------------------------------------
    def start(self) -> None:
        """Check the identification against the page's budget, then run it on the
        solve threads; a refusal is shown at once, where the result would be."""
        if self.record is None or self.system is None or self._cancel is not None:
            return
        model = None if self.model.value == "as simulated" else "auto"
        record, system = self.record, self.system   # as they are now: uploads go on
        fit = free_parameters(system.spring.coefficient_info)
        stop = threading.Event()
        doc = self._doc
        shown = [0]

        def progress(done, total):   # on the solve thread: hand the redraw to the loop
            if done - shown[0] >= PROGRESS_EVERY or done == total:
                shown[0] = done
                later(doc, lambda: self._progressed(done, total))

        def run():
            return identify(record, system, fit=fit, model=model,
                            max_seconds=PAGE_IDENTIFY_SECONDS, knob="", progress=progress,
                            cancel=stop.is_set)
        self._cancel = stop
        self.go.disabled = True
        self.stop.visible = self.progress.visible = True
        self.progress.value, self.progress.max = 0, 1
        self.info.object = "<span class='fd-identify-running'>identifying…</span>"
        beside_the_loop(doc, run, then=lambda future: self._done(future, record))

    def cancel(self) -> None:
        if self._cancel is not None:
            self._cancel.set()

    def _progressed(self, done, total) -> None:
        if self._cancel is None:
            return
        self.progress.max = max(int(total), 1)
        self.progress.value = min(int(done), self.progress.max)

    def _done(self, future, record) -> None:
        self._cancel = None
        self.stop.visible = self.progress.visible = False
        self.go.disabled = self.record is None
        if record is not self.record:   # another file came meanwhile: not its result
            self.info.object = ""
            return
        try:
            res = future.result()
        except ValueError as e:   # refused (budget, record) or no fit: the library's line
            self._error(str(e))
            return
        except Cancelled:
            self._error("cancelled")
            return
        except Exception as e:   # a bug: its type in the log, never the record's data
            log.error("identify failed: %s", type(e).__name__)
            self._error(f"the identification failed ({type(e).__name__})")
            return
        self.show(res)

    def _error(self, message: str) -> None:
        self.result = None
        self.load.visible = False
        self.fig.visible = False
        self.info.object = (f"<b class='fd-identify-error'>identify: "
                            f"{html.escape(message[:300])}</b>")

    # ---- the result -------------------------------------------------------------
    def show(self, res) -> None:
        """Draw an `Identification`: its table, warnings and response."""
        self.result = res
        rows = []
        for name, v in res.estimates.items():
            iv = res.interval95[name]
            ci = ("not determined" if iv is None
                  else f"[{iv[0]:.5g}, {iv[1]:.5g}]")
            rows.append(f"<tr class='fd-identify-{name}'><td>{html.escape(name)}</td>"
                        f"<td>{v:.6g}</td><td>{ci}</td></tr>")
        fit = "".join(f"<li>{html.escape(c)}: RMS residual {res.rms[c]:.4g}, "
                      f"R² = {res.r2[c]:.5f}</li>" for c in res.rms)
        warns = "".join(f"<li class='fd-identify-warning'>{html.escape(w)}</li>"
                        for w in res.warnings)
        ranks = "".join(f"<li>{c['model']}: BIC {c['bic']:.6g}</li>" if "bic" in c else
                        f"<li>{c['model']}: not fitted ({html.escape(c['error'])})</li>"
                        for c in res.candidates)
        self.info.object = (
            f"<p>identified <b>{res.model}</b> joint ({res.n_simulations} simulations, "
            f"{res.seconds:.2f} s)</p><table class='fd-identify-table' border=1 "
            "cellpadding=3 style='border-collapse:collapse'><tr><th>parameter</th>"
            f"<th>estimate (SI)</th><th>95 % interval</th></tr>{''.join(rows)}</table>"
            f"<ul>{fit}</ul>" + (f"<ul>{ranks}</ul>" if ranks else "")
            + (f"<ul>{warns}</ul>" if warns else ""))
        name = next(iter(self.record.channels))
        if name not in res.fitted:
            return
        self.src.data = {"t": res.t, "meas": self.record.channels[name],
                         "fit": res.fitted[name]}
        self.x_follow.follow(res.t)
        self.y_follow.follow(self.src.data["meas"], self.src.data["fit"])
        self.fig.title.text = f"{name}: identified response over the record"
        self.fig.visible = True
        self.load.visible = self.state is not None

    def load_into_state(self) -> None:
        """The identified joint into the sidebar's controls (the impact at t = 0)."""
        if self.result is None or self.state is None:
            return
        p = self.result.parameters()
        coeffs = {k: p[k] for k in self.result.system.spring.coefficient_info}
        self.state.param.update(preset=CUSTOM, model=p["model"], m=p["m"], J=p["J"],
                                L=p["L"], formulation=p["formulation"],
                                damping=p["damping"], u0=0.0, theta0=0.0,
                                u_dot0=p["u_dot0"], theta_dot0=p["theta_dot0"],
                                spring1_only=False, **coeffs)

    def __panel__(self):
        return self._layout
