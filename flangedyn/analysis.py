"""What the article reads off a response (model.md §5).

Natural frequencies and mode shapes of each zone, zones visited, dominant axial
and transverse frequencies, the amplitude spectrum, maximum amplitudes, the
energy error and the predictability horizon (`flangedyn.dynamics`).
"""

from __future__ import annotations

import math

import numpy as np

from .dynamics.frequencies import (MAX_FREQUENCY_POINTS, FrequencySampling, dominant_frequencies,
                                   frequency_sampling, highest_frequency_hz, resolved_frequency)
from .dynamics.modes import ZoneModes, natural_frequencies_hz, zone_modes
from .dynamics.predictability import DEFAULT_REL_PERTURBATION, DEFAULT_THRESHOLD, separation
from .dynamics.spectral import SAMPLES_PER_PERIOD, Peak, Spectrum, dominant_frequency, spectrum
from .result import Result
from .system import ZONE_NAMES

__all__ = [
    "json_safe", "predictability", "summary",
    # read off a run, kept in flangedyn.dynamics: importable from here too
    "MAX_FREQUENCY_POINTS", "FrequencySampling", "dominant_frequencies", "frequency_sampling",
    "highest_frequency_hz", "resolved_frequency", "ZoneModes", "natural_frequencies_hz",
    "zone_modes", "SAMPLES_PER_PERIOD", "Peak", "Spectrum", "dominant_frequency", "spectrum",
]


def json_safe(x):
    """A copy of nested dicts/lists with non-finite floats as None (strict JSON)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    return x


def predictability(result: Result, *,
                   rel_perturbation: float = DEFAULT_REL_PERTURBATION,
                   threshold: float = DEFAULT_THRESHOLD) -> dict:
    """The predictability horizon of a computed run (`flangedyn.dynamics`), reusing
    ``result`` as the reference: costs one more simulation of the same length.

    Returns ``{"horizon_s": float | None, "rel_perturbation", "threshold",
    "max_separation", "note"}``; ``horizon_s`` is None when the two runs stay
    closer than ``threshold`` of the amplitude over the whole run.
    """
    out = {"horizon_s": None, "rel_perturbation": rel_perturbation, "threshold": threshold,
           "max_separation": None}
    t = result.t
    if t.size < 2:
        out["note"] = "not computed: fewer than two output instants"
        return out
    n_points = int(round(result.t_requested / (t[1] - t[0]))) + 1
    try:
        sep = separation(result.system, result.initial, result.t_requested,
                         rel_perturbation=rel_perturbation, n_points=n_points,
                         reference=result, rtol=result.stats.get("rtol"),
                         method=result.solver)
    except ValueError as e:  # e.g. a run not on the simulate grid: report, never fail
        out["note"] = f"not computed: {e}"
        return out
    h = sep.first_time_above(threshold)
    out["horizon_s"] = h
    out["max_separation"] = float(np.max(sep.distance))
    change = f"a {rel_perturbation:.0e} relative change of the initial state (all four components)"
    if h is None:
        span = "the run" if result.ok else f"the computed motion (to t = {t[-1]:.4g} s)"
        out["note"] = (f"stays predictable over {span}: {change} stays below "
                       f"{threshold:.0%} of the amplitude (at most {out['max_separation']:.1e})")
    else:
        out["note"] = (f"predictable for ~{h:.2g} s; after that the trajectory is only "
                       f"statistically meaningful ({change} grows to {threshold:.0%} of the "
                       "amplitude by then)")
    return out


def summary(result: Result, *, predictability_horizon: bool = True) -> dict:
    """Everything the CLI's ``--json`` and the dashboard's summary report.

    Energy: ``energy_drift_over_E0`` = max|E − E0| / |E0| (the headline figure,
    literal), beside ``energy0_J``, ``energy_scale_J`` and ``energy_drift_over_scale``
    = max|E − E0| / energy_scale_J (``energy_drift`` is the same number under its
    older name). ``predictability_horizon_s``: see `predictability`; with
    ``predictability_horizon=False`` it is not computed (None, and the
    ``predictability`` entry says so), which saves one simulation.

    ``dominant_frequency_hz`` (u, θ): `dominant_frequencies`, read from a sampling
    that resolves the motion (a re-run when the output is too coarse for it, at most
    `MAX_FREQUENCY_POINTS` instants) and up to an escape; None beyond the cap, with
    ``dominant_frequency_note`` saying why (the note also says when a frequency was
    read from a re-run). ``zones_visited`` and ``switches`` stop at an escape
    (`Result.t_escape`).
    """
    s = result.system
    peaks = dominant_frequencies(result)
    fu, fth = peaks["u"], peaks["theta"]

    def mx(a):
        return float(np.max(np.abs(a))) if a.size else None

    if predictability_horizon:
        pred = predictability(result)
    else:
        pred = {"horizon_s": None, "rel_perturbation": None, "threshold": None,
                "max_separation": None, "note": "not computed"}
    return {
        "status": result.status,
        "message": result.message,
        "solver": result.solver,
        "solve_seconds": result.solve_seconds,
        "t_stop": result.t_stop,
        # the instant a spring passed its potential barrier (an escape), else None
        "t_escape": result.stats.get("t_escape") if result.status == "escaped" else None,
        "energy_drift_over_E0": result.energy_drift_over_e0,
        "energy0_J": result.energy0,
        "energy_scale_J": result.energy_scale,
        "energy_drift_over_scale": result.energy_drift,
        "energy_drift": result.energy_drift,
        "damping_Ns_per_m": s.damping,
        "energy_balance_error": result.energy_balance_error,
        "damper_work_J": float(result.damper_work[-1]) if result.t.size else 0.0,
        "zones_visited": [ZONE_NAMES[z] for z in result.zones_visited],
        "switches": [sw.as_dict() for sw in result.switches],
        "dominant_frequency_hz": {"u": fu.frequency_hz, "theta": fth.frequency_hz},
        "dominant_frequency_note": {"u": fu.reason, "theta": fth.reason},
        "natural_frequencies_hz": natural_frequencies_hz(s),
        "coupling_mL2_over_J": s.coupling,
        "uncoupled": s.is_uncoupled,
        "max_abs": {"u": mx(result.u), "theta": mx(result.theta),
                    "delta1": mx(result.delta1), "delta2": mx(result.delta2)},
        "predictability_horizon_s": pred["horizon_s"],
        "predictability": pred,
    }
