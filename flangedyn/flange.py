"""The static flange model that yields the spring law (article sections 2–4).

**A reconstruction** (docs/model.md §7): the article's Eqs. 1–9 are garbled and
its Table 1 (materials) is lost. Per bolt segment the flange is an elastic beam
(E_FL, I = W_f t_F³ / 12) pulled by the shell with F at x = 0; the bolt (an axial
spring E_B A_B over the length t_F, preload F_B0) acts at x = l_B; the gasket
(E_g, thickness t_g, contact width l_O, width W_f) touches at x = l_C, found from
the compatibility of the bolt, beam and gasket deflections. With a = l_C − l_B:

    statics        F_B = F l_C / a,  F_g = F l_B / a                        (Eqs. 1–2)
    beam at B      ω_B = F a² (3 l_C − a) / (6 E I) − F_B a³ / (3 E I)        (Eq. 4)
    bolt           δ_B = (F_B − F_B0) t_F / (E_B A_B)                         (Eq. 5)
    gasket         δ_g = F_g t_g / (E_g W_f l_O)                              (Eq. 6)
    compatibility  δ_B = ω_B − δ_g                                            (Eq. 3)
    tension        δ0 = F l_C³ / (3 E I) − F_B a² (3 l_C − a) / (6 E I)        (Eq. 7)
    compression    δ0 = F (k_g + k_FL) / (k_g k_FL),
                   k_g = E_g t_C l / t_g,  k_FL = E_FL t_C l / t_F            (Eq. 8)

The defaults are the worked example of docs/model.md §7 (illustrative values,
not the article's); t_C and l, which that example does not give, default to the
gasket contact width and the segment width. All are assumptions: edit them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from scipy.optimize import brentq

from .system import _positive

#: name -> (unit, meaning); the order of the command line and the dashboard
PARAMETERS = {
    "E_FL": ("Pa", "flange Young's modulus"),
    "W_f": ("m", "flange segment width (per bolt)"),
    "t_F": ("m", "flange thickness"),
    "l_B": ("m", "distance shell → bolt"),
    "E_B": ("Pa", "bolt Young's modulus"),
    "A_B": ("m²", "bolt stress area"),
    "F_B0": ("N", "bolt preload"),
    "E_g": ("Pa", "gasket Young's modulus"),
    "t_g": ("m", "gasket thickness"),
    "l_O": ("m", "gasket contact width"),
    "t_C": ("m", "compression contact thickness (Eq. 8)"),
    "l": ("m", "compression contact length (Eq. 8)"),
}
#: plausible range of a load-curve's largest load magnitude F_max (and of |F_min|):
#: (low, high, unit), as `flangedyn.limits.RANGES` writes them (it has no load entry).
#: Per bolt segment: from a thousandth of a newton (below, the contact solution
#: reaches round-off) to 100 MN, beyond any bolt's strength (an M100 bolt holds
#: ~5 MN); the worked example's preload is 30 kN.
LOAD_RANGE = (1e-3, 1e8, "N")
RECONSTRUCTION_NOTE = ("Reconstructed static model (the model notes, §7): the article's "
                       "Eqs. 1–9 are garbled and its Table 1 is lost; the defaults are "
                       "illustrative assumptions, not the article's values.")


@dataclass(frozen=True)
class Flange:
    E_FL: float = 206e9
    W_f: float = 0.05
    t_F: float = 0.02
    l_B: float = 0.03
    E_B: float = 206e9
    A_B: float = 84e-6
    F_B0: float = 30e3
    E_g: float = 70e9
    t_g: float = 2e-3
    l_O: float = 10e-3
    t_C: float = 10e-3
    l: float = 0.05

    def __post_init__(self):
        for f in fields(self):
            unit, meaning = PARAMETERS[f.name]
            object.__setattr__(self, f.name, _positive(
                f"{f.name} ({meaning})", getattr(self, f.name), unit,
                allow_zero=f.name == "F_B0"))

    @property
    def EI(self) -> float:
        return self.E_FL * self.W_f * self.t_F**3 / 12

    # ---- tension branch -------------------------------------------------------
    def _residual(self, a: float, F: float) -> float:
        lc = self.l_B + a
        EI = self.EI
        fb = F * lc / a
        fg = F * self.l_B / a
        omega_b = F * a * a * (3 * lc - a) / (6 * EI) - fb * a**3 / (3 * EI)
        delta_b = (fb - self.F_B0) * self.t_F / (self.E_B * self.A_B)
        delta_g = fg * self.t_g / (self.E_g * self.W_f * self.l_O)
        return delta_b - (omega_b - delta_g)

    def contact(self, F: float) -> float:
        """a = l_C − l_B [m] solving the compatibility equation at tension load F > 0."""
        if not (math.isfinite(F) and F > 0):
            raise ValueError(f"load F must be finite and > 0 N, got {F!r}")
        lo = 1e-12 * self.l_B
        hi = self.l_B
        if self._residual(lo, F) <= 0:
            raise ValueError(f"no gasket contact beyond the bolt at F = {F:g} N "
                             "(l_C <= l_B): check the geometry")
        for _ in range(80):
            if self._residual(hi, F) < 0:
                break
            hi *= 2
        else:
            raise ValueError(f"no solution of the compatibility equation at F = {F:g} N")
        return brentq(self._residual, lo, hi, args=(F,), xtol=1e-16, rtol=1e-14, maxiter=200)

    def tension(self, F: float) -> dict:
        """The tension state at load F: a, l_C, F_B, F_g, δ0 [SI]."""
        a = self.contact(F)
        lc = self.l_B + a
        fb = F * lc / a
        EI = self.EI
        delta0 = F * lc**3 / (3 * EI) - fb * a * a * (3 * lc - a) / (6 * EI)
        return {"F": F, "a": a, "l_C": lc, "F_B": fb, "F_g": F * self.l_B / a,
                "delta0": delta0}

    # ---- compression branch ---------------------------------------------------
    @property
    def compression_stiffness(self) -> float:
        """k− = k_g k_FL / (k_g + k_FL) [N/m]: gasket and flange in series (Eq. 8)."""
        kg = self.E_g * self.t_C * self.l / self.t_g
        kfl = self.E_FL * self.t_C * self.l / self.t_F
        return kg * kfl / (kg + kfl)

    def load_curve(self, F_max: float = 20e3, n: int = 201,
                   F_min: float | None = None) -> dict[str, np.ndarray]:
        """Displacement [m] and load [N], compression (F < 0) then tension, with the
        contact a and l_C of each tension point (NaN in compression).

        ``F_min`` (default −F_max) is the most compressive load. ValueError when
        F_max or |F_min| is outside `LOAD_RANGE` (1e-3 … 1e8 N) or F_min is not < 0."""
        lo, hi, unit = LOAD_RANGE
        try:
            F_max = float(F_max)
        except (TypeError, ValueError):
            raise ValueError(f"F_max (the largest load) must be a number in {unit}, "
                             f"got {F_max!r}") from None
        if not (math.isfinite(F_max) and lo <= F_max <= hi):
            raise ValueError(f"F_max (the largest load) must be from {lo:g} to {hi:g} {unit}, "
                             f"got {F_max:g}")
        if n < 4:
            raise ValueError(f"points must be >= 4, got {n}")
        F_min = -F_max if F_min is None else float(F_min)
        if not (math.isfinite(F_min) and -hi <= F_min <= -lo):
            raise ValueError(f"F_min (the most compressive load) must be from {-hi:g} to "
                             f"{-lo:g} {unit}, got {F_min:g}")
        nc = n // 2
        Fc = np.linspace(F_min, 0.0, nc, endpoint=False)
        Ft = np.linspace(0.0, F_max, n - nc)[1:]
        tens = [self.tension(float(F)) for F in Ft]
        load = np.concatenate([Fc, [0.0], Ft])
        disp = np.concatenate([Fc / self.compression_stiffness, [0.0],
                               [s["delta0"] for s in tens]])
        a = np.concatenate([np.full(nc + 1, np.nan), [s["a"] for s in tens]])
        return {"displacement_m": disp, "load_N": load, "a_m": a, "l_C_m": a + self.l_B}

    def stiffness(self, F: float) -> tuple[float, float]:
        """(k+, k−) = F/δ0 of each branch at load magnitude F (Eq. 12) [N/m]."""
        return F / self.tension(F)["delta0"], self.compression_stiffness
