"""app/film.py: the sidebar's Download animation, bounded per page."""

from __future__ import annotations

import pytest

pytest.importorskip("panel")

import flangedyn as fd  # noqa: E402
from flangedyn.presets import PRESETS  # noqa: E402
from flangedyn_app.film import MAX_FRAMES, FilmDownload  # noqa: E402
from flangedyn_app.state import FlangeState  # noqa: E402


def test_the_film_is_a_gif_of_the_span_and_a_long_span_is_refused():
    from PIL import Image
    st = FlangeState(preset="fig22")
    p = PRESETS["fig22"]
    st.result = fd.simulate(p.system(), p.initial(), t_end=1.0, n_points=2001)
    film = FilmDownload(state=st)
    assert not film.button.disabled and "301 frames" in film.note.object
    film.w_span.value = (0.0, 1.0)  # 501 frames: over a page's share
    assert film.button.disabled and f"limit of {MAX_FRAMES}" in film.note.object
    film.w_span.value = (0.2, 0.22)
    assert not film.button.disabled
    with Image.open(film._film()) as im:
        assert im.format == "GIF" and im.n_frames == 11
