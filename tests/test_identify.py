"""Identification of the joint from noisy synthetic impact records (issue 26)."""

import math

import numpy as np
import pytest

import flangedyn as fd
from flangedyn.identify import Cancelled, estimate_identification, identify
from flangedyn.record import Record, model_channel, parse_record_csv

NOISE = 0.02


def synthetic(system, channels, *, theta_dot0=1.0, u_dot0=0.0, t_end=0.6, n=1200, t0=0.0,
              seed=0):
    """A record of ``system`` after an impact at ``t0``, each channel with white noise
    of ``NOISE`` times its standard deviation."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, t_end, n)
    r = fd.simulate(system, theta_dot0=theta_dot0, u_dot0=u_dot0, t_eval=t[t >= t0] - t0)
    out = {}
    for c in channels:
        y = np.zeros(n)
        y[t >= t0] = model_channel(r, c)
        out[c] = y + NOISE * y.std() * rng.standard_normal(n)
    return Record(t, out)


def joint(model, damping=0.0, **coeffs):
    return fd.System(1000.0, 2500.0, 1.0, fd.make_spring(model, **coeffs), damping=damping)


def start_from(model):
    """What the engineer knows: the body, and the law's article defaults."""
    return joint(model)


def rel(a, b):
    return abs(a - b) / abs(b)


# (model, channels, impact, tolerance on the stiffness coefficients, on the others)
LAWS = [("linear", ["theta"], 1.0, 0.01, None),
        ("bilinear", ["accel@1.2"], 1.0, 0.01, None),
        ("quadratic", ["theta", "u"], 2.0, 0.01, 0.05),
        ("cubic", ["delta1", "delta2"], 2.0, 0.01, 0.15)]


@pytest.mark.parametrize("model, channels, impact, tol_k, tol_nl", LAWS)
def test_recovers_each_law_from_a_noisy_record(model, channels, impact, tol_k, tol_nl):
    true = joint(model)
    true = joint(model, damping=true.damping_for_ratio(0.02))
    rec = synthetic(true, channels, theta_dot0=impact)
    cls = fd.SPRING_MODELS[model]
    res = identify(rec, start_from(model), fit=(*cls.coefficient_info, "damping",
                                                 "theta_dot0"))
    for name in cls.coefficient_info:
        tol = tol_k if name in cls.stiff_coefficients else tol_nl
        assert rel(res.estimates[name], getattr(true.spring, name)) < tol, name
        lo, hi = res.interval95[name]
        assert lo < res.estimates[name] < hi
    assert rel(res.estimates["damping"], true.damping) < 0.05
    assert rel(res.estimates["theta_dot0"], impact) < 0.01
    for c in channels:
        assert res.r2[c] > 0.99
        # the residual is the noise: its RMS is NOISE times the channel's spread
        assert res.rms[c] == pytest.approx(NOISE * rec.channels[c].std(), rel=0.1)
    assert res.warnings == []
    assert res.n_simulations > 0 and res.seconds > 0


def test_time_offset_and_impact_of_a_damped_bilinear_joint():
    true = joint("bilinear")
    true = joint("bilinear", damping=true.damping_for_ratio(0.02))
    rec = synthetic(true, ["accel@1.2"], t0=0.037, t_end=0.8, n=1600, seed=3)
    res = identify(rec, start_from("bilinear"),
                   fit=("a", "b", "damping", "theta_dot0", "t0"))
    assert rel(res.estimates["a"], true.spring.a) < 0.02
    assert rel(res.estimates["b"], true.spring.b) < 0.02
    assert rel(res.estimates["zeta"], 0.02) < 0.1
    assert abs(res.estimates["t0"] - 0.037) < 1e-4
    lo, hi = res.interval95["t0"]
    assert lo < res.estimates["t0"] < hi
    names, corr = res.correlation
    assert names == ["a", "b", "damping", "theta_dot0", "t0"]
    assert np.allclose(np.diag(corr), 1.0)


def test_compression_stiffness_of_a_record_that_never_compresses_is_named():
    # an axial push, recorded for less than half a period: both springs only stretch
    true = joint("bilinear")
    rec = synthetic(true, ["u"], theta_dot0=0.0, u_dot0=0.1, t_end=0.012, n=200)
    res = identify(rec, start_from("bilinear"), fit=("a", "b", "u_dot0"),
                   fix={"theta_dot0": 0.0})
    assert res.stderr["b"] is None and res.interval95["b"] is None
    assert any(w.startswith("b (the compression stiffness) is not determined")
               and "never enters compression" in w for w in res.warnings)
    # what the record does hold is still determined
    assert rel(res.estimates["a"], true.spring.a) < 0.01
    assert res.interval95["a"] is not None


def test_mass_that_a_rotation_record_does_not_see_is_named():
    true = joint("linear", damping=3000.0)
    rec = synthetic(true, ["theta"])
    res = identify(rec, start_from("linear"), fit=("a", "damping", "theta_dot0", "m"))
    assert res.stderr["m"] is None
    assert any(w.startswith("m is not determined") for w in res.warnings)
    assert rel(res.estimates["a"], true.spring.a) < 0.01


def test_stiffness_and_inertia_free_together_cannot_be_told_apart():
    true = joint("bilinear", damping=3000.0)
    rec = synthetic(true, ["accel@1.2"])
    res = identify(rec, start_from("bilinear"),
                   fit=("a", "b", "m", "J", "damping", "theta_dot0"))
    for name in ("a", "b", "m", "J"):
        assert res.stderr[name] is None and res.interval95[name] is None, name
    assert any("cannot be told apart" in w and "m" in w and "J" in w
               for w in res.warnings)
    # the ratio the record does determine is right, and so is the impact
    assert rel(res.estimates["a"] / res.estimates["J"], true.spring.a / true.J) < 0.01
    assert res.interval95["theta_dot0"] is not None


def test_rotation_alone_cannot_say_which_stiffness_is_tension():
    true = joint("bilinear", damping=3000.0)
    rec = synthetic(true, ["theta"])
    res = identify(rec, start_from("bilinear"), fit=("a", "b", "damping", "theta_dot0"))
    assert any(w.startswith("a and b can be swapped") for w in res.warnings)
    pair = sorted((res.estimates["a"], res.estimates["b"]))
    assert rel(pair[0], true.spring.a) < 0.01 and rel(pair[1], true.spring.b) < 0.01


def test_auto_ranks_the_laws_by_bic_and_picks_the_true_one():
    true = joint("quadratic", damping=2000.0)
    rec = synthetic(true, ["theta", "u"], theta_dot0=2.0)
    res = identify(rec, start_from("bilinear"), fit=("damping", "theta_dot0"),
                   model="auto")
    assert res.model in ("quadratic", "cubic")   # cubic holds quadratic (a = 0 …)
    bics = [c["bic"] for c in res.candidates]
    assert bics == sorted(bics) and len(bics) == len(fd.SPRING_MODELS)
    assert {c["model"] for c in res.candidates} == set(fd.SPRING_MODELS)
    linear = next(c for c in res.candidates if c["model"] == "linear")
    assert linear["bic"] > res.bic
    assert res.warnings[0].startswith(f"model choice: {res.model}")


def test_a_parameter_stopped_by_its_bound_is_named_and_gets_no_interval():
    true = joint("bilinear", damping=3000.0)
    rec = synthetic(true, ["accel@1.2"])
    res = identify(rec, start_from("bilinear"), fit=("a", "b", "theta_dot0"),
                   fix={"damping": 3000.0}, bounds={"a": (1e6, 1.5e7)})
    assert res.estimates["a"] == pytest.approx(1.5e7, rel=1e-6)
    assert res.interval95["a"] is None
    assert any(w.startswith("a (the tension stiffness) ended at its bound")
               for w in res.warnings)


def test_refused_before_any_simulation_when_over_the_budget():
    rec = synthetic(joint("bilinear"), ["theta"])
    calls = []
    with pytest.raises(ValueError, match="over this limit of 0.001 s"):
        identify(rec, start_from("bilinear"), fit=("a", "b", "theta_dot0"),
                 max_seconds=1e-3, progress=lambda i, n: calls.append(i))
    assert calls == []
    plan = estimate_identification(rec, start_from("bilinear"), 3, max_nfev=10, restarts=1)
    assert plan["simulations"] == 3 + 10 * 4 + 1 and plan["seconds"] > 0


def test_progress_is_bounded_and_cancel_stops_it():
    rec = synthetic(joint("bilinear"), ["theta"])
    seen = []
    res = identify(rec, start_from("bilinear"), fit=("a", "b", "theta_dot0"),
                   progress=lambda i, n: seen.append((i, n)))
    assert seen and all(i <= n for i, n in seen) and seen[-1][0] == res.n_simulations
    done = []
    with pytest.raises(Cancelled):
        identify(rec, start_from("bilinear"), fit=("a", "b", "theta_dot0"),
                 cancel=lambda: len(done) >= 5, progress=lambda i, n: done.append(i))
    assert done == [1, 2, 3, 4, 5]   # polled before each simulation: none after


@pytest.mark.parametrize("fit, fix, needle", [
    (("a", "q"), {}, "cannot fit 'q'"),
    (("a", "b"), {}, "theta_dot0 (the impact) must be fitted or fixed"),
    ((), {"theta_dot0": 1.0}, "fit names no parameter"),
    (("a",), {"theta_dot0": 1.0, "w": 2.0}, "cannot fix w"),
])
def test_bad_requests_are_refused_by_name(fit, fix, needle):
    rec = synthetic(joint("bilinear"), ["theta"])
    with pytest.raises(ValueError) as e:
        identify(rec, start_from("bilinear"), fit=fit, fix=fix)
    assert needle in str(e.value)


@pytest.mark.parametrize("text, needle", [
    ("t,theta\n" + "".join(f"{i * 1e-3},{math.sin(i)}\n" for i in range(5)), "too short"),
    ("t,theta\n0,1\n0.1,nan\n" + "".join(f"{0.2 + i},{i}\n" for i in range(20)),
     "line 3: not a finite number"),
    ("t,theta\n0,1\n0.2,2\n0.1,3\n" + "".join(f"{1 + i},{i}\n" for i in range(20)),
     "line 4: times must increase strictly"),
    ("t,theta,u\n" + "".join(f"{i},{i % 3},{1.5}\n" for i in range(20)), "channel u is constant"),
    ("t,theta,speed\n" + "".join(f"{i},{i % 3},{i}\n" for i in range(20)),
     "column 'speed' is not a channel"),
    ("t,theta,\n" + "".join(f"{i},{i % 3},{i}\n" for i in range(20)), "column 3 has no name"),
    ("t,accel@x\n" + "".join(f"{i},{i % 3}\n" for i in range(20)), "needs a distance x"),
])
def test_bad_records_are_refused_in_one_line(text, needle):
    with pytest.raises(ValueError) as e:
        parse_record_csv(text)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_accelerometer_channel_is_the_acceleration_at_its_point():
    s = joint("bilinear", damping=2000.0)
    t = np.linspace(0, 0.2, 4001)
    r = fd.simulate(s, theta_dot0=1.0, t_eval=t)
    a = model_channel(r, "accel@0.7")
    # against differentiating the velocities numerically
    num = np.gradient(r.u_dot, t) + 0.7 * np.gradient(r.theta_dot, t)
    assert np.max(np.abs(a - num)[5:-5]) < 2e-3 * np.max(np.abs(a))
