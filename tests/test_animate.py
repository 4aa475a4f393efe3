"""flangedyn.animate and `flangedyn animate`: a film of a span, bounded before it
starts."""

from __future__ import annotations

import shutil

import pytest

import flangedyn as fd
from flangedyn.animate import MAX_FRAMES, animate, frame_count
from flangedyn.cli import main
from flangedyn.presets import PRESETS


def test_the_frames_are_counted_and_bounded_before_any_is_drawn():
    assert frame_count(0.0, 2.0, 50, 10) == 1001
    with pytest.raises(ValueError, match=f"over the limit of {MAX_FRAMES}.*t_end.*slow.*fps"):
        frame_count(0.0, 20.0, 50, 10)
    with pytest.raises(ValueError, match="slow must be > 0"):
        frame_count(0.0, 1.0, 0, 10)
    with pytest.raises(ValueError, match="0 <= t_start < t_end"):
        frame_count(0.5, 0.2, 50, 10)


def test_a_gif_of_the_span_has_its_frames(tmp_path):
    from PIL import Image
    p = PRESETS["fig22"]
    r = fd.simulate(p.system(), p.initial(), t_end=0.2, n_points=801)
    out = animate(r, tmp_path / "m.gif", t_start=0.1, t_end=0.12, slow=50, fps=10)
    with Image.open(out) as im:
        assert im.n_frames == frame_count(0.1, 0.12, 50, 10) == 11
        assert im.size[0] >= 400
    with pytest.raises(ValueError, match="within the run"):
        animate(r, tmp_path / "m.gif", t_end=1.0)
    with pytest.raises(ValueError, match=r"\.gif or an \.mp4"):
        animate(r, tmp_path / "m.avi", t_end=0.1)
    if shutil.which("ffmpeg") is None:
        with pytest.raises(ValueError, match="needs ffmpeg"):
            animate(r, tmp_path / "m.mp4", t_end=0.1)


def test_the_command_line_writes_the_same_film(tmp_path, capsys):
    out = tmp_path / "fig22.gif"
    assert main(["animate", "--preset", "fig22", "--out", str(out), "--t-end", "0.02",
                 "--slow", "50"]) == 0
    assert out.stat().st_size > 1000 and "11 frames" in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        main(["animate", "--preset", "fig22", "--out", str(out), "--t-end", "20"])
    assert e.value.code == 2
    assert "over the limit" in capsys.readouterr().err
