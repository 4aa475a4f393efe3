"""The command line: parse, call the library, print. Bad input exits 2 with one line."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

from . import analysis
from .params import DEFAULTS, build
from .presets import PRESETS, get_preset
from .limits import CLI_MEMORY, CLI_SECONDS, MAX_POINTS, check_budget
from .outfiles import check_writable
from .simulate import (RESULT_BYTES_PER_POINT, RESULT_BYTES_PER_SWITCH,
                       SPECTRUM_BYTES_PER_POINT, estimate_cost, simulate)
from .solvers import warmup
from .springs import FORMULATIONS, SPRING_MODELS


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, never a traceback or usage dump
        sys.stderr.write(f"flangedyn: error: {message}\n")
        raise SystemExit(2)


def _fail(message: str) -> None:
    sys.stderr.write(f"flangedyn: error: {message}\n")
    raise SystemExit(2)


def add_model_arguments(p: argparse.ArgumentParser) -> None:
    """The model and parameter flags shared by every command that simulates."""
    p.add_argument("--preset", choices=list(PRESETS), help="start from an article parameter set")
    p.add_argument("--model", choices=list(SPRING_MODELS), help="spring law (default bilinear)")
    p.add_argument("--a", type=float, help="coefficient a [SI]; bilinear: tension stiffness [N/m]")
    p.add_argument("--b", type=float, help="coefficient b [SI]; bilinear: compression stiffness [N/m]")
    p.add_argument("--c", type=float, help="coefficient c [N/m] (cubic)")
    p.add_argument("--m", type=float, help="mass [kg] (default 1000)")
    p.add_argument("--J", type=float, help="rotary inertia [kg·m²] (default 2500)")
    p.add_argument("--L", type=float, help="spring distance from the centre [m] (default 1)")
    p.add_argument("--u0", type=float, help="initial axial displacement [m]")
    p.add_argument("--theta0", type=float, help="initial rotation [rad]")
    p.add_argument("--u-dot0", dest="u_dot0", type=float, help="initial axial velocity [m/s]")
    p.add_argument("--theta-dot0", dest="theta_dot0", type=float,
                   help="initial angular velocity, the impact [rad/s] (default 1)")
    p.add_argument("--formulation", choices=list(FORMULATIONS),
                   help="spring force: paper (article's U = ½kδ²) or load-curve (f = F(δ))")
    p.add_argument("--t-end", dest="t_end", type=float, help="simulated time [s] (default 1)")
    p.add_argument("--damping", type=float,
                   help="viscous damper in parallel with each spring [N·s/m] (default 0)")
    p.add_argument("--damping-ratio", dest="damping_ratio", type=float,
                   help="instead of --damping: the damping ratio of the transverse mode of "
                        "the springs linearised at δ = 0")


def resolve_parameters(args) -> dict:
    """Preset values, then explicit flags on top; everything used, defaults included."""
    params = dict(DEFAULTS)
    coeffs = {}
    if args.preset:
        pre = get_preset(args.preset)
        params.update({k: v for k, v in pre.parameters().items() if k not in "abc"})
        coeffs = dict(pre.coefficients)
    if args.model and args.model != params["model"]:
        coeffs = {}  # another law: start from its own (article) defaults
    if args.model:
        params["model"] = args.model
    cls = SPRING_MODELS[params["model"]]
    defaults = cls()
    for name in "abc":
        given = getattr(args, name)
        if name not in cls.coefficient_info:
            if given is not None:
                raise ValueError(f"the {params['model']} model has no coefficient {name} "
                                 f"(it takes {', '.join(cls.coefficient_info)})")
            continue
        params[name] = given if given is not None else coeffs.get(name, getattr(defaults, name))
    for name in ("m", "J", "L", "u0", "theta0", "u_dot0", "theta_dot0", "formulation", "t_end",
                 "damping"):
        v = getattr(args, name, None)
        if v is not None:
            params[name] = v
    zeta = getattr(args, "damping_ratio", None)
    if zeta is not None:
        if getattr(args, "damping", None) is not None:
            raise ValueError("give --damping or --damping-ratio, not both")
        s, _ = build({**params, "damping": 0.0})
        params["damping"] = s.damping_for_ratio(zeta)
    return params


def _budget(args):
    if not (args.max_seconds > 0 and math.isfinite(args.max_seconds)):
        raise ValueError(f"--max-seconds must be > 0, got {args.max_seconds}")
    return args.max_seconds


def _memory(args) -> float:
    """The memory budget [bytes] of --max-memory-mb."""
    mb = args.max_memory_mb
    if not (mb > 0 and math.isfinite(mb)):
        raise ValueError(f"--max-memory-mb must be > 0, got {mb}")
    return mb * 1e6


def _check(args, cost, t_end, points_name: str | None = "--points") -> None:
    """`check_budget` against --max-seconds and --max-memory-mb. ``points_name``
    None: the command has no --points, its output grid grows with the duration."""
    if points_name is None:
        cost = cost._replace(point_bytes=0, switch_bytes=cost.memory_bytes)
    check_budget(cost, t_end, seconds=_budget(args), knob="--max-seconds",
                 memory=_memory(args), memory_knob="--max-memory-mb",
                 points_name=points_name)


#: bytes per zone switch of the summary `simulate` prints: its dict in
#: `analysis.summary` (~216 B with its list slot), and with --json `json_safe`'s copy
#: (~200 B) and the text (~50 B a switch, held about three times while dumped and
#: printed); measured with tracemalloc
SUMMARY_BYTES_PER_SWITCH = 230
JSON_BYTES_PER_SWITCH = 600
#: bytes per output instant of `Result.to_csv` (--out): its nine float copies and
#: the (n, 9) table stacked from them
CSV_BYTES_PER_POINT = 2 * 9 * 8
#: the separation arrays of the predictability run (distance, gap, times, |Δδ|)
_SEPARATION_BYTES_PER_POINT = 5 * 8


def simulate_cost(cost, t_end: float, *, json_out: bool = False, csv_out: bool = False):
    """`estimate_cost` of ``flangedyn simulate``: the run, held while the summary
    works on it, plus the most its steps add on top, one after the other: the
    perturbed run of the predictability horizon and its separation, the spectra of
    the dominant frequencies, the CSV, and the switches as the summary's dicts and
    the JSON text; and the frequencies' re-run at a resolving sampling, kept till
    the end (`sweep.frequency_memory`). An upper estimate (the point and switch
    peaks are added though they come at different moments)."""
    from .sweep import frequency_memory
    n = cost.points
    run_point = cost.point_bytes / max(n, 1)
    points = (RESULT_BYTES_PER_POINT + max(run_point + _SEPARATION_BYTES_PER_POINT,
                                           SPECTRUM_BYTES_PER_POINT,
                                           CSV_BYTES_PER_POINT if csv_out else 0)) * n
    per_switch = JSON_BYTES_PER_SWITCH if json_out else SUMMARY_BYTES_PER_SWITCH
    sw = max(cost.switches, 0)
    switches = RESULT_BYTES_PER_SWITCH * sw + max(cost.switch_bytes, per_switch * sw)
    fixed = cost.memory_bytes - cost.point_bytes - cost.switch_bytes   # the run's own
    _, rerun = frequency_memory(cost, t_end)
    return cost._replace(memory_bytes=int(fixed + rerun + points + switches),
                         point_bytes=int(points), switch_bytes=int(switches))


def _cmd_simulate(args) -> int:
    params = resolve_parameters(args)
    if not 2 <= args.points <= MAX_POINTS:
        raise ValueError(f"--points must be from 2 to {MAX_POINTS}, got {args.points}")
    params["points"] = args.points
    system, state = build(params)
    # bounded before it starts: the estimate, against --max-seconds and --max-memory-mb
    cost = estimate_cost(system, params["t_end"], args.points, state)
    _check(args, simulate_cost(cost, params["t_end"], json_out=args.json,
                               csv_out=bool(args.out)), params["t_end"])
    warmup()  # so that solve_seconds is the solve alone
    result = simulate(system, state, t_end=params["t_end"], n_points=args.points)
    if args.out:
        try:
            result.to_csv(args.out)
        except OSError as e:
            _fail(f"--out: cannot write {args.out}: {e.strerror}")
    info = analysis.summary(result)
    info["parameters"] = params
    if args.json:
        print(json.dumps(analysis.json_safe(info)))
    else:
        _print_human(info, args.out)
    return 0  # an escaped motion is a result, not an error: see "status"


def _energy_line(info) -> str:
    e0, scale = info["energy0_J"], info["energy_scale_J"]
    if info["damping_Ns_per_m"] > 0:
        return (f"energy: damped; {info['damper_work_J']:.4g} J of E0 = {e0:.4g} J "
                f"dissipated, balance max|E + W − E0| / E_scale {info['energy_balance_error']:.1e}")
    if not e0:
        return f"energy: E0 = 0 J; max|E − E0| / E_scale {info['energy_drift_over_scale']:.2e}"
    return (f"energy error max|E − E0| / |E0| {info['energy_drift_over_E0']:.2e} "
            f"(E0 = {e0:.4g} J; relative to the energy in play E_scale = {scale:.4g} J "
            f"= {scale / abs(e0):.3g} |E0|: {info['energy_drift_over_scale']:.2e})")


def _predictability_line(info) -> str:
    note = info["predictability"]["note"]
    return f"predictability: {note}" if note.startswith("not computed") else note


def _print_human(info, out):
    p = info["parameters"]
    print(f"{p['model']} springs ({p['formulation']}), m={p['m']:g} kg, J={p['J']:g} kg·m², "
          f"L={p['L']:g} m, mL²/J={info['coupling_mL2_over_J']:.4g}")
    print(f"status: {info['status']} — {info['message']}")
    print(f"solver: {info['solver']}, {info['solve_seconds'] * 1e3:.3f} ms")
    print(_energy_line(info))
    print(_predictability_line(info))
    print(f"zones visited: {' → '.join(info['zones_visited'])}, "
          f"{len(info['switches'])} switches")
    fd = info["dominant_frequency_hz"]
    fmt = lambda f: "—" if f is None else f"{f:.4g} Hz"  # noqa: E731
    print(f"dominant frequency: u {fmt(fd['u'])}, θ {fmt(fd['theta'])}")
    for z, f in info["natural_frequencies_hz"].items():
        print(f"  zone {z:>3}: natural frequencies {f[0]:.4g}, {f[1]:.4g} Hz")
    mx = info["max_abs"]
    print(f"max |u| {mx['u']:.4g} m, |θ| {mx['theta']:.4g} rad, "
          f"|δ1| {mx['delta1']:.4g} m, |δ2| {mx['delta2']:.4g} m")
    if out:
        print(f"wrote {out}")


def _cmd_presets(args) -> int:
    rows = {name: {"title": p.title, **p.parameters(), "notes": p.notes}
            for name, p in PRESETS.items()}
    if args.json:
        print(json.dumps(analysis.json_safe(rows)))
        return 0
    for name, r in rows.items():
        coeffs = ", ".join(f"{k}={r[k]:.6g}" for k in "abc" if r[k] is not None)
        print(f"{name:7} {r['title']}")
        print(f"        {r['model']}: {coeffs}; m={r['m']:g} J={r['J']:g} L={r['L']:g} "
              f"u̇0={r['u_dot0']:g} θ̇0={r['theta_dot0']:g}")
    return 0


class _Progress:
    """A progress bar on stderr."""

    def __init__(self, stream=None, width=40):
        # sys.stderr looked up now, not at import (it may have been redirected)
        self.stream = stream if stream is not None else sys.stderr
        self.width, self.t0 = width, time.perf_counter()

    def __call__(self, done, total):
        frac = done / total if total else 1.0
        bar = "#" * int(frac * self.width)
        rate = done / max(time.perf_counter() - self.t0, 1e-9)
        self.stream.write(f"\r[{bar:<{self.width}}] {done}/{total} runs, {rate:.0f} runs/s")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


def _cmd_sweep(args) -> int:
    from .sweep import Vary, check_grid, sweep, sweep_memory

    params = resolve_parameters(args)
    vary = [Vary.parse(v) for v in args.vary]   # each COUNT bounded before its values
    runs = check_grid(vary, "the --vary COUNTs")  # and their product, before the grid
    if args.workers is not None and args.workers < 0:
        raise ValueError(f"--workers must be >= 0, got {args.workers}")
    if not 2 <= args.points <= MAX_POINTS:
        raise ValueError(f"--points must be from 2 to {MAX_POINTS}, got {args.points}")
    system, state = build(params)  # the base case itself must be valid
    check_writable(args.out)
    cost = estimate_cost(system, params["t_end"], args.points, state)
    # the base case's cost times the runs, against --max-seconds per worker
    per_run = cost.seconds
    check_budget(cost._replace(seconds=per_run * runs / max(1, args.workers or
                                                             (os.cpu_count() or 1))),
                 params["t_end"], seconds=_budget(args), knob="--max-seconds", memory=None)
    # and the runs in memory at once (one a worker) with the table, against --max-memory-mb
    need = sweep_memory(cost, runs, args.workers, args.scheduler, t_end=params["t_end"])
    limit = _memory(args)
    if need > limit:
        raise ValueError(f"this sweep needs about {need / 1e6:.3g} MB of memory ({runs} runs "
                         f"of {args.points} output points and {cost.switches:.2g} zone "
                         f"switches, one a worker at a time), over this limit of "
                         f"{limit / 1e6:.3g} MB: lower --points, --t-end, --workers or the "
                         f"--vary COUNTs, or raise --max-memory-mb")
    table = sweep(params, vary, t_end=params["t_end"], n_points=args.points,
                  workers=args.workers, client=args.scheduler, progress=_Progress())
    try:
        table.to_csv(args.out)
    except OSError as e:
        _fail(f"--out: cannot write {args.out}: {e.strerror}")
    bad = sum(1 for r in table.rows if r["status"] != "ok")
    sys.stderr.write(f"wrote {args.out}: {len(table.rows)} runs, {bad} not ok\n")
    return 0


def _cmd_fit(args) -> int:
    from .fit import fit_spring, read_curve_csv

    d, f = read_curve_csv(args.file)
    fit = fit_spring(d, f, args.model)
    if args.json:
        print(json.dumps(analysis.json_safe(fit.as_dict())))
        return 0
    coeffs = ", ".join(f"{k} = {v:.6g}" for k, v in fit.coefficients.items())
    print(f"{fit.model} fit of {d.size} points: {coeffs} (SI)")
    print(f"R² = {fit.r2:.6f}, max residual {fit.max_residual_N:.4g} N")
    for w in fit.warnings:
        print(f"warning: {w}")
    return 0


def _cmd_flange(args) -> int:
    from .flange import PARAMETERS, RECONSTRUCTION_NOTE, Flange

    fl = Flange(**{k: getattr(args, k) for k in PARAMETERS if getattr(args, k) is not None})
    if args.points < 4:
        raise ValueError(f"--points must be >= 4, got {args.points}")
    curve = fl.load_curve(F_max=args.f_max, n=args.points)
    try:
        with open(args.out, "w", newline="") as fh:
            fh.write("displacement_m,load_N\n")
            for x, y in zip(curve["displacement_m"], curve["load_N"]):
                fh.write(f"{x:.17g},{y:.17g}\n")
    except OSError as e:
        _fail(f"--out: cannot write {args.out}: {e.strerror}")
    kt, kc = fl.stiffness(args.f_max)
    small, _ = fl.stiffness(1e-3 * args.f_max)
    sys.stderr.write(f"{RECONSTRUCTION_NOTE}\n")
    print(f"wrote {args.out}: {args.points} points, load −{args.f_max:g} … {args.f_max:g} N")
    print(f"tension stiffness F/δ0: {small:.4g} N/m at small load, {kt:.4g} N/m at "
          f"{args.f_max:g} N; compression stiffness {kc:.4g} N/m")
    return 0


#: default simulated time [s] of the commands that study a long motion
POINCARE_T_END = 200.0
LYAPUNOV_T_END = 100.0


def _long_run(args, default: float):
    """Parameters and (System, State), with ``default`` as the simulated time
    unless --t-end was given (a preset's t_end is for one response plot)."""
    params = resolve_parameters(args)
    if args.t_end is None:
        params["t_end"] = default
    system, state = build(params)
    return params, system, state


def _total(*costs):
    """One `estimate_cost` for work done one after the other."""
    first = costs[0]
    return first._replace(seconds=sum(c.seconds for c in costs),
                          switches=sum(c.switches for c in costs),
                          steps=sum(c.steps for c in costs),
                          points=sum(c.points for c in costs),
                          frequency_hz=max(c.frequency_hz for c in costs),
                          # an upper bound: as if every run's data were held at once
                          memory_bytes=sum(c.memory_bytes for c in costs),
                          point_bytes=sum(c.point_bytes for c in costs),
                          switch_bytes=sum(c.switch_bytes for c in costs),
                          result_bytes=sum(c.result_bytes for c in costs))


def _write(out, write) -> None:
    try:
        write(out)
    except OSError as e:
        _fail(f"--out: cannot write {out}: {e.strerror}")


def _cmd_poincare(args) -> int:
    from . import dynamics

    params, system, state = _long_run(args, POINCARE_T_END)
    t_end = params["t_end"]
    # bounded before it starts: the section and, when the points do not decide,
    # the Lyapunov exponent that classifies them
    _check(args, _total(dynamics.poincare_cost(system, state, t_end, args.section),
                        dynamics.lyapunov_cost(system, state, t_end)), t_end, None)
    if args.out:
        check_writable(args.out)
    warmup()
    sec = dynamics.poincare(system, state, t_end, args.section)
    lyap = dynamics.lyapunov(system, state, t_end) if dynamics.needs_lyapunov(sec) else None
    cls = dynamics.classify(sec, lyap)
    if args.out:
        _write(args.out, sec.to_csv)
    info = {
        "section": sec.section,
        "coordinates": list(sec.coordinates),
        "points": sec.points.tolist(),
        "times": sec.times.tolist(),
        "n_returns": sec.n_returns,
        "n_distinct": sec.n_distinct(),
        "distinct_rtol": dynamics.DISTINCT_RTOL,
        "classification": cls.kind,
        "classification_reason": cls.reason,
        "lambda_per_s": None if lyap is None else lyap.lambda_per_s,
        "spread": None if lyap is None else lyap.spread_per_s,
        "method": sec.method,
        "status": sec.result.status,
        "seconds": sec.seconds,
        "lyapunov_seconds": None if lyap is None else lyap.seconds,
        "parameters": params,
    }
    if args.json:
        print(json.dumps(analysis.json_safe(info)))
        return 0
    a, b = sec.coordinates
    print(f"Poincaré section {sec.section} (upward crossings) over {t_end:g} s: "
          f"{info['n_returns']} returns, {info['n_distinct']} distinct "
          f"(to {dynamics.DISTINCT_RTOL:g} of the amplitude); points ({a}, {b})")
    print(f"classification: {cls.kind} — {cls.reason}")
    print(f"located by: {sec.method}; {sec.seconds * 1e3:.1f} ms"
          + ("" if lyap is None else f", Lyapunov exponent {lyap.seconds:.2f} s"))
    if args.out:
        print(f"wrote {args.out}")
    return 0


def _horizon_points(system, state, t_end) -> int:
    """Output instants of the predictability runs: 8 per period of the fastest
    motion (the horizon's resolution), 2001 to 200 001."""
    f = estimate_cost(system, t_end, 2, state).frequency_hz
    return int(min(max(8 * f * t_end + 1, 2001), 200_001))


def _cmd_lyapunov(args) -> int:
    from . import dynamics

    params, system, state = _long_run(args, LYAPUNOV_T_END)
    t_end = params["t_end"]
    n = _horizon_points(system, state, t_end)
    one = estimate_cost(system, t_end, n, state)
    _check(args, _total(dynamics.lyapunov_cost(system, state, t_end), one, one), t_end, None)
    warmup()
    lyap = dynamics.lyapunov(system, state, t_end)
    horizon = dynamics.predictability_horizon(system, state, t_end, n_points=n)
    info = {
        "lambda_per_s": lyap.lambda_per_s,
        "spread": lyap.spread_per_s,
        "predictability_horizon_s": horizon,
        "regular_bound_per_s": lyap.regular_bound_per_s,
        "segments": int(lyap.t.size),
        "tau_s": {"min": float(lyap.tau_s.min()) if lyap.tau_s.size else None,
                  "max": float(lyap.tau_s.max()) if lyap.tau_s.size else None},
        "rel_perturbation": lyap.rel_perturbation,
        "t_reached": lyap.t_reached,
        "status": lyap.status,
        "message": lyap.message,
        "seconds": lyap.seconds,
        "parameters": params,
    }
    if args.json:
        print(json.dumps(analysis.json_safe(info)))
        return 0
    lam = info["lambda_per_s"]
    print(f"largest Lyapunov exponent: {lam:.4g} 1/s (spread over the last half "
          f"{info['spread']:.2g} 1/s; a regular motion shows at most "
          f"{info['regular_bound_per_s']:.2g} 1/s over {lyap.t_reached:g} s)")
    print(f"{info['segments']} renormalisations every {info['tau_s']['min']:.3g}–"
          f"{info['tau_s']['max']:.3g} s, perturbation {lyap.rel_perturbation:g}; "
          f"{lyap.seconds:.2f} s")
    print("predictability horizon: " + ("none within the run" if horizon is None
                                        else f"{horizon:.3g} s"))
    if lyap.message:
        print(f"note: {lyap.message}")
    return 0


def parse_range(text: str, name: str = "--theta-dot0") -> list[float]:
    """``START:STOP:COUNT`` (COUNT values, both ends included) or ``v1,v2,...``."""
    from .dynamics import MAX_BACKBONE
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
            if not 1 <= count <= MAX_BACKBONE:
                raise ValueError(f"{name}: COUNT must be from 1 to {MAX_BACKBONE}, got {count}")
            values = [start] if count == 1 else [start + (stop - start) * i / (count - 1)
                                                 for i in range(count)]
        else:
            values = [float(v) for v in text.split(",")]
    except ValueError as e:
        if str(e).startswith(name):
            raise
        raise ValueError(f"{name} must look like START:STOP:COUNT or v1,v2,...; "
                         f"got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name}: values must be finite, got {text!r}")
    return values


def _cmd_backbone(args) -> int:
    from . import dynamics

    values = parse_range(args.theta_dot0_range)
    params = resolve_parameters(args)
    t_end = dynamics.BACKBONE_T_END if args.t_end is None else params["t_end"]
    params["t_end"] = t_end
    params.pop("theta_dot0", None)
    system, state = build(params)
    for v in values:   # each impact in the plausible range, before anything runs
        build({**params, "theta_dot0": v})
    _check(args, dynamics.backbone_cost(system, state, values, t_end=t_end), t_end, None)
    warmup()
    bb = dynamics.backbone(system, state, values, t_end=t_end)
    info = {**bb.as_dict(), "parameters": params}
    if args.json:
        print(json.dumps(analysis.json_safe(info)))
        return 0
    fmt = lambda f: "—" if f is None else f"{f:.5g}"  # noqa: E731
    print(f"backbone: dominant frequencies over {t_end:g} s runs")
    print(f"{'θ̇0 [rad/s]':>12} {'E0 [J]':>11} {'f_u [Hz]':>10} {'f_θ [Hz]':>10}  status")
    for v, e, fu, ft, st in zip(info["theta_dot0"], info["energy_J"], info["f_u_hz"],
                                info["f_theta_hz"], info["status"]):
        print(f"{v:>12.5g} {e:>11.5g} {fmt(fu):>10} {fmt(ft):>10}  {st}")
    return 0


def _add_budget(p) -> None:
    p.add_argument("--max-seconds", dest="max_seconds", type=float, default=CLI_SECONDS,
                   help=f"refuse a run estimated to need more solver time [s] than this "
                        f"(default {CLI_SECONDS:g}; sweep: per worker)")
    p.add_argument("--max-memory-mb", dest="max_memory_mb", type=float,
                   default=CLI_MEMORY / 1e6,
                   help=f"refuse a run estimated to need more memory [MB] for its data "
                        f"than this (default {CLI_MEMORY / 1e6:g}; sweep: all its workers)")


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="flangedyn", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sim = sub.add_parser("simulate", help="simulate one case")
    add_model_arguments(sim)
    sim.add_argument("--points", type=int, default=2001,
                     help="output instants, evenly spaced from 0 to --t-end inclusive")
    sim.add_argument("--out", help="write the response as CSV")
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    _add_budget(sim)
    sim.set_defaults(func=_cmd_simulate)
    sw = sub.add_parser("sweep", help="a parameter study: vary one or two parameters")
    add_model_arguments(sw)
    sw.add_argument("--vary", action="append", required=True,
                    help="NAME=START:STOP:COUNT or NAME=v1,v2,... (once or twice)")
    sw.add_argument("--points", type=int, default=2001)
    sw.add_argument("--out", required=True, help="CSV file for the table")
    sw.add_argument("--workers", type=int, help="local processes (default: all cores)")
    sw.add_argument("--scheduler", help="a dask.distributed scheduler address")
    _add_budget(sw)
    sw.set_defaults(func=_cmd_sweep)
    fit = sub.add_parser("fit", help="fit a spring law to a load–displacement CSV")
    fit.add_argument("file", help="CSV with the header displacement_m,load_N")
    fit.add_argument("--model", choices=list(SPRING_MODELS), required=True)
    fit.add_argument("--json", action="store_true", help="print one JSON object")
    fit.set_defaults(func=_cmd_fit)
    from .identify_cli import add_identify_parser  # its own module (its options, its checks)
    add_identify_parser(sub)
    from .flange import PARAMETERS, Flange
    fl = sub.add_parser("flange", help="the (reconstructed) static flange model's "
                        "load–displacement curve")
    for k, (unit, meaning) in PARAMETERS.items():
        fl.add_argument(f"--{k}", type=float, help=f"{meaning} [{unit}] (default "
                        f"{getattr(Flange(), k):g})")
    fl.add_argument("--f-max", dest="f_max", type=float, default=20e3,
                    help="largest load magnitude [N] (default 20000)")
    fl.add_argument("--points", type=int, default=201)
    fl.add_argument("--out", required=True, help="CSV file: displacement_m,load_N")
    fl.set_defaults(func=_cmd_flange)
    from .dynamics import SECTIONS
    pc = sub.add_parser("poincare", conflict_handler="resolve",
                        help="Poincaré section of a long motion, classified")
    add_model_arguments(pc)
    pc.add_argument("--t-end", dest="t_end", type=float,
                    help=f"simulated time [s] (default {POINCARE_T_END:g})")
    pc.add_argument("--section", choices=list(SECTIONS), default="delta2",
                    help="delta2: δ2 = 0 with δ̇2 > 0 (default); delta1; "
                         "theta: θ = 0, θ̇ > 0")
    pc.add_argument("--json", action="store_true", help="print one JSON object")
    pc.add_argument("--out", help="write the crossing states as CSV")
    _add_budget(pc)
    pc.set_defaults(func=_cmd_poincare)
    ly = sub.add_parser("lyapunov", conflict_handler="resolve",
                        help="largest Lyapunov exponent and the predictability horizon")
    add_model_arguments(ly)
    ly.add_argument("--t-end", dest="t_end", type=float,
                    help=f"simulated time [s] (default {LYAPUNOV_T_END:g})")
    ly.add_argument("--json", action="store_true", help="print one JSON object")
    _add_budget(ly)
    ly.set_defaults(func=_cmd_lyapunov)
    bb = sub.add_parser("backbone", conflict_handler="resolve",
                        help="dominant frequencies of u and θ against the impact θ̇0")
    add_model_arguments(bb)
    bb.add_argument("--theta-dot0", dest="theta_dot0_range", required=True,
                    help="the impacts [rad/s]: START:STOP:COUNT or v1,v2,...")
    bb.add_argument("--t-end", dest="t_end", type=float,
                    help="simulated time of each run [s] (default 2)")
    bb.add_argument("--json", action="store_true", help="print one JSON object")
    _add_budget(bb)
    bb.set_defaults(func=_cmd_backbone)
    # only listed here: `main` hands `serve` and what follows it to the dashboard's server
    sub.add_parser("serve", add_help=False,
                   help="serve the dashboard: flangedyn serve [--address A] [--port P] "
                        "[--allow-websocket-origin H:P ...] (needs the app extra)")
    pre = sub.add_parser("presets", help="list the article's parameter sets")
    pre.add_argument("--json", action="store_true")
    pre.set_defaults(func=_cmd_presets)
    from . import animate
    an = sub.add_parser("animate", conflict_handler="resolve",
                        help="the mechanism and the u–θ trajectory as a GIF or MP4")
    add_model_arguments(an)
    animate.add_arguments(an)
    an.set_defaults(func=lambda a: animate.run(a, resolve_parameters(a)))
    from . import reproduce
    rep = sub.add_parser("reproduce", help="recompute the article's figures and claims, "
                         "judged by the equations; a self-contained HTML report")
    reproduce.add_arguments(rep)
    rep.set_defaults(func=reproduce.run)
    return parser


def _serve(argv) -> int:
    """``flangedyn serve ...``: the dashboard's server (app/serve.py, installed as
    ``flangedyn_app.serve``) becomes this process. The library imports nothing of
    the dashboard: it is started as a module of its own."""
    import importlib.util

    if importlib.util.find_spec("panel") is None or importlib.util.find_spec(
            "flangedyn_app") is None:
        _fail("serve: the dashboard needs the app extra: pip install 'flangedyn[app]'")
    cmd = [sys.executable, "-P", "-m", "flangedyn_app.serve", *argv]
    sys.stdout.flush()
    os.execv(cmd[0], cmd)
    return 0  # not reached


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["serve"]:
        return _serve(argv[1:])
    args = make_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as e:
        _fail(str(e))


if __name__ == "__main__":
    sys.exit(main())
