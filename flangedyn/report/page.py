"""The report: one self-contained ``index.html`` (inline CSS, figures referenced
relatively, no other host) and `write_report`, which writes it beside the figures
and ``claims.json``."""

from __future__ import annotations

import html
import json
import os
import time

from .. import presets as _presets
from .cases import Context, FULL, QUICK, VERDICTS
from .checks import _section_case
from .judge import _judged
from .figures import FIGURES, GROUPS, VERDICT_COLORS, _plt, _save_figures


_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;
color:#222;line-height:1.4}
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;margin-top:2em}
table{border-collapse:collapse;margin:.5em 0;font-size:.85em}
td,th{border:1px solid #ddd;padding:3px 6px;vertical-align:top;text-align:left}
th{background:#f4f4f4}.v{color:#fff;padding:1px 6px;border-radius:3px;white-space:nowrap}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #eee}
figcaption{font-size:.85em;color:#555}details pre{font-size:.75em;white-space:pre-wrap;
max-height:20em;overflow:auto;background:#fafafa;padding:.5em}
code{font-size:.9em}.note{color:#555;font-size:.9em}
"""


def _badge(v: str) -> str:
    return f'<span class="v" style="background:{VERDICT_COLORS[v]}">{html.escape(v)}</span>'


def _params_table(ctx: Context, names) -> str:
    cols = ("model", "coefficients", "m [kg]", "J [kg·m²]", "L [m]", "θ̇0 [rad/s]",
            "δ̇0 [m/s]", "formulation", "mL²/J", "varied", "notes")
    rows = []
    for n in names:
        if n not in ctx.presets:
            continue
        p = ctx.preset(n)
        coeff = ", ".join(f"{k} = {v:.6g}" for k, v in p.coefficients.items())
        varied = "; ".join(f"{k}: {', '.join(f'{x:g}' for x in v)}" for k, v in p.varied.items())
        cells = (p.model, coeff, f"{p.m:g}", f"{p.J:g}", f"{p.L:g}", f"{p.theta_dot0:g}",
                 "" if p.delta_dot0 is None else f"({p.delta_dot0[0]:g}, {p.delta_dot0[1]:g})",
                 p.formulation, f"{p.system().coupling:.3g}", varied, p.notes)
        rows.append(f"<tr><th>{html.escape(n)}</th>"
                    + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells) + "</tr>")
    head = "<tr><th>preset</th>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols) + "</tr>"
    return f"<table>{head}{''.join(rows)}</table>"


def _claims_table(items: list[dict]) -> str:
    rows = []
    for c in items:
        comp = html.escape(json.dumps(c["computed"], indent=1, ensure_ascii=False))
        rows.append(
            f'<tr id="{html.escape(c["id"])}"><td><code>{html.escape(c["id"])}</code><br>'
            f'{html.escape(c["figure"])}</td><td>{html.escape(c["article_says"])}</td>'
            f'<td>{_badge(c["verdict"])}</td><td>{html.escape(c["why"])}'
            f"<details><summary>computed</summary><pre>{comp}</pre></details></td></tr>")
    return ("<table><tr><th>claim</th><th>the article says</th><th>verdict</th>"
            f"<th>why (computed)</th></tr>{''.join(rows)}</table>")


def render_html(items: list[dict], figures: dict[str, list[str]], ctx: Context,
                seconds: float) -> str:
    """The report page: inline CSS, figures referenced relatively, no other host."""
    counts = {v: sum(c["verdict"] == v for c in items) for v in VERDICTS}
    summary = "".join(
        f'<tr><td><a href="#{html.escape(c["id"])}"><code>{html.escape(c["id"])}</code></a></td>'
        f'<td>{_badge(c["verdict"])}</td></tr>' for c in items)
    s = ctx.settings
    parts = [
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">",
        "<title>flangedyn: the article's dynamics, reproduced</title>",
        f"<style>{_CSS}</style></head><body>",
        ("<h1>Reproducing “Undamped non-linear vibration mechanism of bolted flange joint "
         "under transverse load”, sections 5–8 (Figs. 11–33)</h1>"),
        (f"<p class=\"note\">Every verdict below was computed by <code>flangedyn reproduce"
        f"{' --quick' if s is QUICK else ''}</code> from simulations of the article's "
        f"parameter sets (responses over {s.t_end:g} s, Poincaré sections and predictability "
        f"over {s.t_long:g} s, {s.points_per_s} output instants per second), in "
        f"{seconds:.1f} s. Where the article and the equations differ, the verdict shows "
        "what the equations give (docs/model.md §8); where a verdict depends on the "
        "spring-force formulation (paper: the article's U = ½k(δ)δ²; load-curve: f = F(δ)) "
        "both are given. Zones: I both springs in tension, II spring 1 in tension and "
        "2 in compression, III both in compression, IV spring 1 in compression and 2 in "
        "tension (δ &gt; 0 is tension).</p>"),
        "<p>" + ", ".join(f"{_badge(v)} {n}" for v, n in counts.items()) + "</p>",
        f"<details><summary>all claims</summary><table>{summary}</table></details>",
    ]
    for g, (title, names, note) in GROUPS.items():
        items_g = [c for c in items if c["group"] == g]
        parts.append(f'<section id="{g}"><h2>{html.escape(title)}</h2>')
        if note:
            parts.append(f'<p class="note">{html.escape(note)}</p>')
        parts.append("<h3>Parameters</h3>" + _params_table(ctx, names))
        for stem in figures.get(g, []):
            cap = next(f.caption for f in FIGURES if f.stem == stem)
            parts.append(f'<figure><a href="figures/{stem}.svg"><img src="figures/{stem}.png" '
                         f'alt="{html.escape(cap)}"></a><figcaption>{html.escape(cap)} '
                         f'(<a href="figures/{stem}.svg">SVG</a>)</figcaption></figure>')
        if items_g:
            parts.append("<h3>Claims</h3>" + _claims_table(items_g))
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(out: str, *, quick: bool = False, log=None) -> list[dict]:
    """Write ``out/index.html``, ``out/figures/*.png|svg`` and ``out/claims.json``;
    return the claims. The claims are `claims(quick)` (the same computation the
    dashboard reads); the figures are drawn from the same cases."""
    start = time.perf_counter()
    fig_dir = os.path.join(out, "figures")
    try:
        os.makedirs(fig_dir, exist_ok=True)
    except OSError as e:
        raise ValueError(f"--out {out!r}: cannot create the directory ({e.strerror})") from None
    if not os.access(out, os.W_OK):
        raise ValueError(f"--out {out!r}: not writable")
    ctx = Context(_presets.PRESETS, QUICK if quick else FULL)
    items = _judged(bool(quick), ctx)   # the same computation (and cache) as `claims`
    if log:
        log(f"claims judged by {time.perf_counter() - start:.1f} s")
    for name in ctx.presets:            # the sections figure's, before the workers fork
        _section_case(ctx, ctx.preset(name))
    _plt()                               # imported once, inherited by the workers
    figures = _save_figures(ctx, fig_dir, workers=min(2, os.cpu_count() or 1))
    if log:
        log(f"figures drawn by {time.perf_counter() - start:.1f} s")
    with open(os.path.join(out, "claims.json"), "w", encoding="utf-8") as fh:
        json.dump(_public(items), fh, indent=1, ensure_ascii=False)
        fh.write("\n")
    page = render_html(items, figures, ctx, time.perf_counter() - start)
    with open(os.path.join(out, "index.html"), "w", encoding="utf-8") as fh:
        fh.write(page)
    return items


def _public(items: list[dict]) -> list[dict]:
    return [{k: c[k] for k in ("id", "figure", "article_says", "computed", "verdict", "why",
                                "preset", "presets")} for c in items]
