"""The dashboard's Identify action (app/identify_view.py), outside a served page:
the identification runs at once, as `app.work.beside_the_loop` does without one."""

import numpy as np
import pytest

pytest.importorskip("panel")

import flangedyn as fd  # noqa: E402
from flangedyn.record import model_channel  # noqa: E402


def _csv(system, name="theta", quantity="theta", t_end=0.6, n=1200):
    t = np.linspace(0, t_end, n)
    r = fd.simulate(system, theta_dot0=1.0, t_eval=t)
    y = model_channel(r, name)
    y = y + 0.02 * y.std() * np.random.default_rng(0).standard_normal(n)
    return f"t,{quantity}\n" + "".join(f"{a:.10g},{b:.10g}\n" for a, b in zip(t, y))


@pytest.fixture
def page():
    from bokeh.models import Range1d
    from bokeh.plotting import figure

    from flangedyn_app.measured import MeasuredOverlay
    from flangedyn_app.state import FlangeState
    state = FlangeState()
    fig = figure()
    fig.line([0, 1], [0, 1], legend_label="u")   # the overlay adds its entry to a legend
    view = MeasuredOverlay(figure=fig, x_range=Range1d(), state=state)
    view.update(state.result)
    return state, view


def test_identify_shows_intervals_overlays_and_loads_the_sidebar(page):
    state, view = page
    truth = fd.System(1000, 2500, 1, fd.make_spring("bilinear", a=21e6, b=27e6),
                      damping=4000.0)
    view._uploaded("hammer.csv", _csv(truth, "accel@0", "u_ddot"))
    panel = view.identify
    assert not panel.go.disabled
    panel.start()
    res = panel.result
    assert res is not None, panel.info.object
    assert "fd-identify-table" in panel.info.object and "95 %" in panel.info.object
    assert panel.fig.visible and len(panel.src.data["fit"]) == 1200
    assert panel.load.visible
    panel.load_into_state()
    assert state.preset == "custom" and state.model == "bilinear"
    # the sidebar keeps a stiffness to 5 significant digits (no float noise in the URL)
    assert state.a == pytest.approx(res.estimates["a"], rel=5e-5) and state.a == float(
        f"{res.estimates['a']:.5g}")
    assert state.damping == pytest.approx(res.estimates["damping"])
    assert state.theta_dot0 == pytest.approx(res.estimates["theta_dot0"])


def test_over_the_budget_is_refused_where_the_result_would_be(page, monkeypatch):
    import flangedyn_app.identify_view as iv
    state, view = page
    view._uploaded("hammer.csv", _csv(state.result.system))
    monkeypatch.setattr(iv, "PAGE_IDENTIFY_SECONDS", 1e-4)
    view.identify.start()
    assert "identify: this identification needs about" in view.identify.info.object
    assert view.identify.result is None and not view.identify.load.visible
    assert not view.identify.go.disabled   # ready for another try


def test_cancel_stops_it_and_says_so(page, monkeypatch):
    import flangedyn_app.identify_view as iv
    state, view = page
    view._uploaded("hammer.csv", _csv(state.result.system))
    panel = view.identify
    seen = []

    def later(doc, fn):   # the first progress report cancels
        seen.append(1)
        panel.cancel()
        fn()
    monkeypatch.setattr(iv, "later", later)
    panel.start()
    assert seen and "identify: cancelled" in panel.info.object
    assert panel.result is None
