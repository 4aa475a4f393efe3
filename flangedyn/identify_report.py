"""What an identification found, and how well the record determines it.

`report` turns a finished ``scipy.optimize.least_squares`` run into an
`Identification`: the estimates in SI units, their covariance ``s² (JᵀJ)⁻¹`` from the
Jacobian at the optimum and the residual variance ``s²``, standard errors, 95 %
intervals (Student t, mapped through the log of the positive parameters), the
correlation matrix, the RMS residual and R² per channel, AIC and BIC; and the
identifiability checks: a parameter whose column of the Jacobian is nil (the record
does not depend on it, e.g. the compression stiffness of a motion that never
compresses a spring) or that only enters in a combination with others (a null
direction of the normalised Jacobian, e.g. stiffness and inertia scaled together) is
named in a warning and given no standard error or interval.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.special import stdtrit

from .system import System

#: a column of the Jacobian smaller than this fraction of the largest: no sensitivity
NIL_COLUMN = 1e-9
#: a direction of parameter space whose singular value is below this fraction of the
#: largest (columns normalised) is not determined by the record
RANK_TOLERANCE = 1e-5
#: correlations beyond this are named (the parameters are nearly interchangeable)
STRONG_CORRELATION = 0.995
#: what the warnings call the parameters
MEANING = {"a": "a", "b": "b", "c": "c", "zeta": "the damping", "theta_dot0": "θ̇0",
           "u_dot0": "u̇0", "t0": "the impact instant t0", "m": "m", "J": "J", "L": "L"}


@dataclass
class Identification:
    """What `identify` found.

    ``estimates``, ``stderr``, ``interval95``: keyed by parameter name (SI; with the
    damping free both ``damping`` [N·s/m] and ``zeta``); ``stderr``/``interval95``
    None for a parameter the record does not determine (see ``warnings``).
    ``correlation``: (names, matrix) of the free parameters as fitted. ``rms`` (in the
    channel's unit) and ``r2`` per channel; ``aic``/``bic`` of the weighted residuals;
    ``n_simulations``, ``seconds`` (wall); ``fitted``: channel -> the identified
    model at the record's instants; ``candidates``: with ``model="auto"``, one
    summary per law, best (lowest BIC) first.
    """

    model: str
    estimates: dict
    stderr: dict
    interval95: dict
    fixed: dict
    correlation: tuple
    rms: dict
    r2: dict
    aic: float
    bic: float
    n_samples: int
    n_simulations: int
    seconds: float
    warnings: list
    system: System
    theta_dot0: float
    u_dot0: float
    t0: float
    fitted: dict
    t: np.ndarray
    message: str = ""
    candidates: list = field(default_factory=list)

    def parameters(self) -> dict:
        """Flat parameters of the identified joint (`flangedyn.params.build`'s keys)."""
        s = self.system
        return {"model": self.model, **s.spring.coefficients, "m": s.m, "J": s.J, "L": s.L,
                "formulation": s.formulation, "damping": s.damping, "u0": 0.0,
                "theta0": 0.0, "u_dot0": self.u_dot0, "theta_dot0": self.theta_dot0}

    def summary(self) -> dict:
        """The comparison row of ``model="auto"``."""
        return {"model": self.model, "aic": self.aic, "bic": self.bic,
                "estimates": dict(self.estimates), "rms": dict(self.rms),
                "r2": dict(self.r2), "warnings": list(self.warnings)}

    def as_dict(self) -> dict:
        names, corr = self.correlation
        return {"model": self.model, "estimates": self.estimates, "stderr": self.stderr,
                "interval95": {k: (None if v is None else list(v))
                               for k, v in self.interval95.items()},
                "fixed": self.fixed, "parameters": self.parameters(),
                "correlation": {"names": list(names),
                                "matrix": np.asarray(corr).tolist()},
                "rms": self.rms, "r2": self.r2, "aic": self.aic, "bic": self.bic,
                "n_samples": self.n_samples, "n_simulations": self.n_simulations,
                "seconds": self.seconds, "warnings": list(self.warnings),
                "message": self.message,
                "candidates": [c for c in self.candidates]}


def _label(name: str, model: str) -> str:
    if model == "bilinear" and name in ("a", "b"):
        return f"{name} (the {'tension' if name == 'a' else 'compression'} stiffness)"
    return MEANING.get(name, name)


def _nil_reason(name: str, model: str, result) -> str:
    """Why the record does not depend on ``name`` (its Jacobian column is nil)."""
    if model == "bilinear" and name in ("a", "b") and result is not None:
        lo = min(float(result.delta1.min()), float(result.delta2.min()))
        hi = max(float(result.delta1.max()), float(result.delta2.max()))
        if name == "b" and lo >= 0:
            return ("the identified motion never enters compression (no spring is "
                    "ever compressed), so any compression stiffness fits it equally")
        if name == "a" and hi <= 0:
            return "the identified motion never puts a spring in tension"
    return "the simulated channels do not depend on it at all"


def report(problem, res, names: list, model: str, warnings: list) -> Identification:
    """An `Identification` from the least-squares result ``res`` of ``problem``
    (`flangedyn.identify`'s residual function: ``params``, ``values``, ``system``,
    ``run``, ``record``, ``weights``); ``names`` as the caller gave them."""
    params = problem.params
    x = np.asarray(res.x, float)
    J = np.asarray(res.jac, float)
    r = np.asarray(res.fun, float)
    n, p = J.shape
    dof = max(n - p, 1)
    s2 = 2.0 * float(res.cost) / dof
    values = problem.values(x)
    system = problem.system(values)
    result, pred = problem.run(values)
    if pred is None:
        raise ValueError(f"{model}: the best parameters found give no motion to compare "
                         "(their run escaped or was refused): fix or bound the parameters")
    warnings = list(warnings)

    norms = np.linalg.norm(J, axis=0)
    top = float(norms.max()) if norms.size else 0.0
    lost = set()
    for j, pm in enumerate(params):
        if not norms[j] > NIL_COLUMN * top:
            lost.add(j)
            warnings.append(f"{_label(pm.name, model)} is not determined by the record: "
                            f"{_nil_reason(pm.name, model, result)}; it is left at "
                            f"{pm.si(x[j]):.4g} with no interval (fix it)")
    keep = [j for j in range(p) if j not in lost]
    if keep:
        Jn = J[:, keep] / norms[keep]
        _, sv, vt = np.linalg.svd(Jn, full_matrices=False)
        for k in np.flatnonzero(sv < RANK_TOLERANCE * sv[0]):
            group = [keep[i] for i in np.flatnonzero(np.abs(vt[k]) > 0.1)]
            lost.update(group)
            who = ", ".join(_label(params[j].name, model) for j in group)
            warnings.append(f"{who} cannot be told apart: the record determines only a "
                            "combination of them (scaling them together changes nothing "
                            "it measures), so none of them gets an interval; fix all "
                            "but one")
    keep = [j for j in range(p) if j not in lost]
    cov = np.full((p, p), np.nan)
    if keep:
        sub = J[:, keep]
        cov[np.ix_(keep, keep)] = s2 * np.linalg.pinv(sub.T @ sub)
    se_x = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se_x, se_x)
    q = float(stdtrit(dof, 0.975))   # Student t quantile
    estimates, stderr, interval = {}, {}, {}
    for j, pm in enumerate(params):
        v = pm.si(x[j])
        lo_b, hi_b = pm.bounds()
        at_bound = min(x[j] - lo_b, hi_b - x[j]) <= 1e-6 * max(1.0, abs(x[j]))
        if at_bound and j not in lost:
            warnings.append(f"{_label(pm.name, model)} ended at its bound ({v:.4g}): "
                            "its interval is not meaningful; widen the bounds")
        ok = j not in lost and not at_bound and math.isfinite(se_x[j])
        if pm.log:
            se = v * se_x[j]
            iv = (v * math.exp(-q * se_x[j]), v * math.exp(q * se_x[j]))
        else:
            se = pm.scale * se_x[j]
            iv = (v - q * se, v + q * se)
        estimates[pm.name] = v
        stderr[pm.name] = float(se) if ok else None
        interval[pm.name] = tuple(map(float, iv)) if ok else None
    for a, b in zip(*np.triu_indices(p, 1)):
        if abs(corr[a, b]) > STRONG_CORRELATION:
            warnings.append(f"{_label(params[a].name, model)} and "
                            f"{_label(params[b].name, model)} are strongly correlated "
                            f"({corr[a, b]:+.4f}): the record barely tells them apart")
    names_free = {pm.name for pm in params}
    if model == "bilinear" and {"a", "b"} <= names_free and set(
            problem.record.names) == {"theta"}:
        # (u, θ) -> (−u, θ) maps the law (a, b) onto (b, a) with the same impact
        warnings.append("a and b can be swapped: a rotation record alone is the same "
                        "for (a, b) and (b, a) (only u changes sign), so it determines "
                        "the pair, not which is the tension stiffness; add a u, delta1, "
                        "delta2 or off-centre accel@x channel")
    if "zeta" in values and "zeta" in estimates:
        _damping_coefficient(problem, x, cov, q, system, estimates, stderr, interval)
    rms, r2 = {}, {}
    for c, y in problem.record.channels.items():
        e = pred[c] - y
        rms[c] = float(np.sqrt(np.mean(e * e)))
        ss = float(np.sum((y - y.mean()) ** 2))
        r2[c] = 1.0 - float(e @ e) / ss
    rss = max(float(r @ r), 1e-300)
    fixed = {k: v for k, v in values.items()
             if k in ("m", "J", "L", "damping", "theta_dot0", "u_dot0", "t0",
                      *system.spring.coefficient_info) and k not in estimates
             and not (k == "damping" and "zeta" in estimates)}
    order = [pm.name for pm in params]
    return Identification(
        model=model, estimates=_rename(estimates), stderr=_rename(stderr),
        interval95=_rename(interval), fixed=fixed,
        correlation=([("damping" if k == "zeta" else k) for k in order], corr),
        rms=rms, r2=r2, aic=n * math.log(rss / n) + 2 * p,
        bic=n * math.log(rss / n) + p * math.log(n), n_samples=n,
        n_simulations=problem.n, seconds=0.0, warnings=warnings, system=system,
        theta_dot0=values["theta_dot0"], u_dot0=values["u_dot0"], t0=values["t0"],
        fitted=pred, t=problem.record.t)


def _rename(d: dict) -> dict:
    """The internal ζ keyed as ``zeta`` after ``damping`` (c), as reported."""
    out = {}
    for k, v in d.items():
        if k == "zeta":
            out["damping"] = d.get("damping_c")
            out["zeta"] = v
        elif k != "damping_c":
            out[k] = v
    return out


def _damping_coefficient(problem, x, cov, q, system, estimates, stderr, interval):
    """c = ζ √(2 k J)/L [N·s/m] and its standard error by the delta method (no
    simulation: the gradient of the map from the fitted parameters)."""
    c = system.damping
    grad = np.zeros(x.size)
    for j in range(x.size):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp = x.copy()
        xp[j] += h
        grad[j] = (problem.system(problem.values(xp)).damping - c) / h
    used = np.flatnonzero(grad != 0)
    sub = cov[np.ix_(used, used)]
    var = float(grad[used] @ sub @ grad[used]) if used.size else math.nan
    ok = stderr["zeta"] is not None and math.isfinite(var)
    estimates["damping_c"] = float(c)
    stderr["damping_c"] = math.sqrt(max(var, 0.0)) if ok else None
    interval["damping_c"] = ((max(c - q * stderr["damping_c"], 0.0),
                              c + q * stderr["damping_c"]) if ok else None)
