"""The baseline for bench_dashboard.py: one slider, one 2000-point curve."""

import numpy as np
import panel as pn
from bokeh.models import ColumnDataSource
from bokeh.plotting import figure

pn.extension()

t = np.linspace(0, 1, 2000)
src = ColumnDataSource(name="fd-src-minimal", data={"t": t, "y": np.sin(2 * np.pi * t)})
src.tags = [0]
p = figure(height=300, sizing_mode="stretch_width")
p.line("t", "y", source=src)
slider = pn.widgets.FloatSlider(name="f", start=0.0, end=10.0, step=0.1, value=1.0,
                                css_classes=["fd-theta_dot0"])


def update(event):
    with pn.io.hold():
        src.data = {"t": t, "y": np.sin(2 * np.pi * event.new * t)}
        src.tags = [src.tags[0] + 1]


slider.param.watch(update, "value")
pn.Column(slider, pn.pane.Bokeh(p)).servable()
