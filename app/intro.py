"""What a class reads first: a short introduction at the top of the Response tab, and
docs/model.md rendered as the page's Notes tab.

The introduction is shown on a first visit and can be hidden; the browser remembers
that in localStorage, so a later visit starts without it (the Introduction button
brings it back). The equations are typeset by MathJax, Bokeh's own bundle, which the
server serves itself (nothing from a CDN; its SVG output needs no web fonts, which
KaTeX would, and Panel does not bundle them). The zone pictures are drawn by the
mechanism's own geometry (app/mechanism.py).
"""

from __future__ import annotations

import pathlib

import panel as pn
import param
from panel.viewable import Child

from flangedyn.system import ZONE_NAMES

from .mechanism import zone_picture

#: the package's static files (installed with it: pyproject.toml's package-data)
STATIC = pathlib.Path(__file__).resolve().parent / "static"
#: docs/model.md, which the package carries (app/static/model.md links to it)
MODEL_MD = STATIC / "model.md"
#: the Notes tab's place among the tabs and the link that opens it in a new window
NOTES_QUERY = "?tab=notes"

SENTENCES = """
**The model in two sentences.** A rigid body (mass m, rotary inertia J) stands on two
axial springs at ±L and is set rocking by a transverse impact θ̇0. The springs pull
back differently in tension and in compression, so the body also rises and sinks as
it rocks, and which springs are stretched (the **zone**) decides how it moves next.

▶ **Play** runs it at 1/50 speed (a 20 Hz swing takes 2.5 s), the time bar steps
through it, a **click in the u–θ plane** starts it there. All the equations:
<a href="{notes}" target="_blank" class="fd-model-link">docs/model.md</a>.
"""

EQUATIONS = r"""
$$\begin{aligned}
&\delta_1 = u + L\theta,\quad \delta_2 = u - L\theta\qquad(+ = \text{tension})\\
&m\ddot u = -\bigl(f(\delta_1) + f(\delta_2)\bigr),\quad
 J\ddot\theta = -L\bigl(f(\delta_1) - f(\delta_2)\bigr)\\
&E = \tfrac12\bigl(m\dot u^2 + J\dot\theta^2\bigr) + V(\delta_1) + V(\delta_2) = E_0
\end{aligned}$$
"""

ZONE_CAPTIONS = {
    1: "both springs in tension: up",
    2: "1 in tension, 2 in compression",
    3: "both in compression: down",
    4: "1 in compression, 2 in tension",
}


def _zones():
    """The four zones, each a small picture of the body in it and a caption."""
    cards = []
    for z, caption in ZONE_CAPTIONS.items():
        cards.append(pn.pane.HTML(
            f"<div style='display:flex;gap:4px;align-items:center'>{zone_picture(z, size=64)}"
            f"<div style='font-size:12px;line-height:1.2'><b>zone {ZONE_NAMES[z]}</b>"
            f"<br>{caption}</div></div>",
            width=146, margin=(2, 2), css_classes=[f"fd-zone-card-{ZONE_NAMES[z]}"]))
    return pn.FlexBox(*cards, flex_wrap="wrap", css_classes=["fd-zone-pictures"], max_width=300,
                      sizing_mode="stretch_width")


def intro_content():
    """The introduction's body: the schematic and the four zones beside the model in
    two sentences, how to play it and the equations."""
    text = pn.Column(
        pn.pane.Markdown(SENTENCES.format(notes=NOTES_QUERY), margin=(0, 5),
                         styles={"font-size": "14px"}, sizing_mode="stretch_width"),
        pn.pane.LaTeX(EQUATIONS, renderer="mathjax", margin=(0, 5), styles={"font-size": "13px"},
                      css_classes=["fd-equations"], sizing_mode="stretch_width"),
        styles={"flex": "1 1 360px", "min-width": "0"}, sizing_mode="stretch_width")
    # inline (not an <img>): its labels are text a reader can select and a test can measure
    schematic = pn.pane.SVG(str(STATIC / "schematic.svg"), width=300, encode=False,
                            css_classes=["fd-schematic"], margin=(2, 0))
    pictures = pn.Column(schematic, _zones(), width=304,
                         styles={"flex": "0 0 auto"})
    return pn.FlexBox(pictures, text, flex_wrap="wrap", sizing_mode="stretch_width")


class Intro(pn.custom.JSComponent):
    """The introduction (``fd-intro``): shown until hidden, and remembered as hidden
    in the browser's localStorage (key ``fd-intro-dismissed``)."""

    content = Child()
    dismissed = param.Boolean(default=False, doc="hidden (by its button, or remembered)")

    _esm = """
const KEY = "fd-intro-dismissed"
export function render({model, view}) {
  const box = document.createElement("div")
  box.className = "fd-intro-box"
  const head = document.createElement("div")
  head.className = "fd-intro-head"
  const title = document.createElement("strong")
  title.textContent = "What you are looking at"
  const hide = document.createElement("button")
  hide.type = "button"
  hide.className = "fd-intro-dismiss"
  hide.textContent = "Got it \u2014 hide this"
  head.append(title, hide)
  box.append(head, model.get_child("content"))
  const shown = () => { view.el.style.display = model.dismissed ? "none" : "" }
  let stored = null
  try { stored = window.localStorage.getItem(KEY) } catch (e) {}
  if (stored === "1" && !model.dismissed) {
    // a return visit: hidden at once (no flash), and the server told
    view.el.style.display = "none"
    model.dismissed = true
  }
  hide.addEventListener("click", () => {
    try { window.localStorage.setItem(KEY, "1") } catch (e) {}
    model.dismissed = true
  })
  model.on("dismissed", shown)
  return box
}
"""
    _stylesheets = ["""
.fd-intro-box { border: 1px solid #c8d3dc; border-left: 5px solid #0b3d5c; border-radius: 6px;
  padding: 6px 10px 4px 10px; background: #f6f9fb; }
.fd-intro-head { display: flex; align-items: center; justify-content: space-between;
  gap: 10px; font-size: 16px; margin-bottom: 2px; }
.fd-intro-dismiss { font-size: 14px; padding: 3px 10px; border-radius: 4px; cursor: pointer;
  border: 1px solid #0b3d5c; background: white; color: #0b3d5c; }
"""]

    def __init__(self, **params):
        params.setdefault("content", intro_content())
        params.setdefault("css_classes", ["fd-intro"])
        params.setdefault("sizing_mode", "stretch_width")
        super().__init__(**params)

    @param.depends("dismissed", watch=True)
    def _shown(self):
        self.visible = not self.dismissed

    def show(self):
        """Bring the introduction back (this session; the browser still remembers it
        as hidden for the next visit)."""
        self.dismissed = False


#: code blocks as written: Panel's markdown stylesheet joins a <pre>'s lines
#: (white-space: nowrap); a wide one scrolls inside the page, not the page itself
CODE_CSS = ("pre { white-space: pre; overflow-x: auto; max-width: 100%; } "
            ":host-context(body.fd-present) { font-size: 18px; }")


def model_notes():
    """docs/model.md, rendered (the page's Notes tab): the model written out."""
    text = MODEL_MD.read_text(encoding="utf-8")
    return pn.Column(
        pn.pane.Markdown("*The model notes (docs/model.md in the repository), rendered.*",
                         sizing_mode="stretch_width"),
        pn.pane.Markdown(text, sizing_mode="stretch_width", css_classes=["fd-model-notes"],
                         styles={"max-width": "60em"}, stylesheets=[CODE_CSS]),
        sizing_mode="stretch_width")
