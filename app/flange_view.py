"""The "Flange" view: from a flange design (or a measured load–displacement curve)
to a spring law, and one click to simulate with it.

The static model is a reconstruction (docs/model.md §7) and says so.
"""

from __future__ import annotations

import html
import logging
import traceback

import numpy as np
import panel as pn
import param
from bokeh.core.properties import value
from bokeh.models import ColumnDataSource

from flangedyn import SPRING_MODELS
from flangedyn.fit import fit_spring, parse_curve_csv
from flangedyn.flange import PARAMETERS, RECONSTRUCTION_NOTE, Flange
from flangedyn.measured import csv_text

from .layout import WRAPPED_LABEL
from .numbers import INPUT_FORMAT, MM, eng, significant
from .plotting import MODEL_COLORS, SECOND, following, legend, make_figure, set_ticks
from .state import CUSTOM, FlangeState
from .mends.upload import Upload
from .work import beside_the_loop

log = logging.getLogger("flangedyn.app")

#: a fit is of the load curve F(δ): simulating it with f = F(δ) simulates that law
#: (the paper formulation, ½·k(δ)·δ², would simulate a different one)
FIT_FORMULATION = "load-curve"
#: how a flange input is shown: its SI unit -> (the unit shown, the factor to it), as
#: the article and a datasheet give them (206 GPa, 84 mm², 20 mm); the model and the
#: files stay SI
SHOWN_UNITS = {"Pa": ("GPa", 1e-9), "m": ("mm", 1e3), "m²": ("mm²", 1e6), "N": ("kN", 1e-3)}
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
            shown, factor = SHOWN_UNITS.get(unit, (unit, 1.0))
            w = pn.widgets.FloatInput(name=f"{k} — {meaning} [{shown}]",
                                      value=significant(getattr(d, k) * factor),
                                      format=INPUT_FORMAT, css_classes=[f"fd-flange-{k}"],
                                      sizing_mode="stretch_width", start=None, end=None,
                                      stylesheets=[WRAPPED_LABEL])
            w.param.watch(self._recompute, "value")
            self.inputs[k] = w
        self.w_fmax = pn.widgets.FloatInput.from_param(
            self.param.F_max, name="largest load |F| [N]", css_classes=["fd-flange-F_max"],
            start=None, end=None, sizing_mode="stretch_width", stylesheets=[WRAPPED_LABEL])
        self.param.watch(self._recompute, "F_max")
        self._doc = pn.state.curdoc
        self.upload = Upload(css_classes=["fd-flange-upload"], on_upload=self._uploaded,
                             on_refused=self._error)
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
        self.info = pn.pane.HTML("", css_classes=["fd-flange-info"], sizing_mode="stretch_width",
                                 styles={"overflow-x": "auto"})  # the fit table, on a phone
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
        p.xaxis.axis_label = "displacement δ [mm]"
        set_ticks(p, MM, 1.0)  # in mm, as on every tab (the data stay SI)
        p.yaxis.axis_label = "load F [N]"
        self.fig = p
        # the inputs beside the curve on a desk, above it on a phone (a Row would
        # make a 390 px page 816 px wide)
        self._layout = pn.FlexBox(
            pn.Column(pn.pane.Alert(RECONSTRUCTION_NOTE, alert_type="warning"),
                      *self.inputs.values(), self.w_fmax, width=360),
            pn.Column(
                pn.pane.Markdown("**Or upload a measured curve**: a CSV with the header "
                                 "`displacement_m,load_N` (SI units, ≤ 100 000 rows)."),
                pn.FlexBox(self.upload, self.reset_btn, flex_wrap="wrap"),
                pn.pane.Bokeh(p, sizing_mode="stretch_width"), self.info,
                pn.Row(self.w_use_model, self.use_btn, self.use_note),
                sizing_mode="stretch_width", min_width=320,
                styles={"flex": "1 1 480px"}),
            flex_wrap="wrap", css_classes=["fd-flange"], sizing_mode="stretch_width")
        self._recompute()

    # ---- data ---------------------------------------------------------------
    def flange_values(self) -> dict:
        """The inputs in SI, as `flangedyn.flange.Flange` takes them."""
        return {k: significant(w.value / SHOWN_UNITS.get(PARAMETERS[k][0], ("", 1.0))[1])
                for k, w in self.inputs.items()}

    def _recompute(self, *_):
        try:
            fl = Flange(**self.flange_values())
            curve = fl.load_curve(F_max=self.F_max, n=201)
            kt, kc = fl.stiffness(self.F_max)
            k0, _ = fl.stiffness(1e-3 * self.F_max)
            d, f = curve["displacement_m"], curve["load_N"]
            if not (np.isfinite(d).all() and np.isfinite(f).all()):
                raise ValueError("these dimensions give no finite load curve")
        except ValueError as e:
            self._error(str(e), upload=False)
            return
        except ArithmeticError:  # the dimensions overflow the model's arithmetic
            self._error("these dimensions give no finite load curve", upload=False)
            return
        except Exception as e:  # a bug: said in the page (never a stale table), logged
            log.exception("flange: the static model failed")
            self._error(f"the load curve could not be computed: {type(e).__name__}: {e}",
                        upload=False)
            return
        self.source_label = "static model"
        self._shown(d, f, f"static model: tension F/δ0 = {eng(k0, 'N/m')} at small load, "
                          f"{eng(kt, 'N/m')} at {eng(self.F_max, 'N')}; compression (springs "
                          f"in series) {eng(kc, 'N/m')}", lambda: fit_laws(d, f), upload=False)

    def _uploaded(self, name, data):
        # read and fitted on the solve threads: a large file holds up no page
        self.info.object = f"<p class='fd-flange-reading'>reading {html.escape(name)}…</p>"
        beside_the_loop(self._doc, read_curve, data, then=lambda f: self._read(name, f))

    def _read(self, name, future):
        try:
            d, f, fits = future.result()
        except ValueError as e:
            self._error(str(e))
            return
        except Exception as e:  # a bug, not the file
            private_exception("load curve upload failed", e)
            self._error(f"the file could not be read ({type(e).__name__})")
            return
        self.source_label = f"uploaded {name}"
        self._shown(d, f, f"{self.source_label}: {d.size} points", lambda: fits)

    def _shown(self, d, f, header, fits, upload=True):
        """`_show` of ``fits()``, or the failure in the info line (never the last
        curve's table under a new curve) and the log."""
        try:
            self._show(d, f, header, fits())
        except Exception as e:
            self.fits = {}  # nothing half-made to simulate with
            if upload:  # of the file: never its message, which may quote its data
                private_exception("flange: the uploaded curve could not be drawn", e)
                self._error(f"the curve could not be fitted or drawn ({type(e).__name__})")
            else:
                log.exception("flange: the load curve could not be drawn")
                self._error(f"the load curve could not be fitted or drawn: "
                            f"{type(e).__name__}: {e}",
                            upload=False)

    def _error(self, message: str, upload: bool = True):
        what = "upload: " if upload else ""
        self.info.object = (f"<p class='fd-flange-error'><b>{what}"
                            f"{html.escape(message[:300])}</b></p>")

    def _show(self, d, f, header, fits):
        """Draw the sorted curve ``d, f`` and its fits (`fit_laws`)."""
        self.curve_src.data = dict(x=d, y=f)
        self.fits, rows = {}, []
        x = np.linspace(d.min(), d.max(), 400)
        fits_data = {"x": x}
        for m in SPRING_MODELS:
            fit = fits[m]
            if isinstance(fit, str):
                fits_data[m] = np.full(x.size, np.nan)
                rows.append(f"<tr><td>{m}</td><td colspan=4>{html.escape(fit)}</td></tr>")
                self.legend_items[m].label = value(f"{m}: no fit")
                continue
            self.fits[m] = fit
            fits_data[m] = fit.predict(x)
            self.legend_items[m].label = value(f"{m} (R² = {fit.r2:.4f})")
            units = SPRING_MODELS[m].coefficient_info
            coeffs = ", ".join(f"{k} = {eng(v, units[k][0])}" for k, v in fit.coefficients.items())
            warn = "<br>".join(html.escape(w) for w in fit.warnings) or "—"
            rows.append(f"<tr class='fd-fit-{m}'><td>{m}</td><td>{coeffs}</td>"
                        f"<td>{fit.r2:.4f}</td><td>{eng(fit.max_residual_N, 'N')}</td><td>{warn}</td></tr>")
        self.fit_src.data = fits_data
        self.x_follow.follow(d)
        self.y_follow.follow(f, *(fits_data[m] for m in self.fits))
        self.info.object = (
            f"<p>{html.escape(header)}</p><table class='fd-fit-table' border=1 cellpadding=3 "
            "style='border-collapse:collapse'><tr><th>law</th><th>coefficients (bilinear: "
            "a = tension, b = compression)</th><th>R²</th><th>largest residual</th>"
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


def private_exception(what: str, e: Exception) -> None:
    """Log ``e`` as `log.exception` would, but without its message (an uploaded file's
    error may quote the file's data): its type and traceback."""
    log.error("%s: %s\n%s", what, type(e).__name__,
              "".join(traceback.format_tb(e.__traceback__)).rstrip())


def fit_laws(d, f) -> dict:
    """Each spring law's fit of the curve ``d, f`` (sorted in place by ``d``), or
    the reason there is none."""
    order = np.argsort(d)
    d[:], f[:] = d[order], f[order]
    fits = {}
    for m in SPRING_MODELS:
        try:
            fits[m] = fit_spring(d, f, m)
        except ValueError as e:
            fits[m] = str(e)
    return fits


def read_curve(data):
    """(d, f, fits) of an uploaded load curve, sorted; ValueError if it is not one."""
    d, f = parse_curve_csv(csv_text(data, "the file"))
    return d, f, fit_laws(d, f)
