"""The dashboard's state: a param.Parameterized with no Panel widgets.

It holds every control's value, turns them into a flangedyn System and initial
state (`flangedyn.params.build`, the one builder, with the plausible ranges), checks
the run's estimated work against the page's budget before it starts, runs the
simulation and keeps the last good result. Errors and refusals become a message; the
last good result stays, marked stale (`freshness`).

In a served page the solve runs on `SOLVE_POOL`, threads shared by every session of
the server, never on the session's event loop (`submit`); only the latest request's
result is stored.
"""

from __future__ import annotations

import ctypes
import gc
import json
import logging
import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from typing import NamedTuple

import param

import flangedyn as fd
from flangedyn.analysis import json_safe, summary
from flangedyn.limits import (PAGE_MEMORY, PAGE_POINTS, PAGE_SECONDS, check_budget,
                              check_parameters)
from flangedyn.params import build as build_run
from flangedyn.presets import PRESETS
from flangedyn.springs import FORMULATION_HELP

from .numbers import significant

log = logging.getLogger("flangedyn.app")

try:
    _LIBC = ctypes.CDLL("libc.so.6")
    _LIBC.malloc_trim
except (OSError, AttributeError):
    _LIBC = None


#: sessions closing within this many seconds of one another share one collection
COLLECT_AFTER_S = 2.0
_collect_timer: threading.Timer | None = None
_collect_lock = threading.Lock()


def _collect() -> None:
    global _collect_timer
    with _collect_lock:
        _collect_timer = None
    gc.collect()
    if _LIBC is not None:
        _LIBC.malloc_trim(0)


def free_session_memory(session_context):
    """On session close: collect the session's figures and results soon and hand
    the freed pages back to the OS (glibc keeps them otherwise).

    One full collection for a burst of closing sessions (a class leaving, the
    unused sessions of a crawler), COLLECT_AFTER_S after the first, on a timer
    thread, instead of one per session. A collection holds the GIL throughout, so
    the event loop waits for it wherever it runs (0.05-0.3 s): the gain is the
    number of them. (Collections already run on any thread: the automatic ones.)

    Lives here, not in dashboard.py: Bokeh runs dashboard.py as a throw-away
    module whose globals are gone by the time a session is destroyed."""
    global _collect_timer
    with _collect_lock:
        if _collect_timer is None:
            _collect_timer = threading.Timer(COLLECT_AFTER_S, _collect)
            _collect_timer.daemon = True
            _collect_timer.start()

CUSTOM = "custom"

#: the server's solver threads, shared by every session: one per core (the kernels
#: release the GIL, so a solve holds up no event loop, only other solves)
SOLVE_POOL = ThreadPoolExecutor(max_workers=os.cpu_count() or 1,
                                thread_name_prefix="flangedyn-solve")


class Job(NamedTuple):
    """One run the controls asked for, checked and within the budget."""

    system: fd.System
    initial: fd.State
    t_end: float
    n_points: int
    parameters: dict


def solve(job: Job) -> tuple:
    """(result, summary) of a checked run. Touches no state: runs on any thread."""
    res = fd.simulate(job.system, job.initial, t_end=job.t_end, n_points=job.n_points)
    info = summary(res)
    info["parameters"] = job.parameters
    return res, info


def clean(x: float) -> float:
    """``x`` to 12 significant digits: the float noise of a slider's arithmetic or of
    m·L² gone (1.2000000000000002 -> 1.2, 1440.0000000000005 -> 1440.0), and more
    digits than any control sets."""
    return float(f"{x:.12g}") if math.isfinite(x) else x


class _KeepsWhenEmptied:
    """A number control that an emptied field (its text deleted: the browser sends
    None) leaves as it was: the owner says so (``_emptied``), and the fields show the
    value again. None never reaches a watcher (a slider cannot show it)."""

    def __set__(self, obj, val):
        if val is None and isinstance(obj, param.Parameterized):
            obj._emptied(self.name)
            return
        super().__set__(obj, val)


class Number(_KeepsWhenEmptied, param.Number):
    pass


class Integer(_KeepsWhenEmptied, param.Integer):
    pass


class Rounded(Number):
    """A Number stored `clean`: what a slider sends (1 + 20 × 0.01 is
    1.2000000000000002 in floating point) is kept, shown and put in the URL as 1.2.
    Rounded when set, before any watcher sees it: every field and the URL agree."""

    def __set__(self, obj, val):
        super().__set__(obj, clean(val) if type(val) is float else val)


class Significant(Number):
    """A Number stored to 5 significant digits (`numbers.significant`): a fitted
    coefficient (300467735.0317238 N/m) is kept, shown and put in the URL as what
    the fit can tell, 300470000; the article's stiffnesses have five digits too."""

    def __set__(self, obj, val):
        super().__set__(obj, significant(val) if type(val) is float else val)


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
    a = Significant(default=_DEFAULT_COEFFS["bilinear"]["a"], doc="Coefficient a [SI].")
    b = Significant(default=_DEFAULT_COEFFS["bilinear"]["b"], doc="Coefficient b [SI].")
    c = Significant(default=_DEFAULT_COEFFS["cubic"]["c"], doc="Coefficient c [N/m] (cubic).")
    formulation = param.Selector(default="paper", objects=list(fd.FORMULATIONS))
    # the sliders' values (Rounded: no float noise from a slider's steps)
    m = Rounded(default=1000.0, softbounds=(100.0, 5000.0), doc="Mass [kg].")
    J = Rounded(default=2500.0, softbounds=(100.0, 10000.0), doc="Inertia [kg·m²].")
    L = Rounded(default=1.0, softbounds=(0.1, 5.0), doc="Spring distance [m].")
    theta_dot0 = Rounded(default=1.0, softbounds=(0.0, 10.0),
                         doc="Transverse impact θ̇0 [rad/s].")
    u0 = Number(default=0.0, doc="Initial axial displacement [m].")
    theta0 = Number(default=0.0, doc="Initial rotation [rad].")
    u_dot0 = Number(default=0.0, doc="Initial axial velocity [m/s].")
    spring1_only = param.Boolean(default=False,
                                 doc="Start with only spring 1 moving: δ̇1(0) given, δ̇2(0) = 0.")
    delta_dot1_0 = Number(default=1.0, doc="δ̇1(0) [m/s] when only spring 1 moves.")
    damping = Number(default=0.0, doc="Viscous damper in parallel with each spring [N·s/m].")
    t_end = Number(default=1.0, softbounds=(0.05, 10.0), doc="Duration [s].")
    n_points = Integer(default=2001, doc="Output points.")

    # outputs (not controls)
    result = param.Parameter(default=None, precedence=-1)
    info = param.Dict(default={}, precedence=-1)
    message = param.String(default="", precedence=-1)
    message_kind = param.Selector(default="info", objects=["info", "warning", "danger"],
                                  precedence=-1)
    generation = param.Integer(default=0, precedence=-1)
    freshness = param.Selector(
        default="fresh", objects=["fresh", "computing", "stale"], precedence=-1,
        doc="fresh: the result is of the current controls; computing: a newer request "
            "is being computed; stale: the controls were refused, the result is of "
            "earlier values")

    CONTROLS = ("model", "a", "b", "c", "formulation", "m", "J", "L", "theta_dot0", "u0",
                "theta0", "u_dot0", "spring1_only", "delta_dot1_0", "damping", "t_end",
                "n_points")
    #: the page's budget of one run: output points, estimated solver seconds
    MAX_POINTS = PAGE_POINTS
    MAX_SECONDS = PAGE_SECONDS

    def __init__(self, scheduler=None, **params):
        self._applying = False
        self._ticket = 0  # requests made; a result is stored only for the latest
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
        """mL²/J from valid m, J and L only (positive, in the plausible ranges);
        None while any of them is not."""
        system = self._inertia()
        return None if system is None else system.coupling

    @property
    def uncoupled(self) -> bool | None:
        """The mass matrix in spring coordinates is diagonal (`System.is_uncoupled`);
        None while m, J or L is not valid."""
        system = self._inertia()
        return None if system is None else system.is_uncoupled

    def _inertia(self) -> fd.System | None:
        # a System of the valid m, J and L only (its spring law does not matter here)
        try:
            check_parameters({"m": self.m, "J": self.J, "L": self.L})
            return fd.System(m=self.m, J=self.J, L=self.L)
        except ValueError:
            return None

    @property
    def formulation_help(self) -> str:
        return FORMULATION_HELP[self.formulation]

    def coefficients(self) -> dict:
        names = fd.SPRING_MODELS[self.model].coefficient_info
        return {k: getattr(self, k) for k in names}

    def flat_parameters(self) -> dict:
        """The controls as `flangedyn.params.build` reads them (flat, SI)."""
        p = {k: getattr(self, k) for k in ("model", "formulation", "m", "J", "L", "damping",
                                           "u0", "theta0", "u_dot0", "theta_dot0", "t_end")}
        p.update(self.coefficients())
        if self.spring1_only:
            # δ̇ given: the u̇0 and θ̇0 fields are not used, so not checked either
            p.update(u_dot0=0.0, theta_dot0=0.0, delta_dot0=(self.delta_dot1_0, 0.0))
        return p

    def build(self):
        """System and initial state from the controls (`flangedyn.params.build`,
        plausible ranges checked); ValueError on bad input."""
        t = self.t_end
        if not (isinstance(t, (int, float)) and math.isfinite(t) and t > 0):
            raise ValueError(f"t_end must be finite and > 0 s, got {t!r}")
        return build_run(self.flat_parameters(), plausible=True)

    def prepare(self) -> Job:
        """The run the controls ask for, checked and costed before it starts:
        ValueError naming what is wrong, or what to lower when the estimated work
        is over the page's budget (`MAX_SECONDS`, `MAX_POINTS`). Microseconds."""
        n = self.n_points
        if not (isinstance(n, int) and 2 <= n <= self.MAX_POINTS):
            raise ValueError(f"n_points must be from 2 to {self.MAX_POINTS}, got {n!r}")
        system, initial = self.build()
        try:
            cost = fd.estimate_cost(system, self.t_end, n, initial)
        except (ArithmeticError, OverflowError):  # too large to count: over any budget
            raise ValueError("this run's work cannot even be estimated: lower t_end, the "
                             "stiffness or the impact") from None
        if not math.isfinite(cost.seconds):
            cost = cost._replace(seconds=float("inf"))
        check_budget(cost, self.t_end, seconds=self.MAX_SECONDS, points=self.MAX_POINTS,
                     memory=PAGE_MEMORY)
        return Job(system, initial, float(self.t_end), n, self.parameters())

    # ---- actions --------------------------------------------------------
    def compute(self) -> bool:
        """Simulate the current controls here and now. True when a new result was
        stored."""
        try:
            res, info = solve(self.prepare())
        except ValueError as e:
            self.refuse(e)
            return False
        except Exception as e:  # never a traceback in the page or the log
            self._failed(e)
            return False
        self._store(res, info)
        return True

    def submit(self, deliver, done=None) -> None:
        """Compute the current controls off the event loop.

        Checked here at once (a refusal shows at once), solved on `SOLVE_POOL`;
        ``deliver(fn)`` must run ``fn`` on the session's event loop (it is called
        from the solve thread), where the result is stored unless a newer request
        came in meanwhile: only the latest request's result is shown. Then
        ``done(latest)`` is called there, ``latest`` False when the result was
        dropped for a newer request."""
        ticket = self._ticket
        try:
            job = self.prepare()
        except ValueError as e:
            self.refuse(e)
            if done is not None:
                done(True)
            return
        future = SOLVE_POOL.submit(solve, job)
        future.add_done_callback(lambda f: deliver(partial(self._finish, ticket, f, done)))

    def _finish(self, ticket, future, done) -> None:
        latest = ticket == self._ticket
        try:
            if latest:
                try:
                    res, info = future.result()
                except ValueError as e:
                    self.refuse(e)
                except Exception as e:
                    self._failed(e)
                else:
                    self._store(res, info)
        finally:
            if done is not None:
                done(latest)

    def refuse(self, error: ValueError) -> None:
        """The controls cannot be run: say why; the figures shown are stale."""
        self.param.update(message=str(error), message_kind="danger", freshness="stale")

    def _failed(self, error: Exception) -> None:
        # a bug, not a value: its type in the log, never a traceback or the page's data
        log.error("simulation failed: %s", type(error).__name__)
        self.param.update(message=f"internal error: {type(error).__name__}: {error}",
                          message_kind="danger", freshness="stale")

    def _store(self, res, info) -> None:
        if res.ok:
            msg, kind = "", "info"
        else:
            msg, kind = f"{res.status}: {res.message} — showing the motion up to then", "warning"
        self.param.update(result=res, info=info, message=msg, message_kind=kind,
                          generation=self.generation + 1)
        # after the figures' update, so that a page never says fresh over old figures
        self.freshness = "fresh"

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
        try:
            self.J = clean(fd.System.uncoupled_inertia(self.m, self.L))
        except ValueError:  # m or L not valid: their own fields say so
            pass

    @param.depends("preset", watch=True)
    def _preset_chosen(self):
        if not self._applying and self.preset != CUSTOM:
            self.apply_preset(self.preset)

    def _emptied(self, name: str) -> None:
        """``name``'s field was emptied: it keeps its value, and the page says so."""
        value = getattr(self, name)
        self.param.update(message=f"the {name} field was emptied: {name} keeps its value "
                                  f"{value:g} (type a number to change it)",
                          message_kind="warning")
        self.param.trigger(name)  # the fields show the value again

    def _on_controls(self, *events):
        # a value shown again (`_emptied`'s trigger; inside Panel's batch of a widget's
        # change it comes as a change to the same value)
        events = [e for e in events if e.type != "triggered" and e.old is not e.new
                  and e.old != e.new]
        if self._applying or not events:
            return
        names = {e.name for e in events}
        self._applying = True
        try:
            if "model" in names and not names & {"a", "b", "c"}:
                # a new law starts from the article's coefficients for it
                self.param.update(**_DEFAULT_COEFFS[self.model])
            if self.preset != CUSTOM and not self.matches_preset():
                self.preset = CUSTOM  # a hand-made change leaves the preset
        finally:
            self._applying = False
        self.request()

    def request(self) -> None:
        """Ask for a recomputation. Synchronous here; the app sets `scheduler`,
        which coalesces a burst of changes into one computation off the event loop
        (`submit`): until its result is stored the figures are marked computing."""
        self._ticket += 1
        if self.scheduler is None:
            self.compute()
        else:
            self.freshness = "computing"
            self.scheduler()
