"""Speed of flangedyn.dynamics (Poincaré sections, Lyapunov exponents, backbones)
against scipy.integrate.solve_ivp(method="DOP853") doing the same job.

Run: ``python benchmarks/bench_dynamics.py [--repeats 3] [--baseline-t-end 10]``

Baselines, all at rtol 1e-12 (the DOP853 solver's default):

* Poincaré section: ``solve_ivp`` with an event on δ2 (direction +1), and for the
  bilinear law a restart at every zone switch (the event location the exact
  solver replaces) — run over ``--baseline-t-end`` seconds; ours over the same
  span (the ratio) and over 200 s (the issue's goal: fig22 in <= 50 ms).
* Lyapunov exponent: the same Benettin loop (two runs per segment of 8 mean
  periods, renormalised) with ``solve_ivp`` instead of `flangedyn.simulate`, on a
  cubic law (no restarts needed), over ``--baseline-t-end`` seconds; ours over
  the same span and over 100 s (goal: <= 1 s).
* Backbone: one ``solve_ivp`` run per impact on the same output grid, the same
  `dominant_frequency`.
* Bifurcation diagram (the Studies tab's, `flangedyn.bifurcation.sections`): 200 values
  of k−/k+ × 500 returns of fig22 on 2 worker processes (pool start-up included;
  goal: <= 10 s), against the same sections in this one process.

Times are the median of ``--repeats`` wall times in this one process (JIT
warm-up excluded); the machine's load shows in them, the ratios are steadier.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import flangedyn as fd
from flangedyn.analysis import dominant_frequency, natural_frequencies_hz
from flangedyn.dynamics import GENERIC_DIRECTION, backbone, lyapunov, poincare
from flangedyn.presets import PRESETS
from flangedyn.springs import Bilinear

RTOL = 1e-12


def _rhs(s):
    m, J, L = s.m, s.J, s.L

    def rhs(t, y):
        f1, f2 = s.force(y[0] + L * y[1]), s.force(y[0] - L * y[1])
        return [y[2], y[3], -(f1 + f2) / m, -L * (f1 - f2) / J]
    return rhs


def _atol(s):
    return np.array([1e-12 * 0.01, 1e-12 * 0.01 / s.L, 1e-12, 1e-12 / s.L])


def scipy_section(s, st, t_end):
    """δ2 upward crossings by solve_ivp events; bilinear: restart at every switch."""
    rhs, L = _rhs(s), s.L
    y = np.array([st.u, st.theta, st.u_dot, st.theta_dot], float)

    def ev2(t, y):
        return y[0] - L * y[1]

    if not isinstance(s.spring, Bilinear):
        ev2.direction = 1
        sol = solve_ivp(rhs, (0.0, t_end), y, method="DOP853", rtol=RTOL, atol=_atol(s),
                        events=ev2)
        return sol.t_events[0], sol.y_events[0]

    def ev1(t, y):
        return y[0] + L * y[1]

    ev1.terminal = ev2.terminal = True
    times, states, t0 = [], [], 0.0
    while t0 < t_end:
        sol = solve_ivp(rhs, (t0, t_end), y, method="DOP853", rtol=RTOL, atol=_atol(s),
                        events=[ev1, ev2])
        if sol.status != 1:
            break
        i = min((j for j, e in enumerate(sol.t_events) if len(e)),
                key=lambda j: sol.t_events[j][0])
        t_ev, y = sol.t_events[i][0], sol.y_events[i][0]
        if i == 1 and y[2] - L * y[3] > 0:
            times.append(t_ev)
            states.append(y)
        dt = 1e-12 * max(1.0, t_ev)     # just past the switch, as flangedyn.reference
        y = y + dt * np.asarray(rhs(t_ev, y))
        t0 = t_ev + dt
    return np.array(times), np.array(states)


def scipy_lyapunov(s, st, t_end, eps=1e-8):
    """Benettin with solve_ivp (fixed τ of 8 mean natural periods)."""
    rhs = _rhs(s)
    f = np.mean([v for fs in natural_frequencies_hz(s).values() for v in fs])
    k = max(1, round(t_end * f / 8))
    tau = t_end / k
    x = np.array([st.u, st.theta, st.u_dot, st.theta_dot], float)
    first = solve_ivp(rhs, (0, tau), x, method="DOP853", rtol=RTOL, atol=_atol(s),
                      t_eval=np.linspace(0, tau, 257)).y
    X = max(np.abs(first[0]).max(), s.L * np.abs(first[1]).max())
    V = max(np.abs(first[2]).max(), s.L * np.abs(first[3]).max())
    sc = np.array([X, X / s.L, V, V / s.L])
    n = np.asarray(GENERIC_DIRECTION) / np.linalg.norm(GENERIC_DIRECTION)
    dz, total = eps * n, 0.0
    for _ in range(k):
        a = solve_ivp(rhs, (0, tau), x, method="DOP853", rtol=RTOL, atol=_atol(s)).y[:, -1]
        b = solve_ivp(rhs, (0, tau), x + dz * sc, method="DOP853", rtol=RTOL,
                      atol=_atol(s)).y[:, -1]
        dze = (b - a) / sc
        d = np.linalg.norm(dze)
        total += math.log(d / eps)
        dz, x = dze * eps / d, a
    return total / t_end


def scipy_backbone(s, impacts, t_end, n):
    rhs, t = _rhs(s), np.linspace(0.0, t_end, n)
    out = []
    for v in impacts:
        y = solve_ivp(rhs, (0, t_end), [0.0, 0.0, 0.0, v], method="DOP853", rtol=RTOL,
                      atol=_atol(s), t_eval=t).y
        out.append(dominant_frequency(t, y[1]).frequency_hz)
    return out


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline-t-end", dest="tb", type=float, default=10.0,
                    help="simulated time of the (slow) scipy baselines [s]")
    args = ap.parse_args()
    fd.warmup()
    chaos = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("bilinear", a=19_045e3,
                                                          b=19_045e3 * 1000))
    impact = fd.State(theta_dot=1.0)
    R, tb = args.repeats, args.tb

    print("Poincaré section δ2 = 0, δ̇2 > 0 — baseline: solve_ivp DOP853 rtol 1e-12 + events"
          " (bilinear: restart at every switch)")
    print(f"{'case':8} {'span':>6} {'ours [ms]':>10} {'scipy [ms]':>11} {'ratio':>7} "
          f"{'returns':>8} {'max|Δt| [s]':>12}")
    for name in ("fig22", "fig17"):
        s, st = PRESETS[name].system(), PRESETS[name].initial()
        t_ours, sec = timed(lambda: poincare(s, st, tb), R)
        t_base, (te, _) = timed(lambda: scipy_section(s, st, tb), 1)
        dt = np.max(np.abs(te - sec.times)) if te.size == sec.n_returns else math.nan
        print(f"{name:8} {tb:5g}s {t_ours * 1e3:10.1f} {t_base * 1e3:11.0f} "
              f"{t_base / t_ours:6.0f}x {sec.n_returns:8d} {dt:12.1e}")
    s, st = PRESETS["fig22"].system(), PRESETS["fig22"].initial()
    secs = [poincare(s, st, 200.0) for _ in range(max(R, 3))]
    sec = secs[0]
    t200 = statistics.median(x.seconds for x in secs)
    solve = statistics.median(x.result.solve_seconds for x in secs)
    print(f"fig22 over 200 s: {t200 * 1e3:.1f} ms (goal <= 50 ms), of which the exact "
          f"solver's kernel {solve * 1e3:.1f} ms for {len(sec.result.switches)} switches "
          f"(medians); {sec.n_returns} returns, {sec.n_distinct()} distinct")

    print("\nLyapunov exponent — baseline: the same Benettin loop on solve_ivp DOP853 rtol 1e-12")
    s, st = PRESETS["fig26"].system(), PRESETS["fig26"].initial()
    t_ours, ly = timed(lambda: lyapunov(s, st, tb), R)
    t_base, lam_b = timed(lambda: scipy_lyapunov(s, st, tb), 1)
    print(f"fig26 over {tb:g} s: ours {t_ours:.3f} s (λ = {ly.lambda_per_s:.3g} 1/s), scipy "
          f"{t_base:.2f} s (λ = {lam_b:.3g} 1/s): {t_base / t_ours:.0f}x")
    for label, (s, st) in (("fig13", (PRESETS["fig13"].system(), PRESETS["fig13"].initial())),
                           ("fig22", (PRESETS["fig22"].system(), PRESETS["fig22"].initial())),
                           ("fig26", (PRESETS["fig26"].system(), PRESETS["fig26"].initial())),
                           ("k−/k+=1e3", (chaos, impact))):
        t_ours, ly = timed(lambda: lyapunov(s, st, 100.0), R)
        one = fd.simulate(s, st, t_end=100.0, n_points=2).solve_seconds
        print(f"{label:10} over 100 s: {t_ours:.3f} s (goal <= 1 s; one 100 s run alone "
              f"{one:.3f} s), λ = {ly.lambda_per_s:.4g} ± {ly.spread_per_s:.2g} 1/s, "
              f"{ly.t.size} segments")

    print("\nBackbone (fig17, 10 impacts 0.5-5 rad/s, 2 s each) — baseline: solve_ivp per impact")
    s = PRESETS["fig17"].system()
    impacts = np.linspace(0.5, 5.0, 10)
    t_ours, bb = timed(lambda: backbone(s, fd.State(), impacts), R)
    from flangedyn.dynamics.backbones import _backbone_points
    pts = _backbone_points(s, fd.State(theta_dot=5.0), 2.0, None)
    t_base, fb = timed(lambda: scipy_backbone(s, impacts, 2.0, pts), 1)
    dev = np.max(np.abs(np.array(fb) - bb.f_theta_hz) / bb.f_theta_hz)
    print(f"ours {t_ours * 1e3:.0f} ms, scipy {t_base * 1e3:.0f} ms: {t_base / t_ours:.0f}x "
          f"(f_θ agree to {dev:.1e})")

    print("\nBifurcation diagram (fig22, 200 values of k−/k+ from 0.1 to 1000, 500 returns "
          "each) — baseline: the same sections in this process")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from flangedyn.bifurcation import sections
    from flangedyn.sweep import expand
    base = PRESETS["fig22"].parameters()
    vary = expand(["b/a"], [np.geomspace(0.1, 1000.0, 200)], base)[0]
    cases = [{**base, vary.name: v} for v in vary.values]
    t0 = time.perf_counter()
    par = sections(cases, 500, workers=2)
    t_par = time.perf_counter() - t0
    t0 = time.perf_counter()
    ser = sections(cases, 500, workers=1)
    t_ser = time.perf_counter() - t0
    n = sum(r["t"].size for r in par)
    same = all(np.array_equal(a["t"], b["t"]) for a, b in zip(par, ser))
    print(f"2 workers {t_par:.2f} s (goal <= 10 s), one process {t_ser:.2f} s: "
          f"{t_ser / t_par:.2f}x; {n} points, the same in both: {same}")


if __name__ == "__main__":
    main()
