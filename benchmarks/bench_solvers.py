"""Solve time of every preset against scipy.integrate.solve_ivp(method="DOP853").

Run: ``python benchmarks/bench_solvers.py [--repeats 7]``

For every preset (1 s simulated, 2001 output points) it prints our solve time, the
baseline's, their ratio (median of the repeats, all in this one process) and the
accuracy each reaches against a tight reference (rtol 1e-13). The baseline is
tuned to our accuracy: the loosest rtol on a ladder (1e-7 … 1e-13) whose error is
no larger than ours. For the polynomial laws errors are measured against a
solve_ivp run at rtol 1e-13. The linear and bilinear solutions are exact (to
round-off, see the tests), so there they are the truth and the baseline must
reach 1e-11, the issue's bound for them; where no rung does, the tightest is used
and the line says so. The bilinear baseline restarts at every zone-switch event.

JIT compile time is reported on its own: the time of the first call in this
process (loaded from numba's on-disk cache when an earlier process compiled it).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

import numpy as np

import flangedyn as fd
from flangedyn.presets import PRESETS
from flangedyn.reference import reference_solution

LADDER = [1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10, 3e-11, 1e-11, 3e-12, 1e-12, 3e-13, 1e-13]


def _error(system, t, d1, d2, ref):
    r1, r2 = system.to_delta(ref[0], ref[1])
    scale = max(np.abs(r1).max(), np.abs(r2).max())
    return max(np.abs(d1 - r1).max(), np.abs(d2 - r2).max()) / scale


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--points", type=int, default=2001)
    args = ap.parse_args()
    t0 = time.perf_counter()
    compile_s = fd.warmup()
    print(f"JIT warm-up (compile or cache load) in this process: {compile_s:.3f} s "
          f"(import + warm-up {time.perf_counter() - t0:.3f} s)")
    print(f"{'preset':7} {'model':9} {'ours [ms]':>10} {'scipy [ms]':>11} {'ratio':>8} "
          f"{'our err':>9} {'scipy err':>9}  baseline")
    ratios = []
    for name, p in PRESETS.items():
        s, st = p.system(), p.initial()
        ours = [fd.simulate(s, st, t_end=1.0, n_points=args.points) for _ in range(args.repeats)]
        t_ours = statistics.median(r.solve_seconds for r in ours)
        r = ours[0]
        exact = p.model in ("linear", "bilinear")
        if exact:
            ref = np.array([r.u, r.theta])
            e_ours, target = 0.0, 1e-11
        else:
            ref, _ = reference_solution(s, st, r.t, rtol=1e-13)
            e_ours = target = _error(s, r.t, r.delta1, r.delta2, ref)
        reached = False
        for base_rtol in LADDER:
            base, _ = reference_solution(s, st, r.t, rtol=base_rtol)
            e_base = _error(s, r.t, *s.to_delta(base[0], base[1]), ref)
            if e_base <= target:
                reached = True
                break
        times = []
        for _ in range(args.repeats):
            t1 = time.perf_counter()
            base, _ = reference_solution(s, st, r.t, rtol=base_rtol)
            times.append(time.perf_counter() - t1)
        t_base = statistics.median(times)
        ratio = t_base / t_ours
        ratios.append(ratio)
        label = f"solve_ivp DOP853 rtol={base_rtol:g}" + (" + events" if p.model == "bilinear" else "") + (
            "" if reached else " (cannot reach our error)")
        ours_err = "exact" if exact else f"{e_ours:.1e}"
        print(f"{name:7} {p.model:9} {t_ours * 1e3:10.3f} {t_base * 1e3:11.1f} {ratio:7.0f}x "
              f"{ours_err:>9} {e_base:9.1e}  {label}")
    print(f"minimum ratio over presets: {min(ratios):.0f}x (goal >= 100x)")
    # the kernels release the GIL: two threads solve at once on two cores
    from concurrent.futures import ThreadPoolExecutor
    p = PRESETS["fig26"]
    s, st = p.system(), p.initial()

    def one():
        return fd.simulate(s, st, t_end=20.0, n_points=2001)
    one()
    t1 = time.perf_counter()
    one()
    one()
    serial = time.perf_counter() - t1
    with ThreadPoolExecutor(2) as ex:
        t1 = time.perf_counter()
        list(ex.map(lambda _: one(), range(2)))
        threaded = time.perf_counter() - t1
    print(f"two 20 s fig26 solves: serial {serial * 1e3:.1f} ms, two threads "
          f"{threaded * 1e3:.1f} ms (speed-up {serial / threaded:.2f}x; 2 cores: <= 2x)")
    code = ("import time; t = time.perf_counter(); import flangedyn as fd; "
            "from flangedyn.presets import PRESETS; p = PRESETS['fig26']; "
            "fd.simulate(p.system(), p.initial()); print(time.perf_counter() - t)")
    first = float(subprocess.run([sys.executable, "-c", code], capture_output=True,
                                 text=True, check=True).stdout)
    print(f"first call in a new process (import + cached JIT load + solve): {first:.3f} s "
          f"(goal <= 2 s)")


if __name__ == "__main__":
    main()
