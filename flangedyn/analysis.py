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
from .system import ZONE_NAMES, ZONE_SPRINGS, State, System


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
    """A dominant frequency, or ``None`` with the reason (``reason`` may also hold
    a note on how a found frequency was read, e.g. from a re-sampled run)."""

    frequency_hz: float | None
    reason: str = ""


#: output instants per period of the fastest motion a dominant frequency is read at
SAMPLES_PER_PERIOD = 20
#: the most output instants a re-sampling for frequencies takes (`frequency_sampling`):
#: at the cap the re-run and its zero-padded FFTs (at most 2**21 points) peak at ~42 MB
#: (tracemalloc), ~15 MB kept while the run lives, 0.3-0.5 s on a loaded core (fig22 /
#: fig17 over 340 s); beyond it the frequency is None with a note
MAX_FREQUENCY_POINTS = 2**18


def dominant_frequency(t: np.ndarray, x: np.ndarray, *, min_cycles: float = 2.0,
                       rel_floor: float = 1e-9, scale: float | None = None,
                       max_frequency_hz: float | None = None) -> Peak:
    """Dominant frequency of a sampled signal [Hz].

    A Hann-windowed FFT (zero-padded 8×) whose highest non-DC peak is refined by
    Gaussian (log-parabolic) interpolation. Honest on short or flat records:
    returns ``None`` when the signal does not move (peak-to-peak below
    ``rel_floor`` of ``scale``, by default of its own magnitude), when the
    record holds fewer than ``min_cycles`` periods of the peak, or when it has
    fewer than 8 samples.

    Honest on coarse records too. A sampling coarser than the motion aliases it
    (a 34 Hz motion sampled 20 times a second reads as 6 Hz), and the samples
    alone cannot tell: pass ``max_frequency_hz``, the highest frequency the signal
    can hold, and a record with fewer than `SAMPLES_PER_PERIOD` samples per period
    of it gives None with the reason. For a run, `dominant_frequencies` (or
    `resolved_frequency`) reads the frequencies from a sampling that resolves the
    motion (the output if it does, else a re-run), up to an escape only.
    """
    t = np.asarray(t, dtype=float)
    if max_frequency_hz is not None and t.size >= 2:
        dt = (t[-1] - t[0]) / (t.size - 1)
        per = 1.0 / (dt * max_frequency_hz) if dt > 0 and max_frequency_hz > 0 else math.inf
        if per < SAMPLES_PER_PERIOD * (1 - 1e-9):
            return Peak(None, f"sampling too coarse: {per:.3g} samples per period of "
                              f"the fastest motion ({max_frequency_hz:.4g} Hz), fewer than "
                              f"the {SAMPLES_PER_PERIOD} a frequency needs (aliasing)")
    return _peak(t, x, min_cycles=min_cycles, rel_floor=rel_floor, scale=scale)


def _peak(t, x, *, min_cycles: float = 2.0, rel_floor: float = 1e-9,
          scale: float | None = None) -> Peak:
    """`dominant_frequency` of the samples as they are."""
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


def highest_frequency_hz(system: System, initial: State | None = None, *,
                         method: str | None = None) -> float:
    """The highest frequency a motion of ``system`` from ``initial`` can have [Hz]:
    the largest of the zones' natural frequencies (`zone_modes`) and
    `flangedyn.simulate.estimate_cost`'s bound (for a polynomial law: from the
    stiffest tangent the motion's energy can reach)."""
    from .simulate import estimate_cost
    f = max(max(m.frequencies_hz) for m in zone_modes(system).values())
    try:
        f = max(f, estimate_cost(system, 1.0, 2, initial, method=method).frequency_hz)
    except ValueError:   # no such solver for this system: the zones' figure alone
        pass
    return float(f)


@dataclass(frozen=True)
class FrequencySampling:
    """A sampling of a run's motion fine enough for its frequencies
    (`frequency_sampling`).

    ``t`` [s] and ``arrays`` (name -> samples, the `Result` output names) cover the
    motion from 0 to ``t_span`` (to the escape for an escaped run); both None when
    it would need more than the cap, ``note`` then saying why. ``resampled``: read
    from a re-run (``n`` instants) rather than from the output.
    ``highest_frequency_hz``: the fastest motion it resolves (`highest_frequency_hz`),
    ``samples_per_period`` of it.
    """

    t: np.ndarray | None
    arrays: dict | None
    resampled: bool
    n: int
    t_span: float
    highest_frequency_hz: float
    samples_per_period: float
    note: str


def frequency_sampling(result: Result, *, samples_per_period: int = SAMPLES_PER_PERIOD,
                       max_points: int = MAX_FREQUENCY_POINTS) -> FrequencySampling:
    """The motion of ``result`` sampled finely enough to read its frequencies.

    The output itself when it holds at least ``samples_per_period`` instants per
    period of the fastest motion (`highest_frequency_hz`); otherwise the same run
    computed again (same solver and tolerance) at that many, if that is at most
    ``max_points`` (`MAX_FREQUENCY_POINTS`: bounded cost and memory); otherwise
    nothing, with a note. For an escaped run only the motion up to `Result.t_escape`
    counts.
    """
    return _frequency_sampling(result, samples_per_period, max_points)


def _frequency_sampling(result, samples, max_points) -> FrequencySampling:
    from .simulate import simulate
    from .solvers import SOLVERS
    names = ("u", "theta", "u_dot", "theta_dot", "delta1", "delta2")
    t = result.t
    n = t.size if result.escape_index is None else result.escape_index
    method = result.solver if result.solver in SOLVERS else None
    f_top = highest_frequency_hz(result.system, result.initial, method=method)
    span = float(t[n - 1] - t[0]) if n >= 2 else 0.0
    before = " before the escape" if n < t.size else ""

    def own(note=""):
        per = span / (n - 1) if n >= 2 else 0.0
        spp = 1.0 / (per * f_top) if per > 0 and f_top > 0 else math.inf
        return FrequencySampling(t[:n], {k: getattr(result, k)[:n] for k in names}, False,
                                 n, span, f_top, spp, note)

    if n < 2 or span <= 0 or f_top <= 0 or not math.isfinite(f_top):
        return own()
    per_period = (n - 1) / (span * f_top)
    if per_period >= samples * (1 - 1e-9):
        return own()
    need = math.ceil(samples * f_top * span) + 1
    if need > max_points:
        total = math.ceil(samples * f_top * result.t_requested) + 1
        return FrequencySampling(
            None, None, False, need, span, f_top, per_period,
            f"not computed: the output ({n} instants over {span:.4g} s{before}) has "
            f"{per_period:.2g} per period of the fastest motion ({f_top:.4g} Hz) and "
            f"would alias it; resolving it ({samples} per period) needs {need} instants, "
            f"over the cap of {max_points}: raise n_points to at least {total} or shorten "
            "t_end")
    from .limits import MAX_STEPS, MAX_SWITCHES
    rtol = result.stats.get("rtol")
    # the budgets the run itself needed (it may have been given more than the defaults)
    n_sw = len(result.switches) + len(result.switches_after_escape)
    budget = {"max_switches": max(MAX_SWITCHES, 2 * n_sw + 16),
              "max_steps": max(MAX_STEPS, 2 * int(result.stats.get("steps", 0)) + 16)}
    try:
        r = simulate(result.system, result.initial, t_end=span, n_points=need, rtol=rtol,
                     method=method, **budget)
    except ValueError as e:
        return FrequencySampling(None, None, False, need, span, f_top, per_period,
                                 f"not computed: the output would alias the motion and "
                                 f"re-running it failed: {e}")
    m = r.t.size if r.escape_index is None else r.escape_index
    return FrequencySampling(
        r.t[:m], {k: getattr(r, k)[:m] for k in names}, True, m, span, f_top,
        (need - 1) / (span * f_top),
        f"read from a re-run sampled at {need} instants ({samples} per period of the "
        f"fastest motion, {f_top:.4g} Hz): the output's {n} would alias it")


def resolved_frequency(result: Result, name: str = "u", *, min_cycles: float = 2.0,
                       rel_floor: float = 1e-9, scale: float | None = None,
                       samples_per_period: int = SAMPLES_PER_PERIOD,
                       max_points: int = MAX_FREQUENCY_POINTS,
                       sampling: FrequencySampling | None = None) -> Peak:
    """Dominant frequency [Hz] of the coordinate ``name`` ("u", "theta", "u_dot",
    "theta_dot", "delta1", "delta2") of a run, read (`dominant_frequency`'s FFT)
    from `frequency_sampling`: never from an output too coarse for the motion,
    never past an escape. None with the reason when the resolving sampling is over
    ``max_points``; a found frequency read from a re-run says so in ``reason``.
    ``sampling``: a `frequency_sampling` of ``result`` already made."""
    fs = sampling if sampling is not None else frequency_sampling(
        result, samples_per_period=samples_per_period, max_points=max_points)
    if fs.t is None:
        return Peak(None, fs.note)
    if name not in fs.arrays:
        raise ValueError(f"name must be one of {', '.join(fs.arrays)}, got {name!r}")
    p = _peak(fs.t, fs.arrays[name], min_cycles=min_cycles, rel_floor=rel_floor, scale=scale)
    if p.frequency_hz is not None and fs.note:
        return Peak(p.frequency_hz, fs.note)
    return p


def dominant_frequencies(result: Result, *, scale: float | None = None,
                         **kw) -> dict[str, Peak]:
    """``{"u": Peak, "theta": Peak}`` of a run (`resolved_frequency`, from one
    `frequency_sampling`: a re-run, when needed, is made once), with the
    summary's "no motion" scale: the larger spring amplitude (divided by L for θ)
    up to the escape, unless ``scale`` is given."""
    if scale is None:
        i = result.escape_index
        d1, d2 = result.delta1[:i], result.delta2[:i]
        scale = max(np.max(np.abs(d1), initial=0.0), np.max(np.abs(d2), initial=0.0), 1e-300)
    fs = frequency_sampling(result, **{k: kw.pop(k) for k in ("samples_per_period",
                                                               "max_points") if k in kw})
    return {"u": resolved_frequency(result, "u", scale=scale, sampling=fs, **kw),
            "theta": resolved_frequency(result, "theta", scale=scale / result.system.L,
                                        sampling=fs, **kw)}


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
