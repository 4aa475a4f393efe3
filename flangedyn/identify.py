"""Identify the joint from a measured impact response: the inverse problem.

`identify(record, system, fit=(...), fix={...})` finds the spring coefficients,
damping, impact (and whatever else is named in ``fit``) for which `simulate`
reproduces the record's channels at its instants, by
``scipy.optimize.least_squares`` on the simulated channels, and says how well each
parameter is determined. The exact switched solvers (`flangedyn.solvers`) make
every residual evaluation one exact run at the record's own instants
(``simulate(..., t_eval=...)``).

Parameters that may be fitted: the chosen law's coefficients (``a``, ``b``, ``c``),
``damping`` (fitted as the damping ratio ζ of the transverse mode linearised at
δ = 0, reported both as c [N·s/m] and ``zeta``), ``theta_dot0`` [rad/s],
``u_dot0`` [m/s], ``t0`` [s] (the instant of the impact on the record's clock), and
``m``, ``J``, ``L``. Positive quantities (the stiffnesses, m, J, L) are fitted in
log space, so they stay positive; every parameter is bounded (`flangedyn.limits.RANGES`,
or ``bounds=``).

Before the record's instant ``t0`` the joint is at rest (every channel 0); after it,
the model is the free motion from ``u = θ = 0``, ``u̇ = u̇0``, ``θ̇ = θ̇0`` (Eq. 53).

Uncertainty: the covariance ``s² (JᵀJ)⁻¹`` from the Jacobian at the optimum and the
residual variance ``s²`` (each channel weighted by its RMS), standard errors and
95 % intervals (Student t); a parameter the record cannot determine — its
sensitivity is nil, or it only enters in a combination with others — is named in
``warnings`` and gets no interval.

References: model.md §1-4 (equations, zones, zone modes).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .identify_report import Identification, report
from .identify_start import bilinear_pair, read_start
from .limits import CLI_SECONDS, RANGES
from .record import Record, model_channel
from .simulate import estimate_cost, simulate
from .springs import SPRING_MODELS, Bilinear, Linear, make_spring
from .system import System

#: the initial state and timing parameters that may be fitted besides the law's
STATE_PARAMETERS = ("damping", "theta_dot0", "u_dot0", "t0")
BODY_PARAMETERS = ("m", "J", "L")
#: wall time of one simulation besides the solve itself (`simulate`'s validation,
#: the zone exponentials, the Result; the channels and residuals): 4-10 ms in all per
#: simulation of a 2000-sample record on the 2-core CI machine, the solve 1-3 ms of it
SECONDS_PER_SIMULATION = 5e-3
#: starting points tried (one simulation each) before the least-squares runs
BILINEAR_RATIOS = (1.0, 1.6, 1 / 1.6, 2.5, 1 / 2.5)


class Cancelled(Exception):
    """Raised by `identify` when its ``cancel`` callable returns True."""


@dataclass(frozen=True)
class _Param:
    """One free parameter: SI value ``v`` from the internal (order one) ``x``:
    ``v = ref·exp(x)`` in log space, else ``v = ref + scale·x``."""

    name: str
    log: bool
    ref: float
    scale: float
    lo: float
    hi: float

    def si(self, x: float) -> float:
        return self.ref * math.exp(x) if self.log else self.ref + self.scale * x

    def internal(self, v: float) -> float:
        return math.log(v / self.ref) if self.log else (v - self.ref) / self.scale

    def bounds(self) -> tuple[float, float]:
        if self.log:
            return math.log(self.lo / self.ref), math.log(self.hi / self.ref)
        return (self.lo - self.ref) / self.scale, (self.hi - self.ref) / self.scale


def free_parameters(model: str) -> tuple[str, ...]:
    """The names that may appear in ``fit`` for ``model``."""
    return (*SPRING_MODELS[model].coefficient_info, *STATE_PARAMETERS, *BODY_PARAMETERS)


def _names(fit, model: str) -> list[str]:
    out = []
    for name in fit:
        name = "damping" if name == "zeta" else name
        if name not in free_parameters(model):
            raise ValueError(f"cannot fit {name!r} with the {model} model: choose from "
                             f"{', '.join(free_parameters(model))}")
        if name not in out:
            out.append(name)
    if not out:
        raise ValueError("fit names no parameter to identify")
    return out


class _Problem:
    """The residual function of one law and its bookkeeping (simulation count,
    cancel, budget)."""

    def __init__(self, record, base: dict, params: list[_Param], formulation, *,
                 max_simulations, cancel, progress):
        self.record, self.base, self.params = record, base, params
        self.formulation = formulation
        self.max_simulations, self.cancel, self.progress = max_simulations, cancel, progress
        self.n = 0
        self.weights = {c: 1.0 / max(float(np.sqrt(np.mean(y * y))), 1e-300)
                        for c, y in record.channels.items()}

    def values(self, x) -> dict:
        v = dict(self.base)
        for p, xi in zip(self.params, x):
            v[p.name] = p.si(float(xi))
        return v

    def system(self, v: dict) -> System:
        cls = SPRING_MODELS[v["model"]]
        spring = make_spring(v["model"], **{k: v[k] for k in cls.coefficient_info})
        s = System(v["m"], v["J"], v["L"], spring, self.formulation)
        c = v["damping"] if "zeta" not in v else s.damping_for_ratio(v["zeta"])
        return System(v["m"], v["J"], v["L"], spring, self.formulation, damping=c)

    def run(self, v: dict):
        """(Result, channels) of the model at the record's instants (every channel 0
        before t0); (None, None) when the run is refused, escapes or fails."""
        if self.cancel is not None and self.cancel():
            raise Cancelled("identification cancelled")
        if self.n >= self.max_simulations:
            raise _Budget()
        self.n += 1
        if self.progress is not None:
            self.progress(self.n, self.max_simulations)
        t = self.record.t
        tau = t - v["t0"]
        after = tau >= 0
        out = {c: np.zeros(t.size) for c in self.record.names}
        if after.sum() < 2:
            return None, out
        try:
            s = self.system(v)
            r = simulate(s, theta_dot0=v["theta_dot0"], u_dot0=v["u_dot0"],
                         t_eval=tau[after])
        except ValueError:
            return None, None
        if r.status != "ok" or r.t.size != tau[after].size:
            return None, None
        for c in out:
            out[c][after] = model_channel(r, c)
        return r, out

    def channels(self, v: dict) -> dict | None:
        """Every channel of the model at the record's instants, or None (see `run`)."""
        return self.run(v)[1]

    def residual(self, x) -> np.ndarray:
        pred = self.channels(self.values(x))
        res = []
        for c, y in self.record.channels.items():
            model = np.zeros_like(y) if pred is None else pred[c]
            res.append((model - y) * self.weights[c])
        # an escaped or refused trial is charged as if the model did not move
        return np.nan_to_num(np.concatenate(res), nan=1e6, posinf=1e6, neginf=-1e6)


class _Budget(Exception):
    """The simulation budget is used up (caught inside `identify`)."""


def _bounds_for(name: str, model: str, base: dict, start, user: Mapping) -> tuple:
    """(log?, ref, scale, lo, hi) of a free parameter."""
    cls = SPRING_MODELS[model]
    ref = base[name]
    if name in cls.stiff_coefficients:
        log, (lo, hi, _) = True, RANGES["stiffness"]
        scale = 1.0
    elif name in cls.coefficient_info:   # a δ² or δ³ coefficient: any sign
        power = {"a": 3 if model == "cubic" else 2, "b": 2}[name]
        log, scale = False, base["k_ref"] / start.delta_scale ** (power - 1)
        lo, hi = -RANGES["coefficient"][1], RANGES["coefficient"][1]
    elif name in BODY_PARAMETERS:
        log, (lo, hi, _) = True, RANGES[name]
        scale = 1.0
    elif name == "zeta":
        log, scale, lo, hi = False, 0.05, 0.0, 0.9
    elif name in ("theta_dot0", "u_dot0"):
        v_max = RANGES["speed"][1] / (base["L"] if name == "theta_dot0" else 1.0)
        log, lo, hi = False, -v_max, v_max
        scale = max(abs(ref), 1e-6 * v_max)
    else:   # t0
        period = 1.0 / start.frequency_hz
        log, scale = False, period
        lo = base["t_first"] - 0.25 * base["duration"]
        hi = base["t_first"] + 0.5 * base["duration"]
    if name in user:
        lo, hi = (float(b) for b in user[name])
        if not (lo < hi):
            raise ValueError(f"bounds of {name} must be (low, high) with low < high")
    if log:
        lo = max(lo, 1e-300)
        ref = min(max(ref, lo), hi)
    else:
        ref = min(max(ref, lo), hi)
    return log, ref, scale, lo, hi


def identify(record: Record, system: System, fit=("a", "b", "damping", "theta_dot0"),
             fix: Mapping | None = None, *, model: str | None = None,
             bounds: Mapping | None = None, max_nfev: int = 60, restarts: int = 2,
             max_seconds: float | None = CLI_SECONDS, knob: str = "max_seconds",
             progress: Callable | None = None,
             cancel: Callable | None = None) -> Identification:
    """Identify the joint's parameters from a measured impact response.

    Parameters
    ----------
    record : Record
        Instants [s] and measured channels (`flangedyn.record`).
    system : System
        The joint as known: m, J, L, formulation, and the values of whatever is
        not fitted (its spring law is the model unless ``model`` is given; its
        damping is the fixed damping when ``damping`` is not fitted).
    fit : sequence of str
        The free parameters: the law's coefficients, ``damping`` (or ``zeta``),
        ``theta_dot0``, ``u_dot0``, ``t0``, ``m``, ``J``, ``L``.
    fix : mapping, optional
        Values of parameters held fixed, overriding ``system``: any of the above, or
        ``zeta`` (a damping ratio). ``theta_dot0`` must be fitted or fixed;
        ``u_dot0`` defaults to 0, ``t0`` to the record's first instant.
    model : str, optional
        A law of `flangedyn.SPRING_MODELS`, or ``"auto"``: every law is fitted
        (with all its coefficients free) and they are ranked by BIC; the best is
        returned with the others in ``candidates``.
    bounds : mapping, optional
        name -> (low, high) in SI, instead of the plausible ranges.
    max_nfev : int
        Residual evaluations of each least-squares run (Jacobian columns by finite
        differences come on top: each costs one simulation per free parameter).
    restarts : int
        Least-squares runs from the best of the starting points.
    max_seconds : float or None
        Refuse (ValueError, before any simulation) when the estimated work is over
        this (`estimate_identification`); None: unchecked.
    knob : str
        What the refusal tells the caller to raise (the command line's
        ``--max-seconds``); empty: the caller cannot raise it.
    progress : callable, optional
        ``progress(simulations_done, simulations_at_most)`` after each simulation.
    cancel : callable, optional
        Polled before each simulation; returning True raises `Cancelled`.

    Returns
    -------
    Identification
    """
    t_start = time.perf_counter()
    fix = dict(fix or {})
    model = system.spring.name if model is None else model
    if not isinstance(record, Record):
        raise ValueError(f"record must be a Record, got {type(record).__name__}")
    for name, v in (("max_nfev", max_nfev), ("restarts", restarts)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    laws = list(SPRING_MODELS) if model == "auto" else [model]
    if model != "auto" and model not in SPRING_MODELS:
        raise ValueError(f"model must be one of {', '.join(SPRING_MODELS)} or auto, "
                         f"got {model!r}")
    plans = [_prepare(record, system, law, fit, fix, bounds or {}, max_nfev, restarts,
                      every_coefficient=model == "auto") for law in laws]
    total = sum(pl["cost"]["seconds"] for pl in plans)
    if max_seconds is not None and total > max_seconds:
        sims = sum(pl["cost"]["simulations"] for pl in plans)
        raise ValueError(
            f"this identification needs about {total:.2g} s (up to {sims} simulations of "
            f"{plans[0]['cost']['seconds_per_simulation']:.2g} s each), over this limit of "
            f"{max_seconds:g} s: shorten the record, free fewer parameters, or lower "
            f"max_nfev or restarts" + (f", or raise {knob}" if knob else ""))
    budget = sum(pl["cost"]["simulations"] for pl in plans)
    done = [0]

    def counted(i, _total):   # one progress scale over every law of model="auto"
        if progress is not None:
            progress(done[0] + i, budget)

    results, failed = [], []
    for pl in plans:
        try:
            results.append(_run(record, system, pl, max_nfev, restarts, counted, cancel))
        except ValueError as e:
            if model != "auto":
                raise
            failed.append({"model": pl["model"], "error": str(e)})
            continue
        done[0] += results[-1].n_simulations
    if not results:
        raise ValueError("no law could be fitted: " + "; ".join(f["error"] for f in failed))
    results.sort(key=lambda r: r.bic)
    best = results[0]
    best.seconds = time.perf_counter() - t_start
    if model == "auto":
        best.n_simulations = sum(r.n_simulations for r in results)
        best.candidates = [r.summary() for r in results] + failed
        if len(results) > 1:
            best.warnings.insert(0, f"model choice: {best.model} has the lowest BIC "
                                    f"({best.bic:.6g}; next {results[1].model}, "
                                    f"{results[1].bic:.6g})")
    return best


def _prepare(record, system, model, fit, fix, bounds, max_nfev, restarts, *,
             every_coefficient=False) -> dict:
    """The free parameters, their starting values and the work estimate of one law
    (no simulation)."""
    if every_coefficient:   # model="auto": each law with all its coefficients free
        others = [n for n in fit if n not in ("a", "b", "c")]
        fit = [*SPRING_MODELS[model].coefficient_info, *others]
        fix = {k: v for k, v in fix.items() if k not in ("a", "b", "c")}
    names = _names(fit, model)
    base, start, notes = _base(record, system, model, names, fix)
    starts = _starts(model, names, base, start)
    cost = estimate_identification(record, _guess_system(base, system.formulation),
                                   len(names), max_nfev=max_nfev, restarts=restarts,
                                   n_starts=len(starts))
    params, internal = _parameters(names, model, base, start, bounds)
    return {"model": model, "names": names, "base": internal, "starts": starts,
            "notes": notes, "cost": cost, "params": params}


def _run(record, system, plan, max_nfev, restarts, progress, cancel) -> Identification:
    """Fit one law (`_prepare`'s plan)."""
    t_start = time.perf_counter()
    problem = _Problem(record, plan["base"], plan["params"], system.formulation,
                       max_simulations=plan["cost"]["simulations"], cancel=cancel,
                       progress=progress)
    impact = next((n for n in ("theta_dot0", "u_dot0") if n in plan["names"]), None)
    best, n_runs = _solve(problem, plan["starts"], max_nfev, restarts, impact)
    if best is None:
        raise ValueError(f"{plan['model']}: no starting point gave a motion to fit (every "
                         "trial run escaped or was refused): fix or bound the parameters")
    warnings = list(plan["notes"])
    if not best.success:
        warnings.append(f"least squares stopped before converging ({best.message}); "
                        "raise max_nfev")
    out = report(problem, best, plan["names"], plan["model"], warnings)
    out.seconds = time.perf_counter() - t_start
    out.message = (f"{n_runs} least-squares run(s) from the best of {len(plan['starts'])} "
                   "starting point(s)")
    return out


def _base(record, system, model, names, fix):
    """All parameter values before fitting: system, then ``fix``, then the record's
    starting values for the free ones; and notes from reading the record."""
    cls = SPRING_MODELS[model]
    known = {"m", "J", "L", "damping", "zeta", "theta_dot0", "u_dot0", "t0",
             *cls.coefficient_info}
    unknown = set(fix) - known - {"a", "b", "c"}
    if unknown:
        raise ValueError(f"cannot fix {', '.join(sorted(unknown))}: choose from "
                         f"{', '.join(sorted(known))}")
    base = {"model": model, "m": system.m, "J": system.J, "L": system.L,
            "damping": system.damping, "u_dot0": 0.0, "t0": float(record.t[0])}
    own = system.spring.coefficients if system.spring.name == model else cls().coefficients
    base.update(own)
    for k, v in fix.items():
        if k in known:
            base[k] = float(v)
    if "zeta" in fix and "damping" not in names:
        s = System(base["m"], base["J"], base["L"],
                   make_spring(model, **{k: base[k] for k in cls.coefficient_info}))
        base["damping"] = s.damping_for_ratio(float(fix["zeta"]))
    base.pop("zeta", None)
    if "theta_dot0" not in names and "theta_dot0" not in fix:
        raise ValueError("theta_dot0 (the impact) must be fitted or fixed")
    given = make_spring(model, **{k: base[k] for k in cls.coefficient_info})
    start = read_start(record, base["m"], base["J"], base["L"],
                       float(given.tangent(0.0, system.formulation)),
                       decay="damping" in names)
    notes = list(start.notes)
    k = start.stiffness
    lin = "c" if model == "cubic" else "b" if model == "quadratic" else "a"
    if lin in names:
        base[lin] = k
    if model == "bilinear":
        if "a" in names and "b" in names:
            base["a"], base["b"] = k, k
        elif "a" in names:
            base["a"] = max(2 * k - base["b"], 0.1 * k)
        elif "b" in names:
            base["b"] = max(2 * k - base["a"], 0.1 * k)
    for nonlinear in set(cls.coefficient_info) - set(cls.stiff_coefficients):
        if nonlinear in names:
            base[nonlinear] = 0.0
    base["k_ref"] = float(make_spring(model, **{c: base[c] for c in cls.coefficient_info}
                                      ).tangent(0.0)) if model != "bilinear" else k
    if "damping" in names:
        base["zeta"] = start.zeta
    if "t0" in names:
        base["t0"] = start.t0
    if "theta_dot0" in names:
        base["theta_dot0"] = float(fix.get("theta_dot0", 1.0))
    elif "u_dot0" in names:   # an axial impact: any non-zero start, scaled by projection
        base["u_dot0"] = float(fix.get("u_dot0", 0.1))
    base["t_first"], base["duration"] = float(record.t[0]), record.duration
    return base, start, notes


def _guess_system(base, formulation) -> System:
    cls = SPRING_MODELS[base["model"]]
    spring = make_spring(base["model"], **{k: base[k] for k in cls.coefficient_info})
    return System(base["m"], base["J"], base["L"], spring, formulation,
                  damping=base.get("damping", 0.0))


def _parameters(names, model, base, start, user_bounds):
    params = []
    internal = dict(base)
    for name in names:
        key = "zeta" if name == "damping" else name
        log, ref, scale, lo, hi = _bounds_for(key, model, base, start, user_bounds)
        params.append(_Param(key, log, ref, scale, lo, hi))
        internal[key] = ref
    return params, internal


def _starts(model, names, base, start) -> list[dict]:
    """Starting points (SI overrides of the base): the bilinear stiffness ratios."""
    if model == "bilinear" and "a" in names and "b" in names:
        return [dict(zip("ab", bilinear_pair(start.stiffness, r))) for r in BILINEAR_RATIOS]
    return [{}]


def _solve(problem, starts, max_nfev, restarts, impact):
    """Score every start (one simulation each, the impact scaled to the record by
    projection), then least squares from the best ``restarts``; the best run."""
    scored = []
    for over in starts:
        x = np.array([p.internal(min(max(over.get(p.name, problem.base[p.name]), p.lo), p.hi))
                      for p in problem.params])
        try:
            if impact is not None:
                x = _project_impact(problem, x, impact)
            r = problem.residual(x)
        except _Budget:
            break
        scored.append((float(r @ r), x))
    scored.sort(key=lambda s: s[0])
    best, runs = None, 0
    for cost, x0 in scored[:restarts]:
        lo, hi = zip(*(p.bounds() for p in problem.params))
        x0 = np.clip(x0, np.array(lo) + 1e-12, np.array(hi) - 1e-12)
        try:
            res = least_squares(problem.residual, x0, bounds=(lo, hi), method="trf",
                                x_scale=1.0, max_nfev=max_nfev)
        except _Budget:
            break
        runs += 1
        if best is None or res.cost < best.cost:
            best = res
    return best, runs


def _project_impact(problem, x, impact: str) -> np.ndarray:
    """``x`` with the free ``impact`` (θ̇0, or u̇0 when θ̇0 is fixed) scaled to the
    record by least squares (exact for the piecewise linear laws, whose motion is
    proportional to the impact alone; a first step for the others)."""
    i = next(j for j, p in enumerate(problem.params) if p.name == impact)
    p = problem.params[i]
    for _ in range(2):
        v = problem.values(x)
        pred = problem.channels(v)
        if pred is None:
            return x
        num = den = 0.0
        for c, y in problem.record.channels.items():
            w2 = problem.weights[c] ** 2
            num += w2 * float(pred[c] @ y)
            den += w2 * float(pred[c] @ pred[c])
        if den <= 0:
            return x
        x = x.copy()
        x[i] = p.internal(min(max(v[impact] * num / den, p.lo), p.hi))
        others = v["u_dot0" if impact == "theta_dot0" else "theta_dot0"]
        if others == 0 and isinstance(_guess_system(v, problem.formulation).spring,
                                      (Bilinear, Linear)):
            break   # exact in one step: the response is proportional to θ̇0
    return x


def estimate_identification(record: Record, system: System, n_free: int, *,
                            max_nfev: int = 60, restarts: int = 2, n_starts: int = 1) -> dict:
    """Upper estimate of an identification's work, before any simulation: the
    simulations (starting points, then per least-squares run ``max_nfev``
    evaluations each followed by a finite-difference Jacobian of ``n_free``
    columns) and their seconds (`flangedyn.simulate.estimate_cost` of one run at
    the record's instants, plus `SECONDS_PER_SIMULATION`)."""
    cost = estimate_cost(system, max(record.duration, 1e-6), record.t.size)
    per = cost.seconds + SECONDS_PER_SIMULATION
    sims = 3 * n_starts + restarts * max_nfev * (n_free + 1) + 1
    return {"simulations": int(sims), "seconds_per_simulation": per,
            "seconds": sims * per, "solver": cost.solver}


