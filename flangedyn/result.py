"""The Result every solver returns."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .system import ZONE_NAMES, State, System

#: Result.status values
STATUSES = {
    "ok": "the motion was computed over the whole time span",
    "escaped": "a spring crossed its potential barrier: the motion runs off to infinity",
    "non-finite": "the state became non-finite",
    "failed": "the solver could not continue (step size or switch count limit)",
}

CSV_COLUMNS = ("t", "u", "theta", "u_dot", "theta_dot", "delta1", "delta2", "zone", "energy")


class Switch(NamedTuple):
    """A zone switch at time ``t`` [s] from zone ``from_zone`` to ``to_zone`` (1-4)."""

    t: float
    from_zone: int
    to_zone: int

    def as_dict(self) -> dict:
        return {"t": self.t, "from": ZONE_NAMES[self.from_zone], "to": ZONE_NAMES[self.to_zone]}


class Switches(Sequence):
    """The zone switches of a run, in time order: a sequence of `Switch`, kept as
    three arrays (``t`` [s], ``from_zone``, ``to_zone``, 1-4) so that a run with
    10⁵ switches costs no Python objects until they are read."""

    __slots__ = ("t", "from_zone", "to_zone")

    def __init__(self, t=(), from_zone=(), to_zone=()):
        self.t = np.asarray(t, dtype=float)
        self.from_zone = np.asarray(from_zone, dtype=np.int8)
        self.to_zone = np.asarray(to_zone, dtype=np.int8)
        if not self.t.shape == self.from_zone.shape == self.to_zone.shape:
            raise ValueError("switch arrays must have one shape")

    @classmethod
    def of(cls, switches) -> Switches:
        """From `Switch` tuples (or a `Switches`, returned as it is)."""
        if isinstance(switches, Switches):
            return switches
        rows = list(switches)
        return cls([w[0] for w in rows], [w[1] for w in rows], [w[2] for w in rows])

    def __len__(self) -> int:
        return self.t.size

    def __getitem__(self, i):
        if isinstance(i, slice):
            return Switches(self.t[i], self.from_zone[i], self.to_zone[i])
        return Switch(float(self.t[i]), int(self.from_zone[i]), int(self.to_zone[i]))

    def __iter__(self):
        return map(Switch._make, zip(self.t.tolist(), self.from_zone.tolist(),
                                     self.to_zone.tolist()))

    def __eq__(self, other) -> bool:
        if isinstance(other, Switches):
            return (np.array_equal(self.t, other.t)
                    and np.array_equal(self.from_zone, other.from_zone)
                    and np.array_equal(self.to_zone, other.to_zone))
        if isinstance(other, (list, tuple)):
            return list(self) == list(other)
        return NotImplemented

    def __repr__(self) -> str:
        return f"Switches({len(self)} switches)"


@dataclass
class Result:
    """A computed motion.

    Arrays have shape ``(n,)`` with ``n`` the number of output instants reached
    (fewer than requested when the motion escaped or failed). Units: SI.

    **Escape.** A run whose spring passed its potential barrier has status
    ``"escaped"`` and ``stats["t_escape"]`` (also `t_escape`), the instant of the
    passage; the solver goes on a little past it (to `t_stop`). What the run says
    about the *motion* stops at ``t_escape``: `switches` (the switch table) and
    `zones_visited` hold only what happened up to it; the switches after it are in
    `switches_after_escape`. The arrays keep the whole computed motion, the part
    past the escape included, marked by `past_escape` (a boolean array, True at
    the instants ``t > t_escape``) and `escape_index` (``arrays[:escape_index]``
    is the motion up to the escape; None without an escape).
    """

    system: System
    initial: State
    t: np.ndarray
    delta1: np.ndarray
    delta2: np.ndarray
    delta_dot1: np.ndarray
    delta_dot2: np.ndarray
    zone: np.ndarray
    switches: Switches
    initial_zone: int
    status: str
    message: str
    solver: str
    solve_seconds: float
    t_requested: float
    t_stop: float | None = None  # time the solver stopped (escape / failure)
    stats: dict = field(default_factory=dict)
    #: the zone switches computed after `t_escape` (empty without an escape)
    switches_after_escape: Switches = field(default_factory=Switches)

    def __post_init__(self):
        s = self.system
        self.switches = Switches.of(self.switches)
        self.switches_after_escape = Switches.of(self.switches_after_escape)
        te = self.t_escape
        if te is not None:
            keep = int(np.searchsorted(self.switches.t, te, side="right"))
            if keep < len(self.switches):   # the switch table stops at the escape
                late = self.switches[keep:]
                rest = self.switches_after_escape
                self.switches_after_escape = Switches(
                    np.r_[late.t, rest.t], np.r_[late.from_zone, rest.from_zone],
                    np.r_[late.to_zone, rest.to_zone])
                self.switches = self.switches[:keep]
        self.u, self.theta = s.from_delta(self.delta1, self.delta2)
        self.u_dot, self.theta_dot = s.from_delta(self.delta_dot1, self.delta_dot2)
        self.energy = s.energy(self.delta1, self.delta2, self.delta_dot1, self.delta_dot2)
        d1, d2 = s.to_delta(self.initial.u, self.initial.theta)
        v1, v2 = s.to_delta(self.initial.u_dot, self.initial.theta_dot)
        self.energy0 = float(s.energy(d1, d2, v1, v2))

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def t_escape(self) -> float | None:
        """The instant a spring passed its potential barrier [s] (status "escaped"),
        else None: ``stats["t_escape"]``."""
        te = self.stats.get("t_escape") if self.status == "escaped" else None
        return None if te is None else float(te)

    @property
    def escape_index(self) -> int | None:
        """The number of output instants at or before `t_escape`: ``arrays[:i]`` is
        the motion up to the escape, ``arrays[i:]`` the part past it. None without
        an escape."""
        te = self.t_escape
        return None if te is None else int(np.searchsorted(self.t, te, side="right"))

    @property
    def past_escape(self) -> np.ndarray:
        """Boolean array, shape ``(n,)``: True at the output instants past `t_escape`
        (``t > t_escape``); all False without an escape."""
        i = self.escape_index
        out = np.zeros(self.t.size, dtype=bool)
        if i is not None:
            out[i:] = True
        return out

    @property
    def energy_scale(self) -> float:
        """The size of the energy in play [J], the reference of `energy_drift`:
        ``max(|E0|, max over the run of T + S(δ1) + S(δ2))``, S = `potential_scale`
        (the magnitudes of the terms of V). Always ``>= |E0|``.

        Its ratio to |E0| is the factor between `energy_drift_over_e0` and
        `energy_drift`:

        * linear and bilinear springs: every term is positive, so it is E0 (to
          round-off) and the two figures agree;
        * a quadratic law, for a motion that does not pass its barrier δ*: each
          term-to-V ratio is ``(3 + 2x) / (3 − 2x)`` with ``x = δ/δ*`` on the
          barrier side (1 on the other), so ``E0 <= energy_scale <= 5 E0``; the
          factor 5 is reached as the motion comes close to the barrier top;
        * a cubic law with one well: at most ``max S/V`` times E0 (1.69 for the
          article's cubic in the paper formulation, 1.53 in load-curve);
        * a cubic law's second, deeper well, or past a barrier: far beyond E0.

        Round-off in E, and any relative integration error, grow with the terms,
        not with their sum E0: that is why `energy_drift` divides by this.
        """
        if self.energy.size == 0:
            return float("nan")
        s = self.system
        f = s.formulation
        terms = (0.5 * (s.m * self.u_dot**2 + s.J * self.theta_dot**2)
                 + s.spring.potential_scale(self.delta1, f)
                 + s.spring.potential_scale(self.delta2, f))
        return float(max(abs(self.energy0), np.max(terms)))

    @property
    def damper_work(self) -> np.ndarray:
        """Energy the dampers have dissipated by each output instant [J]:
        ``∫ c (δ̇1² + δ̇2²) dt`` by cumulative Simpson quadrature of the output (zero
        without damping). Its accuracy is that of the quadrature on the output grid."""
        c = self.system.damping
        if c == 0 or self.t.size < 2:
            return np.zeros(self.t.size)
        from scipy.integrate import cumulative_simpson
        power = c * (self.delta_dot1**2 + self.delta_dot2**2)
        return cumulative_simpson(power, x=self.t, initial=0.0)

    @property
    def energy_balance_error(self) -> float:
        """``max |E + W − E0| / energy_scale`` with W the `damper_work`: for a damped
        run, the check that the lost energy is the dampers' work (quadrature-limited)."""
        if self.energy.size == 0:
            return float("nan")
        scale = self.energy_scale
        bal = self.energy + self.damper_work - self.energy0
        return float(np.max(np.abs(bal)) / scale) if scale else 0.0

    @property
    def energy_drift_over_e0(self) -> float:
        """``max |E − E0| / |E0|`` literally (NaN when damped or E0 = 0): the headline
        energy error of the summary. ``= energy_drift × energy_scale / |E0|``, so
        never smaller than `energy_drift`; equal to it for linear and bilinear
        springs, up to 5× larger near a quadratic law's barrier (see
        `energy_scale`)."""
        if self.energy.size == 0 or self.system.damping > 0 or self.energy0 == 0:
            return float("nan")
        return float(np.max(np.abs(self.energy - self.energy0)) / abs(self.energy0))

    @property
    def energy_drift(self) -> float:
        """``max |E − E0| / energy_scale`` over the output instants (NaN for a damped
        system, whose energy decays: see `energy_balance_error`). 0 at rest.

        The error relative to the size of the energy in play, not to E0:
        ``energy_drift = energy_drift_over_e0 × |E0| / energy_scale <=
        energy_drift_over_e0``, equal for linear and bilinear springs, smaller by
        the factor ``energy_scale / |E0|`` (up to 5 for a quadratic law in its
        well, see `energy_scale`) otherwise.
        """
        if self.energy.size == 0 or self.system.damping > 0:
            return float("nan")  # damped: see energy_balance_error
        scale = self.energy_scale
        if scale == 0:
            return 0.0
        return float(np.max(np.abs(self.energy - self.energy0)) / scale)

    @property
    def zones_visited(self) -> list[int]:
        """Zones in order of first visit, from the exact switch list (up to
        `t_escape` for an escaped run: a zone entered only after it is not listed)."""
        seen = [self.initial_zone]
        for sw in self.switches:
            if sw.to_zone not in seen:
                seen.append(sw.to_zone)
        return seen

    def columns(self) -> dict[str, np.ndarray]:
        """The response as named columns (the CSV's, in order)."""
        return {"t": self.t, "u": self.u, "theta": self.theta, "u_dot": self.u_dot,
                "theta_dot": self.theta_dot, "delta1": self.delta1,
                "delta2": self.delta2, "zone": self.zone, "energy": self.energy}

    def to_csv(self, path_or_buffer) -> None:
        """Write the CSV: header ``t,u,theta,…,zone,energy``, full double precision."""
        cols = self.columns()
        data = np.column_stack([cols[c].astype(float) for c in CSV_COLUMNS])
        fmt = ["%.17g"] * len(CSV_COLUMNS)
        fmt[CSV_COLUMNS.index("zone")] = "%d"
        np.savetxt(path_or_buffer, data, delimiter=",", header=",".join(CSV_COLUMNS),
                   comments="", fmt=fmt)

    def csv_text(self) -> str:
        import io
        buf = io.StringIO()
        self.to_csv(buf)
        return buf.getvalue()
