"""The Result every solver returns."""

from __future__ import annotations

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


@dataclass
class Result:
    """A computed motion.

    Arrays have shape ``(n,)`` with ``n`` the number of output instants reached
    (fewer than requested when the motion escaped or failed). Units: SI.
    """

    system: System
    initial: State
    t: np.ndarray
    delta1: np.ndarray
    delta2: np.ndarray
    delta_dot1: np.ndarray
    delta_dot2: np.ndarray
    zone: np.ndarray
    switches: list[Switch]
    initial_zone: int
    status: str
    message: str
    solver: str
    solve_seconds: float
    t_requested: float
    t_stop: float | None = None  # time of escape / failure
    stats: dict = field(default_factory=dict)

    def __post_init__(self):
        s = self.system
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
    def energy_drift(self) -> float:
        """``max |E − E0| / E0`` over the output instants (0 for a system at rest)."""
        if self.energy.size == 0:
            return float("nan")
        if self.energy0 == 0:
            return float(np.max(np.abs(self.energy)))
        return float(np.max(np.abs(self.energy - self.energy0)) / abs(self.energy0))

    @property
    def zones_visited(self) -> list[int]:
        """Zones in order of first visit, from the exact switch list."""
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
