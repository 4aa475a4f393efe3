"""A 100 × 100 map of the bilinear preset over (L, θ̇0): 10 000 runs of 1 s, 2001
points each, on 1 and on 2 local worker processes.

Run: ``python benchmarks/bench_sweep.py [--n 100]``
Goal: the 2-worker map in <= 30 s on a 2-core machine, speed-up >= 1.7x.
"""

from __future__ import annotations

import argparse
import os
import time

from flangedyn.presets import PRESETS
from flangedyn.sweep import Vary, sweep


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100)
    args = ap.parse_args()
    base = PRESETS["fig22"].parameters()
    vary = [Vary.parse(f"L=0.4:4:{args.n}"), Vary.parse(f"theta_dot0=0.5:5:{args.n}")]
    runs = args.n * args.n
    times = {}
    for w in (1, 2):
        t0 = time.perf_counter()
        table = sweep(base, vary, workers=w, t_end=1.0, n_points=2001)
        times[w] = time.perf_counter() - t0
        ok = sum(r["status"] == "ok" for r in table.rows)
        print(f"{w} worker(s): {runs} runs in {times[w]:.1f} s = {runs / times[w]:.0f} runs/s, "
              f"{runs / times[w] / w:.0f} runs/s per core ({ok} ok)")
    print(f"speed-up 2 vs 1 worker: {times[1] / times[2]:.2f}x (goal >= 1.7); "
          f"2-worker map {times[2]:.1f} s (goal <= 30 s) on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
