"""Reproduce the article's dynamics part (Figs. 11-33) and judge its claims.

Every claim the article makes in its sections 5-8 is one `Claim` in `CLAIMS`: an id,
the figure it is about, what the article says and a check that *computes* the
verdict from simulations of the article's parameter sets (`flangedyn.presets`),
each time it runs: zones visited, the axial ratio ``max|u| / (L max|θ|)``,
frequency fits, Poincaré return counts and Lyapunov exponents
(`flangedyn.dynamics.poincare`, `lyapunov`, `classify`), predictability horizons,
thresholds found by bisection. Change a
preset and the verdicts follow; nothing here is typed in.

``claims(quick=False)`` is the list of judged claims (cached per process) that the
dashboard reads; ``write_report(out, quick=False)`` writes the self-contained
``index.html``, the figures (PNG and SVG, matplotlib, no browser) and
``claims.json``; ``add_arguments``/``run`` are the ``flangedyn reproduce`` command.

Verdicts are ``holds``, ``holds-partly``, ``does-not-hold`` and ``cannot-tell``.
Where a verdict depends on the spring-force formulation (``paper`` vs
``load-curve``, docs/model.md §2) both are computed and the ``why`` says so; the
headline is the preset's own formulation (``paper``: what the article's figures
were computed with). Where the article and the equations part ways
(docs/model.md §8) the verdict shows what the equations give.

References: the article's sections 5-8, Figs. 12-33; docs/model.md §§5, 8, 9.
"""

from __future__ import annotations

import copy
import html
import json
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

from . import presets as _presets
from .analysis import dominant_frequencies, json_safe, zone_modes
from .dynamics import separation
from .presets import Preset
from .result import Result
from .simulate import estimate_cost, simulate
from .springs import FORMULATIONS, Bilinear
from .system import ZONE_NAMES

VERDICTS = ("holds", "holds-partly", "does-not-hold", "cannot-tell")

#: a ratio at or below this is zero to round-off (the exact solvers give ~1e-16)
ZERO = 1e-9
#: a motion below this fraction of the other is invisible at the scale of a figure
#: drawn for the larger one (the article's figures): present, but not to be seen there
VISIBLE = 1e-2
#: frequencies within this fraction of their median count as "not moved by L"
FREQ_SPREAD = 0.10
#: f_θ / (s L) within this of 1 for every L: "in lockstep with L"
PROPORTIONAL = 0.05
#: a frequency that moves by more than this when L doubles "depends on L"
DEPENDS = 0.10
#: the smallest impact [rad/s] the zone-threshold searches go down to
THETA_DOT_MIN = 0.01
#: estimated solver seconds (`estimate_cost`) above which a run is refused: these are
#: fixed cases that each take milliseconds, so anything near this is a mistake
RUN_SECONDS = 5.0
#: the mirror of the sign convention (δ > 0 as compression): I <-> III, II <-> IV
MIRROR = {1: 3, 2: 4, 3: 1, 4: 2}
#: the dashboard's palette (app/plotting.py; the library never imports app)
ZONE_COLORS = {1: "#0072B2", 2: "#E69F00", 3: "#009E73", 4: "#CC79A7"}
FIRST, SECOND, THIRD = "#000000", "#D55E00", "#0072B2"
VERDICT_COLORS = {"holds": "#009E73", "holds-partly": "#E69F00",
                  "does-not-hold": "#D55E00", "cannot-tell": "#777777"}


@dataclass(frozen=True)
class Settings:
    """How long and how finely the cases are run."""

    t_end: float           # one response [s] (zones, ratios, frequencies)
    t_long: float          # Poincaré sections and predictability [s]
    points_per_s: int      # output instants per simulated second
    L_grid: int            # L values of the zone-III scan (0.2 to 4 m)
    bisect_steps: int      # halvings of a threshold's bracket
    dpi: int               # PNG resolution


FULL = Settings(t_end=2.0, t_long=20.0, points_per_s=2000, L_grid=40, bisect_steps=12, dpi=90)
QUICK = Settings(t_end=1.0, t_long=6.0, points_per_s=2000, L_grid=16, bisect_steps=7, dpi=60)


class Outcome(NamedTuple):
    """What a check returns: the verdict, one sentence why, and the numbers it rests on."""

    verdict: str
    why: str
    computed: dict


@dataclass
class Context:
    """The parameter sets and run settings a check works from, and a cache of runs
    (each case is simulated once per evaluation, whatever asks for it)."""

    presets: Mapping[str, Preset]
    settings: Settings
    formulation: str | None = None   # override every preset's formulation
    cache: dict = field(default_factory=dict, repr=False)

    def with_formulation(self, formulation: str) -> Context:
        return Context(self.presets, self.settings, formulation, self.cache)

    def preset(self, name: str, **changes) -> Preset:
        p = self.presets[name]
        if self.formulation is not None:
            changes.setdefault("formulation", self.formulation)
        return replace(p, **changes) if changes else p

    def run(self, p: Preset, *, long: bool = False) -> Result:
        """The response of ``p`` over ``t_end`` (``t_long`` with ``long``), refused
        beforehand if `estimate_cost` says it would be expensive."""
        t_end = self.settings.t_long if long else self.settings.t_end
        n = round(t_end * self.settings.points_per_s) + 1
        key = ("run", _preset_key(p), t_end, n)
        if key not in self.cache:
            system, initial = p.system(), p.initial()
            _check_cost(p, estimate_cost(system, t_end, n, initial))
            self.cache[key] = simulate(system, initial, t_end=t_end, n_points=n)
        return self.cache[key]

    def memo(self, key, compute: Callable[[], object]):
        """A derived quantity (a scan, a section), computed once per evaluation."""
        key = ("memo", key, self.formulation)
        if key not in self.cache:
            self.cache[key] = compute()
        return self.cache[key]


def _preset_key(p: Preset) -> tuple:
    return (p.model, tuple(sorted(p.coefficients.items())), p.m, p.J, p.L, p.u0, p.theta0,
            p.u_dot0, p.theta_dot0, p.delta_dot0, p.formulation)


@dataclass(frozen=True)
class Claim:
    """One explicit claim of the article and the check that judges it.

    ``check(ctx) -> Outcome`` computes the verdict from ``ctx`` (presets, settings).
    With ``formulations`` the check is also run in the other spring-force
    formulation and both results are reported (polynomial laws only: the linear
    and bilinear forces are the same in both).
    """

    id: str
    figure: str
    group: str
    preset: str
    article_says: str
    check: Callable[[Context], Outcome]
    presets: tuple[str, ...] = ()
    formulations: bool = False


# ---- measurements -----------------------------------------------------------------

def _zones(r: Result) -> list[int]:
    return sorted(r.zones_visited)


def _names(zones) -> str:
    zs = sorted(zones)
    return ", ".join(ZONE_NAMES[z] for z in zs) if zs else "none"


def _mirror(zones) -> set[int]:
    return {MIRROR[z] for z in zones}


def _axial_ratio(r: Result) -> float:
    lt = r.system.L * float(np.max(np.abs(r.theta), initial=0.0))
    mu = float(np.max(np.abs(r.u), initial=0.0))
    return mu / lt if lt > 0 else (math.inf if mu > 0 else math.nan)


def _spring_ratio(r: Result) -> float:
    """max|δ2| / max|δ1|: how much spring 2 moves when only spring 1 was set going."""
    d1 = float(np.max(np.abs(r.delta1), initial=0.0))
    d2 = float(np.max(np.abs(r.delta2), initial=0.0))
    return d2 / d1 if d1 > 0 else math.nan


def _zone_fractions(r: Result) -> dict[str, float]:
    return {ZONE_NAMES[z]: round(float(np.mean(r.zone == z)), 5) for z in ZONE_NAMES}


def _frequencies(r: Result) -> tuple[float | None, float | None]:
    """Dominant (axial, transverse) frequencies [Hz] of a response."""
    scale = max(float(np.max(np.abs(r.delta1), initial=0.0)),
                float(np.max(np.abs(r.delta2), initial=0.0)), 1e-300)
    peaks = dominant_frequencies(r, scale=scale)
    return peaks["u"].frequency_hz, peaks["theta"].frequency_hz


def bisect(pred: Callable[[float], bool], lo: float, hi: float, steps: int, *,
           log: bool = False) -> tuple[float, float]:
    """Shrink ``[lo, hi]``, with ``pred(lo)`` false and ``pred(hi)`` true, ``steps``
    times by halves (geometric halves with ``log``) around the change of ``pred``;
    returns the final bracket. Assumes one change inside: with several it finds one."""
    a, b = float(lo), float(hi)
    for _ in range(int(steps)):
        mid = math.sqrt(a * b) if log else 0.5 * (a + b)
        a, b = (a, mid) if pred(mid) else (mid, b)
    return a, b


def _grade_absent(x: float) -> str:
    """The article says "none": none to round-off, invisible, or plainly there."""
    if not math.isfinite(x):
        return "cannot-tell"
    return "holds" if x <= ZERO else "holds-partly" if x < VISIBLE else "does-not-hold"


def _grade_present(x: float) -> str:
    """The article says "there too": plainly there, there but invisible, or none."""
    if not math.isfinite(x):
        return "cannot-tell"
    return "holds" if x >= VISIBLE else "holds-partly" if x > ZERO else "does-not-hold"


def _g(x, digits=4):
    """A float rounded to ``digits`` significant figures (for computed and why)."""
    if x is None or not isinstance(x, (int, float)) or not math.isfinite(x) or x == 0:
        return x
    return float(f"{x:.{digits}g}")


def _not_ok(r: Result, p: Preset) -> Outcome | None:
    if r.ok:
        return None
    return Outcome("cannot-tell", f"the {p.name} run ended early ({r.status}: {r.message}), so "
                   "there is no whole response to judge", {"status": r.status})


# ---- checks (each a factory over its case; the registry below is data) ---------------

def _axial(name: str, *, article: str) -> Callable[[Context], Outcome]:
    """The axial ratio max|u| / (L max|θ|) against "no axial vibration" (article =
    "absent") or "axial as well as transverse" (article = "present")."""
    def check(ctx: Context) -> Outcome:
        p = ctx.preset(name)
        r = ctx.run(p)
        bad = _not_ok(r, p)
        if bad:
            return bad
        x = _axial_ratio(r)
        verdict = (_grade_absent if article == "absent" else _grade_present)(x)
        size = (f"max|u| is {_g(x, 3):.3g} of L·max|θ|" if x > ZERO
                else "u stays zero to round-off")
        why = {
            ("absent", "holds"): f"{size}: the impact drives no axial motion",
            ("absent", "holds-partly"): f"{size}: axial motion is there but under "
                                        f"{VISIBLE:.0%} of the transverse, invisible at the "
                                        "scale of the article's figure",
            ("absent", "does-not-hold"): f"{size}: the asymmetric spring law drives u "
                                         "(m ü = −(f(δ1) + f(δ2)) ≠ 0 when f(δ1) ≠ −f(δ2))",
            ("present", "holds"): f"{size}: axial and transverse vibration together",
            ("present", "holds-partly"): f"{size}: axial motion is there, but under "
                                         f"{VISIBLE:.0%} of the transverse",
            ("present", "does-not-hold"): f"{size}: no axial motion",
        }[(article, verdict)]
        return Outcome(verdict, why + ".", {"axial_ratio": _g(x, 6),
                                            "max_abs_u_m": _g(float(np.max(np.abs(r.u))), 6),
                                            "L_max_abs_theta_m": _g(p.L * float(
                                                np.max(np.abs(r.theta))), 6)})
    return check


def _springs(name: str, *, article: str) -> Callable[[Context], Outcome]:
    """Only spring 1 set going (δ̇1(0) ≠ 0, δ̇2(0) = 0): does spring 2 stay at rest
    (article = "independent") or vibrate too ("coupled")?"""
    def check(ctx: Context) -> Outcome:
        p = ctx.preset(name)
        r = ctx.run(p)
        bad = _not_ok(r, p)
        if bad:
            return bad
        x = _spring_ratio(r)
        if article == "independent":
            verdict = _grade_absent(x)
            why = ("spring 2 stays at rest to round-off while spring 1 vibrates"
                   if verdict == "holds" else
                   f"spring 2 moves by {_g(x, 3):.3g} of spring 1's amplitude")
        else:
            verdict = _grade_present(x)
            why = (f"spring 1 sets spring 2 vibrating (max|δ2| = {_g(x, 3):.3g} max|δ1|, "
                   f"mL²/J = {_g(p.system().coupling, 3)})" if x > ZERO else
                   "spring 2 stays at rest: the springs are not coupled")
        return Outcome(verdict, why + ".", {"delta2_over_delta1": _g(x, 6),
                                            "coupling_mL2_over_J": _g(p.system().coupling, 6)})
    return check


def _zone_set(ctx: Context, p: Preset) -> tuple[list[int], Result]:
    r = ctx.run(p)
    return _zones(r), r


def _zone_verdict(got: set[int], said: set[int]) -> str:
    if got == said:
        return "holds"
    if _mirror(got) == said:
        return "holds-partly"
    return "does-not-hold"


def _zones_claim(name: str, said: set[int], *, scan_L: bool = False):
    """The set of zones visited against the article's."""
    def check(ctx: Context) -> Outcome:
        p = ctx.preset(name)
        got, r = _zone_set(ctx, p)
        bad = _not_ok(r, p)
        if bad:
            return bad
        verdict = _zone_verdict(set(got), said)
        computed = {"zones_visited": [ZONE_NAMES[z] for z in got],
                    "article_zones": [ZONE_NAMES[z] for z in sorted(said)],
                    "time_fraction": _zone_fractions(r), "mirror_matches": _mirror(got) == said}
        if verdict == "holds":
            why = f"the motion visits zones {_names(got)}, as the article says"
        elif verdict == "holds-partly":
            why = (f"the equations give zones {_names(got)}, the article's {_names(said)} "
                   "with tension and compression swapped: with δ > 0 as tension these "
                   "coefficients make the springs stiffer in tension, so the motion leans "
                   "into compression (docs/model.md §8)")
        else:
            extra = set(got) - said
            frac = sum(computed["time_fraction"][ZONE_NAMES[z]] for z in extra)
            why = (f"the motion visits zones {_names(got)}, not {_names(said)}"
                   + (f" (zone {_names(extra)} for {frac:.1%} of the time)" if extra else ""))
        if scan_L:
            scan = _L_scan(ctx, name)
            computed["L_scan"] = scan
            if scan["zone_III_L"]:
                why += (f" at L = {p.L:g} m; zone III also appears for some L below "
                        f"{scan['zone_III_upper_edge_m']:.3g} m within {scan['t_end_s']:g} s "
                        f"({scan['zone_III_windows']})")
        return Outcome(verdict, why + ".", computed)
    return check


def _threshold_search(ctx: Context, name: str, low: set[int]) -> dict:
    """Bisect (in log θ̇0) the impact above which the motion leaves ``low``."""
    def compute():
        p = ctx.preset(name)
        values = sorted({float(v) for v in p.varied.get("theta_dot0", ())} | {p.theta_dot0})

        def zones_at(v):
            r = ctx.run(replace(p, theta_dot0=float(v)))
            return _zones(r), r.status

        at_values = {f"{v:g}": _names(zones_at(v)[0]) for v in values}
        lo, hi = THETA_DOT_MIN, max(values)
        z_lo, z_hi = zones_at(lo)[0], zones_at(hi)[0]
        out = {"zones_at_theta_dot0": at_values, "search_range_rad_s": [lo, hi],
               "zones_at_low_end": _names(z_lo), "zones_at_high_end": _names(z_hi),
               "threshold_rad_s": None, "monotonic_assumed": True}
        if not set(z_lo) <= low:
            out["kind"] = "left-low-already"
        elif set(z_hi) <= low:
            out["kind"] = "never-left"
        else:
            a, b = bisect(lambda v: not set(zones_at(v)[0]) <= low, lo, hi,
                          ctx.settings.bisect_steps, log=True)
            out["kind"] = "threshold"
            out["threshold_rad_s"] = _g(math.sqrt(a * b), 3)
            out["threshold_bracket_rad_s"] = [_g(a, 4), _g(b, 4)]
        out["zones_high"] = z_hi
        return out
    return ctx.memo(("threshold", name, tuple(sorted(low))), compute)


def _zone_threshold(name: str, low: set[int], high: set[int], bracket: tuple[float, float]):
    """The article: small impacts stay in ``low``, impacts above ~``bracket`` visit ``high``."""
    def check(ctx: Context) -> Outcome:
        s = dict(_threshold_search(ctx, name, low))
        z_hi = set(s.pop("zones_high"))
        thr = s["threshold_rad_s"]
        matches, mirrored = z_hi == high, _mirror(z_hi) == high
        s.update(article_low=_names(low), article_high=_names(high),
                 article_bracket_rad_s=list(bracket))
        lo, hi = s["search_range_rad_s"]
        if s["kind"] == "left-low-already":
            verdict = "does-not-hold"
            why = (f"there is no threshold: zones {s['zones_at_low_end']} are visited from "
                   f"θ̇0 = {lo:g} rad/s up to {hi:g} rad/s")
            if mirrored:
                why += (f", the mirror of the article's {_names(high)} (tension and "
                        "compression swapped, docs/model.md §8) at every impact")
        elif s["kind"] == "never-left":
            verdict = "does-not-hold"
            why = f"the motion stays in zones {_names(low)} up to θ̇0 = {hi:g} rad/s"
        else:
            inside = bracket[0] <= thr <= bracket[1]
            verdict = ("holds" if matches and inside else
                       "holds-partly" if matches or mirrored else "does-not-hold")
            why = (f"the motion leaves zones {_names(low)} above θ̇0 ≈ {thr:.3g} rad/s "
                   f"(bisection) for zones {_names(z_hi)}"
                   + ("" if inside else f", outside the article's {bracket[0]:g}-"
                      f"{bracket[1]:g} rad/s"))
        return Outcome(verdict, why + ".", s)
    return check


def _zones_independent(name: str, said: set[int]):
    """The article: the same zones ``said`` whatever the impact."""
    def check(ctx: Context) -> Outcome:
        p = ctx.preset(name)
        values = sorted({float(v) for v in p.varied.get("theta_dot0", ())} | {p.theta_dot0})
        sets = {v: tuple(_zones(ctx.run(replace(p, theta_dot0=v)))) for v in values}
        distinct = set(sets.values())
        computed = {"zones_at_theta_dot0": {f"{v:g}": _names(z) for v, z in sets.items()},
                    "article_zones": _names(said)}
        if len(distinct) > 1:
            return Outcome("does-not-hold", "the zones visited change with the impact: "
                           + "; ".join(f"{v:g} rad/s: {_names(z)}" for v, z in sets.items())
                           + ".", computed)
        (z,) = distinct
        if set(z) == said:
            return Outcome("holds", f"zones {_names(z)} at every impact from {values[0]:g} "
                           f"to {values[-1]:g} rad/s.", computed)
        return Outcome("holds-partly", f"the zones do not depend on the impact "
                       f"({values[0]:g}-{values[-1]:g} rad/s), but they are {_names(z)}, "
                       f"not {_names(said)}.", computed)
    return check


def _L_scan(ctx: Context, name: str, zone: int = 3) -> dict:
    """Which L in 0.2-4 m let the motion into ``zone``; the upper edge of the last
    such L window by bisection (the windows alternate, so only that edge is sharp)."""
    def compute():
        p = ctx.preset(name)
        grid = np.geomspace(0.2, 4.0, ctx.settings.L_grid)

        def visits(L):
            return zone in ctx.run(replace(p, L=float(L))).zones_visited

        def all_four(L):
            return len(set(ctx.run(replace(p, L=float(L))).zones_visited)) == 4

        hit = [float(L) for L in grid if visits(L)]
        out = {"L_grid_m": [_g(float(x), 4) for x in (grid[0], grid[-1])],
               "t_end_s": ctx.settings.t_end,
               "L_grid_points": int(grid.size),
               "zone_III_L": [_g(x, 3) for x in hit],
               "all_four_zones_L": [_g(float(L), 3) for L in grid if all_four(L)],
               "zone_III_upper_edge_m": None, "zone_III_windows": ""}
        if hit:
            i = int(np.flatnonzero(grid == hit[-1])[0])
            if i + 1 < grid.size:
                a, b = bisect(lambda L: not visits(L), float(grid[i]), float(grid[i + 1]),
                              ctx.settings.bisect_steps)
                out["zone_III_upper_edge_m"] = _g(0.5 * (a + b), 4)
            else:
                out["zone_III_upper_edge_m"] = _g(float(grid[-1]), 4)
            # windows: runs of consecutive grid points that visit the zone
            idx = [int(np.flatnonzero(grid == x)[0]) for x in hit]
            runs, start = [], idx[0]
            for j, k in zip(idx, idx[1:] + [None]):
                if k != j + 1:
                    runs.append((grid[start], grid[j]))
                    start = k
            out["zone_III_windows"] = ", ".join(
                f"L ≈ {a:.3g} m" if a == b else f"L ≈ {a:.3g}-{b:.3g} m" for a, b in runs)
        return out
    return ctx.memo(("Lscan", name, zone), compute)


def _never_zone(name: str, zone: int):
    """The article: the bilinear motion never enters ``zone`` (a property of the law)."""
    def check(ctx: Context) -> Outcome:
        p = ctx.preset(name)
        at_preset = zone in ctx.run(p).zones_visited
        scan = _L_scan(ctx, name, zone)
        computed = {"zone_visited_at_preset_L": at_preset, "L_m": p.L, **scan}
        if at_preset:
            return Outcome("does-not-hold", f"at L = {p.L:g} m the motion enters zone "
                           f"{ZONE_NAMES[zone]}.", computed)
        if scan["zone_III_L"]:
            edge = scan["zone_III_upper_edge_m"]
            return Outcome("holds-partly", f"true at L = {p.L:g} m and for every L above "
                           f"{edge:.3g} m (bisection; none above it on the "
                           f"{scan['L_grid_points']}-point grid to 4 m, runs of "
                           f"{scan['t_end_s']:g} s), "
                           f"but not a property of the law: zone {ZONE_NAMES[zone]} is entered "
                           f"at {scan['zone_III_windows']}.", computed)
        return Outcome("holds", f"zone {ZONE_NAMES[zone]} is never entered for L from 0.2 "
                       "to 4 m.", computed)
    return check


def _all_zones(name: str):
    """The article (§6.3): the bilinear motion covers the whole u-θ plane (all zones)."""
    def check(ctx: Context) -> Outcome:
        p = ctx.preset(name)
        got = _zones(ctx.run(p))
        scan = _L_scan(ctx, name)
        computed = {"zones_visited_at_preset_L": _names(got),
                    "all_four_zones_L": scan["all_four_zones_L"], "L_m": p.L}
        if len(got) == 4:
            return Outcome("holds", f"all four zones at L = {p.L:g} m.", computed)
        if scan["all_four_zones_L"]:
            at = ", ".join(f"{x:g}" for x in scan["all_four_zones_L"])
            return Outcome("holds-partly", f"only zones {_names(got)} at L = {p.L:g} m; all "
                           f"four only at some L (L ≈ {at} m on the scan).", computed)
        return Outcome("does-not-hold", f"zones {_names(got)} at L = {p.L:g} m and never all "
                       "four for L from 0.2 to 4 m.", computed)
    return check


def _L_frequencies(ctx: Context, name: str) -> dict:
    def compute():
        p = ctx.preset(name)
        Ls = [float(x) for x in p.varied.get("L", (p.L,))]
        rows = []
        for L in Ls:
            r = ctx.run(replace(p, L=L))
            fu, ft = _frequencies(r)
            rows.append({"L_m": L, "f_u_hz": _g(fu, 5), "f_theta_hz": _g(ft, 5),
                         "status": r.status})
        return rows
    return ctx.memo(("Lfreq", name), compute)


def _f_proportional_L(name: str):
    """f_θ = s L through the origin for the article's L values."""
    def check(ctx: Context) -> Outcome:
        rows = _L_frequencies(ctx, name)
        computed = {"by_L": rows}
        if any(r["f_theta_hz"] is None or r["status"] != "ok" for r in rows) or len(rows) < 2:
            return Outcome("cannot-tell", "a transverse frequency could not be read (record "
                           "too short or run not ok).", computed)
        L = np.array([r["L_m"] for r in rows])
        f = np.array([r["f_theta_hz"] for r in rows])
        s = float(L @ f / (L @ L))
        dev = np.abs(f / (s * L) - 1)
        r2 = 1 - float(np.sum((f - s * L) ** 2) / np.sum((f - f.mean()) ** 2))
        computed.update(slope_hz_per_m=_g(s, 5), r2=_g(r2, 6), max_rel_deviation=_g(float(
            dev.max()), 3))
        verdict = ("holds" if dev.max() <= PROPORTIONAL else
                   "holds-partly" if dev.max() <= 4 * PROPORTIONAL else "does-not-hold")
        return Outcome(verdict, f"f_θ = {s:.4g} Hz/m × L fits L = {L.min():g}-{L.max():g} m "
                       f"with R² = {r2:.5f} and at most {dev.max():.1%} off at any L.", computed)
    return check


def _f_independent_L(name: str):
    """The axial frequency hardly moves with L."""
    def check(ctx: Context) -> Outcome:
        rows = _L_frequencies(ctx, name)
        p = ctx.preset(name)
        computed = {"by_L": rows}
        if any(r["f_u_hz"] is None or r["status"] != "ok" for r in rows):
            return Outcome("cannot-tell", "an axial frequency could not be read (record too "
                           "short or no axial motion).", computed)
        fu = np.array([r["f_u_hz"] for r in rows])
        med = float(np.median(fu))
        off = [r for r in rows if abs(r["f_u_hz"] / med - 1) > FREQ_SPREAD]
        sp = p.system().spring
        if isinstance(sp, Bilinear):  # zones I and III: ω = √(2k/m), no L in it
            computed["zone_axial_natural_hz"] = {
                "I": _g(math.sqrt(2 * sp.a / p.m) / (2 * math.pi), 5),
                "III": _g(math.sqrt(2 * sp.b / p.m) / (2 * math.pi), 5)}
        computed.update(median_f_u_hz=_g(med, 5), outliers=[
            {"L_m": r["L_m"], "f_u_hz": r["f_u_hz"],
             "f_u_over_f_theta": _g(r["f_u_hz"] / r["f_theta_hz"], 4)} for r in off])
        if not off:
            Ls = [r["L_m"] for r in rows]
            return Outcome("holds", f"the dominant axial frequency stays within "
                           f"{FREQ_SPREAD:.0%} of {med:.4g} Hz for L = {min(Ls):g}-"
                           f"{max(Ls):g} m.", computed)
        note = ", ".join(f"L = {r['L_m']:g} m: {r['f_u_hz']:.4g} Hz = "
                         f"{r['f_u_hz'] / r['f_theta_hz']:.3g} f_θ" for r in off)
        verdict = "holds-partly" if len(off) <= len(rows) // 2 else "does-not-hold"
        return Outcome(verdict, f"the dominant axial frequency stays near {med:.4g} Hz except "
                       f"{note} (the axial motion locked to the transverse one).", computed)
    return check


def _section_case(ctx: Context, p: Preset) -> dict:
    """`flangedyn.dynamics.poincare` over ``t_long`` (section δ2 = 0 upward; δ1 = 0 when
    spring 2 never crosses, as when only spring 1 was set going in an uncoupled case)
    and `classify` (with `lyapunov` when the section alone cannot tell)."""
    def compute():
        from .dynamics import (
            MIN_RETURNS, classify, lyapunov, lyapunov_cost, needs_lyapunov, poincare,
            poincare_cost)
        s, st, t = p.system(), p.initial(), ctx.settings.t_long
        for section in ("delta2", "delta1"):
            _check_cost(p, poincare_cost(s, st, t, section))
            sec = poincare(s, st, t, section)
            if sec.n_returns >= MIN_RETURNS:
                break
        lyap = None
        if needs_lyapunov(sec):
            _check_cost(p, lyapunov_cost(s, st, t))
            lyap = lyapunov(s, st, t)
        c = classify(sec, lyap)
        scales = np.maximum(np.asarray(sec.scales), 1e-300)
        return {"section": sec.section, "returns": sec.n_returns, "distinct": sec.n_distinct(),
                "class": c.kind, "reason": c.reason,
                "lyapunov_per_s": None if lyap is None else _g(lyap.lambda_per_s, 3),
                "regular_bound_per_s": None if lyap is None else _g(lyap.regular_bound_per_s, 3),
                "points": sec.points / scales}
    return ctx.memo(("section", _preset_key(p)), compute)


def _check_cost(p: Preset, cost) -> None:
    if cost.seconds > RUN_SECONDS:
        raise ValueError(f"reproduce: case {p.name} would take ~{cost.seconds:.1f} s "
                         f"(over {RUN_SECONDS:g} s): lower its t_end or stiffness")


def _periodic(ctx: Context) -> Outcome:
    """Every case a periodic vibration: the Poincaré section's return count, and the
    largest Lyapunov exponent where the returns do not repeat (`dynamics.classify`)."""
    cases = {}
    for name in ctx.presets:
        c = dict(_section_case(ctx, ctx.preset(name)))
        c.pop("points")
        cases[name] = c
    by = {k: [n for n, c in cases.items() if c["class"] == k]
          for k in ("periodic", "quasi-periodic", "chaotic", "undetermined")}
    computed = {"t_long_s": ctx.settings.t_long, "by_case": cases}
    if by["undetermined"]:
        return Outcome("cannot-tell", "the section cannot classify "
                       + "; ".join(f"{n} ({cases[n]['reason'].rstrip('.')})"
                                   for n in by["undetermined"]) + ".", computed)
    if len(by["periodic"]) == len(cases):
        return Outcome("holds", f"every case's returns to its Poincaré section fall on a few "
                       f"distinct points over {ctx.settings.t_long:g} s.", computed)
    others = "; ".join(f"{k}: {', '.join(v)}" for k, v in by.items() if v and k != "periodic")
    detail = ", ".join(f"{n} {cases[n]['distinct']} of {cases[n]['returns']}"
                       for n in by["quasi-periodic"] + by["chaotic"])
    if by["periodic"]:
        return Outcome("holds-partly", f"periodic for {', '.join(by['periodic'])} (their "
                       f"returns repeat), but not for the rest ({others}; distinct returns "
                       f"{detail} over {ctx.settings.t_long:g} s).", computed)
    return Outcome("does-not-hold", f"no case is periodic ({others}; distinct returns "
                   f"{detail}).", computed)


def _stable(ctx: Context) -> Outcome:
    """Every case stable: bounded, and a 1e-9 change of the initial state stays small
    over the long run (the predictability horizon, docs/model.md §9)."""
    cases = {}
    for name in ctx.presets:
        p = ctx.preset(name)
        r = ctx.run(p, long=True)

        def horizon(r=r, p=p):
            sep = separation(r.system, r.initial, r.t_requested, n_points=r.t.size,
                             reference=r)
            return sep.first_time_above(0.1), float(np.max(sep.distance))
        h, dmax = ctx.memo(("horizon", _preset_key(p)), horizon)
        cases[name] = {"status": r.status, "horizon_s": _g(h, 3),
                       "max_separation": _g(dmax, 3)}
    unstable = [n for n, c in cases.items() if c["status"] != "ok" or c["horizon_s"] is not None]
    computed = {"t_long_s": ctx.settings.t_long, "rel_perturbation": 1e-9,
                "threshold": 0.1, "by_case": cases}
    if not unstable:
        return Outcome("holds", f"every case stays bounded and a 1e-9 change of its initial "
                       f"state stays under 10 % of the amplitude for {ctx.settings.t_long:g} s.",
                       computed)
    detail = ", ".join(f"{n} (horizon {cases[n]['horizon_s']} s, {cases[n]['status']})"
                       for n in unstable)
    verdict = "holds-partly" if len(unstable) < len(cases) else "does-not-hold"
    return Outcome(verdict, f"not every case is predictable: {detail}.", computed)


def _transverse_exceeds_axial(ctx: Context) -> Outcome:
    """§8: the model gives axial and transverse responses, transverse the larger."""
    cases = {}
    for name in ctx.presets:
        p = ctx.preset(name)
        if p.delta_dot0 is not None or p.model == "linear" or p.theta_dot0 == 0:
            continue
        r = ctx.run(p)
        cases[name] = {"axial_ratio": _g(_axial_ratio(r), 4), "status": r.status}
    good = [n for n, c in cases.items() if ZERO < (c["axial_ratio"] or 0) < 1]
    computed = {"by_case": cases}
    if not cases:
        return Outcome("cannot-tell", "no nonlinear impact case to compare.", computed)
    ratios = [c["axial_ratio"] for c in cases.values()]
    tail = ("; the measured accelerations of Fig. 36 are not in the article's text, so the "
            "test itself cannot be compared")
    if len(good) == len(cases):
        return Outcome("holds", f"in every nonlinear impact case the model moves axially, by "
                       f"{min(ratios):.2g}-{max(ratios):.2g} of the transverse amplitude" + tail
                       + ".", computed)
    verdict = "holds-partly" if good else "does-not-hold"
    return Outcome(verdict, f"axial between 0 and the transverse amplitude only in "
                   f"{', '.join(good) or 'no case'}" + tail + ".", computed)


def _linear_frequencies(name: str):
    """§6.1: ω1 = √(2a/m) axial, ω2 = √(2aL²/J) transverse, independent motions."""
    def check(ctx: Context) -> Outcome:
        p = ctx.preset(name)
        a = p.coefficients["a"]
        both = replace(p, u_dot0=0.5 * p.L * p.theta_dot0)   # an axial velocity too
        r, r0 = ctx.run(both), ctx.run(p)
        fu, ft = _frequencies(r)
        w1 = math.sqrt(2 * a / p.m) / (2 * math.pi)
        w2 = math.sqrt(2 * a * p.L**2 / p.J) / (2 * math.pi)
        amp = float(np.max(np.abs(r0.theta))) or 1.0
        cross = float(np.max(np.abs(r.theta - r0.theta))) / amp
        computed = {"f_u_hz": _g(fu, 6), "f_theta_hz": _g(ft, 6), "sqrt_2a_m_hz": _g(w1, 6),
                    "sqrt_2aL2_J_hz": _g(w2, 6), "theta_change_from_axial_velocity": _g(cross, 3)}
        if fu is None or ft is None:
            return Outcome("cannot-tell", "a frequency could not be read from the record.",
                           computed)
        e = max(abs(fu / w1 - 1), abs(ft / w2 - 1))
        computed["max_rel_error"] = _g(e, 3)
        verdict = "holds" if e < 5e-3 and cross <= ZERO else (
            "holds-partly" if e < 5e-2 else "does-not-hold")
        return Outcome(verdict, f"the measured {fu:.5g} Hz axial and {ft:.5g} Hz transverse "
                       f"match √(2a/m)/2π = {w1:.5g} Hz and √(2aL²/J)/2π = {w2:.5g} Hz within "
                       f"{e:.1e}, and an axial velocity changes θ(t) by {cross:.1e}.", computed)
    return check


def _bilinear_zone_modes(name: str):
    """§6.3: zones I, III uncoupled (ω1 = √(2k/m), ω2 = √(2L²k/J)); II, IV coupled."""
    def check(ctx: Context) -> Outcome:
        p = ctx.preset(name)
        s = p.system()
        modes = zone_modes(s)
        out, ok_pure, ok_coupled = {}, True, True
        for z, zm in modes.items():
            sh = np.abs(zm.shapes) * np.array([[1.0], [s.L]])   # (|u|, |Lθ|) per mode
            mix = float(np.min(sh, axis=0).max())            # the smaller component
            out[ZONE_NAMES[z]] = {"frequencies_hz": [_g(f, 6) for f in zm.frequencies_hz],
                                  "mode_mixing": _g(mix, 3)}
            if z in (1, 3):
                k = zm.k1
                expect = sorted([math.sqrt(2 * k / s.m), math.sqrt(2 * s.L**2 * k / s.J)])
                err = max(abs(f * 2 * math.pi / w - 1) for f, w in zip(zm.frequencies_hz, expect))
                out[ZONE_NAMES[z]]["formula_rel_error"] = _g(err, 3)
                ok_pure &= mix <= ZERO and err < 1e-9
            else:
                ok_coupled &= mix >= VISIBLE
        verdict = ("holds" if ok_pure and ok_coupled else
                   "holds-partly" if ok_pure or ok_coupled else "does-not-hold")
        why = ("zones I and III have pure axial and pure rotation modes at √(2k/m) and "
               "√(2L²k/J), zones II and IV modes that mix u and θ (mixing "
               f"{out['II']['mode_mixing']}, {out['IV']['mode_mixing']})")
        if verdict != "holds":
            why = f"zone modes: pure in I/III {ok_pure}, coupled in II/IV {ok_coupled}"
        return Outcome(verdict, why + ".", {"zones": out})
    return check


def _stiffness_asymmetric(name: str):
    """§5.3: "the stiffness matrix is asymmetric owing to k1 ≠ k2"."""
    def check(ctx: Context) -> Outcome:
        p = ctx.preset(name)
        s = p.system()
        sp = s.spring
        kt, kc = (sp.a, sp.b) if isinstance(sp, Bilinear) else (None, None)
        if kt is None:
            return Outcome("cannot-tell", "not a bilinear law: no zone stiffness matrices.", {})
        K = s.stiffness_matrix(kt, kc)              # zone II: spring 1 tension, 2 compression
        asym = float(np.max(np.abs(K - K.T)) / np.max(np.abs(K)))
        off = float(K[0, 1])
        computed = {"K_zone_II": [[_g(x, 6) for x in row] for row in K.tolist()],
                    "asymmetry": _g(asym, 3), "off_diagonal_N": _g(off, 6)}
        if asym > ZERO:
            return Outcome("holds", f"K_z − K_zᵀ is {asym:.2g} of K_z.", computed)
        return Outcome("does-not-hold", f"K_z is symmetric (K_z − K_zᵀ = 0, as a stiffness "
                       f"matrix from a potential must be); what k1 ≠ k2 brings is the "
                       f"off-diagonal L(k1 − k2) = {off:.4g} N, an elastic coupling.", computed)
    return check


def _inertial_coupling(coupled: str, uncoupled: str):
    """§6.2, 6.4: in (δ1, δ2) coupled only through M_δ, diagonal exactly when mL² = J."""
    def check(ctx: Context) -> Outcome:
        out = {}
        for name in (coupled, uncoupled):
            s = ctx.preset(name).system()
            M = s.mass_matrix_delta
            # the restoring force on spring 1, −(M_δ δ̈)_1, through the equations of
            # motion: how much does it change when only spring 2 is deformed more?
            d, h = 1e-4, 1e-5

            def force1(d1, d2, s=s, M=M):
                a1, a2 = s.acceleration_delta(d1, d2)
                return -(M[0, 0] * a1 + M[0, 1] * a2)
            elastic = abs(force1(d, d + h) - force1(d, d)) / abs(force1(d, d))
            r = ctx.run(ctx.preset(name, theta_dot0=0.0, delta_dot0=(1.0, 0.0)))
            out[name] = {"mL2_over_J": _g(s.coupling, 6),
                         "M_delta_offdiag_rel": _g(abs(M[0, 1]) / M[0, 0], 6),
                         "elastic_cross_term": _g(float(elastic), 3),
                         "spring2_moves_when_only_1_set_going": _g(_spring_ratio(r), 4)}
        c, u = out[coupled], out[uncoupled]
        follow = "spring2_moves_when_only_1_set_going"
        ok = (u["M_delta_offdiag_rel"] <= ZERO and c["M_delta_offdiag_rel"] > ZERO
              and u["spring2_moves_when_only_1_set_going"] <= ZERO
              and c["spring2_moves_when_only_1_set_going"] > ZERO)
        return Outcome("holds" if ok else "does-not-hold",
                       f"M_δ's off-diagonal is {u['M_delta_offdiag_rel']:.2g} of its diagonal at "
                       f"mL²/J = {u['mL2_over_J']:g} and {c['M_delta_offdiag_rel']:.2g} at "
                       f"{c['mL2_over_J']:g}, with no elastic cross term, and spring 2 follows "
                       f"spring 1 only in the coupled case ({c[follow]:.2g} vs {u[follow]:.2g}).",
                       {"cases": out})
    return check


def _depends_on_L(ctx: Context) -> Outcome:
    """§5: the response depends on L for every spring law (f_θ at L and 2L)."""
    cases = {}
    for name in ctx.presets:
        p = ctx.preset(name)
        if p.delta_dot0 is not None:
            continue
        f1 = _frequencies(ctx.run(p))[1]
        f2 = _frequencies(ctx.run(replace(p, L=2 * p.L)))[1]
        cases[name] = {"model": p.model, "f_theta_hz_L": _g(f1, 5), "f_theta_hz_2L": _g(f2, 5),
                       "change": _g(f2 / f1 - 1, 3) if f1 and f2 else None}
    moved = [n for n, c in cases.items() if c["change"] is not None and abs(c["change"]) > DEPENDS]
    computed = {"by_case": cases}
    if any(c["change"] is None for c in cases.values()):
        return Outcome("cannot-tell", "a transverse frequency could not be read.", computed)
    ch = [c["change"] for c in cases.values()]
    if len(moved) == len(cases):
        return Outcome("holds", f"doubling L moves the transverse frequency by "
                       f"{min(ch):+.0%} to {max(ch):+.0%} for every law.", computed)
    return Outcome("holds-partly" if moved else "does-not-hold",
                   f"doubling L moves f_θ by more than {DEPENDS:.0%} only for "
                   f"{', '.join(moved) or 'no case'}.", computed)


# ---- the registry ---------------------------------------------------------------------

G_MODEL, G12, G13, G17, G22, G26, G30, G_ALL = (
    "sec5-6", "fig12", "fig13-16", "fig17-20", "fig21-25", "fig26-29", "fig30-33", "all")
I, II, III, IV = 1, 2, 3, 4

#: every claim of the article's sections 5-8 (and its conclusions), in reading order
CLAIMS: list[Claim] = [
    Claim("sec5-depends-on-L", "§5 (Eqs. 18-24)", G_MODEL, "fig22",
          "Whatever the spring law, the system's response depends on the geometry L.",
          _depends_on_L, presets=("fig12", "fig13", "fig17", "fig22", "fig26", "fig30")),
    Claim("sec5-stiffness-asymmetric", "§5.3 (Eq. 22)", G_MODEL, "fig22",
          "With bilinear springs the stiffness matrix is asymmetric owing to k1 ≠ k2, and "
          "the equations are elastically coupled.", _stiffness_asymmetric("fig22")),
    Claim("sec6-linear-frequencies", "§6.1 (Eqs. 25-30)", G_MODEL, "fig12",
          "Linear springs: axial frequency ω1 = √(2a/m), transverse ω2 = √(2aL²/J), the "
          "axial and transverse motions independent.", _linear_frequencies("fig12")),
    Claim("sec6-inertial-coupling", "§6.2, §6.4 (Eqs. 31, 52)", G_MODEL, "fig17",
          "For the polynomial laws the equations in (δ1, δ2) are coupled inertially but not "
          "elastically; the mass matrix is diagonal, and the springs independent, exactly "
          "when mL² = J.", _inertial_coupling("fig17", "fig13"), presets=("fig17", "fig13")),
    Claim("sec6-bilinear-zone-modes", "§6.3 (Eqs. 34-48, Table 3)", G_MODEL, "fig22",
          "Bilinear springs: in zones I and III the axial and transverse vibrations are "
          "independent (ω1 = √(2k/m), ω2 = √(2L²k/J)); in zones II and IV they are coupled.",
          _bilinear_zone_modes("fig22")),
    Claim("sec6-bilinear-all-zones", "§6.3, §7.3", G_MODEL, "fig22",
          "With a bilinear load curve the system vibrates throughout the whole u-θ plane "
          "(all partitions).", _all_zones("fig22")),

    Claim("fig12-pure-rotation", "Fig. 12", G12, "fig12",
          "Linear springs: the transverse impact causes rotation only, no axial vibration.",
          _axial("fig12", article="absent")),

    Claim("fig13-axial-and-transverse", "Fig. 13", G13, "fig13",
          "Quadratic law, uncoupled (mL² = J): the impact causes axial as well as transverse "
          "vibration.", _axial("fig13", article="present"), formulations=True),
    Claim("fig13-zones", "Figs. 13-14", G13, "fig13",
          "The vibration is stable and always in zones I, II and IV.",
          _zones_claim("fig13", {I, II, IV}), formulations=True),
    Claim("fig15-zone-threshold", "Fig. 15", G13, "fig13",
          "Small impacts stay in zones II and IV; above about 1 rad/s the motion visits "
          "zones I, II and IV: the region depends on the initial conditions.",
          _zone_threshold("fig13", {II, IV}, {I, II, IV}, (0.5, 2.0)), formulations=True),
    Claim("fig16-independent-springs", "Fig. 16", G13, "fig16",
          "Uncoupled: with only spring 1 set going, the two springs vibrate fully "
          "independently.", _springs("fig16", article="independent"), formulations=True),

    Claim("fig17-no-axial", "Fig. 17", G17, "fig17",
          "Quadratic law, coupled (mL² ≠ J): only transverse vibration, no axial vibration.",
          _axial("fig17", article="absent"), formulations=True),
    Claim("fig17-zones", "Figs. 17-18", G17, "fig17",
          "The system is always in zone II or IV.", _zones_claim("fig17", {II, IV}),
          formulations=True),
    Claim("fig19-zones-independent-of-impact", "Fig. 19", G17, "fig17",
          "Whatever the initial angular velocity the motion stays in zones II and IV: the "
          "region does not depend on the initial conditions.",
          _zones_independent("fig17", {II, IV}), formulations=True),
    Claim("fig20-coupled-springs", "Fig. 20", G17, "fig20",
          "Coupled: with only spring 1 set going, spring 1 makes spring 2 vibrate.",
          _springs("fig20", article="coupled"), formulations=True),

    Claim("fig22-axial-and-transverse", "Fig. 22", G22, "fig22",
          "Bilinear springs: the impact causes axial as well as transverse vibration.",
          _axial("fig22", article="present")),
    Claim("fig22-zones", "Figs. 22-23", G22, "fig22",
          "The motion is stable and always in zones I, II and IV.",
          _zones_claim("fig22", {I, II, IV}, scan_L=True)),
    Claim("fig24-never-zone-III", "Fig. 24", G22, "fig22",
          "The motion never enters zone III: a critical property of the bilinear system.",
          _never_zone("fig22", III)),
    Claim("fig25-f-proportional-L", "Fig. 25", G22, "fig22",
          "The transverse frequency increases in lockstep with L (L = 0.4-4 m).",
          _f_proportional_L("fig22")),
    Claim("fig25-axial-f-independent-L", "Fig. 25", G22, "fig22",
          "L has a negligible effect on the axial vibration frequency.",
          _f_independent_L("fig22")),

    Claim("fig26-no-axial", "Fig. 26", G26, "fig26",
          "Cubic law, uncoupled: only transverse vibration, no axial vibration.",
          _axial("fig26", article="absent"), formulations=True),
    Claim("fig26-zones", "Figs. 26-27", G26, "fig26",
          "The vibration is steady and always in zones II and IV.",
          _zones_claim("fig26", {II, IV}), formulations=True),
    Claim("fig28-zone-threshold", "Fig. 28", G26, "fig26",
          "Small impacts stay in zones II and IV; above about 1 rad/s the motion visits "
          "zones I, II and IV.",
          _zone_threshold("fig26", {II, IV}, {I, II, IV}, (0.5, 2.0)), formulations=True),
    Claim("fig29-independent-springs", "Fig. 29", G26, "fig29",
          "Uncoupled: with only spring 1 set going, the springs vibrate independently.",
          _springs("fig29", article="independent"), formulations=True),

    Claim("fig30-axial-and-transverse", "Fig. 30", G30, "fig30",
          "Cubic law, coupled: axial as well as transverse vibration.",
          _axial("fig30", article="present"), formulations=True),
    Claim("fig30-zones", "Figs. 30-31", G30, "fig30",
          "The vibration is stable and always in zones I, II and IV.",
          _zones_claim("fig30", {I, II, IV}), formulations=True),
    Claim("fig32-zone-threshold", "Fig. 32", G30, "fig30",
          "Low impacts stay in zones II and IV; high impacts visit zones I, II and IV.",
          _zone_threshold("fig30", {II, IV}, {I, II, IV}, (0.5, 2.0)), formulations=True),
    Claim("fig33-coupled-springs", "Fig. 33", G30, "fig33",
          "Coupled: with only spring 1 set going, spring 1 makes spring 2 vibrate, stably.",
          _springs("fig33", article="coupled"), formulations=True),

    Claim("periodic", "Figs. 12-33, conclusion 2", G_ALL, "fig22",
          "Whatever the spring law, the motions are all periodic vibrations.", _periodic,
          presets=tuple(_presets.PRESETS), formulations=True),
    Claim("stable", "Figs. 12-33, conclusion 2", G_ALL, "fig22",
          "The phase diagrams show that every vibration state is stable.", _stable,
          presets=tuple(_presets.PRESETS)),
    Claim("sec8-transverse-exceeds-axial", "§8.2 (Fig. 36)", G_ALL, "fig22",
          "Under a transverse impact the model predicts coupled axial and transverse "
          "responses, the transverse amplitude the larger, as the test shows.",
          _transverse_exceeds_axial, presets=("fig13", "fig17", "fig22", "fig26", "fig30"),
          formulations=True),
]
CLAIMS_BY_ID = {c.id: c for c in CLAIMS}


def _polynomial_cases(ctx: Context, claim: Claim) -> bool:
    names = claim.presets or (claim.preset,)
    return any(ctx.preset(n).model in ("quadratic", "cubic") for n in names if n in ctx.presets)


def evaluate(claim: Claim, ctx: Context) -> dict:
    """Judge one claim: a dict with ``id, figure, article_says, computed, verdict,
    why`` and ``preset``, ``presets``, ``group``."""
    try:
        main = claim.check(ctx)
    except ValueError as e:   # a refused or invalid case: say so, never guess
        main = Outcome("cannot-tell", f"the case could not be run: {e}.", {})
    own = ctx.preset(claim.preset).formulation if claim.preset in ctx.presets else None
    computed = {"formulation": own, **main.computed}
    why = main.why
    if claim.formulations and _polynomial_cases(ctx, claim):
        other = next(f for f in FORMULATIONS if f != own)
        try:
            alt = claim.check(ctx.with_formulation(other))
        except ValueError as e:
            alt = Outcome("cannot-tell", f"the case could not be run: {e}.", {})
        computed["other_formulation"] = {"formulation": other, "verdict": alt.verdict,
                                         "why": alt.why, **alt.computed}
        if alt.verdict != main.verdict:
            why = (why.rstrip(".") + f"; in the {other} formulation the verdict is "
                   f"{alt.verdict} instead ({alt.why.rstrip('.')}).")
    if main.verdict not in VERDICTS:
        raise RuntimeError(f"claim {claim.id}: unknown verdict {main.verdict!r}")
    return {"id": claim.id, "figure": claim.figure, "article_says": claim.article_says,
            "computed": json_safe(_plain(computed)), "verdict": main.verdict, "why": why,
            "preset": claim.preset, "presets": list(claim.presets or (claim.preset,)),
            "group": claim.group}


def _plain(x):
    """numpy scalars and arrays to Python, sets to sorted lists (for JSON)."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, set):
        return sorted(_plain(v) for v in x)
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    return x


def evaluate_all(ctx: Context, claims_list=None) -> list[dict]:
    return [evaluate(c, ctx) for c in (CLAIMS if claims_list is None else claims_list)]


_CACHE: dict[bool, list[dict]] = {}
_LOCK = threading.Lock()


def _judged(quick: bool, ctx: Context | None = None) -> list[dict]:
    with _LOCK:
        if quick not in _CACHE:
            if ctx is None:
                ctx = Context(_presets.PRESETS, QUICK if quick else FULL)
            _CACHE[quick] = evaluate_all(ctx)
        return copy.deepcopy(_CACHE[quick])


def claims(quick: bool = False) -> list[dict]:
    """The judged claims (`CLAIMS`, evaluated on `flangedyn.presets.PRESETS`), computed
    once per process and setting (``claims.cache_clear()`` forgets them): a list of
    dicts with ``id, figure, article_says, computed, verdict, why, preset, presets,
    group``."""
    return _judged(bool(quick))


claims.cache_clear = _CACHE.clear   # type: ignore[attr-defined]


# ---- figures -------------------------------------------------------------------------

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


# ---- the report ----------------------------------------------------------------------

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


# ---- the command ---------------------------------------------------------------------

def add_arguments(parser) -> None:
    """The ``flangedyn reproduce`` flags."""
    parser.add_argument("--out", required=True,
                        help="directory for index.html, figures/ and claims.json")
    parser.add_argument("--quick", action="store_true",
                        help="shorter runs and coarser scans (CI, ~10 s)")


def run(args) -> int:
    """Write the report; print where and the verdict counts. Bad --out: ValueError."""
    t0 = time.perf_counter()
    items = write_report(args.out, quick=args.quick,
                         log=lambda m: print(f"reproduce: {m}", file=sys.stderr))
    counts = ", ".join(f"{sum(c['verdict'] == v for c in items)} {v}" for v in VERDICTS)
    print(f"{len(items)} claims: {counts}")
    print(f"wrote {os.path.join(args.out, 'index.html')} in {time.perf_counter() - t0:.1f} s")
    return 0
