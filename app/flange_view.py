"""The "Flange" view: from a flange design (or a measured load–displacement curve)
to a spring law, and one click to simulate with it.

The static model is a reconstruction (docs/model.md §7) and says so.
"""

from __future__ import annotations

import html

import numpy as np
import panel as pn
import param
from bokeh.core.properties import value
from bokeh.models import ColumnDataSource

from flangedyn import SPRING_MODELS
from flangedyn.fit import fit_spring, parse_curve_csv
from flangedyn.flange import PARAMETERS, RECONSTRUCTION_NOTE, Flange

from .plotting import MODEL_COLORS, SECOND, following, legend, make_figure
from .state import CUSTOM, FlangeState

#: a fit is of the load curve F(δ): simulating it with f = F(δ) simulates that law
#: (the paper formulation, ½·k(δ)·δ², would simulate a different one)
FIT_FORMULATION = "load-curve"
USE_NOTE = (f"Simulated with the <b>{FIT_FORMULATION}</b> formulation, f = F(δ): the fit "
            "is of the load curve F(δ), and the paper formulation (½·k(δ)·δ²) would "
            "simulate a different law.")


class FlangeView(pn.viewable.Viewer):
    state = param.ClassSelector(class_=FlangeState)
    use_model = param.Selector(default="bilinear", objects=list(SPRING_MODELS),
                               doc="the fitted law to simulate with")
    F_max = param.Number(default=20e3, doc="largest load magnitude [N]")
    on_use = param.Callable(default=None, doc="called after a fit is sent to the simulation")

    def __init__(self, **params):
        super().__init__(**params)
        self.fits = {}
        self.source_label = "static model"
        d = Flange()
        self.inputs = {}
        for k, (unit, meaning) in PARAMETERS.items():
            w = pn.widgets.FloatInput(name=f"{k} — {meaning} [{unit}]", value=getattr(d, k),
                                      format="0.[0000]e+0", css_classes=[f"fd-flange-{k}"],
                                      sizing_mode="stretch_width", start=None, end=None)
            w.param.watch(self._recompute, "value")
            self.inputs[k] = w
        self.w_fmax = pn.widgets.FloatInput.from_param(
            self.param.F_max, name="largest load |F| [N]", css_classes=["fd-flange-F_max"],
            start=None, end=None, sizing_mode="stretch_width")
        self.param.watch(self._recompute, "F_max")
        self.upload = pn.widgets.FileInput(accept=".csv", css_classes=["fd-flange-upload"])
        self.upload.param.watch(self._uploaded, "value")
        self.reset_btn = pn.widgets.Button(name="Back to the static model",
                                           css_classes=["fd-flange-reset"])
        self.reset_btn.on_click(lambda e: self._recompute())
        self.w_use_model = pn.widgets.Select.from_param(
            self.param.use_model, name="Fitted law to simulate", css_classes=["fd-flange-model"])
        self.use_btn = pn.widgets.Button(name="Simulate with this fit", button_type="primary",
                                         css_classes=["fd-flange-use"])
        self.use_btn.on_click(lambda e: self.use_fit())
        self.use_note = pn.pane.HTML(USE_NOTE, css_classes=["fd-flange-use-note"],
                                     sizing_mode="stretch_width")
        self.info = pn.pane.HTML("", css_classes=["fd-flange-info"], sizing_mode="stretch_width")
        self.curve_src = ColumnDataSource(name="fd-src-flange", data=dict(x=[], y=[]))
        self.fit_src = ColumnDataSource(name="fd-src-flange-fits",
                                        data={"x": [], **{m: [] for m in SPRING_MODELS}})
        p = make_figure("fd-flange-fig", height=420,
                        title="load–displacement (+ = tension); fitted spring laws (Eq. 10)")
        pts = p.scatter("x", "y", source=self.curve_src, size=4, color=SECOND)
        fits = [p.line("x", m, source=self.fit_src, color=MODEL_COLORS[m], line_width=1.6)
                for m in SPRING_MODELS]
        leg = legend(p, [("curve", pts), *zip(SPRING_MODELS, fits)], location="top_left")
        #: "curve" and each law -> its legend entry (a fit's label carries its R²)
        self.legend_items = dict(zip(["curve", *SPRING_MODELS], leg.items))
        self.x_follow, self.y_follow = following(p)
        p.xaxis.axis_label = "displacement δ [m]"
        p.yaxis.axis_label = "load F [N]"
        self.fig = p
        self._layout = pn.Row(
            pn.Column(pn.pane.Alert(RECONSTRUCTION_NOTE, alert_type="warning"),
                      *self.inputs.values(), self.w_fmax, width=360),
            pn.Column(
                pn.pane.Markdown("**Or upload a measured curve**: a CSV with the header "
                                 "`displacement_m,load_N` (SI units, ≤ 100 000 rows)."),
                pn.Row(self.upload, self.reset_btn),
                pn.pane.Bokeh(p, sizing_mode="stretch_width"), self.info,
                pn.Row(self.w_use_model, self.use_btn, self.use_note),
                sizing_mode="stretch_width"),
            css_classes=["fd-flange"], sizing_mode="stretch_width")
        self._recompute()

    # ---- data ---------------------------------------------------------------
    def _recompute(self, *_):
        try:
            fl = Flange(**{k: w.value for k, w in self.inputs.items()})
            curve = fl.load_curve(F_max=self.F_max, n=201)
        except ValueError as e:
            self.info.object = f"<p class='fd-flange-error'><b>{html.escape(str(e))}</b></p>"
            return
        kt, kc = fl.stiffness(self.F_max)
        k0, _ = fl.stiffness(1e-3 * self.F_max)
        self.source_label = "static model"
        self._show(curve["displacement_m"], curve["load_N"],
                   f"static model: tension F/δ0 = {k0:.4g} N/m at small load, {kt:.4g} N/m at "
                   f"{self.F_max:g} N; compression (springs in series) {kc:.4g} N/m")

    def _uploaded(self, event):
        if not event.new:
            return
        try:
            d, f = parse_curve_csv(event.new)
        except ValueError as e:
            self.info.object = f"<p class='fd-flange-error'><b>upload: {html.escape(str(e))}</b></p>"
            return
        self.source_label = f"uploaded {self.upload.filename or 'curve'}"
        self._show(d, f, f"{self.source_label}: {d.size} points")

    def _show(self, d, f, header):
        order = np.argsort(d)
        d, f = d[order], f[order]
        self.curve_src.data = dict(x=d, y=f)
        self.fits, rows = {}, []
        x = np.linspace(d.min(), d.max(), 400)
        fits_data = {"x": x}
        for m in SPRING_MODELS:
            try:
                fit = fit_spring(d, f, m)
            except ValueError as e:
                fits_data[m] = np.full(x.size, np.nan)
                rows.append(f"<tr><td>{m}</td><td colspan=4>{html.escape(str(e))}</td></tr>")
                self.legend_items[m].label = value(f"{m}: no fit")
                continue
            self.fits[m] = fit
            fits_data[m] = fit.predict(x)
            self.legend_items[m].label = value(f"{m} (R² = {fit.r2:.4f})")
            coeffs = ", ".join(f"{k} = {v:.4g}" for k, v in fit.coefficients.items())
            warn = "<br>".join(html.escape(w) for w in fit.warnings) or "—"
            rows.append(f"<tr class='fd-fit-{m}'><td>{m}</td><td>{coeffs}</td>"
                        f"<td>{fit.r2:.5f}</td><td>{fit.max_residual_N:.4g}</td><td>{warn}</td></tr>")
        self.fit_src.data = fits_data
        self.x_follow.follow(d)
        self.y_follow.follow(f, *(fits_data[m] for m in self.fits))
        self.info.object = (
            f"<p>{html.escape(header)}</p><table class='fd-fit-table' border=1 cellpadding=3 "
            "style='border-collapse:collapse'><tr><th>law</th><th>coefficients (SI; "
            "bilinear a = tension, b = compression)</th><th>R²</th><th>max residual [N]</th>"
            f"<th>warnings</th></tr>{''.join(rows)}</table>")

    # ---- to the simulation ----------------------------------------------------
    def use_fit(self):
        """Simulate the chosen fit: its law and coefficients, in the formulation that
        makes the simulated force the fitted F(δ)."""
        fit = self.fits.get(self.use_model)
        if fit is None:
            self.use_note.object = "<b>no fit of that law to send</b>"
            return
        self.state.param.update(preset=CUSTOM, model=fit.model, formulation=FIT_FORMULATION,
                                **fit.coefficients)
        self.use_note.object = (f"<span class='fd-flange-sent'>Simulating the {fit.model} fit"
                                f"</span>. {USE_NOTE}")
        if self.on_use is not None:
            self.on_use()

    def __panel__(self):
        return self._layout
