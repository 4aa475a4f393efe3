"""Spring laws of the two axial springs (article section 4, Eqs. 10-11, 16).

Contract
--------
A spring law is a small immutable object holding the coefficients of the fitted
load curve ``F(δ)`` (Eq. 10). Every law provides, for a deformation ``δ`` [m]
(positive = tension) and a *formulation*:

``force(δ, formulation)``
    the force ``f(δ) = dV/dδ`` [N] that enters the equations of motion;
``tangent(δ, formulation)``
    its derivative ``df/dδ`` [N/m];
``potential(δ, formulation)``
    the stored energy ``V(δ)`` [J], with ``V(0) = 0``;
``load(δ)`` and ``stiffness(δ)``
    the fitted curve ``F(δ)`` and its slope ``k(δ) = dF/dδ``, independent of the
    formulation.

Two formulations exist (model.md §2):

* ``"paper"``: the article's ``U = ½ k(δ) δ²`` with the tangent stiffness, so
  ``f = d(½ k δ²)/dδ`` (its Eqs. 21, 24, 30, 31, 51, 52);
* ``"load-curve"``: ``f = F(δ)``, ``V = ∫ F``.

They coincide for the linear and bilinear laws. Polynomial laws reduce to a force
polynomial ``f(δ) = p1 δ + p2 δ² + p3 δ³``; the compiled integrator only ever sees
``(p1, p2, p3)``, so a new polynomial law is a new row of data, not new numerics.

Every law must be stiff at ``δ = 0`` (``tangent(0) > 0``); this is checked at
construction with a message naming the coefficient.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np

FORMULATIONS = ("paper", "load-curve")
FORMULATION_HELP = {
    "paper": "the article's U = ½·k(δ)·δ² with the tangent stiffness k(δ) "
    "(what its figures were computed with)",
    "load-curve": "the spring force is the fitted load curve F(δ) itself "
    "(the energy-consistent reading of Eq. 10)",
}


def check_formulation(formulation: str) -> str:
    if formulation not in FORMULATIONS:
        raise ValueError(
            f"formulation must be one of {', '.join(FORMULATIONS)}, got {formulation!r}"
        )
    return formulation


def _finite(name: str, value, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in {unit}, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite ({unit}), got {v!r}")
    return v


def _nonzero_roots(p1: float, p2: float, p3: float) -> list[float]:
    """Finite real roots of p1 + p2 δ + p3 δ² (the non-zero roots of the force),
    by the cancellation-free quadratic formula; robust to a vanishing p3."""
    if p3 == 0.0:
        return [] if p2 == 0.0 else [-p1 / p2]
    with np.errstate(all="ignore"):
        disc = p2 * p2 - 4.0 * p3 * p1
        if not math.isfinite(disc):  # scale to avoid overflow
            sc = max(abs(p1), abs(p2), abs(p3))
            return _nonzero_roots(p1 / sc, p2 / sc, p3 / sc)
        if disc < 0:
            return []
        q = -0.5 * (p2 + math.copysign(math.sqrt(disc), p2))
        roots = [p1 / q] if q != 0 else []
        if q != 0:
            roots.append(q / p3)
    return sorted(r for r in roots if math.isfinite(r) and r != 0.0)


@dataclass(frozen=True)
class SpringLaw:
    """Base class; see the module docstring for the contract."""

    name: ClassVar[str] = ""
    label: ClassVar[str] = ""
    #: coefficient name -> (unit, meaning)
    coefficient_info: ClassVar[dict[str, tuple[str, str]]] = {}
    #: the coefficient that must be > 0 for the spring to be stiff at δ = 0
    stiff_coefficients: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self):
        for f in fields(self):
            unit = self.coefficient_info[f.name][0]
            object.__setattr__(self, f.name, _finite(f.name, getattr(self, f.name), unit))
        for c in self.stiff_coefficients:
            v = getattr(self, c)
            if not v > 0:
                unit = self.coefficient_info[c][0]
                raise ValueError(
                    f"{c} must be > 0 {unit} (the {self.label} spring must be stiff "
                    f"at δ = 0), got {v:g}"
                )

    @property
    def coefficients(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def load(self, delta):
        raise NotImplementedError

    def stiffness(self, delta):
        raise NotImplementedError

    def force(self, delta, formulation: str = "paper"):
        raise NotImplementedError

    def tangent(self, delta, formulation: str = "paper"):
        raise NotImplementedError

    def potential(self, delta, formulation: str = "paper"):
        raise NotImplementedError

    def potential_scale(self, delta, formulation: str = "paper"):
        """Size of the numbers whose sum is V(δ) [J] (the sum of the magnitudes of
        its terms, ≥ |V|). Round-off in V, and the energy error of an integrator
        with a relative error control, grow with it rather than with V itself."""
        return np.abs(self.potential(delta, formulation))

    def escape_limits(self, formulation: str = "paper") -> tuple[float, float]:
        """Deformations (lo < 0 < hi) beyond which the motion cannot come back.

        ``-inf``/``inf`` where the potential well is unbounded on that side.
        """
        return (-math.inf, math.inf)

    def escape_barriers(self, formulation: str = "paper") -> tuple[float, float]:
        """The potential's outermost maxima (lo < 0 < hi) [m]; ``-inf``/``inf`` for none."""
        return (-math.inf, math.inf)


@dataclass(frozen=True)
class PolynomialSpring(SpringLaw):
    """A law whose force is ``p1 δ + p2 δ² + p3 δ³`` in either formulation."""

    def force_poly(self, formulation: str = "paper") -> tuple[float, float, float]:
        """Coefficients ``(p1, p2, p3)`` of the force polynomial [N/m, N/m², N/m³]."""
        raise NotImplementedError

    def load_poly(self) -> tuple[float, float, float]:
        """Coefficients of the load curve ``F(δ)`` (Eq. 10)."""
        raise NotImplementedError

    def load(self, delta):
        q1, q2, q3 = self.load_poly()
        d = np.asarray(delta, dtype=float)
        return d * (q1 + d * (q2 + d * q3))

    def stiffness(self, delta):
        q1, q2, q3 = self.load_poly()
        d = np.asarray(delta, dtype=float)
        return q1 + d * (2 * q2 + d * 3 * q3)

    def force(self, delta, formulation: str = "paper"):
        p1, p2, p3 = self.force_poly(formulation)
        d = np.asarray(delta, dtype=float)
        return d * (p1 + d * (p2 + d * p3))

    def tangent(self, delta, formulation: str = "paper"):
        p1, p2, p3 = self.force_poly(formulation)
        d = np.asarray(delta, dtype=float)
        return p1 + d * (2 * p2 + d * 3 * p3)

    def potential(self, delta, formulation: str = "paper"):
        p1, p2, p3 = self.force_poly(formulation)
        d = np.asarray(delta, dtype=float)
        return d * d * (p1 / 2 + d * (p2 / 3 + d * p3 / 4))

    def potential_scale(self, delta, formulation: str = "paper"):
        p1, p2, p3 = self.force_poly(formulation)
        d = np.abs(np.asarray(delta, dtype=float))
        return d * d * (abs(p1) / 2 + d * (abs(p2) / 3 + d * abs(p3) / 4))

    def escape_barriers(self, formulation: str = "paper") -> tuple[float, float]:
        """The potential's outermost maxima (lo < 0 < hi) [m], past which the force
        pushes a spring outward for ever; ``-inf``/``inf`` where the well is unbounded
        on that side. Passing one is an escape (`simulate` reports its instant)."""
        # f/δ = p1 + p2 δ + p3 δ² is > 0 near 0. A side escapes when f/δ stays
        # negative out to infinity on it: past its outermost root the force pushes
        # outward and grows.
        p1, p2, p3 = self.force_poly(formulation)
        real = _nonzero_roots(p1, p2, p3)
        lo, hi = -math.inf, math.inf
        far_neg = p3 < 0 or (p3 == 0 and p2 > 0)   # f/δ -> -inf as δ -> -inf
        far_pos = p3 < 0 or (p3 == 0 and p2 < 0)
        neg = [r for r in real if r < 0]
        pos = [r for r in real if r > 0]
        if far_neg and neg:
            lo = min(neg)
        if far_pos and pos:
            hi = max(pos)
        return lo, hi

    def escape_limits(self, formulation: str = "paper") -> tuple[float, float]:
        # three times the barrier is beyond any return: the integration stops there
        lo, hi = self.escape_barriers(formulation)
        return 3 * lo, 3 * hi

    def barriers(self, formulation: str = "paper") -> list[float]:
        """Real non-zero roots of the force: the tops of the potential barriers [m]."""
        return _nonzero_roots(*self.force_poly(formulation))


@dataclass(frozen=True)
class Linear(PolynomialSpring):
    """Constant stiffness ``k = a``; ``F = a δ`` (article section 5.1, Eq. 18)."""

    a: float = 22_102e3

    name: ClassVar[str] = "linear"
    label: ClassVar[str] = "linear"
    coefficient_info: ClassVar = {"a": ("N/m", "stiffness")}
    stiff_coefficients: ClassVar = ("a",)

    def load_poly(self):
        return (self.a, 0.0, 0.0)

    def force_poly(self, formulation="paper"):
        check_formulation(formulation)
        return (self.a, 0.0, 0.0)


@dataclass(frozen=True)
class Quadratic(PolynomialSpring):
    """Stiffness linear in δ, ``k = 2 a δ + b``; ``F = a δ² + b δ`` (Eq. 10)."""

    a: float = 26_481e3
    b: float = 25_297e3

    name: ClassVar[str] = "quadratic"
    label: ClassVar[str] = "quadratic (k linear in δ)"
    coefficient_info: ClassVar = {"a": ("N/m²", "δ² coefficient of F"),
                                  "b": ("N/m", "stiffness at δ = 0")}
    stiff_coefficients: ClassVar = ("b",)

    def load_poly(self):
        return (self.b, self.a, 0.0)

    def force_poly(self, formulation="paper"):
        if check_formulation(formulation) == "paper":
            return (self.b, 3 * self.a, 0.0)       # d/dδ[½(2aδ + b)δ²]
        return (self.b, self.a, 0.0)


@dataclass(frozen=True)
class Cubic(PolynomialSpring):
    """Stiffness quadratic in δ, ``k = 3 a δ² + 2 b δ + c``; ``F = a δ³ + b δ² + c δ``."""

    a: float = 66_720e3
    b: float = 19_019e3
    c: float = 27_478e3

    name: ClassVar[str] = "cubic"
    label: ClassVar[str] = "cubic (k quadratic in δ)"
    coefficient_info: ClassVar = {"a": ("N/m³", "δ³ coefficient of F"),
                                  "b": ("N/m²", "δ² coefficient of F"),
                                  "c": ("N/m", "stiffness at δ = 0")}
    stiff_coefficients: ClassVar = ("c",)

    def load_poly(self):
        return (self.c, self.b, self.a)

    def force_poly(self, formulation="paper"):
        if check_formulation(formulation) == "paper":
            return (self.c, 3 * self.b, 6 * self.a)  # d/dδ[½(3aδ² + 2bδ + c)δ²]
        return (self.c, self.b, self.a)


@dataclass(frozen=True)
class Bilinear(SpringLaw):
    """Tension stiffness ``a`` (δ ≥ 0), compression stiffness ``b`` (δ < 0) (Eq. 11-12)."""

    a: float = 19_045e3
    b: float = 29_130e3

    name: ClassVar[str] = "bilinear"
    label: ClassVar[str] = "bilinear"
    coefficient_info: ClassVar = {"a": ("N/m", "tension stiffness k+"),
                                  "b": ("N/m", "compression stiffness k−")}
    stiff_coefficients: ClassVar = ("a", "b")

    def _k(self, delta):
        d = np.asarray(delta, dtype=float)
        return np.where(d >= 0, self.a, self.b)

    def load(self, delta):
        return self._k(delta) * np.asarray(delta, dtype=float)

    def stiffness(self, delta):
        return self._k(delta)

    def force(self, delta, formulation="paper"):
        check_formulation(formulation)
        return self.load(delta)

    def tangent(self, delta, formulation="paper"):
        check_formulation(formulation)
        return self._k(delta)

    def potential(self, delta, formulation="paper"):
        check_formulation(formulation)
        d = np.asarray(delta, dtype=float)
        return 0.5 * self._k(d) * d * d


#: The one registry of spring models: every menu (CLI, presets, dashboard) reads it.
SPRING_MODELS: dict[str, type[SpringLaw]] = {
    cls.name: cls for cls in (Linear, Bilinear, Quadratic, Cubic)
}


def make_spring(model: str, **coefficients) -> SpringLaw:
    """Build a spring law by registry name; unknown coefficients are refused."""
    try:
        cls = SPRING_MODELS[model]
    except KeyError:
        raise ValueError(
            f"model must be one of {', '.join(SPRING_MODELS)}, got {model!r}"
        ) from None
    allowed = set(cls.coefficient_info)
    extra = {k for k, v in coefficients.items() if v is not None} - allowed
    if extra:
        raise ValueError(
            f"the {model} model takes coefficients {', '.join(sorted(allowed))}; "
            f"got {', '.join(sorted(extra))}"
        )
    return cls(**{k: v for k, v in coefficients.items() if v is not None})
