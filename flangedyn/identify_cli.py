"""``flangedyn identify RECORD.csv``: the command-line side of `flangedyn.identify`.

Parse, call the library, print. Every refusal is a ValueError that
`flangedyn.cli.main` prints as one line and exits 2 with (a bad record, a bad
``--fit``/``--fix``, a run over ``--max-seconds``), before any simulation.
"""

from __future__ import annotations

import argparse
import json
import math

from .analysis import json_safe
from .identify import STATE_PARAMETERS, identify
from .limits import CLI_SECONDS
from .outfiles import check_writable
from .params import DEFAULTS, build
from .record import read_record_csv, write_record_csv
from .springs import FORMULATIONS, SPRING_MODELS

#: what --fix accepts besides the free-parameter names
FIXABLE_BODY = ("m", "J", "L")


def add_identify_parser(sub) -> argparse.ArgumentParser:
    """Register ``identify`` on the subparsers ``sub`` of `flangedyn.cli`."""
    p = sub.add_parser("identify", help="identify the joint (spring law, stiffnesses, "
                       "damping, impact) from a measured impact response CSV")
    p.add_argument("file", help="CSV: header t and channels u, theta, delta1, delta2, "
                   "accel@X (X m from the centre), SI units")
    p.add_argument("--model", choices=[*SPRING_MODELS, "auto"], default="bilinear",
                   help="spring law, or auto: fit every law, rank by BIC (default bilinear)")
    p.add_argument("--fit", help="free parameters, comma separated: the law's coefficients "
                   "(a, b, c), damping, theta_dot0, u_dot0, t0, m, J, L (default: the "
                   "coefficients, damping, theta_dot0)")
    p.add_argument("--fix", help="fixed values NAME=VALUE,... (SI): m, J, L, a, b, c, "
                   "damping [N·s/m] or zeta, theta_dot0, u_dot0, t0 (defaults m=1000, "
                   "J=2500, L=1, theta_dot0=1, u_dot0=0, t0 = first instant)")
    p.add_argument("--formulation", choices=list(FORMULATIONS), default="paper")
    p.add_argument("--max-nfev", dest="max_nfev", type=int, default=60,
                   help="residual evaluations per least-squares run (default 60)")
    p.add_argument("--restarts", type=int, default=2,
                   help="least-squares runs from the best starting points (default 2)")
    p.add_argument("--max-seconds", dest="max_seconds", type=float, default=CLI_SECONDS,
                   help=f"refuse an identification estimated to need more than this [s] "
                        f"(default {CLI_SECONDS:g})")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", help="write the identified response at the record's instants "
                   "as CSV (the record's header)")
    p.set_defaults(func=run)
    return p


def parse_fix(text: str | None) -> dict:
    """``NAME=VALUE,...`` -> {name: float}; ValueError naming the bad item."""
    out = {}
    for item in (text or "").split(","):
        item = item.strip()
        if not item:
            continue
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ValueError(f"--fix: expected NAME=VALUE, got {item!r}")
        try:
            v = float(value)
        except ValueError:
            raise ValueError(f"--fix {name}: not a number: {value.strip()!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"--fix {name}: must be finite, got {value.strip()!r}")
        out[name] = v
    return out


def run(args) -> int:
    """The ``identify`` command."""
    record = read_record_csv(args.file)
    fix = parse_fix(args.fix)
    law = "bilinear" if args.model == "auto" else args.model
    cls = SPRING_MODELS[law]
    allowed = {*FIXABLE_BODY, *cls.coefficient_info, *STATE_PARAMETERS, "zeta"}
    if args.model == "auto":
        allowed |= {"a", "b", "c"}
    bad = sorted(set(fix) - allowed)
    if bad:
        raise ValueError(f"--fix: cannot fix {', '.join(bad)} with the {args.model} model "
                         f"(choose from {', '.join(sorted(allowed))})")
    if "damping" in fix and "zeta" in fix:
        raise ValueError("--fix: give damping or zeta, not both")
    fit = ([n.strip() for n in args.fit.split(",") if n.strip()] if args.fit
           else [*cls.coefficient_info, "damping", "theta_dot0"])
    both = sorted(set(fit) & set(fix))
    if both:
        raise ValueError(f"{', '.join(both)} is both fitted (--fit) and fixed (--fix)")
    if "theta_dot0" not in fit and "theta_dot0" not in fix:
        fix["theta_dot0"] = DEFAULTS["theta_dot0"]
    body = {k: fix.pop(k) for k in list(fix) if k in FIXABLE_BODY}
    coeffs = {k: fix[k] for k in cls.coefficient_info if k in fix}
    system, _ = build({**body, **coeffs, "model": law, "formulation": args.formulation,
                       "damping": fix.get("damping", 0.0)})
    if args.out:
        check_writable(args.out)
    result = identify(record, system, fit=fit, fix=fix, model=args.model,
                      max_nfev=args.max_nfev, restarts=args.restarts,
                      max_seconds=args.max_seconds, knob="--max-seconds")
    if args.out:
        try:
            write_record_csv(args.out, result.t, result.fitted)
        except OSError as e:
            raise ValueError(f"--out: cannot write {args.out}: {e.strerror}") from None
    if args.json:
        print(json.dumps(json_safe(result.as_dict())))
        return 0
    _print_human(result, record)
    return 0


def _print_human(res, record) -> None:
    print(f"{res.model} joint identified from {record.t.size} samples of "
          f"{', '.join(record.names)} ({res.n_simulations} simulations, {res.seconds:.2f} s)")
    for name, v in res.estimates.items():
        se, iv = res.stderr[name], res.interval95[name]
        if se is None:
            print(f"  {name:>10} = {v:.6g}   (not determined: see the warnings)")
        else:
            print(f"  {name:>10} = {v:.6g} ± {se:.2g}   95 % [{iv[0]:.6g}, {iv[1]:.6g}]")
    for c in record.names:
        print(f"  {c}: RMS residual {res.rms[c]:.4g}, R² = {res.r2[c]:.6f}")
    for c in res.candidates:
        if "error" in c:
            print(f"  model {c['model']:>9}: not fitted ({c['error']})")
        else:
            print(f"  model {c['model']:>9}: BIC {c['bic']:.6g}, AIC {c['aic']:.6g}")
    for w in res.warnings:
        print(f"warning: {w}")
