"""Natural frequencies and mode shapes of each zone (model.md §5: Eqs. 34, 39-40,
44-45, 48): the linear modes the spectra, the Lyapunov intervals and the
dashboard's mechanism read."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..springs import Bilinear
from ..system import ZONE_NAMES, ZONE_SPRINGS, System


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
