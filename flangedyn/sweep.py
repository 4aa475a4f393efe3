"""Parameter studies: one or two parameters varied over a base case (issue: sweeps).

``sweep(base, [Vary("L", ...), Vary("theta_dot0", ...)])`` runs every combination
and returns a `SweepTable`, one row per run, in a fixed order (the first parameter
varies slowest) whichever way it ran: serially, on local processes (the default,
all cores, kernels warmed in each worker) or on a Dask cluster (a
``dask.distributed.Client`` or a scheduler address). A run that fails or escapes
is a row with its status; it never ends the sweep.
"""

from __future__ import annotations

import csv
import math
import os
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .analysis import dominant_frequencies
from .executor import SCHEDULER_TIMEOUT, run_chunks  # noqa: F401  (sweep.SCHEDULER_TIMEOUT)
from .limits import MAX_SWEEP_RUNS
from .params import build
from .simulate import (
    RESULT_BYTES_PER_POINT,
    SPECTRUM_BYTES_PER_POINT,
    simulate,
    switch_memory,
)
from .springs import FORMULATIONS, SPRING_MODELS
from .system import ZONE_NAMES

NUMERIC = ("m", "J", "L", "u0", "theta0", "u_dot0", "theta_dot0", "a", "b", "c", "damping")
VARIABLE = NUMERIC + ("formulation", "model")
#: bytes a run's entry in the sweep costs this process (its parameters in the grid,
#: its row of metrics, the table's row): ~1.3-1.5 kB measured with tracemalloc
ROW_BYTES = 2000
METRICS = ("f_u_hz", "f_theta_hz", "zones_visited", "axial_ratio", "switches",
           "energy_drift", "status")
UNITS = {"m": "kg", "J": "kg·m²", "L": "m", "u0": "m", "theta0": "rad", "u_dot0": "m/s",
         "theta_dot0": "rad/s", "damping": "N·s/m", "a": "SI", "b": "SI", "c": "SI", "f_u_hz": "Hz",
         "f_theta_hz": "Hz", "axial_ratio": "", "switches": "", "energy_drift": ""}


@dataclass(frozen=True)
class Vary:
    """A parameter and the values it takes."""

    name: str
    values: tuple

    def __post_init__(self):
        if self.name not in VARIABLE:
            raise ValueError(f"vary: parameter must be one of {', '.join(VARIABLE)}, "
                             f"got {self.name!r}")
        if len(self.values) == 0:
            raise ValueError(f"vary {self.name}: no values")
        if self.name in NUMERIC:
            vals = tuple(float(v) for v in self.values)
            bad = [v for v in vals if not math.isfinite(v)]
            if bad:
                raise ValueError(f"vary {self.name}: values must be finite, got {bad[0]!r}")
        else:
            allowed = FORMULATIONS if self.name == "formulation" else tuple(SPRING_MODELS)
            vals = tuple(str(v) for v in self.values)
            bad = [v for v in vals if v not in allowed]
            if bad:
                raise ValueError(f"vary {self.name}: must be among {', '.join(allowed)}, "
                                 f"got {bad[0]!r}")
        object.__setattr__(self, "values", vals)

    @classmethod
    def parse(cls, text: str) -> Vary:
        """``NAME=START:STOP:COUNT`` (COUNT values, both ends included) or
        ``NAME=v1,v2,...``."""
        name, sep, spec = text.partition("=")
        name = name.strip()
        if not sep or not spec.strip():
            raise ValueError(f"--vary must look like NAME=START:STOP:COUNT or NAME=v1,v2; "
                             f"got {text!r}")
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError(f"--vary {name}: a range is START:STOP:COUNT, got {spec!r}")
            try:
                start, stop = float(parts[0]), float(parts[1])
                count = int(parts[2])
            except ValueError:
                raise ValueError(f"--vary {name}: START:STOP:COUNT must be numbers, "
                                 f"got {spec!r}") from None
            if not 1 <= count <= MAX_SWEEP_RUNS:  # before the values are built
                raise ValueError(f"--vary {name}: COUNT must be from 1 to {MAX_SWEEP_RUNS}, "
                                 f"got {count}")
            return cls(name, tuple(np.linspace(start, stop, count)))
        items = [s.strip() for s in spec.split(",") if s.strip()]
        if name in NUMERIC:
            try:
                values = tuple(float(s) for s in items)
            except ValueError:
                raise ValueError(f"--vary {name}: values must be numbers, got {spec!r}") from None
            return cls(name, values)
        return cls(name, tuple(items))


@dataclass
class SweepTable:
    """One row per run: the varied values, then the metrics (`METRICS`)."""

    varied: tuple[str, ...]
    rows: list[dict]

    @property
    def columns(self) -> tuple[str, ...]:
        return (*self.varied, *METRICS)

    def column(self, name: str) -> np.ndarray:
        return np.array([r[name] for r in self.rows])

    def to_csv(self, path_or_buffer) -> None:
        close = False
        if isinstance(path_or_buffer, (str, os.PathLike)):
            path_or_buffer = open(path_or_buffer, "w", newline="")
            close = True
        try:
            w = csv.writer(path_or_buffer)
            w.writerow(self.columns)
            for r in self.rows:
                w.writerow([_fmt(r[c]) for c in self.columns])
        finally:
            if close:
                path_or_buffer.close()


def _fmt(v):
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return v


def run_case(params: dict, t_end: float, n_points: int) -> dict:
    """Simulate one parameter set and reduce it to the sweep metrics."""
    row = dict.fromkeys(METRICS, float("nan"))
    row.update(zones_visited="", switches=0)
    try:
        system, state = build(params)
        res = simulate(system, state, t_end=t_end, n_points=n_points)
    except (ValueError, KeyError) as e:
        row["status"] = f"invalid: {e}"
        return row
    scale = max(np.max(np.abs(res.delta1), initial=0.0), np.max(np.abs(res.delta2), initial=0.0),
                1e-300)
    # read from a sampling that resolves the motion (a re-run when the output is
    # too coarse: it would alias), up to an escape
    peaks = dominant_frequencies(res, scale=scale)
    fu, ft = peaks["u"].frequency_hz, peaks["theta"].frequency_hz
    lt = system.L * np.max(np.abs(res.theta), initial=0.0)
    mu = np.max(np.abs(res.u), initial=0.0)
    row.update(
        f_u_hz=float("nan") if fu is None else fu,
        f_theta_hz=float("nan") if ft is None else ft,
        zones_visited="-".join(ZONE_NAMES[z] for z in res.zones_visited),
        axial_ratio=float(mu / lt) if lt > 0 else (float("inf") if mu > 0 else float("nan")),
        switches=len(res.switches), energy_drift=res.energy_drift, status=res.status)
    return row


def _run_chunk(cases, t_end, n_points):
    return [run_case(c, t_end, n_points) for c in cases]


def check_grid(vary: Sequence[Vary], what: str = "the number of values varied") -> int:
    """The number of runs of the grid of ``vary`` (the product of its value counts),
    checked against `MAX_SWEEP_RUNS` before any case is built (ValueError naming
    ``what`` to lower)."""
    counts = [len(v.values) for v in vary]
    runs = math.prod(counts)
    if runs > MAX_SWEEP_RUNS:
        raise ValueError(f"the grid has {runs:.3g} runs ({' × '.join(map(str, counts))}), "
                         f"over this limit of {MAX_SWEEP_RUNS}: lower {what}")
    return runs


def frequency_memory(cost, t_end: float) -> tuple[int, int]:
    """Bytes that reading a run's dominant frequencies (`analysis.dominant_frequency`
    of its own arrays, as `run_case` and the CLI's summary do) adds to its Result,
    as ``(by the points, fixed)``: the FFT of the output, and the re-run at
    `analysis.SAMPLES_PER_PERIOD` instants a period of the fastest motion (kept
    while the Result lives) that replaces it when the output would alias the
    motion, unless that needs more than `analysis.MAX_FREQUENCY_POINTS`. Both are
    counted (lowering the points can bring the re-run in), the re-run as the most
    any duration up to ``t_end`` needs (a shorter run can need it when this one is
    too long to), so that a lower duration or fewer points never need more."""
    from .analysis import MAX_FREQUENCY_POINTS, SAMPLES_PER_PERIOD
    n, f = cost.points, cost.frequency_hz
    spectra = SPECTRUM_BYTES_PER_POINT * n
    rerun = 0
    if t_end > 0 and 0 < f < math.inf:
        need = min(math.ceil(SAMPLES_PER_PERIOD * f * t_end) + 1, MAX_FREQUENCY_POINTS)
        t_rerun = min(t_end, (need - 1) / (SAMPLES_PER_PERIOD * f))
        peak_per_point = cost.point_bytes / max(n, 1)
        nfft = 8 * (1 << math.ceil(math.log2(need)))   # dominant_frequency's FFT
        cap, per_switch = switch_memory(int(4 * f * t_rerun) + 4, f, t_rerun)
        rerun = int(max(peak_per_point * need, RESULT_BYTES_PER_POINT * need
                        + SPECTRUM_BYTES_PER_POINT / 16 * nfft) + cap + per_switch)
    return int(spectra), rerun


def sweep_memory(cost, runs: int, workers: int | None = None, client=None,
                 t_end: float = 0.0) -> int:
    """Estimated peak memory [bytes] of a sweep's data on this machine, from one
    run's `flangedyn.estimate_cost`: each local worker holds one run at a time (its
    solve, or its Result and the spectra of the metrics), and this process the grid
    and the table (`ROW_BYTES` a run). On a Dask cluster the runs are the cluster's.
    ``t_end`` [s], the runs' duration, for the frequencies' re-run
    (`frequency_memory`)."""
    per_run = max(cost.memory_bytes, cost.result_bytes + sum(frequency_memory(cost, t_end)))
    workers = (os.cpu_count() or 1) if workers is None else workers
    local = 0 if client is not None else min(max(1, workers), runs)
    return local * per_run + runs * ROW_BYTES


def _grid(base: dict, vary: Sequence[Vary]) -> list[dict]:
    cases = [{}]
    for v in vary:
        cases = [{**c, v.name: x} for c in cases for x in v.values]
    out = []
    for c in cases:
        p = {**base, **c}
        if "model" in c and c["model"] != base.get("model"):
            # another law: its own (article) coefficients unless varied too
            defaults = SPRING_MODELS[c["model"]]().coefficients
            for k in "abc":
                if k not in c:
                    p[k] = defaults.get(k)
        out.append(p)
    return out


def sweep(base: dict, vary: Sequence[Vary], *, t_end: float | None = None,
          n_points: int = 2001, workers: int | None = None, client=None,
          chunk_size: int | None = None,
          progress: Callable[[int, int], None] | None = None,
          cancel: threading.Event | None = None, nice: int = 0) -> SweepTable:
    """Run the grid of ``vary`` over ``base``.

    Parameters
    ----------
    base : dict
        Simulate parameters in snake case: model, a, b, c, m, J, L, u0, theta0,
        u_dot0, theta_dot0, formulation (and optionally t_end), e.g. from
        ``Preset.parameters()``.
    vary : one or two `Vary`
    workers : int, optional
        Local processes; default all cores; 0 or 1 runs in this process.
    client : dask.distributed.Client or str, optional
        Run on this Dask cluster (a client or a scheduler address) instead.
    progress : callable(done, total), optional
    cancel : threading.Event, optional
        Set it to stop: pending runs are dropped and marked ``cancelled``.
    nice : int
        Lower the local worker processes' priority by this much (the dashboard
        does, so a study never starves the sessions it is served beside).
    """
    vary = list(vary)
    if not 1 <= len(vary) <= 2:
        raise ValueError(f"vary one or two parameters, got {len(vary)}")
    names = [v.name for v in vary]
    if len(set(names)) != len(names):
        raise ValueError(f"vary each parameter once, got {names}")
    t_end = float(t_end if t_end is not None else base.get("t_end", 1.0))
    check_grid(vary)
    cases = _grid(base, vary)
    total = len(cases)
    workers = (os.cpu_count() or 1) if workers is None else workers
    if chunk_size is None:
        n_exec = workers if client is None else 8
        chunk_size = max(1, min(200, total // max(1, 4 * n_exec)))
    # serially, on local worker processes (from a fork server, warm, niced) or on a
    # Dask cluster: flangedyn.executor
    results = run_chunks(_run_chunk, cases, chunk_size, t_end, n_points, workers=workers,
                         client=client, nice=nice, progress=progress, cancel=cancel)
    rows = []
    for c, r in zip(cases, results):
        if r is None:
            r = dict.fromkeys(METRICS, float("nan"))
            r.update(zones_visited="", switches=0, status="cancelled")
        rows.append({**{n: c[n] for n in names}, **r})
    return SweepTable(tuple(names), rows)


# ---- ratios swept through the parameter they set --------------------------------

class Derived(NamedTuple):
    """A swept ratio that is not a parameter itself: the parameter it sets, how
    (``to(value, base)``), and the parameters it depends on (which cannot vary
    beside it)."""

    label: str
    sets: str
    to: Callable[[float, dict], float]
    depends: tuple[str, ...]


#: the ratios a study can sweep besides `NUMERIC`
DERIVED = {
    "b/a": Derived("k−/k+ = b/a (compression over tension stiffness) [-]", "b",
                   lambda r, p: r * float(p["a"]), ("a", "b")),
    "mL²/J": Derived("mL²/J (1: uncoupled) [-]", "J",
                     lambda r, p: float(p["m"]) * float(p["L"]) ** 2 / r, ("m", "L", "J")),
}


def swept_label(name: str) -> str:
    """The axis label of a swept quantity."""
    if name in DERIVED:
        return DERIVED[name].label
    return f"{name} [{UNITS.get(name, '')}]"


def expand(names: Sequence[str], values: Sequence[Sequence[float]], base: dict) -> list[Vary]:
    """The `Vary` list a sweep runs for the swept ``names`` (ratios of `DERIVED`
    become the parameter they set). ValueError for a ratio beside what it depends on,
    or one that sets a non-positive parameter."""
    out = []
    for name, vals in zip(names, values):
        d = DERIVED.get(name)
        if d is None:
            out.append(Vary(name, tuple(vals)))
            continue
        others = [n for n in names if n != name]
        clash = [n for n in others
                 if n in d.depends or (n in DERIVED and DERIVED[n].sets in d.depends)]
        if clash:
            raise ValueError(f"{name} cannot be varied together with {clash[0]}")
        if d.sets == "b" and base.get("model") != "bilinear":
            raise ValueError("b/a is the bilinear law's stiffness ratio: choose the bilinear "
                             f"model (the current one is {base.get('model')})")
        if any(not (math.isfinite(v) and v > 0) for v in vals):
            raise ValueError(f"{name} must be > 0, got {min(vals):g}")
        out.append(Vary(d.sets, tuple(d.to(float(v), base) for v in vals)))
    return out


def relabel(table, names: Sequence[str], values: Sequence[Sequence[float]]):
    """The sweep ``table`` with each derived ratio as its varied column (the row keeps
    the parameter the ratio set, for `case`)."""
    if not any(n in DERIVED for n in names):
        return table
    grids = [np.asarray(v, dtype=float) for v in values]
    # the first parameter varies slowest (`sweep`'s order)
    idx = np.indices([g.size for g in grids]).reshape(len(grids), -1)
    for k, row in enumerate(table.rows):
        for j, n in enumerate(names):
            if n in DERIVED:
                row[n] = float(grids[j][idx[j, k]])
    table.varied = tuple(names)
    return table


def case(table, i: int) -> dict:
    """The control values that load run ``i`` of ``table`` (a ratio as the parameter
    it set)."""
    row = table.rows[i]
    out = {}
    for n in table.varied:
        d = DERIVED.get(n)
        out[d.sets if d else n] = row[d.sets if d else n]
    return out
