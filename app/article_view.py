"""The "Article" tab: the article's claims and what the equations say.

The table is `flangedyn.reproduce.claims()` itself (the checks, their verdicts and
reasons; cached per server process by the library, so the second session to open
the tab reads it at once), computed in a thread on the first opening with the
elapsed time shown. Each row's button loads that claim's case (its preset) into the
current session and shows the Response tab. If the claims cannot be computed or
shown, the status line says why (and stays: the elapsed-time ticks stop first) and
the server's log has the traceback.
"""

from __future__ import annotations

import html
import logging
import threading
import time
from collections import Counter
from functools import partial

import panel as pn
import param

from flangedyn import reproduce
from flangedyn.presets import PRESETS

from .state import FlangeState
from .layout import wrapping_row
from .work import later

log = logging.getLogger("flangedyn.app")

#: a verdict's words in the table, and its colour (the report's, flangedyn.reproduce)
VERDICT_TEXT = {"holds": "holds", "holds-partly": "holds partly",
                "does-not-hold": "does not hold", "cannot-tell": "cannot tell"}

#: a row's look: its own stylesheet (a pane's shadow root takes no rule of the
#: Column around it), three columns as in a table
CSS = """
:host { width: 100%; }
.fd-claim { display: grid; grid-template-columns: 118px 160px 1fr; gap: 4px 12px;
  padding: 6px 4px; border-bottom: 1px solid #e5e5e5; font-size: 13px; line-height: 1.35; }
.fd-claim-verdict { color: white; border-radius: 4px; padding: 2px 6px; font-weight: bold;
  text-align: center; align-self: start; font-size: 12px; }
.fd-claim-figure { font-weight: bold; }
.fd-claim-case { display: block; font-weight: normal; color: #555; font-size: 12px; }
.fd-claim-why { color: #333; }
.fd-claim-says { display: block; margin-bottom: 2px; }
.fd-claim-why { display: block; }
:host-context(body.fd-present) .fd-claim { font-size: 18px; }
@media (max-width: 700px) { .fd-claim { grid-template-columns: 1fr; } }
"""


def claim_html(c: dict) -> str:
    """One claim as a row of the table: its verdict, figure, what the article says,
    why the verdict (all escaped: the text is the library's, not markup)."""
    v = c["verdict"]
    color = reproduce.VERDICT_COLORS.get(v, "#777777")
    e = html.escape
    return (f"<div class='fd-claim' data-id='{e(c['id'])}' data-verdict='{e(v)}'>"
            f"<span class='fd-claim-verdict' style='background:{color}'>"
            f"{e(VERDICT_TEXT.get(v, v))}</span>"
            f"<span class='fd-claim-figure'>{e(c['figure'])}"
            f"<span class='fd-claim-case'>case {e(str(c.get('preset')))}</span></span>"
            f"<span><span class='fd-claim-says'>{e(c['article_says'])}</span>"
            f"<span class='fd-claim-why'><i>The equations:</i> {e(c['why'])}</span></span>"
            "</div>")


#: a verdict said of one claim and of several
VERDICT_VERBS = {"holds": ("holds", "hold"), "holds-partly": ("holds partly", "hold partly"),
                 "does-not-hold": ("does not hold", "do not hold"),
                 "cannot-tell": ("cannot be judged", "cannot be judged")}
_WORDS = ("no one two three four five six seven eight nine ten eleven twelve thirteen "
          "fourteen fifteen sixteen seventeen eighteen nineteen twenty").split()
_TENS = {20: "twenty", 30: "thirty", 40: "forty", 50: "fifty"}


def in_words(n: int) -> str:
    """A count in words up to 59 ("thirty-one"), in digits beyond."""
    if n <= 20:
        return _WORDS[n]
    if n < 60:
        t, u = divmod(n, 10)
        return _TENS[10 * t] + (f"-{_WORDS[u]}" if u else "")
    return str(n)


def summary_text(claims: list[dict]) -> str:
    """"Of the 31 claims, eight hold, one does not hold." — counts in words, each
    verb agreeing with its count."""
    n = Counter(c["verdict"] for c in claims)
    parts = [f"{in_words(n[v])} {VERDICT_VERBS[v][n[v] != 1]}"
             for v in reproduce.VERDICTS if n[v]]
    if len(parts) > 1:
        parts[-1] = "and " + parts[-1]
    total = len(claims)
    head = "Of the one claim" if total == 1 else f"Of the {in_words(total)} claims"
    return f"{head}, " + ", ".join(parts) + "."


class ArticleView(pn.viewable.Viewer):
    """The claims, one row each with a button that loads its preset."""

    state = param.ClassSelector(class_=FlangeState)

    def __init__(self, on_load=None, **params):
        super().__init__(**params)
        self._doc = pn.state.curdoc
        self._on_load = on_load
        self.claims: list[dict] | None = None
        self.progress = pn.indicators.Progress(value=-1, active=True, css_classes=["fd-article-progress"],
                                               sizing_mode="stretch_width", height=12)
        self.status = pn.pane.Markdown("", css_classes=["fd-article-status"])
        self.rows = pn.pane.HTML("", sizing_mode="stretch_width", margin=0,
                                 stylesheets=[CSS], css_classes=["fd-claims"])
        self.case = pn.widgets.Select(label="A claim's case", options={}, max_width=420,
                                      css_classes=["fd-claim-case-select"])
        self.load_btn = pn.widgets.Button(label="Load this case", button_type="primary",
                                          css_classes=["fd-claim-load"], align="end",
                                          disabled=True)
        self.load_btn.on_click(lambda e: self.load(self.case.value))
        self._layout = pn.Column(
            pn.pane.Markdown(
                "Every claim the article makes about the motion (sections 5–8), judged by "
                "the equations on the article's own parameter sets, recomputed on this "
                "server (the same list as the project's reproduction report). Each row "
                "names its case: choose it below and *Load this case* shows it in the "
                "Response tab.",
                stylesheets=[":host-context(body.fd-present) p { font-size: 18px; }"]),
            self.progress, self.status, wrapping_row(self.case, self.load_btn), self.rows,
            css_classes=["fd-article"], sizing_mode="stretch_width")
        self._start()

    def _later(self, fn):
        later(self._doc, fn)

    def _start(self):
        n = len(reproduce.CLAIMS)
        t0 = time.monotonic()
        done = threading.Event()
        self.status.object = f"computing the article's {in_words(n)} claims (once per server)…"

        def tick():
            if not done.is_set():
                self.status.object = (f"computing the article's {in_words(n)} claims (once per server, "
                                      f"about 10 s)… {time.monotonic() - t0:.0f} s")
        cb = None
        if self._doc is not None and self._doc.session_context is not None:
            cb = self._doc.add_periodic_callback(tick, 1000)

        def work():
            try:
                claims = reproduce.claims()
                show = partial(self._shown, claims)
            except Exception as e:  # a message in the page, the traceback in the log
                log.exception("the article's claims could not be computed")
                msg = f"**the claims could not be computed:** {type(e).__name__}: {e}"
                show = partial(setattr, self.status, "object", msg)
            finally:
                done.set()  # before the outcome is shown: no tick overwrites it
                if cb is not None:
                    self._later(lambda: self._doc.remove_periodic_callback(cb))
                self._later(lambda: setattr(self.progress, "visible", False))
            self._later(show)

        threading.Thread(target=work, daemon=True, name="fd-claims").start()

    def _shown(self, claims):
        """`_show`, or why the claims cannot be shown in the status line."""
        try:
            self._show(claims)
        except Exception as e:
            log.exception("the article's claims could not be shown")
            self.status.object = (f"**the claims could not be shown:** "
                                  f"{type(e).__name__}: {e}")

    def _show(self, claims):
        self.rows.object = "".join(claim_html(c) for c in claims)
        cases = list(dict.fromkeys(c.get("preset") for c in claims))
        self.case.options = {f"{p} — {PRESETS[p].title}": p for p in cases if p in PRESETS}
        self.load_btn.disabled = not self.case.options
        self.status.object = summary_text(claims)
        self.claims = claims

    def load(self, preset: str):
        """That claim's case in the current session, then the Response tab."""
        if preset not in PRESETS:
            return
        if self.state.preset == preset:
            self.state.apply_preset(preset)   # back to the preset's own values
        else:
            self.state.preset = preset
        if self._on_load is not None:
            self._on_load()

    def __panel__(self):
        return self._layout
