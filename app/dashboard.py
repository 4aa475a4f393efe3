"""flangedyn dashboard: wiring and template only.

The servable script of the installed package ``flangedyn_app`` (the app/ folder).
``flangedyn serve`` (or ``python app/serve.py``) serves it with the server's options:
the warm start, the limits, the websocket origins. A plain
``panel serve app/dashboard.py`` serves the same page, without those.
"""

from __future__ import annotations

import asyncio
import io
import math
import pathlib
import time

import panel as pn
import param
from bokeh.models import CustomJS

from flangedyn_app.article_view import ArticleView
from flangedyn_app.compare import CompareView
from flangedyn_app.dynamics_view import DynamicsView
from flangedyn_app.energy import EnergyView
from flangedyn_app.film import FilmDownload
from flangedyn_app.flange_view import FlangeView
from flangedyn_app.intro import CODE_CSS, Intro, model_notes
from flangedyn_app.mechanism import MechanismView
from flangedyn_app.mends.debounce import debounce
from flangedyn_app.mends.held_changes import hold_changes
from flangedyn_app.mends.paint import BokehPaint  # noqa: F401  (its script, on every page)
from flangedyn_app.numbers import INPUT_FORMAT, MM, MRAD, eng, significant
from flangedyn_app.mends.kept_stylesheets import LiveAlert, LiveHTML
from flangedyn_app.mends.shown_later import ShownLater
from flangedyn_app.plotting import keep_presented, present_document
from flangedyn_app.player import PageMode, Player
from flangedyn_app.serve import local_stylesheets, mend_the_server, page_query
from flangedyn_app.state import SOLVE_POOL, CUSTOM, FlangeState, coefficient_label, free_session_memory
from flangedyn_app.studies import StudiesView
from flangedyn_app.work import on_the_loop
from flangedyn_app.response import PLANES, PhaseView, SummaryView, TimeView, response_source
from flangedyn import SPRING_MODELS
from flangedyn.presets import PRESETS

#: the package's static files (installed with it)
STATIC = pathlib.Path(__file__).resolve().parent / "static"
MIN_INTERVAL = 0.04  # s: at most ~25 recomputations a second while a slider is dragged
#: Panel waits 50 ms (app/mends/debounce.py) before it processes a change that
#: comes from the browser, gathering a burst into one; the controls here wait this
#: long [ms] instead: a slider step's two messages (value, value_throttled) arrive
#: within a few ms, and the bursts of a drag are gathered by `_schedule` itself
CONTROL_DEBOUNCE_MS = 10
#: the badge over figures that are not of the current controls (FlangeState.freshness)
FRESHNESS = {"fresh": "",
             "computing": "computing… (the figures show the previous result)",
             "stale": "stale: showing the previous result (the values above were not run)"}
#: A computation answered within this delay [s] shows no "computing" state: the
#: badge's text waits for it in the browser (CSS; its data-freshness attribute says
#: "computing" at once) and the figures are dimmed only after it, so a slider step
#: neither flashes the page nor makes the browser restyle and repaint it twice.
COMPUTING_DELAY_S = 0.3
#: a card's header: set apart from its content (Bootstrap's design draws it plain)
CARD_HEADER = "#eef1f4"
#: how the figures of a result that is not current are drawn
DIMMED = {"opacity": "0.45"}
#: The badge keeps its height whatever it says (an empty badge is one line high): a
#: badge that grew and shrank at every step would make the browser lay out the whole
#: Response tab again twice a step (Bokeh re-lays out a layout whose size changed)
BADGE_CSS = (":host { min-height: 1.5em }"
             # one line on a phone too: a long text ends in an ellipsis, never wraps
             " .fd-freshness-badge { display: block; white-space: nowrap; overflow: hidden;"
             " text-overflow: ellipsis }"
             f" .fd-freshness-badge[data-freshness='computing'] {{"
             f" animation: fd-badge-show 0s linear {COMPUTING_DELAY_S}s both }}"
             " @keyframes fd-badge-show { from { visibility: hidden } to { visibility: visible } }")

MODEL_TEXT = """
### The model (article sections 4–5)

A rigid body (mass **m**, inertia **J**) on two axial springs at ±**L**, hit by a
transverse impact θ̇0. Spring deformations, + = tension:
**δ1 = u + Lθ**, **δ2 = u − Lθ**. Equations of motion for every spring law:

    m ü = −( f(δ1) + f(δ2) )
    J θ̈ = −L ( f(δ1) − f(δ2) )

Spring laws (load curve F, Eq. 10): linear F = aδ; bilinear F = aδ (δ ≥ 0),
bδ (δ < 0); quadratic F = aδ² + bδ; cubic F = aδ³ + bδ² + cδ. The **paper**
formulation uses the article's potential ½k(δ)δ²; **load-curve** uses f = F(δ).
Zones: I both springs in tension, II spring 1 tension / spring 2 compression,
III both compressed, IV spring 1 compressed / spring 2 tension. The mass matrix in
spring coordinates is diagonal (uncoupled) exactly when mL² = J.

Linear: closed form; bilinear: exact zone-by-zone modal solution with exact
switch instants; quadratic and cubic: compiled DOP853 (rtol 1e-12).
The full equations and where the article is inconsistent (the app shows what
the equations give, not the article's figures):
<a href="?tab=notes" target="_blank">docs/model.md</a> (the Notes tab).
"""

SLIDERS = {  # name: (label, start, end, step)
    "m": ("m — mass [kg]", 100.0, 5000.0, 10.0),
    "J": ("J — rotary inertia [kg·m²]", 100.0, 10000.0, 10.0),
    "L": ("L — spring distance [m]", 0.1, 5.0, 0.01),
    "theta_dot0": ("dθ/dt at t = 0 — transverse impact [rad/s]", 0.0, 10.0, 0.1),
}


def _css(name):
    return [f"fd-{name}"]


class FlangeApp(pn.viewable.Viewer):
    state = param.ClassSelector(class_=FlangeState)

    def __init__(self, **params):
        params.setdefault("state", FlangeState())
        super().__init__(**params)
        st = self.state
        self._pending = False  # a computation is scheduled on the session's loop
        self._busy = False     # ... or under way on the solve threads
        self._again = False    # ... and another request came in meanwhile
        self._doc = pn.state.curdoc
        self._last_done = 0.0
        self._dimmed = False    # the figures are drawn dimmed (not of the controls)
        self._dim_later = None  # the timeout that dims them if a computation takes long
        if self._doc is not None and self._doc.session_context is not None:
            st.scheduler = self._schedule
        src = response_source()
        self.time_view = TimeView(state=st, source=src)
        self.planes = [PhaseView(state=st, source=src, cursor=True, **PLANES[k])
                       for k in ("u-theta", "delta")]
        self.summary = SummaryView(state=st)
        self.mechanism = MechanismView(state=st)
        self.energy = EnergyView(state=st, x_range=self.time_view.x_follow.range)
        self.views = [self.time_view, *self.planes, self.summary, self.mechanism, self.energy]
        self.player = Player()
        self.page_mode = PageMode()
        self.page_mode.param.watch(self._present, "present")
        keep_presented(self._doc, self.page_mode)
        self.intro = Intro()
        self.w_intro = pn.widgets.Button(name="Introduction", css_classes=["fd-intro-show"],
                                         button_type="light", margin=(0, 10), width=120,
                                         height=32, sizing_mode="fixed")
        self.w_intro.on_click(lambda e: self._show_intro())
        # a click in the u–θ plane starts the motion there: the browser tells the
        # player to play the new run from its start, the server sets (u0, θ0)
        uth = self.planes[0].fig
        uth.js_on_event("tap", CustomJS(
            code="document.dispatchEvent(new CustomEvent('fd-restart'))"))
        uth.on_event("tap", self._tap)
        self._build_controls()
        st.param.watch(self._redraw, "generation")
        st.param.watch(self._model_changed, ["model", "a", "b", "c"])
        st.param.watch(self._show_message, ["message", "message_kind"])
        st.param.watch(self._show_freshness, "freshness")
        self._redraw()
        self._model_changed()
        self._show_message()

    # ---- controls ---------------------------------------------------------
    def _scaled_input(self, name: str, label: str, scale: float):
        """A number field for the state's ``name`` (SI) shown times ``scale`` (m in mm),
        to what it can tell (no float noise either way); an emptied field keeps the
        value and says so, as the other fields do."""
        st = self.state
        w = pn.widgets.FloatInput(name=label, value=significant(getattr(st, name) * scale),
                                  css_classes=_css(name), sizing_mode="stretch_width",
                                  start=None, end=None)
        showing = []

        def to_state(event):
            if showing:
                return
            if event.new is None:
                st._emptied(name)  # its trigger shows the value again (to_field)
            else:
                setattr(st, name, significant(event.new / scale))

        def to_field(*_):
            showing.append(True)
            try:
                w.value = significant(getattr(st, name) * scale)
            finally:
                showing.pop()
        w.param.watch(to_state, "value")
        st.param.watch(to_field, name)
        return w

    def _build_controls(self):
        st = self.state
        labels = {"custom (your own values)": CUSTOM} | {
            f"{n} — {p.title}": n for n, p in PRESETS.items()}
        self.w_preset = pn.widgets.Select.from_param(
            st.param.preset, name="Preset (the article's figures)", options=labels,
            css_classes=_css("preset"), sizing_mode="stretch_width")
        self.w_model = pn.widgets.Select.from_param(
            st.param.model, name="Stiffness model", css_classes=_css("model"),
            sizing_mode="stretch_width")
        self.w_coeffs = {k: pn.widgets.FloatInput.from_param(
            st.param[k], css_classes=_css(k), format=INPUT_FORMAT, sizing_mode="stretch_width")
            for k in "abc"}
        self.w_formulation = pn.widgets.RadioButtonGroup.from_param(
            st.param.formulation, name="Force formulation", css_classes=_css("formulation"),
            button_type="default", sizing_mode="stretch_width")
        self.formulation_help = pn.pane.Markdown(
            pn.bind(lambda f: f"*{st.formulation_help}*", st.param.formulation),
            css_classes=["fd-formulation-help"], margin=(0, 10))
        rows = []
        self.w_sliders = {}
        for name, (label, lo, hi, step) in SLIDERS.items():
            slider = pn.widgets.FloatSlider.from_param(
                st.param[name], name=label, start=lo, end=hi, step=step,
                css_classes=_css(name), sizing_mode="stretch_width")
            # the exact entry takes any number (start/end None): the library, not
            # the widget, says what is wrong with J = 0 or a negative m
            entry = pn.widgets.FloatInput.from_param(
                st.param[name], name="", width=95, css_classes=_css(f"{name}-entry"),
                margin=(22, 5, 5, 5), start=None, end=None)
            self.w_sliders[name] = (slider, entry)
            rows.append(pn.Row(slider, entry, sizing_mode="stretch_width"))
        self.w_uncouple = pn.widgets.Button(name="Make it uncoupled (J = mL²)",
                                            css_classes=_css("uncouple"),
                                            sizing_mode="stretch_width")
        self.w_uncouple.on_click(lambda e: st.make_uncoupled())
        self.coupling = LiveHTML(pn.bind(self._coupling_html, st.param.m, st.param.J,
                                             st.param.L), css_classes=["fd-coupling"])
        # the initial displacement in mm and rotation in mrad, as every plot shows them
        # (the state, the URL and the data files stay SI)
        init = [self._scaled_input("u0", "u0 [mm]", MM),
                self._scaled_input("theta0", "θ0 [mrad]", MRAD),
                pn.widgets.FloatInput.from_param(st.param.u_dot0, name="du/dt at t = 0 [m/s]",
                                                 css_classes=_css("u_dot0"),
                                                 sizing_mode="stretch_width")]
        self.w_spring1 = pn.widgets.Checkbox.from_param(
            st.param.spring1_only, name="Only spring 1 moving (dδ2/dt = 0 at t = 0)",
            css_classes=_css("spring1_only"))
        self.w_dd1 = pn.widgets.FloatInput.from_param(
            st.param.delta_dot1_0, name="dδ1/dt at t = 0 [m/s]", css_classes=_css("delta_dot1_0"),
            sizing_mode="stretch_width")
        self.w_damping = pn.widgets.FloatInput.from_param(
            st.param.damping, name="Damping c per spring [N·s/m] (0 = the article's model)",
            css_classes=_css("damping"), sizing_mode="stretch_width", start=None, end=None)
        self.w_t_end = pn.widgets.FloatInput.from_param(
            st.param.t_end, name="Duration [s]", css_classes=_css("t_end"),
            sizing_mode="stretch_width", start=None, end=None)
        self.w_n = pn.widgets.IntInput.from_param(
            st.param.n_points, name="Output points [-]", css_classes=_css("n_points"),
            sizing_mode="stretch_width")
        self.init_card = pn.Card(*init, self.w_spring1, self.w_dd1, self.w_damping,
                                 self.w_t_end, self.w_n,
                                 title="Initial state and duration", collapsed=False,
                                 header_background=CARD_HEADER,
                                 css_classes=["fd-initial"], sizing_mode="stretch_width")
        self.dl_csv = pn.widgets.FileDownload(
            callback=self._csv, filename="flangedyn-response.csv", label="Download response (CSV)",
            css_classes=_css("download-csv"), button_type="primary", sizing_mode="stretch_width")
        self.dl_json = pn.widgets.FileDownload(
            callback=self._json, filename="flangedyn-summary.json", label="Download summary (JSON)",
            css_classes=_css("download-json"), sizing_mode="stretch_width")
        self.message = LiveAlert("", alert_type="info", visible=False,
                                     css_classes=["fd-message"], sizing_mode="stretch_width")
        self.freshness = LiveHTML(self._freshness_html(), css_classes=["fd-freshness"],
                                      sizing_mode="stretch_width", margin=(0, 10),
                                      stylesheets=[BADGE_CSS])
        self.sidebar = [self.w_preset, self.w_model, *self.w_coeffs.values(),
                        self.w_formulation, self.formulation_help, *rows, self.w_uncouple,
                        self.coupling, self.init_card, self.dl_csv, self.dl_json,
                        FilmDownload(state=st)]
        typed = (*self.w_coeffs.values(), *(w for pair in self.w_sliders.values() for w in pair),
                 *init, self.w_dd1, self.w_damping, self.w_t_end, self.w_n)
        for w in typed:
            debounce(w, CONTROL_DEBOUNCE_MS)
        for w in (self.w_preset, self.w_model, self.w_formulation, self.w_spring1, *typed):
            # a browser change's consequences (the paired entry, the URL, the
            # badge) go to the page as one message, not one each
            hold_changes(w)

    def _coupling_html(self, *_):  # bound to m, J, L so it redraws with them
        ratio = self.state.coupling
        if ratio is None:
            return "<span class='fd-coupling-state'>mL²/J undefined (m, J or L not valid)</span>"
        unc = self.state.uncoupled
        color = "#1a7f37" if unc else "#8250df"
        text = "uncoupled" if unc else "inertially coupled"
        return (f"<span class='fd-coupling-state' style='color:{color};font-weight:bold'>"
                f"{text}</span> (mL²/J = {ratio:.4g})")

    def _model_changed(self, *_):
        model = self.state.model
        for k, w in self.w_coeffs.items():
            label = coefficient_label(model, k)
            w.visible = label is not None
            if label:  # the value in engineering notation beside its SI entry
                unit = SPRING_MODELS[model].coefficient_info[k][0]
                w.name = f"{label}: {eng(getattr(self.state, k), unit)}"

    def _show_message(self, *_):
        st = self.state
        self.message.object = st.message
        self.message.alert_type = st.message_kind
        self.message.visible = bool(st.message)

    def _freshness_html(self) -> str:
        f = self.state.freshness
        return (f"<span class='fd-freshness-badge' data-freshness='{f}' style='color:#6e4b00;"
                f"font-weight:bold'>{FRESHNESS[f]}</span>")

    def _show_freshness(self, *_):
        """Figures that are not of the current controls say so, and are dimmed: at
        once when the values were refused, after COMPUTING_DELAY_S while computing."""
        f = self.state.freshness
        with pn.io.hold(self._doc):  # the badge and the dimming in one message
            self.freshness.object = self._freshness_html()
            if self._dim_later is not None:
                try:
                    self._doc.remove_timeout_callback(self._dim_later)
                except ValueError:  # it has run
                    pass
                self._dim_later = None
            if (f == "computing" and self._doc is not None
                    and self._doc.session_context is not None):
                self._dim_later = self._doc.add_timeout_callback(
                    self._dim_if_computing, int(COMPUTING_DELAY_S * 1000))
            else:
                self._dim(f != "fresh")

    def _dim_if_computing(self):
        self._dim_later = None
        if self.state.freshness == "computing":
            self._dim(True)

    def _dim(self, on: bool):
        if on != self._dimmed:
            self._dimmed = on
            self._apply_dim()

    def _apply_dim(self):
        dim = DIMMED if self._dimmed else {k: "1" for k in DIMMED}
        with pn.io.hold(self._doc):
            parts = getattr(self, "_parts", {})
            for view in (parts.get("planes"), self.summary.pane, self.time_view.__panel__(),
                         self.energy.__panel__()):
                if view is not None:
                    view.styles = {**view.styles, **dim}

    # ---- computation and drawing --------------------------------------------
    def _schedule(self):
        # A change that arrives when the session is idle is computed on the next
        # tick (a keyboard step, a typed value). One that arrives within
        # MIN_INTERVAL of the last computation (a dragged slider), or while one is
        # being solved, is coalesced: a single later computation picks up the
        # latest values, so no backlog builds up. The solve itself runs on the
        # server's solve threads, never on this session's event loop.
        if self._pending:
            return
        self._pending = True
        wait = MIN_INTERVAL - (time.monotonic() - self._last_done)
        if wait > 0:
            self._doc.add_timeout_callback(self._run, int(wait * 1000) + 1)
        else:
            self._doc.add_next_tick_callback(self._run)

    def _run(self):
        self._pending = False
        if self._busy:
            self._again = True
            return
        self._busy = True
        self.state.submit(self._deliver, done=self._finished)

    def _deliver(self, fn):
        """Run ``fn`` on this session's loop (called from a solve thread), its
        changes to the page sent as one message: the figures, the summary, the
        badge and the dimming of a result arrive together."""
        def held():
            with pn.io.hold(self._doc):
                fn()
        on_the_loop(self._doc, held)

    def _finished(self, latest):
        self._busy = False
        self._last_done = time.monotonic()
        if self._again or not latest:
            self._again = False
            self._schedule()

    def _redraw(self, *_):
        res = self.state.result
        if res is None:
            return
        gen = self.state.generation
        with pn.io.hold(self._doc):
            for v in self.views:
                v.update(res, gen)

    async def _csv(self):
        # 100 000 rows in full precision: half a second of formatting, made on the
        # solve threads while the loop goes on
        res = self.state.result
        return io.StringIO(await asyncio.wrap_future(SOLVE_POOL.submit(res.csv_text)))

    def _json(self):
        return io.StringIO(self.state.summary_json())

    def _tap(self, event):
        """(u0, θ0) = the clicked point, to the resolution of a pixel or so (no float
        noise in the fields or the URL)."""
        xr, yr = self.planes[0].x_follow.range, self.planes[0].y_follow.range

        def snap(v, lo, hi):
            q = 10.0 ** math.floor(math.log10(max(abs(hi - lo), 1e-300) / 500))
            return float(f"{round(v / q) * q:.12g}")
        if event.x is None or event.y is None:
            return
        self.state.param.update(theta0=snap(event.x, xr.start, xr.end),
                                u0=snap(event.y, yr.start, yr.end))

    def _present(self, *_):
        on = self.page_mode.present
        with pn.io.hold(self._doc):
            for v in (*self.views, self.player):
                if hasattr(v, "present"):
                    v.present(on)
            self.player.css_classes = ["fd-player", *(["fd-present"] if on else [])]
            present_document(self._doc, on)  # the other tabs' figures too
            # the introduction is for reading, not for projecting
            self.intro.visible = not on and not self.intro.dismissed
            self._arrange()

    def _arrange(self):
        """The Response tab's order: presentation mode puts the (compact) summary after
        the time plots, so that at 1280×720 the mechanism, the u–θ plane and the first
        time plot fit on the screen, and folds the mode table away."""
        parts = getattr(self, "_parts", None)
        if parts is None:
            return
        on = self.page_mode.present
        summary = [self.summary.pane, parts["details"]]
        parts["modes"].visible = parts["details"].visible = not on
        self._response.objects = [
            self.message, self.freshness, self.intro, self.player, parts["planes"],
            *([] if on else summary), self.time_view, *(summary if on else []), self.energy,
            parts["modes"], parts["about"]]

    def _show_intro(self):
        self.intro.show()
        tabs = getattr(self, "_tabs", None)
        if tabs is not None:
            tabs.active = 0

    # ---- layout ---------------------------------------------------------------
    def __panel__(self):
        summ = self.summary
        about = pn.Row(pn.pane.Markdown(MODEL_TEXT, sizing_mode="stretch_width",
                                        stylesheets=[CODE_CSS]),
                       pn.pane.SVG(str(STATIC / "schematic.svg"), width=380,
                                   css_classes=["fd-schematic"]),
                       sizing_mode="stretch_width")
        # the motion first: the mechanism beside the u–θ plane, the δ1–δ2 plane
        # after them (each moves to a row of its own on a narrow screen)
        tile = dict(styles={"flex": "1 1 340px", "min-width": "0"}, sizing_mode="stretch_width")
        planes = pn.FlexBox(pn.Column(self.mechanism, **tile),
                            *[pn.Column(v, **tile) for v in self.planes],
                            flex_wrap="wrap", css_classes=["fd-planes"],
                            sizing_mode="stretch_width")
        # a wide table scrolls inside its card on a phone (the page does not)
        summ.modes.styles = {"overflow-x": "auto"}
        self._parts = {
            "planes": planes,
            "modes": pn.Card(summ.modes, title="Each zone's stiffnesses, natural frequencies "
                             "and mode shapes", collapsed=False, css_classes=["fd-modes-card"],
                             header_background=CARD_HEADER,
                             sizing_mode="stretch_width"),
            # how the result was computed and checked, folded under the summary
            "details": (details := pn.Card(
                summ.details, title="Details: the solver, the energy check, the switch "
                "instants", collapsed=True, css_classes=["fd-details-card"],
                header_background=CARD_HEADER, sizing_mode="stretch_width")),
            "about": pn.Card(about, title="About the model", collapsed=True,
                             header_background=CARD_HEADER,
                             sizing_mode="stretch_width")}
        details.param.watch(lambda e: setattr(summ, "details_shown", not e.new), "collapsed")
        # what is below the fold is drawn once the rest is
        response = self._response = ShownLater(
            later=[self.time_view, self.energy, self._parts["details"], self._parts["modes"],
                   self._parts["about"]],
            sizing_mode="stretch_width",
            # presentation mode's larger type is for the other tabs' controls and text
            # (dashboard.css): this tab has a layout of its own for a 1280x720
            # projector, with the figures' type enlarged in the figures
            stylesheets=[":host { --bokeh-font-size: initial; }"])
        self._arrange()
        self._apply_dim()  # dimmed already if the values were refused before this
        # The other tabs are built when first opened (most sessions never open
        # them: less memory per session, a faster first render): until then each is
        # an empty column. Not Panel's dynamic tabs: those send a tab's models anew
        # each time it is opened, and the browser builds every view of it again
        # (1.2-1.5 s to come back to Response); here a tab seen before is only shown
        # again (docs/benchmarks.md). Compare and Dynamics compute only while shown.
        builders = {1: lambda: StudiesView(state=self.state),
                    2: lambda: CompareView(state=self.state),
                    3: lambda: FlangeView(state=self.state,
                                          on_use=lambda: setattr(tabs, "active", 0)),
                    4: lambda: DynamicsView(state=self.state),
                    5: lambda: ArticleView(state=self.state,
                                           on_load=lambda: setattr(tabs, "active", 0)),
                    6: model_notes}
        holders = {i: pn.Column(sizing_mode="stretch_width") for i in builders}
        built = {}
        tabs = pn.Tabs(("Response", response), ("Studies", holders[1]), ("Compare", holders[2]),
                       ("Flange", holders[3]), ("Dynamics", holders[4]), ("Article", holders[5]),
                       ("Notes", holders[6]), dynamic=False,
                       css_classes=["fd-tabs"], sizing_mode="stretch_width",
                       # on a phone the tab names wrap instead of running off the screen
                       stylesheets=[".bk-headers-wrapper { flex-wrap: wrap; }",
                                    # readable from the back of the room
                                    ":host-context(body.fd-present) .bk-tab "
                                    "{ font-size: 20px; padding: 6px 16px; }"])
        self._tabs = tabs

        def opened(event):
            i = event.new
            if i in builders and i not in built:
                built[i] = builders[i]()
                holders[i].objects = [built[i]]
            if self.page_mode.present:  # the tab's figures in the projector's type
                present_document(self._doc, True)
            for k in (2, 4):  # Compare and Dynamics compute only while shown
                if k in built:
                    built[k].active = i == k
        tabs.param.watch(opened, "active")
        self._open_asked_tab()  # (once the tab it opens is built when opened)
        return tabs

    def _open_asked_tab(self):
        # the docs/model.md link opens the page on its Notes tab (?tab=notes)
        args = pn.state.session_args if pn.state.curdoc is not None else {}
        tabs = getattr(self, "_tabs", None)
        if tabs is not None and (args.get("tab") or [b""])[0] == b"notes":
            tabs.active = 6

    def read_query(self):
        """What the visitor's address asks for: the controls' values and the page
        mode (synced with the address), the tab. (A page made ahead is taken only by
        an address without a query, app/mends/pages_ahead.py.)"""
        if pn.state.location is not None:
            page_query(pn.state.location)  # a session made at its websocket's connection
        self._open_asked_tab()

    def template(self):
        # Bootstrap's template pulls nothing from a CDN: the page works offline
        tpl = pn.template.BootstrapTemplate(
            title="flangedyn — bolted flange joint vibration",
            # one root for the whole sidebar: each root added to a document makes
            # Bokeh walk every model again, so a root per widget makes every new
            # session slow to build
            sidebar=[pn.Column(*self.sidebar, sizing_mode="stretch_width")],
            main=[self], sidebar_width=380,
            header=[pn.Row(self.page_mode, self.w_intro, margin=0, width=340, height=36,
                           sizing_mode="fixed")],
            header_background="#0b3d5c",
            # a phone lays the page out at its own width (no zoomed-out desktop page)
            meta_viewport="width=device-width, initial-scale=1",
            # the page's own rules (phone layout, presentation mode): inline, no request
            raw_css=[(STATIC / "dashboard.css").read_text(encoding="utf-8")],
            # no header spinner: a slider step would toggle it twice, each time a
            # message to the page and a repaint, for a step that is done before it
            # shows; anything slow (a study) shows its own progress bar
            busy_indicator=None)
        return tpl


#: what the page shows, at once, when its connection to the server is lost (the
#: server stopped, a proxy's backend died): a reload reaches a living server, and the
#: controls' values are in the address (`location.sync`), so it comes back as it was
CONNECTION_LOST_JS = """
if (document.querySelector('.fd-lost')) { return; }
const el = document.createElement('div');
el.className = 'fd-lost';
el.setAttribute('role', 'alert');
el.innerHTML = '<b>The connection to the server was lost.</b> Nothing you change is ' +
  'computed until the page is reloaded; your values are kept in its address. ';
const button = document.createElement('button');
button.className = 'fd-lost-reload';
button.textContent = 'Reload';
button.addEventListener('click', () => window.location.reload());
el.appendChild(button);
document.body.appendChild(el);
"""


def serve_app():
    if pn.state.curdoc is not None:
        local_stylesheets(pn.state.curdoc)  # before any model is made: offline styles
        mend_the_server()  # before the page's websocket opens
        pn.state.curdoc.js_on_event("connection_lost", CustomJS(code=CONNECTION_LOST_JS))
    pn.state.on_session_destroyed(free_session_memory)
    st = FlangeState()
    app = FlangeApp(state=st)
    if pn.state.location is not None:
        pn.state.location.sync(st, {k: k for k in ("preset", *FlangeState.CONTROLS)})
        pn.state.location.sync(app.page_mode, {"present": "present"})
    app.read_query()
    return app.template()


# filedropper: the uploads (app/mends/upload.py), whose scripts the page loads from the start;
# app/mends/static/bokeh-paint.js comes with every page through its component
# (app/mends/paint.py)
pn.extension("filedropper", "mathjax", notifications=False, sizing_mode="stretch_width")

if pn.state.served:
    serve_app().servable()
