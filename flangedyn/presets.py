"""The article's parameter sets, by name (model.md §6).

m = 1000 kg, L = 1 m throughout; the impact is θ̇0 = 1 rad/s. The "only spring 1
moving" presets (figs. 16, 20, 29, 33) start from δ̇1(0) = 1 m/s, δ̇2(0) = 0: the
article does not give the value, so we take the spring speed that the standard
impact gives (L·θ̇0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .simulate import initial_state
from .springs import make_spring
from .system import State, System

QUADRATIC = {"a": 26_481e3, "b": 25_297e3}
CUBIC = {"a": 66_720e3, "b": 19_019e3, "c": 27_478e3}
BILINEAR = {"a": 19_045e3, "b": 29_130e3}
LINEAR = {"a": 22_102e3}


@dataclass(frozen=True)
class Preset:
    name: str
    title: str
    model: str
    coefficients: dict
    J: float
    m: float = 1000.0
    L: float = 1.0
    u0: float = 0.0
    theta0: float = 0.0
    u_dot0: float = 0.0
    theta_dot0: float = 1.0
    delta_dot0: tuple[float, float] | None = None
    formulation: str = "paper"
    t_end: float = 1.0
    notes: str = ""
    varied: dict = field(default_factory=dict)

    def system(self) -> System:
        return System(self.m, self.J, self.L, make_spring(self.model, **self.coefficients),
                      self.formulation)

    def initial(self) -> State:
        return initial_state(self.system(), u0=self.u0, theta0=self.theta0,
                             u_dot0=self.u_dot0, theta_dot0=self.theta_dot0,
                             delta_dot0=self.delta_dot0)

    def parameters(self) -> dict:
        """Flat simulate parameters (snake case, SI), with the initial velocities
        resolved to (u̇0, θ̇0)."""
        st = self.initial()
        return {"model": self.model, **{k: self.coefficients.get(k) for k in "abc"},
                "m": self.m, "J": self.J, "L": self.L, "u0": st.u, "theta0": st.theta,
                "u_dot0": st.u_dot, "theta_dot0": st.theta_dot,
                "formulation": self.formulation, "t_end": self.t_end}


_SPRING1 = dict(theta_dot0=0.0, delta_dot0=(1.0, 0.0))

PRESETS: dict[str, Preset] = {p.name: p for p in (
    Preset("fig12", "Linear springs, transverse impact (Fig. 12)", "linear", LINEAR, 2500.0),
    Preset("fig13", "Quadratic law, uncoupled (mL² = J), impact (Figs. 13-15)", "quadratic",
           QUADRATIC, 1000.0, varied={"theta_dot0": [0.5, 2, 3, 5]}),
    Preset("fig16", "Quadratic law, uncoupled, only spring 1 moving (Fig. 16)", "quadratic",
           QUADRATIC, 1000.0, **_SPRING1),
    Preset("fig17", "Quadratic law, coupled (mL² ≠ J), impact (Figs. 17-19)", "quadratic",
           QUADRATIC, 2500.0, varied={"theta_dot0": [0.5, 2, 3, 5]}),
    Preset("fig20", "Quadratic law, coupled, only spring 1 moving (Fig. 20)", "quadratic",
           QUADRATIC, 2500.0, **_SPRING1),
    Preset("fig22", "Bilinear springs, coupled, impact (Figs. 22-25)", "bilinear",
           BILINEAR, 2500.0, varied={"L": [0.4, 0.5, 0.9, 1, 2, 4]}),
    Preset("fig26", "Cubic law, uncoupled, impact (Figs. 26-28)", "cubic", CUBIC, 1000.0,
           varied={"theta_dot0": [0.5, 2, 3, 5]}),
    Preset("fig29", "Cubic law, uncoupled, only spring 1 moving (Fig. 29)", "cubic",
           CUBIC, 1000.0, **_SPRING1),
    Preset("fig30", "Cubic law, coupled, impact (Figs. 30-32)", "cubic", CUBIC, 2500.0,
           notes="the article prints the quadratic a, b here (a copy slip); "
                 "we use the cubic coefficients of Figs. 26-29",
           varied={"theta_dot0": [0.5, 1, 2, 3]}),
    Preset("fig33", "Cubic law, coupled, only spring 1 moving (Fig. 33)", "cubic",
           CUBIC, 2500.0, **_SPRING1),
)}


def get_preset(name: str) -> Preset:
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"preset must be one of {', '.join(PRESETS)}, got {name!r}") from None
