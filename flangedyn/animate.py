"""The motion as a film: the mechanism and the u–θ trajectory of a span of a run,
drawn with matplotlib and written by its animation writers (an animated GIF with
Pillow, an MP4 with ffmpeg where it is installed). No browser is needed.

`animate(result, path, t_start=0, t_end=2, slow=50)` writes the span 0–2 s of
``result`` played 50 times slower than real time (a 20 Hz swing once every 2.5 s).
The number of frames is known before any is drawn, and bounded (`MAX_FRAMES`,
with the knobs in the message): ``span × slow × fps``.

The picture is the dashboard's mechanism (app/mechanism.py) in outline: the body
at its displaced and rotated position, u and θ drawn multiplied by a stated
factor, the springs as zig-zags, vermillion in tension and sky blue in
compression, the zone named.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from .result import Result
from .system import ZONE_NAMES

#: the most frames one film may have (a GIF of 1200 frames at 480×240 is ~5 MB)
MAX_FRAMES = 1200
#: frames per second of the film (a GIF is shown at 10–25; fewer frames, smaller file)
FPS = 10
#: the colours of the dashboard (Okabe–Ito): tension, compression, the body, the path
TENSION, COMPRESSION, BODY, PATH = "#D55E00", "#56B4E9", "#0072B2", "#999999"
#: the picture's proportions, in units of L (as the dashboard's mechanism)
REST, HALF_W, BODY_H, COILS, COIL_W, LEAD = 1.0, 1.25, 0.22, 6, 0.09, 0.1
#: how large the drawn motion is: the largest deformation a quarter of the spring
STRETCH, TURN = 0.25, 0.3


def frame_count(t_start: float, t_end: float, slow: float, fps: float = FPS) -> int:
    """The frames of the span ``t_start``–``t_end`` [s] played ``slow`` times slower
    at ``fps`` frames a second; ValueError naming the knob when it is not a film."""
    for name, v in (("slow", slow), ("fps", fps)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be > 0, got {v:g}")
    if not (math.isfinite(t_start) and math.isfinite(t_end) and t_end > t_start >= 0):
        raise ValueError(f"the span must satisfy 0 <= t_start < t_end, got {t_start:g} to "
                         f"{t_end:g} s")
    n = int(math.ceil((t_end - t_start) * slow * fps)) + 1
    if n > MAX_FRAMES:
        raise ValueError(f"{n} frames ({t_end - t_start:g} s × slow {slow:g} × {fps:g} fps): "
                         f"over the limit of {MAX_FRAMES}; shorten the span (t_end), play it "
                         "less slowly (slow) or with fewer frames a second (fps)")
    return n


def exaggeration(result: Result) -> float:
    """The factor u and θ are drawn multiplied by: the motion visible, the body never
    turned over (1, 2 or 5 × 10^k)."""
    L = result.system.L
    spring = (REST - BODY_H / 2) * L
    d = max(np.abs(result.delta1).max(initial=0.0), np.abs(result.delta2).max(initial=0.0))
    th = np.abs(result.theta).max(initial=0.0)
    limits = [x for x in (STRETCH * spring / d if d > 0 else None,
                          TURN / th if th > 0 else None) if x and math.isfinite(x)]
    if not limits:
        return 1.0
    x = min(limits)
    e = math.floor(math.log10(x))
    return next(float(m * 10.0 ** e) for m in (5, 2, 1) if m * 10.0 ** e <= x * (1 + 1e-12))


def _rotate(x, y, phi):
    c, s = math.cos(phi), math.sin(phi)
    return c * x - s * y, s * x + c * y


def _zigzag(x0, y0, x1, y1, L):
    dx, dy = x1 - x0, y1 - y0
    length = math.hypot(dx, dy) or 1e-12
    ex, ey = dx / length, dy / length
    a = min(LEAD * L, 0.3 * length)
    b = max(a, length - BODY_H * L / 2)
    xs, ys = [x0, x0 + a * ex], [y0, y0 + a * ey]
    for k in range(2 * COILS):
        s = a + (b - a) * (k + 0.5) / (2 * COILS)
        w = COIL_W * L * (1 if k % 2 == 0 else -1)
        xs.append(x0 + s * ex - w * ey)
        ys.append(y0 + s * ey + w * ex)
    return xs + [x0 + b * ex, x1], ys + [y0 + b * ey, y1]


def pose(u: float, theta: float, L: float, factor: float):
    """The body's outline and the two springs' polylines (spring 1 at +L first) at
    (u, θ), drawn ``factor`` times larger."""
    oy, phi = REST * L + factor * u, factor * theta
    hw, hh = HALF_W * L, BODY_H * L / 2
    corners = [_rotate(x, y, phi) for x, y in ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh))]
    body = ([x for x, _ in corners], [oy + y for _, y in corners])
    springs = []
    for side in (1.0, -1.0):
        x, y = _rotate(side * L, 0.0, phi)
        springs.append(_zigzag(side * L, 0.0, x, oy + y, L))
    return body, springs


def animate(result: Result, path, *, t_start: float = 0.0, t_end: float | None = None,
            slow: float = 50.0, fps: float = FPS, dpi: int = 80) -> pathlib.Path:
    """Write the span ``t_start``–``t_end`` [s] of ``result`` (default: all of it),
    played ``slow`` times slower than real time, to ``path``: ``.gif`` (Pillow) or
    ``.mp4`` (ffmpeg, ValueError if it is not installed). The frame count is checked
    first (`frame_count`). Returns the path written."""
    try:
        from matplotlib import animation
        from matplotlib.figure import Figure
    except ImportError:
        raise ValueError("a film needs matplotlib: pip install 'flangedyn[report]'") from None

    path = pathlib.Path(path)
    kind = path.suffix.lower()
    if kind not in (".gif", ".mp4"):
        raise ValueError(f"the film must be a .gif or an .mp4 file, got {path.name!r}")
    t = result.t
    t_end = float(t[-1]) if t_end is None else float(t_end)
    if t.size < 2 or t_end > float(t[-1]) + 1e-12:
        raise ValueError(f"t_end must be within the run (0 to {float(t[-1]):g} s), got {t_end:g}")
    n = frame_count(float(t_start), t_end, slow, fps)
    if kind == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise ValueError("an MP4 needs ffmpeg, which is not installed: write a .gif")
        writer = animation.FFMpegWriter(fps=fps)
    else:
        writer = animation.PillowWriter(fps=fps)
    at = np.linspace(float(t_start), t_end, n)
    u, th = np.interp(at, t, result.u), np.interp(at, t, result.theta)
    d1, d2 = np.interp(at, t, result.delta1), np.interp(at, t, result.delta2)
    zone = result.zone[np.clip(np.searchsorted(t, at, side="right") - 1, 0, t.size - 1)]
    L, k = result.system.L, exaggeration(result)

    fig = Figure(figsize=(8, 4), dpi=dpi)
    # a fixed layout: a constrained one is computed again at every frame
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.13, top=0.9, wspace=0.18)
    ax_m, ax_p = fig.subplots(1, 2, width_ratios=(1, 1.1))
    ax_m.set_aspect("equal")
    ax_m.set_xlim(-1.6 * L, 1.6 * L)
    ax_m.set_ylim(-0.1 * L, 1.6 * L)
    ax_m.set_axis_off()
    ax_m.axhline(0, color="#444", lw=2)
    body_line, = ax_m.fill([0], [0], color=BODY, alpha=0.85)
    springs = [ax_m.plot([], [], lw=2)[0] for _ in range(2)]
    title = ax_m.set_title("", fontsize=11)
    ax_m.text(0.5, 0.0, f"u, θ drawn ×{k:g}; springs: vermillion in tension, sky blue in "
              "compression", transform=ax_m.transAxes, ha="center", va="top", fontsize=8,
              color="#444")
    span = (t >= float(t_start)) & (t <= t_end)
    ax_p.plot(result.theta[span] * 1e3, result.u[span] * 1e3, color=PATH, lw=0.6)
    trail, = ax_p.plot([], [], color=BODY, lw=1.5)
    dot, = ax_p.plot([], [], "o", color="black", ms=6)
    ax_p.set_xlabel("θ [mrad]")
    ax_p.set_ylabel("u [mm]")
    ax_p.set_title("u–θ trajectory", fontsize=11)
    ax_p.grid(alpha=0.3)
    trail_n = max(2, n // 20)

    def draw(i):
        (bx, by), sp = pose(u[i], th[i], L, k)
        body_line.set_xy(np.c_[bx, by])
        for line, (xs, ys), d in zip(springs, sp, (d1[i], d2[i])):
            line.set_data(xs, ys)
            line.set_color(TENSION if d >= 0 else COMPRESSION)
        title.set_text(f"t = {at[i]:.3f} s   zone {ZONE_NAMES.get(int(zone[i]), '?')}"
                       f"   (×1/{slow:g} speed)")
        j = max(0, i - trail_n)
        trail.set_data(th[j:i + 1] * 1e3, u[j:i + 1] * 1e3)
        dot.set_data([th[i] * 1e3], [u[i] * 1e3])
        return body_line, *springs, title, trail, dot

    film = animation.FuncAnimation(fig, draw, frames=n, interval=1000 / fps, blit=False)
    film.save(str(path), writer=writer, dpi=dpi)
    return path


def add_arguments(p) -> None:
    """``flangedyn animate``'s own options (flangedyn/cli.py adds the model's)."""
    p.add_argument("--t-end", dest="t_end", type=float, default=2.0,
                   help="the film's span ends here [s] (default 2); the run is this long")
    p.add_argument("--t-start", dest="t_start", type=float, default=0.0,
                   help="the film's span starts here [s] (default 0)")
    p.add_argument("--slow", type=float, default=50.0,
                   help="played this many times slower than real time (default 50)")
    p.add_argument("--fps", type=float, default=FPS, help=f"frames a second (default {FPS})")
    p.add_argument("--out", required=True, help="the film: a .gif (Pillow) or .mp4 (ffmpeg)")


def run(args, params: dict) -> int:
    """``flangedyn animate``: simulate the case of ``params`` (the command line's
    resolved parameters), check the film's size first, write it (needs matplotlib,
    the report extra)."""
    from .params import build
    from .simulate import simulate
    n = frame_count(args.t_start, args.t_end, args.slow, args.fps)  # before any work
    params = {**params, "t_end": args.t_end}
    system, initial = build(params)
    result = simulate(system, initial, t_end=args.t_end,
                      n_points=min(20001, max(2001, 4 * n)))
    out = animate(result, args.out, t_start=args.t_start, t_end=args.t_end, slow=args.slow,
                  fps=args.fps)
    print(f"wrote {out} ({n} frames, {n / args.fps:.1f} s at {args.fps:g} fps)")
    return 0
