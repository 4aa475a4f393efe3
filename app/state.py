"""The dashboard's state: a param.Parameterized with no Panel widgets.

It holds every control's value, turns them into a flangedyn System and initial
state, runs the simulation and keeps the last good result. Errors become a
message; the last good result stays.
"""

from __future__ import annotations

import ctypes
import gc
import json
import logging
import math

import param

import flangedyn as fd
from flangedyn.analysis import json_safe, summary
from flangedyn.presets import PRESETS
from flangedyn.springs import FORMULATION_HELP

log = logging.getLogger("flangedyn.app")

try:
    _LIBC = ctypes.CDLL("libc.so.6")
    _LIBC.malloc_trim
except (OSError, AttributeError):
    _LIBC = None


def free_session_memory(session_context):
    """On session close: collect the session's figures and results at once and
    hand the freed pages back to the OS (glibc keeps them otherwise).

    Lives here, not in dashboard.py: Bokeh runs dashboard.py as a throw-away
    module whose globals are gone by the time a session is destroyed."""
    gc.collect()
    if _LIBC is not None:
        _LIBC.malloc_trim(0)

CUSTOM = "custom"


def clean(x: float) -> float:
    """``x`` to 12 significant digits: the float noise of a slider's arithmetic or of
    m·L² gone (1.2000000000000002 -> 1.2, 1440.0000000000005 -> 1440.0), and more
    digits than any control sets."""
    return float(f"{x:.12g}") if math.isfinite(x) else x
_DEFAULT_COEFFS = {name: cls().coefficients for name, cls in fd.SPRING_MODELS.items()}


def coefficient_label(model: str, name: str) -> str | None:
    """'a — tension stiffness k+ [N/m]' or None when the model has no such coefficient."""
    info = fd.SPRING_MODELS[model].coefficient_info.get(name)
    return None if info is None else f"{name} — {info[1]} [{info[0]}]"


class FlangeState(param.Parameterized):
    """Every control of the dashboard, in the command line's snake-case names."""

    preset = param.Selector(default="fig22", objects=[CUSTOM, *PRESETS],
                            doc="An article parameter set; sets every control at once.")
    model = param.Selector(default="bilinear", objects=list(fd.SPRING_MODELS),
                           doc="The spring law (from the library's registry).")
    a = param.Number(default=_DEFAULT_COEFFS["bilinear"]["a"], doc="Coefficient a [SI].")
    b = param.Number(default=_DEFAULT_COEFFS["bilinear"]["b"], doc="Coefficient b [SI].")
    c = param.Number(default=_DEFAULT_COEFFS["cubic"]["c"], doc="Coefficient c [N/m] (cubic).")
    formulation = param.Selector(default="paper", objects=list(fd.FORMULATIONS))
    m = param.Number(default=1000.0, softbounds=(100.0, 5000.0), doc="Mass [kg].")
    J = param.Number(default=2500.0, softbounds=(100.0, 10000.0), doc="Inertia [kg·m²].")
    L = param.Number(default=1.0, softbounds=(0.1, 5.0), doc="Spring distance [m].")
    theta_dot0 = param.Number(default=1.0, softbounds=(0.0, 10.0),
                              doc="Transverse impact θ̇0 [rad/s].")
    u0 = param.Number(default=0.0, doc="Initial axial displacement [m].")
    theta0 = param.Number(default=0.0, doc="Initial rotation [rad].")
    u_dot0 = param.Number(default=0.0, doc="Initial axial velocity [m/s].")
    spring1_only = param.Boolean(default=False,
                                 doc="Start with only spring 1 moving: δ̇1(0) given, δ̇2(0) = 0.")
    delta_dot1_0 = param.Number(default=1.0, doc="δ̇1(0) [m/s] when only spring 1 moves.")
    damping = param.Number(default=0.0, doc="Viscous damper in parallel with each spring [N·s/m].")
    t_end = param.Number(default=1.0, softbounds=(0.05, 10.0), doc="Duration [s].")
    n_points = param.Integer(default=2001, doc="Output points.")

    # outputs (not controls)
    result = param.Parameter(default=None, precedence=-1)
    info = param.Dict(default={}, precedence=-1)
    message = param.String(default="", precedence=-1)
    message_kind = param.Selector(default="info", objects=["info", "warning", "danger"],
                                  precedence=-1)
    generation = param.Integer(default=0, precedence=-1)

    CONTROLS = ("model", "a", "b", "c", "formulation", "m", "J", "L", "theta_dot0", "u0",
                "theta0", "u_dot0", "spring1_only", "delta_dot1_0", "damping", "t_end",
                "n_points")
    #: the controls the dashboard sets with a slider (whose steps add float noise)
    SLIDER_SET = ("m", "J", "L", "theta_dot0")
    MAX_POINTS = 200_001
    MAX_T_END = 120.0

    def __init__(self, scheduler=None, **params):
        self._applying = False
        self.scheduler = scheduler
        super().__init__(**params)
        self.param.watch(self._on_controls, list(self.CONTROLS))
        if self.preset != CUSTOM and not self.matches_preset():
            self._applying = True
            try:
                self.param.update(**self.preset_values(self.preset))
            finally:
                self._applying = False
        self.compute()

    # ---- derived --------------------------------------------------------
    @property
    def coupling(self) -> float | None:
        """mL²/J, or None while the typed values make it meaningless."""
        try:
            r = self.m * self.L**2 / self.J
        except (ZeroDivisionError, TypeError):
            return None
        return r if math.isfinite(r) else None

    @property
    def formulation_help(self) -> str:
        return FORMULATION_HELP[self.formulation]

    def coefficients(self) -> dict:
        names = fd.SPRING_MODELS[self.model].coefficient_info
        return {k: getattr(self, k) for k in names}

    def build(self):
        """System and initial state from the controls; ValueError on bad input."""
        spring = fd.make_spring(self.model, **self.coefficients())
        system = fd.System(self.m, self.J, self.L, spring, self.formulation,
                           damping=self.damping)
        if self.spring1_only:
            state = fd.initial_state(system, u0=self.u0, theta0=self.theta0,
                                     delta_dot0=(self.delta_dot1_0, 0.0))
        else:
            state = fd.initial_state(system, u0=self.u0, theta0=self.theta0,
                                     u_dot0=self.u_dot0, theta_dot0=self.theta_dot0)
        v = self.t_end
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= self.MAX_T_END):
            raise ValueError(f"t_end must be > 0 and <= {self.MAX_T_END:g} s, got {v!r}")
        if not (2 <= int(self.n_points) <= self.MAX_POINTS):
            raise ValueError(f"n_points must be from 2 to {self.MAX_POINTS}, got {self.n_points}")
        return system, state

    # ---- actions --------------------------------------------------------
    def compute(self) -> bool:
        """Simulate the current controls. True when a new result was stored."""
        try:
            system, state = self.build()
            res = fd.simulate(system, state, t_end=self.t_end, n_points=int(self.n_points))
            info = summary(res)
        except ValueError as e:
            self.param.update(message=str(e), message_kind="danger")
            return False
        except Exception as e:  # never a traceback in the page or the log
            log.error("simulation failed: %s: %s", type(e).__name__, e)
            self.param.update(message=f"internal error: {type(e).__name__}: {e}",
                              message_kind="danger")
            return False
        info["parameters"] = self.parameters()
        if res.ok:
            msg, kind = "", "info"
        else:
            msg, kind = f"{res.status}: {res.message} — showing the motion up to then", "warning"
        self.param.update(result=res, info=info, message=msg, message_kind=kind,
                          generation=self.generation + 1)
        return True

    def parameters(self) -> dict:
        return {k: getattr(self, k) for k in ("preset", *self.CONTROLS)}

    def summary_json(self) -> str:
        return json.dumps(json_safe(self.info), indent=1)

    @staticmethod
    def preset_values(name: str) -> dict:
        """The control values a preset stands for."""
        p = PRESETS[name]
        values = dict(model=p.model, formulation=p.formulation, m=p.m, J=p.J, L=p.L,
                      u0=p.u0, theta0=p.theta0, t_end=p.t_end, damping=0.0,
                      **{**_DEFAULT_COEFFS[p.model], **p.coefficients})
        if p.delta_dot0 is not None and p.delta_dot0[1] == 0:
            values.update(spring1_only=True, delta_dot1_0=p.delta_dot0[0], u_dot0=0.0,
                          theta_dot0=0.0)
        else:
            values.update(spring1_only=False, u_dot0=p.u_dot0, theta_dot0=p.theta_dot0)
        return values

    def matches_preset(self) -> bool:
        if self.preset == CUSTOM:
            return False
        return all(getattr(self, k) == v for k, v in self.preset_values(self.preset).items())

    def apply_preset(self, name: str) -> None:
        """Set every control from a preset at once (one recomputation)."""
        if name == CUSTOM:
            return
        self._applying = True
        try:
            self.param.update(preset=name, **self.preset_values(name))
        finally:
            self._applying = False
        self.request()

    def make_uncoupled(self) -> None:
        """J = m L²: the mass matrix in spring coordinates becomes diagonal."""
        self.J = clean(self.m * self.L**2)

    @param.depends("preset", watch=True)
    def _preset_chosen(self):
        if not self._applying and self.preset != CUSTOM:
            self.apply_preset(self.preset)

    def _on_controls(self, *events):
        if self._applying:
            return
        names = {e.name for e in events}
        self._applying = True
        try:
            # 1.2000000000000002 from a slider's steps is 1.2: no float noise in the
            # fields or the URL (only the sliders' values: a fitted coefficient keeps
            # every digit)
            noisy = {e.name: clean(e.new) for e in events if e.name in self.SLIDER_SET
                     and type(e.new) is float and clean(e.new) != e.new}
            if noisy:
                self.param.update(**noisy)
            if "model" in names and not names & {"a", "b", "c"}:
                # a new law starts from the article's coefficients for it
                self.param.update(**_DEFAULT_COEFFS[self.model])
            if self.preset != CUSTOM and not self.matches_preset():
                self.preset = CUSTOM  # a hand-made change leaves the preset
        finally:
            self._applying = False
        self.request()

    def request(self) -> None:
        """Ask for a recomputation. Synchronous here; the app replaces
        `scheduler` to coalesce a burst of changes into one computation."""
        if self.scheduler is None:
            self.compute()
        else:
            self.scheduler()
