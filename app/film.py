"""*Download animation*: the current response's mechanism and u–θ trajectory over a
chosen span, as an animated GIF made on the server by `flangedyn.animate` (no
browser recording). The span is checked before any frame is drawn: at most
`MAX_FRAMES` frames per download, a page's share of the server (the command line,
``flangedyn animate``, allows more).
"""

from __future__ import annotations

import io
import pathlib
import tempfile

import panel as pn
import param

from flangedyn.animate import FPS, frame_count

from .state import FlangeState

#: a page's film: 0.6 s of motion at 1/50 speed, 10 fps (about 15 s of drawing)
MAX_FRAMES = 301
SLOW = 50.0


class FilmDownload(pn.viewable.Viewer):
    """The span's two ends and the download button (``fd-download-film``)."""

    state = param.ClassSelector(class_=FlangeState)

    def __init__(self, **params):
        super().__init__(**params)
        st = self.state
        end = float(st.t_end)
        self.w_span = pn.widgets.RangeSlider(
            name="Animation span [s] (played at 1/50 speed)", start=0.0, end=end,
            value=(0.0, min(end, self.longest())), step=0.01, css_classes=["fd-film-span"],
            sizing_mode="stretch_width")
        self.button = pn.widgets.FileDownload(
            callback=self._film, filename="flangedyn-motion.gif",
            label="Download animation (GIF)", css_classes=["fd-download-film"],
            sizing_mode="stretch_width")
        self.note = pn.pane.HTML("", css_classes=["fd-film-note"], margin=(0, 10))
        st.param.watch(self._t_end, "t_end")
        self.w_span.param.watch(self._checked, "value")
        self._checked()

    @staticmethod
    def longest() -> float:
        """The longest span a page makes a film of [s]."""
        return (MAX_FRAMES - 1) / (SLOW * FPS)

    def _t_end(self, *_):
        end = float(self.state.t_end)
        lo, hi = self.w_span.value
        self.w_span.end = end
        self.w_span.value = (min(lo, end), min(hi, end))

    def _checked(self, *_):
        """The span's frames, said; a span over the page's limit is refused here."""
        lo, hi = self.w_span.value
        try:
            n = frame_count(lo, hi, SLOW, FPS)
            if n > MAX_FRAMES:
                raise ValueError(f"{n} frames: over this page's limit of {MAX_FRAMES} "
                                 f"({self.longest():g} s of motion); shorten the span, or "
                                 "use the command line: flangedyn animate")
        except ValueError as e:
            self.note.object = f"<small><b>cannot animate:</b> {e}</small>"
            self.button.disabled = True
            return
        self.note.object = f"<small>{n} frames, {n / FPS:.0f} s of film</small>"
        self.button.disabled = False

    def _film(self):
        from flangedyn.animate import animate
        res = self.state.result
        if res is None:
            return io.BytesIO(b"")
        lo, hi = self.w_span.value
        hi = min(hi, float(res.t[-1]))
        with tempfile.TemporaryDirectory() as tmp:
            path = pathlib.Path(tmp) / "motion.gif"
            animate(res, path, t_start=lo, t_end=hi, slow=SLOW, fps=FPS)
            return io.BytesIO(path.read_bytes())

    def __panel__(self):
        return pn.Column(self.w_span, self.button, self.note, sizing_mode="stretch_width",
                         css_classes=["fd-film"])
