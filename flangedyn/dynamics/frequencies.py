"""The dominant frequencies of a run, read from a sampling that resolves its motion
(model.md §5): the output when it is fine enough for the fastest motion the run
can have, else the same run computed again at that many instants (bounded)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..result import Result
from ..system import State, System
from .modes import zone_modes
from .spectral import SAMPLES_PER_PERIOD, Peak, _peak


#: the most output instants a re-sampling for frequencies takes (`frequency_sampling`):
#: at the cap the re-run and its zero-padded FFTs (at most 2**21 points) peak at ~42 MB
#: (tracemalloc), ~15 MB kept while the run lives, 0.3-0.5 s on a loaded core (fig22 /
#: fig17 over 340 s); beyond it the frequency is None with a note
MAX_FREQUENCY_POINTS = 2**18


def highest_frequency_hz(system: System, initial: State | None = None, *,
                         method: str | None = None) -> float:
    """The highest frequency a motion of ``system`` from ``initial`` can have [Hz]:
    the largest of the zones' natural frequencies (`zone_modes`) and
    `flangedyn.simulate.estimate_cost`'s bound (for a polynomial law: from the
    stiffest tangent the motion's energy can reach)."""
    from ..simulate import estimate_cost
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
    from ..simulate import simulate
    from ..solvers import SOLVERS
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
    from ..limits import MAX_STEPS, MAX_SWITCHES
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
