"""Identification of a damped bilinear joint from a noisy impact record, against the
same least-squares driver on scipy.integrate.solve_ivp(method="DOP853").

Run: ``python benchmarks/bench_identify.py [--seed 0] [--baseline-rtol 1e-11] [--no-baseline]``

The record (issue 26): 1 s, 2000 samples of an accelerometer 1.2 m from the centre
(``accel@1.2``), the article's bilinear joint (Fig. 22: k+ = 19.045e6, k− = 29.13e6
N/m, m = 1000 kg, J = 2500 kg·m², L = 1 m) with ζ = 2 %, hit by θ̇0 = 1 rad/s at
t0 = 0.05 s on the record's clock, white noise of 2 % of the signal's standard
deviation. Five free parameters: a, b, ζ, θ̇0, t0.

Ours: `flangedyn.identify` (exact zone-by-zone damped solver, `simulate(t_eval=)`).
Baseline, in this same process: the very same `identify` code — same starts,
same `least_squares` calls, same budget — with every simulation done instead by
`flangedyn.reference.reference_solution` (solve_ivp DOP853, a restart at every
zone-switch event) at ``--baseline-rtol`` (default 1e-11: the error bound the exact
solvers are held to in bench_solvers.py). Printed: both wall times, their ratio
(goal >= 50x), simulations, and the accuracy of each against the truth (goal:
a, b, θ̇0 within 2 %, ζ within 10 %; ours in <= 2 s).

The baseline is slow: 3 to 8 minutes on the 2-core CI machine, with its load
(2026-12-19: ours 0.35 s and 113 simulations, baseline 197 s and 144: 559x overall,
439x per simulation; loaded: 1.32 s against 476 s, 361x). ``--no-baseline`` for ours
alone.
"""

from __future__ import annotations

import argparse
import time
from types import SimpleNamespace

import numpy as np

import flangedyn as fd
import flangedyn.identify as idmod
from flangedyn.identify import estimate_identification, identify
from flangedyn.record import Record, model_channel
from flangedyn.reference import reference_solution

TRUE = {"a": 19_045e3, "b": 29_130e3, "zeta": 0.02, "theta_dot0": 1.0, "t0": 0.05}
FIT = ("a", "b", "damping", "theta_dot0", "t0")
GOALS = {"a": 0.02, "b": 0.02, "zeta": 0.10, "theta_dot0": 0.02}


def make_record(seed: int) -> tuple[Record, fd.System]:
    s0 = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("bilinear", a=TRUE["a"], b=TRUE["b"]))
    s = fd.System(1000.0, 2500.0, 1.0, s0.spring, damping=s0.damping_for_ratio(TRUE["zeta"]))
    t = np.linspace(0.0, 1.0, 2000)
    after = t >= TRUE["t0"]
    r = fd.simulate(s, theta_dot0=TRUE["theta_dot0"], t_eval=t[after] - TRUE["t0"])
    y = np.zeros(t.size)
    y[after] = model_channel(r, "accel@1.2")
    rng = np.random.default_rng(seed)
    y += 0.02 * y.std() * rng.standard_normal(t.size)
    return Record(t, {"accel@1.2": y}), s


def solve_ivp_simulate(rtol: float):
    """A stand-in for `flangedyn.simulate` built on `reference_solution`: what the
    identification reads of a Result (the spring deformations and rates)."""
    def simulate(system, *, theta_dot0=0.0, u_dot0=0.0, t_eval):
        st = fd.State(0.0, 0.0, u_dot0, theta_dot0)
        y, _ = reference_solution(system, st, np.asarray(t_eval), rtol=rtol)
        d1, d2 = system.to_delta(y[0], y[1])
        v1, v2 = system.to_delta(y[2], y[3])
        ok = bool(np.all(np.isfinite(y)))
        return SimpleNamespace(system=system, t=np.asarray(t_eval), status="ok" if ok
                               else "failed", u=y[0], theta=y[1], delta1=d1, delta2=d2,
                               delta_dot1=v1, delta_dot2=v2)
    return simulate


def errors(res) -> dict:
    return {k: abs(res.estimates[k] - TRUE[k]) / abs(TRUE[k]) for k in GOALS}


def line(label, res, seconds):
    e = errors(res)
    ok = all(e[k] <= GOALS[k] for k in GOALS)
    errs = ", ".join(f"{k} {100 * v:.3f} %" for k, v in e.items())
    print(f"{label:9} {seconds:8.3f} s  {res.n_simulations:4d} simulations  "
          f"t0 error {abs(res.estimates['t0'] - TRUE['t0']) * 1e6:.1f} µs; {errs} "
          f"({'within' if ok else 'NOT within'} the goals)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--baseline-rtol", dest="rtol", type=float, default=1e-11)
    ap.add_argument("--no-baseline", dest="baseline", action="store_false",
                    help="ours only (the baseline takes minutes)")
    args = ap.parse_args()
    fd.warmup()
    record, truth = make_record(args.seed)
    start = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("bilinear"))
    plan = estimate_identification(record, start, len(FIT), max_nfev=60, restarts=2,
                                   n_starts=len(idmod.BILINEAR_RATIOS))
    print(f"estimate before starting: at most {plan['simulations']} simulations, "
          f"{plan['seconds']:.2f} s ({plan['solver']})")
    t1 = time.perf_counter()
    ours = identify(record, start, fit=FIT)
    t_ours = time.perf_counter() - t1
    line("ours", ours, t_ours)
    for w in ours.warnings:
        print(f"          warning: {w}")
    if not args.baseline:
        return
    real = idmod.simulate
    idmod.simulate = solve_ivp_simulate(args.rtol)
    try:
        t1 = time.perf_counter()
        base = identify(record, start, fit=FIT, max_seconds=None)
        t_base = time.perf_counter() - t1
    finally:
        idmod.simulate = real
    line("solve_ivp", base, t_base)
    per_ours = t_ours / ours.n_simulations
    per_base = t_base / base.n_simulations
    print(f"baseline: the same identify() with solve_ivp DOP853 rtol={args.rtol:g} + "
          "zone-switch events in place of the exact solver")
    print(f"ratio (baseline / ours): {t_base / t_ours:.1f}x over the identification, "
          f"{per_base / per_ours:.1f}x per simulation (goal >= 50x); ours "
          f"{t_ours:.2f} s (goal <= 2 s)")


if __name__ == "__main__":
    main()
