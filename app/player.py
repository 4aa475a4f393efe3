"""Playing the motion: play, pause, speed, scrub and loop, all in the browser.

`Player` is a small ReactiveESM component whose JavaScript (app/static/player.js)
draws every frame from the data already in the page: the cursor line of each time
plot (`plotting.cursor_span`), the dot on both planes (`plotting.cursor_dot`), the
mechanism (app/mechanism.py) and the energy bars (app/energy.py). A frame sends
nothing to the server; only pressing a control does (play, speed, loop: one
message each). The server sends data only when the response changes.

`PageMode` is the page-level switch: presentation mode (``?present=1``: larger
type, the sidebar folded, details folded away) and, on a narrow screen, the
controls folded above the plots at the first visit.
"""

from __future__ import annotations

import pathlib

import panel as pn
import param

STATIC = pathlib.Path(__file__).resolve().parent / "static"
#: the speeds offered, as fractions of real time: 1/50 shows a 20 Hz oscillation
#: as one swing every 2.5 s
SPEEDS = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0]


class Player(pn.custom.JSComponent):
    """▶/❚❚, the instant shown and a scrubber over the run, the speed, loop."""

    playing = param.Boolean(default=False, doc="playing (else paused)")
    speed = param.Selector(default=0.02, objects=SPEEDS,
                           doc="the playing speed as a fraction of real time")
    loop = param.Boolean(default=True, doc="start again at the end")
    speeds = param.List(default=SPEEDS, doc="the speeds the menu offers")

    _esm = STATIC / "player.js"
    _stylesheets = ["""
:host { width: 100%; }
.fd-player-bar { display: flex; flex-wrap: wrap; align-items: center; gap: 6px 12px;
  padding: 4px 6px; font-size: 15px; }
.fd-play { min-width: 96px; padding: 4px 12px; font-size: 15px; border-radius: 4px;
  border: 1px solid #0b3d5c; background: #0b3d5c; color: white; cursor: pointer; }
.fd-play:focus-visible { outline: 3px solid #E69F00; }
.fd-time-readout { font-variant-numeric: tabular-nums; display: inline-block; width: 15.5em;
  height: 1.5em; overflow: hidden; white-space: nowrap; contain: strict; }
.fd-time-cursor { flex: 1 1 200px; min-width: 140px; }
.fd-speed { font-size: 14px; }
:host(.fd-present) .fd-player-bar, :host(.fd-present) .fd-play,
:host(.fd-present) .fd-speed { font-size: 18px; }
"""]

    def __init__(self, **params):
        params.setdefault("css_classes", ["fd-player"])
        params.setdefault("sizing_mode", "stretch_width")
        super().__init__(**params)


class Flag(param.Boolean):
    """A Boolean that a URL sets with present=1 (or true, yes, on)."""

    @classmethod
    def deserialize(cls, value):
        if isinstance(value, bool):
            return value
        return str(value).strip().lower() in ("1", "true", "yes", "on")


class PageMode(pn.custom.JSComponent):
    """The presentation-mode toggle (``fd-present-toggle``) in the header; it marks
    the page (``body.fd-present``, see app/static/dashboard.css) and folds the sidebar
    away. On a phone-sized screen it folds the controls above the plots at load."""

    present = Flag(default=False, doc="presentation mode (the URL's ?present=1)")

    _esm = """
export function render({model}) {
  const btn = document.createElement("button")
  btn.type = "button"
  btn.className = "fd-present-toggle"
  const sidebar = () => document.getElementById("sidebar")
  const fold = (open) => {
    const sb = sidebar()
    if (sb == null) return
    sb.classList.toggle("show", open)
    const t = document.getElementById("sidebar-toggle")
    if (t != null) t.setAttribute("aria-expanded", open ? "true" : "false")
  }
  const apply = (initial) => {
    document.body.classList.toggle("fd-present", model.present)
    btn.textContent = model.present ? "Leave presentation" : "Presentation mode"
    btn.setAttribute("aria-pressed", model.present ? "true" : "false")
    if (model.present) fold(false)
    else if (!initial) fold(window.innerWidth >= 768)
  }
  btn.addEventListener("click", () => { model.present = !model.present })
  model.on("present", () => apply(false))
  apply(true)
  // a phone: the controls start folded above the plots (the menu button unfolds them)
  if (window.innerWidth < 768) fold(false)
  return btn
}
"""
    _stylesheets = ["""
.fd-present-toggle { font-size: 15px; padding: 4px 12px; border-radius: 4px; cursor: pointer;
  border: 1px solid white; background: transparent; color: white; white-space: nowrap; }
.fd-present-toggle[aria-pressed="true"] { background: white; color: #0b3d5c; }
"""]

    def __init__(self, **params):
        params.setdefault("css_classes", ["fd-page-mode"])
        super().__init__(**params)
