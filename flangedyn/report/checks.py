"""The checks: a factory per kind of claim over its case, each computing an
`Outcome` from the cases' runs (zones, axial ratio, frequency fits, Poincaré
returns, Lyapunov exponents, thresholds found by bisection). `registry.CLAIMS` lists
which check judges which claim."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..analysis import zone_modes
from ..dynamics import separation
from ..presets import Preset
from ..result import Result
from ..springs import Bilinear
from ..system import ZONE_NAMES
from .cases import (Context, DEPENDS, FREQ_SPREAD, Outcome, PROPORTIONAL, THETA_DOT_MIN,
                    VISIBLE, ZERO, _axial_ratio, _check_cost, _frequencies, _g,
                    _grade_absent, _grade_present, _mirror, _names, _not_ok, _preset_key,
                    _spring_ratio, _zone_fractions, _zones, bisect)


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
        from ..dynamics import (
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
