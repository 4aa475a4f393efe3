"""Frequencies read off samples (model.md §5): a dominant frequency by a
Hann-windowed FFT, and the amplitude spectrum of a run's u and θ. A leaf: it
computes from the arrays it is given and runs nothing."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..result import Result
from .modes import natural_frequencies_hz


@dataclass(frozen=True)
class Peak:
    """A dominant frequency, or ``None`` with the reason (``reason`` may also hold
    a note on how a found frequency was read, e.g. from a re-sampled run)."""

    frequency_hz: float | None
    reason: str = ""


#: output instants per period of the fastest motion a dominant frequency is read at
SAMPLES_PER_PERIOD = 20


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
