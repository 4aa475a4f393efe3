"""The article's figures redrawn (matplotlib, no browser): `FIGURES`, the report's
`GROUPS`, the palette, and drawing them all, on forked workers when there are cores
to spare."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from .. import presets as _presets
from ..palette import FIRST, OKABE_ITO, SECOND, THIRD, ZONE_COLORS
from ..result import Result
from ..system import ZONE_NAMES
from .cases import Context, _axial_ratio, _frequencies, _names, _spring_ratio
from .checks import _L_frequencies, _section_case
from .registry import G12, G13, G17, G22, G26, G30, G_ALL, G_MODEL


#: a verdict's colour (the one palette's, flangedyn.palette; grey for "cannot tell")
VERDICT_COLORS = {"holds": OKABE_ITO["green"], "holds-partly": OKABE_ITO["orange"],
                  "does-not-hold": OKABE_ITO["vermillion"], "cannot-tell": "#777777"}


def _plt():
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    matplotlib.rcParams.update({"svg.hashsalt": "flangedyn", "svg.fonttype": "none",
                                "font.size": 8,
                                "axes.titlesize": 9, "axes.grid": True, "grid.alpha": 0.3,
                                "lines.linewidth": 0.9})
    return plt


def _window(r: Result, seconds: float = 0.5):
    k = int(np.searchsorted(r.t, min(seconds, r.t[-1]), side="right"))
    return slice(0, max(k, 2))


def _zone_wedges(ax, L, th_max, u_max):
    """Zone boundaries u = ±Lθ in the (θ, u) plane, and the zone names."""
    th = np.array([-th_max, th_max])
    ax.plot(th, L * th, color="#999999", lw=0.6)
    ax.plot(th, -L * th, color="#999999", lw=0.6)
    for z, (x, y) in {1: (0, 0.85), 2: (0.85, 0), 3: (0, -0.85), 4: (-0.85, 0)}.items():
        ax.text(x * th_max, y * u_max, ZONE_NAMES[z], color=ZONE_COLORS[z], ha="center",
                va="center", fontsize=9, fontweight="bold")


def _zone_lines(ax, x, y, zone):
    """The curve (x, y) drawn in its zones' colours: one line per zone, broken where
    the motion is elsewhere (a few line objects, however long the run)."""
    for z in ZONE_NAMES:
        sel = zone == z
        if not np.any(sel):
            continue
        # keep the point after each segment so that the colours join up
        keep = sel | np.concatenate([[False], sel[:-1]])
        ax.plot(np.where(keep, x, np.nan), np.where(keep, y, np.nan), color=ZONE_COLORS[z],
                lw=0.7, label=f"zone {ZONE_NAMES[z]}")


def _plane(ax, r: Result, title: str):
    """u against θ coloured by zone (the article's u-θ plane), each axis scaled to its
    own motion (u is often far smaller than Lθ)."""
    L = r.system.L
    th, u = r.theta * 1e3, r.u * 1e3
    th_max = max(float(np.max(np.abs(th))), 1e-12) * 1.15
    u_max = max(float(np.max(np.abs(u))), 1e-3 * L * th_max) * 1.3
    _zone_lines(ax, th, u, r.zone)
    _zone_wedges(ax, L, th_max, u_max)
    ax.set_xlim(-th_max, th_max)
    ax.set_ylim(-u_max, u_max)
    ax.set_xlabel("θ [mrad]")
    ax.set_ylabel("u [mm]")
    ax.set_title(f"{title}: zones {_names(r.zones_visited)}")


def _fig_time(ctx: Context, name: str):
    """Axial and transverse motion on one scale (u and Lθ, u̇ and Lθ̇), as the
    article draws them: (a) displacements, (b) velocities."""
    plt = _plt()
    p = ctx.preset(name)
    r = ctx.run(p)
    w = _window(r)
    L = p.L
    fig, ax = plt.subplots(1, 2, figsize=(8, 3.0))
    ax[0].plot(r.t[w], r.u[w] * 1e3, color=FIRST, label="u (axial)")
    ax[0].plot(r.t[w], L * r.theta[w] * 1e3, color=SECOND, label="Lθ (transverse)")
    ax[0].set_ylabel("displacement [mm]")
    ax[1].plot(r.t[w], r.u_dot[w], color=FIRST, label="u̇")
    ax[1].plot(r.t[w], L * r.theta_dot[w], color=SECOND, label="Lθ̇")
    ax[1].set_ylabel("velocity [m/s]")
    for a in ax:
        a.set_xlabel("t [s]")
        a.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"{p.title} — axial ratio max|u|/(L·max|θ|) = {_axial_ratio(r):.3g}",
                 fontsize=9)
    fig.tight_layout()
    return fig


def _fig_springs(ctx: Context, name: str):
    plt = _plt()
    p = ctx.preset(name)
    r = ctx.run(p)
    w = _window(r)
    fig, ax = plt.subplots(1, 2, figsize=(8, 3.4), gridspec_kw={"width_ratios": [1.6, 1]})
    ax[0].plot(r.t[w], r.delta1[w] * 1e3, color=SECOND, label="δ1 (spring 1)")
    ax[0].plot(r.t[w], r.delta2[w] * 1e3, color=THIRD, label="δ2 (spring 2)")
    ax[0].set_xlabel("t [s]")
    ax[0].set_ylabel("δ [mm]")
    ax[0].legend(loc="upper right", fontsize=7)
    d1, d2 = r.delta1 * 1e3, r.delta2 * 1e3
    m = max(float(np.max(np.abs(d1))), float(np.max(np.abs(d2))), 1e-12) * 1.1
    _zone_lines(ax[1], d1, d2, r.zone)
    ax[1].axhline(0, color="#999999", lw=0.6)
    ax[1].axvline(0, color="#999999", lw=0.6)
    for z, (x, y) in {1: (0.8, 0.8), 2: (0.8, -0.8), 3: (-0.8, -0.8), 4: (-0.8, 0.8)}.items():
        ax[1].text(x * m, y * m, ZONE_NAMES[z], color=ZONE_COLORS[z], ha="center",
                   fontweight="bold")
    ax[1].set_xlim(-m, m)
    ax[1].set_ylim(-m, m)
    ax[1].set_aspect("equal")
    ax[1].set_xlabel("δ1 [mm]")
    ax[1].set_ylabel("δ2 [mm]")
    fig.suptitle(f"{p.title} — springs", fontsize=9)
    fig.tight_layout()
    return fig


def _fig_springs_time(ctx: Context, name: str):
    plt = _plt()
    p = ctx.preset(name)
    r = ctx.run(p)
    w = _window(r)
    fig, ax = plt.subplots(1, 2, figsize=(8, 3.0))
    ax[0].plot(r.t[w], r.delta1[w] * 1e3, color=SECOND, label="δ1")
    ax[0].plot(r.t[w], r.delta2[w] * 1e3, color=THIRD, label="δ2")
    ax[0].set_ylabel("δ [mm]")
    ax[1].plot(r.t[w], r.delta_dot1[w], color=SECOND, label="δ̇1")
    ax[1].plot(r.t[w], r.delta_dot2[w], color=THIRD, label="δ̇2")
    ax[1].set_ylabel("δ̇ [m/s]")
    for a in ax:
        a.set_xlabel("t [s]")
        a.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"{p.title} — max|δ2|/max|δ1| = {_spring_ratio(r):.3g}", fontsize=9)
    return fig


def _fig_planes(ctx: Context, name: str):
    plt = _plt()
    p = ctx.preset(name)
    values = [float(v) for v in p.varied.get("theta_dot0", (p.theta_dot0,))]
    fig, ax = plt.subplots(1, len(values), figsize=(2.3 * len(values), 2.6), squeeze=False)
    for a, v in zip(ax[0], values):
        _plane(a, ctx.run(replace(p, theta_dot0=v)), f"θ̇0 = {v:g} rad/s")
    fig.suptitle(f"{p.title} — the u–θ plane", fontsize=9)
    fig.tight_layout()
    return fig


def _fig_plane(ctx: Context, name: str):
    plt = _plt()
    p = ctx.preset(name)
    fig, ax = plt.subplots(figsize=(3.6, 3.4))
    _plane(ax, ctx.run(p), f"L = {p.L:g} m")
    fig.tight_layout()
    return fig


def _fig_L(ctx: Context, name: str):
    plt = _plt()
    p = ctx.preset(name)
    Ls = [float(x) for x in p.varied.get("L", (p.L,))]
    fig, ax = plt.subplots(2, (len(Ls) + 1) // 2, figsize=(9, 4.4), squeeze=False,
                           sharey=True)
    for a, L in zip(ax.flat, Ls):
        r = ctx.run(replace(p, L=L))
        w = _window(r, 0.25)
        a.plot(r.t[w], r.u[w] * 1e3, color=FIRST, label="u [mm]")
        a.plot(r.t[w], L * r.theta[w] * 1e3, color=SECOND, label="Lθ [mm]")
        fu, ft = _frequencies(r)
        a.set_title(f"L = {L:g} m: f_u {fu or float('nan'):.3g}, f_θ "
                    f"{ft or float('nan'):.3g} Hz", fontsize=8)
        a.set_xlabel("t [s]")
    ax.flat[0].legend(loc="upper right", fontsize=7)
    fig.suptitle(f"{p.title} — varying L (Fig. 25)", fontsize=9)
    fig.tight_layout()
    return fig


def _fig_L_fit(ctx: Context, name: str):
    plt = _plt()
    rows = _L_frequencies(ctx, name)
    L = np.array([r["L_m"] for r in rows])
    fu = np.array([np.nan if r["f_u_hz"] is None else r["f_u_hz"] for r in rows])
    ft = np.array([np.nan if r["f_theta_hz"] is None else r["f_theta_hz"] for r in rows])
    fig, ax = plt.subplots(figsize=(5, 3.4))
    ax.plot(L, fu, "o", color=FIRST, label="axial f_u")
    ax.plot(L, ft, "s", color=SECOND, label="transverse f_θ")
    ok = np.isfinite(ft)
    if ok.any():
        s = float(L[ok] @ ft[ok] / (L[ok] @ L[ok]))
        x = np.linspace(0, L.max() * 1.05, 50)
        ax.plot(x, s * x, "--", color=SECOND, lw=0.8, label=f"f_θ = {s:.3g}·L")
    ax.set_xlabel("L [m]")
    ax.set_ylabel("dominant frequency [Hz]")
    ax.legend(fontsize=7)
    ax.set_title("Fig. 25: frequencies against L")
    fig.tight_layout()
    return fig


def _fig_sections(ctx: Context, _name: str = ""):
    plt = _plt()
    names = list(ctx.presets)
    cols = 5
    rows = (len(names) + cols - 1) // cols
    fig, ax = plt.subplots(rows, cols, figsize=(9, 1.9 * rows + 0.4), squeeze=False)
    for a in ax.flat[len(names):]:
        a.set_visible(False)
    for a, n in zip(ax.flat, names):
        c = _section_case(ctx, ctx.preset(n))
        pts = c["points"][:600]   # enough to see a curve or a few points; SVG stays small
        if len(pts):
            a.plot(pts[:, 0], pts[:, 1], ".", ms=1.5, color=THIRD)
            for k, setlim in enumerate((a.set_xlim, a.set_ylim)):
                lo, hi = float(pts[:, k].min()), float(pts[:, k].max())
                if hi - lo < 1e-3:   # a point (to round-off): show it as one
                    setlim(0.5 * (lo + hi) - 0.05, 0.5 * (lo + hi) + 0.05)
        sec = {"delta2": "δ2", "delta1": "δ1"}.get(c["section"], c["section"])
        a.set_title(f"{n} ({sec} = 0): {c['distinct']} of {c['returns']}\n{c['class']}",
                    fontsize=7)
        a.tick_params(labelsize=6)
    fig.suptitle(f"Poincaré sections (upward crossings of δ2 = 0, or δ1 = 0): the other "
                 f"spring's (δ, δ̇) over {ctx.settings.t_long:g} s, scaled", fontsize=9)
    fig.tight_layout()
    return fig


class Figure(NamedTuple):
    """A regenerated figure: file stem, group, caption, drawing function and case."""

    stem: str
    group: str
    caption: str
    draw: Callable
    preset: str


FIGURES: list[Figure] = [
    Figure("fig12", G12, "Fig. 12: displacements and velocities", _fig_time, "fig12"),
    Figure("fig12b", G12, "Fig. 12(b): the springs and their plane", _fig_springs, "fig12"),
    Figure("fig13", G13, "Fig. 13: response to the impact", _fig_time, "fig13"),
    Figure("fig14", G13, "Fig. 14: the springs", _fig_springs, "fig13"),
    Figure("fig15", G13, "Fig. 15: the u–θ plane for four impacts", _fig_planes, "fig13"),
    Figure("fig16", G13, "Fig. 16: only spring 1 set going", _fig_springs_time, "fig16"),
    Figure("fig17", G17, "Fig. 17: response to the impact", _fig_time, "fig17"),
    Figure("fig18", G17, "Fig. 18: the springs", _fig_springs, "fig17"),
    Figure("fig19", G17, "Fig. 19: the u–θ plane for four impacts", _fig_planes, "fig17"),
    Figure("fig20", G17, "Fig. 20: only spring 1 set going", _fig_springs_time, "fig20"),
    Figure("fig22", G22, "Fig. 22: response to the impact", _fig_time, "fig22"),
    Figure("fig23", G22, "Fig. 23: the springs", _fig_springs, "fig22"),
    Figure("fig24", G22, "Fig. 24: the u–θ plane", _fig_plane, "fig22"),
    Figure("fig25", G22, "Fig. 25: u and Lθ for six L", _fig_L, "fig22"),
    Figure("fig25b", G22, "Fig. 25: dominant frequencies against L, with f_θ = s·L",
           _fig_L_fit, "fig22"),
    Figure("fig26", G26, "Fig. 26: response to the impact", _fig_time, "fig26"),
    Figure("fig27", G26, "Fig. 27: the springs", _fig_springs, "fig26"),
    Figure("fig28", G26, "Fig. 28: the u–θ plane for four impacts", _fig_planes, "fig26"),
    Figure("fig29", G26, "Fig. 29: only spring 1 set going", _fig_springs_time, "fig29"),
    Figure("fig30", G30, "Fig. 30: response to the impact", _fig_time, "fig30"),
    Figure("fig31", G30, "Fig. 31: the springs", _fig_springs, "fig30"),
    Figure("fig32", G30, "Fig. 32: the u–θ plane for four impacts", _fig_planes, "fig30"),
    Figure("fig33", G30, "Fig. 33: only spring 1 set going", _fig_springs_time, "fig33"),
    Figure("sections", G_ALL, "Poincaré sections of every case (the 'periodic' claim)",
           _fig_sections, ""),
]

#: the report's sections: group -> (title, the cases whose parameters it shows, a note)
GROUPS: dict[str, tuple[str, tuple[str, ...], str]] = {
    G_MODEL: ("Sections 5–6 (Figs. 11, 21): the model and its solution",
              ("fig12", "fig13", "fig17", "fig22"),
              "Figs. 11 (the two-spring model) and 21 (the article's time-stepping algorithm) "
              "are diagrams; flangedyn replaces the algorithm by the exact zone-by-zone modal "
              "solution with exact switch instants (docs/model.md §4)."),
    G12: ("Fig. 12: linear springs", ("fig12",), ""),
    G13: ("Figs. 13–16: quadratic law, uncoupled (mL² = J)", ("fig13", "fig16"), ""),
    G17: ("Figs. 17–20: quadratic law, inertially coupled (mL² ≠ J)", ("fig17", "fig20"), ""),
    G22: ("Figs. 21–25: bilinear springs", ("fig22",), ""),
    G26: ("Figs. 26–29: cubic law, uncoupled", ("fig26", "fig29"), ""),
    G30: ("Figs. 30–33: cubic law, coupled", ("fig30", "fig33"),
          "The article prints the quadratic a, b for this case (a copy slip); the cubic "
          "coefficients of Figs. 26–29 are used."),
    G_ALL: ("Every case (conclusions, §8): periodic, stable, the test", tuple(_presets.PRESETS),
            "The measured accelerations of the test (§8, Fig. 36) are not in the article's "
            "text: only the model's side of that comparison can be computed."),
}


#: the context the figure workers draw from (inherited by fork, never pickled)
_FIG_CTX: Context | None = None


def _draw(i: int, fig_dir: str, ctx: Context | None = None) -> tuple[str, str]:
    plt = _plt()
    f = FIGURES[i]
    ctx = ctx or _FIG_CTX
    fig = f.draw(ctx, f.preset)
    for ext in ("png", "svg"):
        fig.savefig(os.path.join(fig_dir, f"{f.stem}.{ext}"), dpi=ctx.settings.dpi,
                    metadata={"Date": None} if ext == "svg" else None)
    plt.close(fig)
    return f.group, f.stem


def _save_figures(ctx: Context, fig_dir: str, workers: int = 1) -> dict[str, list[str]]:
    """Draw `FIGURES` (PNG and SVG) into ``fig_dir``; on ``workers`` forked processes
    when there are cores to spare (they inherit ``ctx`` and its runs)."""
    global _FIG_CTX
    import multiprocessing as mp
    idx = range(len(FIGURES))
    if workers > 1 and "fork" in mp.get_all_start_methods():
        from concurrent.futures import ProcessPoolExecutor
        _FIG_CTX = ctx
        try:
            with ProcessPoolExecutor(workers, mp_context=mp.get_context("fork")) as ex:
                done = list(ex.map(_draw, idx, [fig_dir] * len(FIGURES)))
        finally:
            _FIG_CTX = None
    else:
        done = [_draw(i, fig_dir, ctx) for i in idx]
    out: dict[str, list[str]] = {}
    for group, stem in done:
        out.setdefault(group, []).append(stem)
    return out
