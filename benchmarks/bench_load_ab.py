"""Server capacity of this checkout against a named baseline, in turns.

Run: ``python benchmarks/bench_load_ab.py --baseline URL PID --candidate URL PID
[--clients 30] [--pace 2] [--duration 60] [--rounds 3]``

`bench_load.py` measures one server; its absolute figures move with whatever else the
machine runs (on this shared 2-core machine: p95 from 57 to 131 ms for the same code
on two days). Here the same trial of `bench_load.py` (the same headless clients, the
same stepping) runs against two servers already started, the baseline and the
candidate, in turns (A, B, A, B, ...), so a busy stretch of the machine falls on
both: it prints each trial, then the candidate's p50, p95 and server CPU per step as
ratios of the baseline's (the medians over the rounds). A ratio within ~1.2 is noise
on this machine.

Start the two servers with the two installs, e.g. the baseline from a worktree of an
older commit::

    git worktree add --detach /tmp/base <commit>
    (cd /tmp/base && python3 -m venv .venv && .venv/bin/pip install -q ".[app]")
    (cd /tmp/base && FLANGEDYN_PORT=5101 FLANGEDYN_ADDRESS=127.0.0.1 \\
        FLANGEDYN_ALLOWED_ORIGIN=127.0.0.1:5101 .venv/bin/python app/serve.py) &
    FLANGEDYN_PORT=5102 FLANGEDYN_ADDRESS=127.0.0.1 \\
        FLANGEDYN_ALLOWED_ORIGIN=127.0.0.1:5102 flangedyn serve &

and give their page URLs and the pids of the server processes (``pgrep -f "port
5101"``: the panel process, not the wrapper).
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
import sys
import types

from bench_load import Servers, show, trial


def _servers(url: str, pid: int) -> Servers:
    return Servers(types.SimpleNamespace(url=url, server_pid=[pid], gc_trace=False,
                                         cluster=None, port=None))


async def run(args) -> list[tuple[str, dict]]:
    sides = {"baseline": _servers(*args.baseline), "candidate": _servers(*args.candidate)}
    out = []
    for name, s in sides.items():  # each server's first sessions (imports, caches)
        await trial(s, 2, args.pace, 4.0, seed=99)
    for k in range(args.rounds):
        for name, s in (sides.items() if k % 2 == 0 else reversed(sides.items())):
            r = await trial(s, args.clients, args.pace, args.duration, seed=k)
            print(f"round {k + 1}, {name}:")
            show(r, args.goal_ms)
            out.append((name, r))
            await asyncio.sleep(args.settle)
    return out


def ratios(results: list[tuple[str, dict]]) -> dict:
    """Candidate / baseline of the medians over the rounds."""
    def med(name, key):
        xs = [r[key] for n, r in results if n == name and r[key] is not None]
        return statistics.median(xs) if xs else None
    out = {}
    for key in ("p50_ms", "p95_ms", "server_cpu_ms_per_step"):
        a, b = med("baseline", key), med("candidate", key)
        out[key] = (a, b, None if not a or b is None else b / a)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", nargs=2, metavar=("URL", "PID"), required=True)
    ap.add_argument("--candidate", nargs=2, metavar=("URL", "PID"), required=True)
    ap.add_argument("--clients", type=int, default=30)
    ap.add_argument("--pace", type=float, default=2.0)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--settle", type=float, default=6.0, help="s between trials")
    ap.add_argument("--goal-ms", type=float, default=250.0)
    args = ap.parse_args(argv)
    args.baseline[1] = int(args.baseline[1])
    args.candidate[1] = int(args.candidate[1])
    results = asyncio.run(run(args))
    print("\ncandidate / baseline (medians over the rounds):")
    for key, (a, b, q) in ratios(results).items():
        print(f"  {key:24s} baseline {a}  candidate {b}  ratio "
              f"{'-' if q is None else f'{q:.2f}'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
