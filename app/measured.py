"""The measured-response overlay of the Response tab: an uploaded record (t and u,
θ or an acceleration) drawn over the simulation, with the damping ratio its decay
gives. Reading, the damping estimate and the model's acceleration come from
`flangedyn.measured`; this component only draws them.
"""

from __future__ import annotations

import html
import logging

import numpy as np
import panel as pn
import param
from bokeh.core.properties import value
from bokeh.models import ColumnDataSource, LegendItem, Range1d

from flangedyn.measured import estimate_damping_ratio, model_acceleration, parse_measured_csv
from flangedyn.record import from_measured

from .identify_view import IdentifyPanel
from .plotting import FIRST, MEASURED, legend, make_figure, stand_in
from .mends.upload import Upload
from .work import beside_the_loop

log = logging.getLogger("flangedyn.app")

HELP = ("Overlay a measured response: a CSV with the header <code>t</code> and one of "
        "<code>u</code> [m], <code>theta</code> [rad], <code>u_ddot</code> [m/s²], "
        "<code>theta_ddot</code> [rad/s²].")
ACCEL_LABEL = {"u_ddot": "ü [m/s²]", "theta_ddot": "θ̈ [rad/s²]"}


class MeasuredOverlay(pn.viewable.Viewer):
    """A displacement record (u, or θ drawn as L·θ) is overlaid on ``figure``; an
    acceleration gets a plot of its own on ``x_range``, built with the first one."""

    figure = param.Parameter(doc="the displacement figure the u / L·θ record is drawn on")
    x_range = param.ClassSelector(class_=Range1d, doc="the time axis shared with it")
    state = param.Parameter(default=None, doc="the FlangeState the Identify action's "
                            "result is loaded into (its button is hidden without one)")

    def __init__(self, **params):
        super().__init__(**params)
        self.measured = None  # (quantity, t, values)
        self.estimate = None  # estimate_damping_ratio of the record
        self._drawn = (None, None)  # the record and the L the overlay was drawn for
        self.src = ColumnDataSource(name="fd-src-measured", data=dict(t=[], y=[]))
        self.renderer = self.figure.line("t", "y", source=self.src, color=MEASURED,
                                         line_width=1.4, line_dash="dashed", visible=False)
        self.acc_src = ColumnDataSource(name="fd-src-accel", data=dict(t=[], sim=[], meas=[]))
        self.acc_fig = None
        self._doc = pn.state.curdoc
        self.upload = Upload(css_classes=["fd-measured-upload"], on_upload=self._uploaded,
                             on_refused=self._error)
        self.info = pn.pane.HTML(HELP, css_classes=["fd-measured-info"],
                                 sizing_mode="stretch_width")
        self._acc_holder = pn.Column(sizing_mode="stretch_width")
        self.identify = IdentifyPanel(state=self.state)
        self._layout = pn.Column(self._acc_holder,
                                 pn.Row(self.upload, self.info, sizing_mode="stretch_width"),
                                 self.identify, sizing_mode="stretch_width")
        self._last = None

    def _uploaded(self, name, data):
        # read and analysed on the solve threads: a large file holds up no page
        self.info.object = f"<span class='fd-measured-reading'>reading {html.escape(name)}…</span>"
        beside_the_loop(self._doc, read_measured, data, then=self._read)

    def _read(self, future):
        try:
            self.measured, self.estimate, record = future.result()
        except ValueError as e:
            self._error(str(e))
            return
        except Exception as e:  # a bug, not the file: its type in the log, never the data
            log.error("measured upload: %s", type(e).__name__)
            self._error(f"the file could not be read ({type(e).__name__})")
            return
        system = self._last.system if self._last is not None else None
        if isinstance(record, str):   # readable, but not a record to identify from
            self.identify.set_record(None, system)
            self.identify.info.object = f"<i>identify: {html.escape(record)}</i>"
        else:
            self.identify.set_record(record, system)
        if self._last is not None:
            self.update(self._last)

    def _error(self, message: str):
        self.info.object = (f"<b class='fd-measured-error'>upload: "
                            f"{html.escape(message[:300])}</b>")

    def update(self, res) -> None:
        self._last = res
        self.identify.set_system(res.system)
        if self.measured is None:
            return
        q, t, x = self.measured
        if q in ("u", "theta"):
            self._displacement(res, q, t, x)
        else:
            self._acceleration(res, q, t, x)
        self.info.object = self._describe(res.system, q, t)

    def _displacement(self, res, q, t, x):
        L = res.system.L
        record, drawn_L = self._drawn
        if record is not self.measured or (q == "theta" and drawn_L != L):  # L·θ moves with L
            self.src.data = {"t": t, "y": x if q == "u" else L * x}
            self._drawn = (self.measured, L)
        if self.acc_fig is not None:
            self.acc_fig.visible = False
        if not self.renderer.visible:  # its legend entry appears with it
            self.renderer.visible = True
            leg = self.figure.legend[0]
            leg.items = [*leg.items, LegendItem(
                label=value(f"measured {'u' if q == 'u' else 'L·θ'}"),
                renderers=[stand_in(self.figure, self.renderer)])]

    def _acceleration(self, res, q, t, x):
        sim = model_acceleration(res, q)
        n = res.t.size
        # one source, two curves on their own instants: each is NaN on the other's
        self.acc_src.data = {"t": np.concatenate([res.t, t]),
                             "sim": np.concatenate([sim, np.full(t.size, np.nan)]),
                             "meas": np.concatenate([np.full(n, np.nan), x])}
        f = self._accel_figure()
        f.title.text = f"acceleration {ACCEL_LABEL[q]}: measured vs model"
        f.yaxis.axis_label = ACCEL_LABEL[q]
        f.visible = True

    def _accel_figure(self):
        if self.acc_fig is None:
            f = make_figure("fd-time-accel", height=190, x_range=self.x_range,
                            title="acceleration: measured vs model")
            model = f.line("t", "sim", source=self.acc_src, color=FIRST)
            meas = f.line("t", "meas", source=self.acc_src, color=MEASURED, line_dash="dashed")
            legend(f, [("model", model), ("measured", meas)])
            f.xaxis.axis_label = "t [s]"
            self.acc_fig = f
            self._acc_holder.objects = [pn.pane.Bokeh(f, sizing_mode="stretch_width")]
        return self.acc_fig

    def _describe(self, system, q, t) -> str:
        est = self.estimate
        if est["zeta"] is None:
            zeta = f"no damping estimate: {html.escape(est['reason'])}"
        else:
            try:
                c = system.damping_for_ratio(max(est["zeta"], 0.0))
                ctext = f" (for these springs: c ≈ {c:.4g} N·s/m)"
            except ValueError:
                ctext = ""
            zeta = (f"damping ratio from the decay of {est['peaks']} peaks: "
                    f"<b class='fd-measured-zeta'>ζ ≈ {est['zeta']:.4g}</b>, at "
                    f"{est['f_d_hz']:.4g} Hz{ctext}")
        return f"measured <b>{q}</b>, {t.size} points, {t[0]:.4g} … {t[-1]:.4g} s; {zeta}"

    def __panel__(self):
        return self._layout


def read_measured(data):
    """(record, damping estimate, identification record) of an uploaded file;
    ValueError if it is not one. The last is a `flangedyn.record.Record`, or the
    reason (str) the record cannot be identified from."""
    record = parse_measured_csv(data)
    try:
        channels = from_measured(*record)
    except ValueError as e:
        channels = str(e)
    return record, estimate_damping_ratio(*record[1:]), channels
