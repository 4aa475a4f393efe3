"""What a claim is judged with: the verdicts, the run settings (`FULL`, `QUICK`),
the `Context` (the cases, and each case run once per evaluation), the `Claim`, and
the measurements the checks share (zones, ratios, frequencies, bisection)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

from ..analysis import dominant_frequencies
from ..presets import Preset
from ..result import Result
from ..simulate import estimate_cost, simulate
from ..system import ZONE_NAMES


VERDICTS = ("holds", "holds-partly", "does-not-hold", "cannot-tell")

#: a ratio at or below this is zero to round-off (the exact solvers give ~1e-16)
ZERO = 1e-9
#: a motion below this fraction of the other is invisible at the scale of a figure
#: drawn for the larger one (the article's figures): present, but not to be seen there
VISIBLE = 1e-2
#: frequencies within this fraction of their median count as "not moved by L"
FREQ_SPREAD = 0.10
#: f_θ / (s L) within this of 1 for every L: "in lockstep with L"
PROPORTIONAL = 0.05
#: a frequency that moves by more than this when L doubles "depends on L"
DEPENDS = 0.10
#: the smallest impact [rad/s] the zone-threshold searches go down to
THETA_DOT_MIN = 0.01
#: estimated solver seconds (`estimate_cost`) above which a run is refused: these are
#: fixed cases that each take milliseconds, so anything near this is a mistake
RUN_SECONDS = 5.0
#: the mirror of the sign convention (δ > 0 as compression): I <-> III, II <-> IV
MIRROR = {1: 3, 2: 4, 3: 1, 4: 2}

@dataclass(frozen=True)
class Settings:
    """How long and how finely the cases are run."""

    t_end: float           # one response [s] (zones, ratios, frequencies)
    t_long: float          # Poincaré sections and predictability [s]
    points_per_s: int      # output instants per simulated second
    L_grid: int            # L values of the zone-III scan (0.2 to 4 m)
    bisect_steps: int      # halvings of a threshold's bracket
    dpi: int               # PNG resolution


FULL = Settings(t_end=2.0, t_long=20.0, points_per_s=2000, L_grid=40, bisect_steps=12, dpi=90)
QUICK = Settings(t_end=1.0, t_long=6.0, points_per_s=2000, L_grid=16, bisect_steps=7, dpi=60)


class Outcome(NamedTuple):
    """What a check returns: the verdict, one sentence why, and the numbers it rests on."""

    verdict: str
    why: str
    computed: dict


@dataclass
class Context:
    """The parameter sets and run settings a check works from, and a cache of runs
    (each case is simulated once per evaluation, whatever asks for it)."""

    presets: Mapping[str, Preset]
    settings: Settings
    formulation: str | None = None   # override every preset's formulation
    cache: dict = field(default_factory=dict, repr=False)

    def with_formulation(self, formulation: str) -> Context:
        return Context(self.presets, self.settings, formulation, self.cache)

    def preset(self, name: str, **changes) -> Preset:
        p = self.presets[name]
        if self.formulation is not None:
            changes.setdefault("formulation", self.formulation)
        return replace(p, **changes) if changes else p

    def run(self, p: Preset, *, long: bool = False) -> Result:
        """The response of ``p`` over ``t_end`` (``t_long`` with ``long``), refused
        beforehand if `estimate_cost` says it would be expensive."""
        t_end = self.settings.t_long if long else self.settings.t_end
        n = round(t_end * self.settings.points_per_s) + 1
        key = ("run", _preset_key(p), t_end, n)
        if key not in self.cache:
            system, initial = p.system(), p.initial()
            _check_cost(p, estimate_cost(system, t_end, n, initial))
            self.cache[key] = simulate(system, initial, t_end=t_end, n_points=n)
        return self.cache[key]

    def memo(self, key, compute: Callable[[], object]):
        """A derived quantity (a scan, a section), computed once per evaluation."""
        key = ("memo", key, self.formulation)
        if key not in self.cache:
            self.cache[key] = compute()
        return self.cache[key]


def _preset_key(p: Preset) -> tuple:
    return (p.model, tuple(sorted(p.coefficients.items())), p.m, p.J, p.L, p.u0, p.theta0,
            p.u_dot0, p.theta_dot0, p.delta_dot0, p.formulation)


@dataclass(frozen=True)
class Claim:
    """One explicit claim of the article and the check that judges it.

    ``check(ctx) -> Outcome`` computes the verdict from ``ctx`` (presets, settings).
    With ``formulations`` the check is also run in the other spring-force
    formulation and both results are reported (polynomial laws only: the linear
    and bilinear forces are the same in both).
    """

    id: str
    figure: str
    group: str
    preset: str
    article_says: str
    check: Callable[[Context], Outcome]
    presets: tuple[str, ...] = ()
    formulations: bool = False


# ---- measurements -----------------------------------------------------------------

def _zones(r: Result) -> list[int]:
    return sorted(r.zones_visited)


def _names(zones) -> str:
    zs = sorted(zones)
    return ", ".join(ZONE_NAMES[z] for z in zs) if zs else "none"


def _mirror(zones) -> set[int]:
    return {MIRROR[z] for z in zones}


def _axial_ratio(r: Result) -> float:
    lt = r.system.L * float(np.max(np.abs(r.theta), initial=0.0))
    mu = float(np.max(np.abs(r.u), initial=0.0))
    return mu / lt if lt > 0 else (math.inf if mu > 0 else math.nan)


def _spring_ratio(r: Result) -> float:
    """max|δ2| / max|δ1|: how much spring 2 moves when only spring 1 was set going."""
    d1 = float(np.max(np.abs(r.delta1), initial=0.0))
    d2 = float(np.max(np.abs(r.delta2), initial=0.0))
    return d2 / d1 if d1 > 0 else math.nan


def _zone_fractions(r: Result) -> dict[str, float]:
    return {ZONE_NAMES[z]: round(float(np.mean(r.zone == z)), 5) for z in ZONE_NAMES}


def _frequencies(r: Result) -> tuple[float | None, float | None]:
    """Dominant (axial, transverse) frequencies [Hz] of a response."""
    scale = max(float(np.max(np.abs(r.delta1), initial=0.0)),
                float(np.max(np.abs(r.delta2), initial=0.0)), 1e-300)
    peaks = dominant_frequencies(r, scale=scale)
    return peaks["u"].frequency_hz, peaks["theta"].frequency_hz


def bisect(pred: Callable[[float], bool], lo: float, hi: float, steps: int, *,
           log: bool = False) -> tuple[float, float]:
    """Shrink ``[lo, hi]``, with ``pred(lo)`` false and ``pred(hi)`` true, ``steps``
    times by halves (geometric halves with ``log``) around the change of ``pred``;
    returns the final bracket. Assumes one change inside: with several it finds one."""
    a, b = float(lo), float(hi)
    for _ in range(int(steps)):
        mid = math.sqrt(a * b) if log else 0.5 * (a + b)
        a, b = (a, mid) if pred(mid) else (mid, b)
    return a, b


def _grade_absent(x: float) -> str:
    """The article says "none": none to round-off, invisible, or plainly there."""
    if not math.isfinite(x):
        return "cannot-tell"
    return "holds" if x <= ZERO else "holds-partly" if x < VISIBLE else "does-not-hold"


def _grade_present(x: float) -> str:
    """The article says "there too": plainly there, there but invisible, or none."""
    if not math.isfinite(x):
        return "cannot-tell"
    return "holds" if x >= VISIBLE else "holds-partly" if x > ZERO else "does-not-hold"


def _g(x, digits=4):
    """A float rounded to ``digits`` significant figures (for computed and why)."""
    if x is None or not isinstance(x, (int, float)) or not math.isfinite(x) or x == 0:
        return x
    return float(f"{x:.{digits}g}")


def _not_ok(r: Result, p: Preset) -> Outcome | None:
    if r.ok:
        return None
    return Outcome("cannot-tell", f"the {p.name} run ended early ({r.status}: {r.message}), so "
                   "there is no whole response to judge", {"status": r.status})


def _check_cost(p: Preset, cost) -> None:
    if cost.seconds > RUN_SECONDS:
        raise ValueError(f"reproduce: case {p.name} would take ~{cost.seconds:.1f} s "
                         f"(over {RUN_SECONDS:g} s): lower its t_end or stiffness")
