"""The rigid bolt-connection body on two axial springs (article section 5, model.md §1).

Coordinates: ``u`` axial displacement [m], ``θ`` rotation [rad]; spring
deformations ``δ1 = u + Lθ``, ``δ2 = u − Lθ`` (Eq. 17, positive = tension).
Equations of motion for every spring law::

    m ü = −(f(δ1) + f(δ2)),    J θ̈ = −L (f(δ1) − f(δ2))

or, in spring coordinates, ``δ̈ = −G f(δ)`` with ``G = A M⁻¹ Aᵀ``,
``A = [[1, L], [1, −L]]``; ``G = M_δ⁻¹``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .springs import SpringLaw, check_formulation, make_spring

ZONE_NAMES = {1: "I", 2: "II", 3: "III", 4: "IV"}
ZONE_SPRINGS = {  # zone -> (spring 1 in tension?, spring 2 in tension?)  (Eq. 13)
    1: (True, True), 2: (True, False), 3: (False, False), 4: (False, True)}


def _positive(name: str, value, unit: str, *, allow_zero: bool = False) -> float:
    """``value`` as a float, or a ValueError naming the parameter, unit and value."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in {unit}, got {value!r}") from None
    if not math.isfinite(v) or not (v >= 0 if allow_zero else v > 0):
        need = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {need} {unit}, got {value!r}")
    return v


def zone_of_signs(tension1, tension2):
    """Zone number 1-4 (I-IV) from which spring is in tension (δ ≥ 0)."""
    t1 = np.asarray(tension1, dtype=bool)
    t2 = np.asarray(tension2, dtype=bool)
    return np.where(t1, np.where(t2, 1, 2), np.where(t2, 4, 3)).astype(np.int8)


@dataclass(frozen=True)
class State:
    """A state in generalised coordinates: u [m], θ [rad], u̇ [m/s], θ̇ [rad/s]."""

    u: float = 0.0
    theta: float = 0.0
    u_dot: float = 0.0
    theta_dot: float = 0.0

    def __post_init__(self):
        units = {"u": "m", "theta": "rad", "u_dot": "m/s", "theta_dot": "rad/s"}
        for name, unit in units.items():
            try:
                v = float(getattr(self, name))
            except (TypeError, ValueError):
                raise ValueError(
                    f"{name}0 must be a number in {unit}, got {getattr(self, name)!r}"
                ) from None
            if not math.isfinite(v):
                raise ValueError(f"{name}0 must be finite ({unit}), got {v!r}")
            object.__setattr__(self, name, v)


@dataclass(frozen=True)
class System:
    """Mass ``m`` [kg], inertia ``J`` [kg·m²], half-span ``L`` [m], a spring law and
    the force formulation (``"paper"`` or ``"load-curve"``, model.md §2).

    Validated at construction: a ``ValueError`` names the parameter, its unit and
    the value given.

    ``damping`` [N·s/m]: a viscous damper of that coefficient in parallel with each
    spring (default 0: the article's undamped model). The damper forces are
    ``−c δ̇i`` on each spring, so ``m ü = −(f1 + f2) − 2c u̇`` and
    ``J θ̈ = −L (f1 − f2) − 2cL² θ̇``.

    Conditioning: the integrator works in (u, θ), where the mass matrix is
    diagonal, and the zone modes are solved there in closed form, so no value of
    mL²/J degrades the accuracy.
    """

    m: float
    J: float
    L: float
    spring: SpringLaw = field(default_factory=lambda: make_spring("linear"))
    formulation: str = "paper"
    damping: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "damping",
                           _positive("damping", self.damping, "N·s/m", allow_zero=True))
        object.__setattr__(self, "m", _positive("m", self.m, "kg"))
        object.__setattr__(self, "J", _positive("J", self.J, "kg·m²"))
        object.__setattr__(self, "L", _positive("L", self.L, "m"))
        if not isinstance(self.spring, SpringLaw):
            raise ValueError(f"spring must be a SpringLaw, got {self.spring!r}")
        check_formulation(self.formulation)

    # ---- matrices ---------------------------------------------------------
    @property
    def mass_matrix(self) -> np.ndarray:
        """``M = diag(m, J)`` in (u, θ)."""
        return np.diag([self.m, self.J])

    @property
    def mass_matrix_delta(self) -> np.ndarray:
        """``M_δ`` in (δ1, δ2) (Eqs. 21, 24, 31, 52)."""
        s = self.m / 4 + self.J / (4 * self.L**2)
        d = self.m / 4 - self.J / (4 * self.L**2)
        return np.array([[s, d], [d, s]])

    @property
    def inverse_mass_delta(self) -> tuple[float, float]:
        """``(G11, G12)`` of ``G = M_δ⁻¹``: ``1/m ± L²/J``. ``G12 = 0`` when uncoupled."""
        return (1 / self.m + self.L**2 / self.J, 1 / self.m - self.L**2 / self.J)

    @property
    def coupling(self) -> float:
        """``m L² / J``: 1 for the uncoupled case, anything else is inertially coupled."""
        return self.m * self.L**2 / self.J

    @property
    def is_uncoupled(self) -> bool:
        return math.isclose(self.coupling, 1.0, rel_tol=1e-12)

    @staticmethod
    def uncoupled_inertia(m: float, L: float) -> float:
        """The inertia ``J = m L²`` [kg·m²] that makes a system of mass ``m`` [kg] and
        half-span ``L`` [m] uncoupled (its mass matrix in spring coordinates diagonal)."""
        return _positive("m", m, "kg") * _positive("L", L, "m") ** 2

    def stiffness_matrix(self, k1: float, k2: float) -> np.ndarray:
        """``K_z`` in (u, θ) for spring stiffnesses k1, k2 (model.md §4)."""
        L = self.L
        return np.array([[k1 + k2, L * (k1 - k2)], [L * (k1 - k2), L * L * (k1 + k2)]])

    def damping_for_ratio(self, zeta: float, k: float | None = None) -> float:
        """The damper coefficient c [N·s/m] that gives the linear system of stiffness
        k (default: the tangent stiffness at δ = 0) the damping ratio ``zeta`` in its
        transverse (θ) mode: ``J θ̈ + 2cL² θ̇ + 2kL² θ = 0`` → ``c = ζ √(2kJ) / L``."""
        if not (math.isfinite(zeta) and zeta >= 0):
            raise ValueError(f"damping ratio must be finite and >= 0, got {zeta!r}")
        k = float(self.spring.tangent(0.0, self.formulation)) if k is None else k
        return zeta * math.sqrt(2 * k * self.J) / self.L

    def modes(self, k1: float, k2: float) -> tuple[np.ndarray, np.ndarray]:
        """Normal modes of ``K_z φ = ω² M φ`` in (u, θ): (ω² ascending, Φ) with
        ``Φᵀ M Φ = I``.

        Solved in closed form for the symmetric 2×2 ``M^-½ K M^-½``, with the
        smaller eigenvalue from the determinant (``λ_min = det / λ_max``) so it
        keeps full relative accuracy however far apart the two frequencies are
        (m vs J/L² over many decades); a general eigensolver loses it.
        """
        m, J, L = self.m, self.J, self.L
        p = (k1 + k2) / m
        q = L * L * (k1 + k2) / J
        r = L * (k1 - k2) / math.sqrt(m * J)
        lam_big = 0.5 * (p + q) + math.hypot(0.5 * (p - q), r)
        lam_small = (4.0 * k1 * k2 * L * L / (m * J)) / lam_big
        # unit eigenvector (c, s) of λ_max, each form free of cancellation; an
        # exactly diagonal matrix keeps exactly axis-aligned shapes
        if r == 0.0:
            c, s = (1.0, 0.0) if p >= q else (0.0, 1.0)
        else:
            c, s = (lam_big - q, r) if p >= q else (r, lam_big - p)
            norm = math.hypot(c, s)
            c, s = c / norm, s / norm
        # columns: the small eigenvalue's vector (−s, c), then the big one's (c, s)
        shapes = np.array([[-s / math.sqrt(m), c / math.sqrt(m)],
                           [c / math.sqrt(J), s / math.sqrt(J)]])
        return np.array([lam_small, lam_big]), shapes

    # ---- forces and energy -------------------------------------------------
    def force(self, delta):
        return self.spring.force(delta, self.formulation)

    def potential(self, delta):
        return self.spring.potential(delta, self.formulation)

    def energy(self, delta1, delta2, delta_dot1, delta_dot2):
        """Total energy ``T + V(δ1) + V(δ2)`` [J] from spring coordinates."""
        # T in (u̇, θ̇), not as ½ δ̇ᵀ M_δ δ̇: when m and J/L² differ by orders of
        # magnitude M_δ's entries nearly cancel and that form loses digits
        ud, thd = self.from_delta(np.asarray(delta_dot1, float), np.asarray(delta_dot2, float))
        return self.kinetic_energy(ud, thd) + self.potential(delta1) + self.potential(delta2)

    def kinetic_energy(self, u_dot, theta_dot):
        """``T = ½ (m u̇² + J θ̇²)`` [J] from the generalised velocities [m/s, rad/s]."""
        u_dot, theta_dot = np.asarray(u_dot, float), np.asarray(theta_dot, float)
        return 0.5 * (self.m * u_dot * u_dot + self.J * theta_dot * theta_dot)

    # ---- coordinates ---------------------------------------------------------
    def to_delta(self, u, theta):
        """``(δ1, δ2) = (u + Lθ, u − Lθ)`` (Eq. 17)."""
        return u + self.L * theta, u - self.L * theta

    def from_delta(self, delta1, delta2):
        """``(u, θ) = ((δ1 + δ2)/2, (δ1 − δ2)/(2L))`` (Eq. 19)."""
        return 0.5 * (delta1 + delta2), (delta1 - delta2) / (2 * self.L)

    def acceleration_delta(self, delta1, delta2):
        """``δ̈ = −G f(δ)``."""
        g11, g12 = self.inverse_mass_delta
        f1, f2 = self.force(delta1), self.force(delta2)
        return -(g11 * f1 + g12 * f2), -(g12 * f1 + g11 * f2)

    def zone(self, delta1, delta2, delta_dot1=0.0, delta_dot2=0.0):
        """Zone 1-4 (I-IV) of a state (Eq. 13, Table 3).

        On a boundary (δi = 0 exactly) the zone is the one the motion enters:
        decided by the sign of δ̇i, then of δ̈i. A spring at rest at zero counts as
        in tension (δ ≥ 0).
        """
        a1, a2 = self.acceleration_delta(delta1, delta2)
        t1 = _entering_tension(delta1, delta_dot1, a1)
        t2 = _entering_tension(delta2, delta_dot2, a2)
        z = zone_of_signs(t1, t2)
        return int(z) if z.ndim == 0 else z


def _entering_tension(d, v, a):
    d, v, a = (np.asarray(x, dtype=float) for x in (d, v, a))
    return np.where(d != 0, d > 0, np.where(v != 0, v > 0, a >= 0))
