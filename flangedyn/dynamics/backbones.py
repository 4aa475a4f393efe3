"""Backbone curves: `backbone` follows the dominant frequencies of u and θ as the
impact θ̇0 (the energy) grows."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..simulate import simulate
from ..system import State, System
from .sections import MAX_SECTION_POINTS, _t_end


#: default simulated time of each backbone run [s]: ~40 periods of the article's cases
BACKBONE_T_END = 2.0
#: the most impacts one backbone sweeps
MAX_BACKBONE = 1000
#: output instants per period of the fastest motion in a backbone run: what
#: `flangedyn.analysis.resolved_frequency` needs to read the output as it is
_SAMPLES_BACKBONE = 20


@dataclass(frozen=True)
class Backbone:
    """Dominant frequencies of u and θ against the impact (`backbone`).

    Arrays of shape (k,), one entry per impact θ̇0 [rad/s]: ``f_u_hz``,
    ``f_theta_hz`` [Hz] (NaN where `flangedyn.analysis.resolved_frequency` finds
    none: no motion, too short, escaped early, too long to resolve), ``energy_J``
    [J] the initial energy;
    ``status`` and ``note`` per run; ``t_end`` [s] of each run.
    """

    theta_dot0: np.ndarray
    f_u_hz: np.ndarray
    f_theta_hz: np.ndarray
    energy_J: np.ndarray
    status: tuple[str, ...]
    note: tuple[str, ...]
    t_end: float

    def as_dict(self) -> dict:
        def lst(a):
            return [None if not math.isfinite(v) else float(v) for v in a]
        return {"theta_dot0": lst(self.theta_dot0), "f_u_hz": lst(self.f_u_hz),
                "f_theta_hz": lst(self.f_theta_hz), "energy_J": lst(self.energy_J),
                "status": list(self.status), "note": list(self.note), "t_end": self.t_end}


def _impacts(values) -> np.ndarray:
    try:
        v = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"theta_dot0 must be numbers in rad/s, got {values!r}") from None
    if v.ndim != 1 or not 1 <= v.size <= MAX_BACKBONE or not np.all(np.isfinite(v)):
        raise ValueError(f"theta_dot0 must be 1 to {MAX_BACKBONE} finite numbers in rad/s, "
                         f"got {values!r}")
    return v


def _backbone_points(system, state, t_end, method) -> int:
    from .frequencies import highest_frequency_hz
    from ..simulate import estimate_cost
    f = max(estimate_cost(system, t_end, 2, state, method=method).frequency_hz,
            highest_frequency_hz(system, state, method=method))
    return int(min(max(math.ceil(_SAMPLES_BACKBONE * f * t_end) + 1, 2001), MAX_SECTION_POINTS))


def backbone(system: System, initial: State, theta_dot0, *, t_end: float = BACKBONE_T_END,
             rtol: float | None = None, method: str | None = None) -> Backbone:
    """Dominant frequencies of u and θ as the impact θ̇0 (the energy) is swept.

    Parameters
    ----------
    system : System
        Any spring law.
    initial : State
        The other initial values (u0, θ0, u̇0); its θ̇0 is replaced by each value.
    theta_dot0 : sequence of float
        The impacts [rad/s].
    t_end : float
        Simulated time of each run [s] (default 2: ~40 periods of the article's
        cases).
    rtol, method
        Passed to `flangedyn.simulate`.

    Returns
    -------
    Backbone

    Notes
    -----
    Each run is sampled at 20 points per period of its fastest motion (at most
    `MAX_SECTION_POINTS`) and its dominant frequencies read by
    `flangedyn.analysis.dominant_frequencies`: from the motion up to an escape, and
    None with a note where the run is too long to be resolved. A
    bilinear (or linear) law is positively homogeneous, f(λδ) = λ f(δ): the
    motion from λ·θ̇0 is λ times the motion from θ̇0, so its backbone is flat;
    a polynomial law's frequencies move with the energy (hardening or softening).
    """
    from .frequencies import dominant_frequencies
    values = _impacts(theta_dot0)
    t_end = _t_end(t_end)
    fu, fth, energy, status, note = [], [], [], [], []
    for v in values:
        st = State(initial.u, initial.theta, initial.u_dot, float(v))
        d1, d2 = system.to_delta(st.u, st.theta)
        w1, w2 = system.to_delta(st.u_dot, st.theta_dot)
        energy.append(float(system.energy(d1, d2, w1, w2)))
        if st == State():
            fu.append(math.nan)
            fth.append(math.nan)
            status.append("ok")
            note.append("no motion")
            continue
        r = simulate(system, st, t_end=t_end, n_points=_backbone_points(system, st, t_end, method),
                     rtol=rtol, method=method)
        peaks = dominant_frequencies(r)
        pu, pt = peaks["u"], peaks["theta"]
        fu.append(math.nan if pu.frequency_hz is None else pu.frequency_hz)
        fth.append(math.nan if pt.frequency_hz is None else pt.frequency_hz)
        status.append(r.status)
        why = [f"{k}: {p.reason}" for k, p in (("u", pu), ("theta", pt)) if p.reason]
        note.append("; ".join(why) if r.ok else r.message)
    return Backbone(values, np.array(fu), np.array(fth), np.array(energy), tuple(status),
                    tuple(note), t_end)


def backbone_cost(system: System, initial: State, theta_dot0, *,
                  t_end: float = BACKBONE_T_END, method: str | None = None):
    """`flangedyn.estimate_cost` of `backbone`: the sum over its runs."""
    from ..simulate import estimate_cost
    values = _impacts(theta_dot0)
    t_end = _t_end(t_end)
    total = None
    for v in values:
        st = State(initial.u, initial.theta, initial.u_dot, float(v))
        c = estimate_cost(system, t_end, _backbone_points(system, st, t_end, method), st,
                          method=method)
        total = c if total is None else total._replace(
            seconds=total.seconds + c.seconds, switches=total.switches + c.switches,
            steps=total.steps + c.steps, points=total.points + c.points,
            frequency_hz=max(total.frequency_hz, c.frequency_hz))
    return total
