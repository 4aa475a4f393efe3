"""What the article reads off a response (model.md §5).

Natural frequencies and mode shapes of each zone, zones visited, dominant axial
and transverse frequencies, the amplitude spectrum, maximum amplitudes, the
energy error and the predictability horizon (`flangedyn.dynamics`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .dynamics import DEFAULT_REL_PERTURBATION, DEFAULT_THRESHOLD, separation
from .result import Result
from .springs import Bilinear
from .system import ZONE_NAMES, ZONE_SPRINGS, System


@dataclass(frozen=True)
class ZoneModes:
    """Natural frequencies [Hz] (ascending) and mode shapes of one zone.

    ``shapes[:, j]`` is mode j in (u [m], θ [rad]) scaled so that its largest of
    (|u|, |Lθ|) is 1. ``linearised`` is true for polynomial springs, whose modes
    are those of the small motion about δ = 0 (the same in every zone).
    """

    zone: int
    k1: float
    k2: float
    frequencies_hz: tuple[float, float]
    shapes: np.ndarray
    linearised: bool


def zone_modes(system: System) -> dict[int, ZoneModes]:
    """Modes of ``K_z φ = ω² M φ`` for each zone I-IV (Eqs. 34, 39-40, 44-45, 48)."""
    spring = system.spring
    if isinstance(spring, Bilinear):
        kt, kc, lin = spring.a, spring.b, False
    else:
        k0 = float(spring.tangent(0.0, system.formulation))
        kt = kc = k0
        lin = not (spring.name == "linear")
    out = {}
    for z, (t1, t2) in ZONE_SPRINGS.items():
        k1 = kt if t1 else kc
        k2 = kt if t2 else kc
        w2, vec = system.modes(k1, k2)
        scale = np.maximum(np.abs(vec[0]), np.abs(vec[1]) * system.L)
        vec = vec / scale
        # a deterministic sign: the larger component positive
        for j in range(2):
            big = 0 if abs(vec[0, j]) >= abs(vec[1, j]) * system.L else 1
            if vec[big, j] < 0:
                vec[:, j] = -vec[:, j]
        f = tuple(float(math.sqrt(max(w, 0.0)) / (2 * math.pi)) for w in w2)
        out[z] = ZoneModes(z, k1, k2, f, vec, lin)
    return out


def natural_frequencies_hz(system: System) -> dict[str, list[float]]:
    """Zone name ("I" … "IV") -> its two natural frequencies [Hz], ascending
    (`zone_modes`; for polynomial springs those of the small motion about δ = 0)."""
    return {ZONE_NAMES[z]: list(m.frequencies_hz) for z, m in zone_modes(system).items()}


@dataclass(frozen=True)
class Peak:
    """A dominant frequency, or ``None`` with the reason."""

    frequency_hz: float | None
    reason: str = ""


def dominant_frequency(t: np.ndarray, x: np.ndarray, *, min_cycles: float = 2.0,
                       rel_floor: float = 1e-9, scale: float | None = None) -> Peak:
    """Dominant frequency of a sampled signal [Hz].

    A Hann-windowed FFT (zero-padded 8×) whose highest non-DC peak is refined by
    Gaussian (log-parabolic) interpolation. Honest on short or flat records:
    returns ``None`` when the signal does not move (peak-to-peak below
    ``rel_floor`` of ``scale``, by default of its own magnitude), when the
    record holds fewer than ``min_cycles`` periods of the peak, or when it has
    fewer than 8 samples.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    n = x.size
    if n < 8 or not np.all(np.isfinite(x)):
        return Peak(None, "too few (finite) samples")
    span = t[-1] - t[0]
    ref = scale if scale is not None else max(np.max(np.abs(x)), 1e-300)
    if np.ptp(x) <= rel_floor * ref or np.ptp(x) == 0:
        return Peak(None, "no motion")
    dt = span / (n - 1)
    y = (x - x.mean()) * np.hanning(n)
    nfft = 8 * (1 << int(math.ceil(math.log2(n))))
    spec = np.abs(np.fft.rfft(y, nfft))
    spec[0] = 0.0
    i = int(np.argmax(spec[1:-1])) + 1
    a, b, c = (np.log(max(v, 1e-300)) for v in spec[i - 1:i + 2])
    denom = a - 2 * b + c
    shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
    f = (i + shift) / (nfft * dt)
    if f * span < min_cycles:
        return Peak(None, f"record too short: {f * span:.2g} cycles of the peak")
    return Peak(float(f), "")


@dataclass(frozen=True)
class Spectrum:
    """Single-sided amplitude spectrum of u and θ (`spectrum`).

    Attributes
    ----------
    frequency_hz : ndarray, shape (k,)
        Bin frequencies [Hz], 0 … the Nyquist frequency.
    u_m, theta_rad : ndarray, shape (k,)
        Amplitude at each bin [m], [rad]: a sinusoid ``A sin(2πft)`` with f on a
        bin shows as A there (between bins as up to 15 % less: the Hann window's
        scalloping). The mean is removed first (bin 0 is 0).
    u_mean_m, theta_mean_rad : float
        The means [m], [rad] (a polynomial law's drift toward compression).
    resolution_hz : float
        ``1 / (n Δt)``, the record's own resolution (the bins are ``pad`` times
        closer).
    natural_frequencies_hz : dict
        Zone name -> its two natural frequencies [Hz] (`natural_frequencies_hz`),
        to mark on the plot.
    """

    frequency_hz: np.ndarray
    u_m: np.ndarray
    theta_rad: np.ndarray
    u_mean_m: float
    theta_mean_rad: float
    resolution_hz: float
    natural_frequencies_hz: dict

    def as_dict(self) -> dict:
        return {"frequency_hz": self.frequency_hz.tolist(), "u_m": self.u_m.tolist(),
                "theta_rad": self.theta_rad.tolist(), "u_mean_m": self.u_mean_m,
                "theta_mean_rad": self.theta_mean_rad, "resolution_hz": self.resolution_hz,
                "natural_frequencies_hz": self.natural_frequencies_hz}


def spectrum(result: Result, *, pad: int = 1) -> Spectrum:
    """Amplitude spectrum of u and θ, with the zones' natural frequencies.

    A Hann-windowed FFT of the mean-removed output, scaled by ``2 / Σw`` so that
    a sinusoid's amplitude reads directly [m], [rad]; ``pad`` (1-16) zero-pads
    the record that many times for a smoother curve (the resolution stays
    ``1/(n Δt)``). The output must be the even grid `flangedyn.simulate` gives,
    with at least 8 instants.
    """
    from numbers import Integral
    if isinstance(pad, bool) or not isinstance(pad, Integral) or not 1 <= pad <= 16:
        raise ValueError(f"pad must be an integer from 1 to 16, got {pad!r}")
    t = np.asarray(result.t, dtype=float)
    n = t.size
    if n < 8:
        raise ValueError(f"a spectrum needs at least 8 output instants, got {n}")
    dt = (t[-1] - t[0]) / (n - 1)
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=0):
        raise ValueError("a spectrum needs evenly spaced output instants")
    w = np.hanning(n)
    nfft = int(pad) * n
    freq = np.fft.rfftfreq(nfft, dt)

    def amp(x):
        x = np.asarray(x, dtype=float)
        mean = float(np.mean(x))
        a = np.abs(np.fft.rfft((x - mean) * w, nfft)) * (2.0 / w.sum())
        a[0] = 0.0
        return a, mean

    au, mu = amp(result.u)
    at, mt = amp(result.theta)
    return Spectrum(freq, au, at, mu, mt, 1.0 / (n * dt), natural_frequencies_hz(result.system))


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
    """
    s = result.system
    L = s.L
    amp_scale = max(np.max(np.abs(result.delta1), initial=0.0),
                    np.max(np.abs(result.delta2), initial=0.0), 1e-300)
    fu = dominant_frequency(result.t, result.u, scale=amp_scale)
    fth = dominant_frequency(result.t, result.theta, scale=amp_scale / L)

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
