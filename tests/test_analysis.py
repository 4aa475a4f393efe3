import math

import numpy as np
import pytest

import flangedyn as fd
from flangedyn import analysis
from flangedyn.analysis import dominant_frequency, natural_frequencies_hz, summary, zone_modes
from helpers import article_system


def test_dominant_frequency_interpolates_between_bins():
    t = np.linspace(0, 1, 2001)
    for f in (7.3, 21.83, 33.96, 101.01):
        peak = dominant_frequency(t, np.sin(2 * math.pi * f * t + 0.3))
        assert peak.frequency_hz == pytest.approx(f, rel=2e-3)


def test_dominant_frequency_is_honest_on_short_and_flat_records():
    t = np.linspace(0, 0.05, 201)
    short = dominant_frequency(t, np.sin(2 * math.pi * 10 * t))  # half a cycle
    assert short.frequency_hz is None and "too short" in short.reason
    flat = dominant_frequency(t, np.zeros_like(t))
    assert flat.frequency_hz is None and flat.reason == "no motion"


def test_zone_modes_closed_forms_eqs_34_40():
    s = article_system("bilinear", J=2500.0)
    kp, km = s.spring.a, s.spring.b
    modes = zone_modes(s)
    two_pi = 2 * math.pi
    # zones I and III are uncoupled: ω² = 2k/m axial, 2kL²/J transverse
    for z, k in ((1, kp), (3, km)):
        f = sorted([math.sqrt(2 * k / s.m) / two_pi, math.sqrt(2 * k * s.L**2 / s.J) / two_pi])
        assert modes[z].frequencies_hz == pytest.approx(tuple(f), rel=1e-12)
    # zones II and IV: roots of det(K − ω² M) = 0 (Eq. 40)
    K = s.stiffness_matrix(kp, km)
    tr = K[0, 0] / s.m + K[1, 1] / s.J
    det = (K[0, 0] * K[1, 1] - K[0, 1] ** 2) / (s.m * s.J)
    w2 = sorted([(tr - math.sqrt(tr * tr - 4 * det)) / 2, (tr + math.sqrt(tr * tr - 4 * det)) / 2])
    for z in (2, 4):
        assert modes[z].frequencies_hz == pytest.approx(tuple(math.sqrt(w) / two_pi for w in w2))
        shape = modes[z].shapes
        assert abs(shape[0, 0]) > 0 and abs(shape[1, 0]) > 0   # coupled modes
    assert abs(modes[1].shapes[1, 0]) < 1e-12 or abs(modes[1].shapes[0, 0]) < 1e-12


def test_summary_fields_and_zones_visited():
    r = fd.simulate(article_system("bilinear"), theta_dot0=1.0)
    info = summary(r)
    # the zones in order of first visit, recomputed from the sampled zone
    first_seen = list(dict.fromkeys(r.zone.tolist()))
    assert info["zones_visited"] == [fd.ZONE_NAMES[z] for z in first_seen]
    assert info["switches"] == [sw.as_dict() for sw in r.switches]
    assert info["max_abs"]["delta1"] == pytest.approx(np.abs(r.delta1).max())
    assert set(info["natural_frequencies_hz"]) == {"I", "II", "III", "IV"}
    assert info["dominant_frequency_hz"]["theta"] == pytest.approx(
        natural_frequencies_hz(r.system)["II"][0], rel=0.15)


def test_summary_reports_the_predictability_horizon():
    chaotic = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("bilinear", a=19_045e3, b=19_045e6))
    r = fd.simulate(chaotic, theta_dot0=1.0)
    info = summary(r)
    h = info["predictability_horizon_s"]
    assert h is not None and 0 < h < 0.8
    # the summary reuses the run as the reference: the same figure as computed afresh
    from flangedyn.dynamics import predictability_horizon
    assert h == pytest.approx(predictability_horizon(chaotic, r.initial, 1.0))
    assert f"~{h:.2g} s" in info["predictability"]["note"]
    assert info["predictability"]["max_separation"] > info["predictability"]["threshold"]
    regular = summary(fd.simulate(article_system("bilinear"), theta_dot0=1.0))
    assert regular["predictability_horizon_s"] is None
    assert regular["predictability"]["note"].startswith("stays predictable over the run")
    skipped = summary(r, predictability_horizon=False)
    assert skipped["predictability_horizon_s"] is None
    assert skipped["predictability"]["note"] == "not computed"


def test_summary_energy_headline_is_literal():
    r = fd.simulate(article_system("quadratic", J=1000.0), theta_dot0=30.0)
    info = summary(r, predictability_horizon=False)
    lit = float(np.max(np.abs(r.energy - r.energy0)) / abs(r.energy0))
    assert info["energy_drift_over_E0"] == pytest.approx(lit, rel=1e-12)
    assert info["energy_drift_over_scale"] * info["energy_scale_J"] == pytest.approx(
        lit * abs(info["energy0_J"]), rel=1e-12)
    keys = list(info)
    assert keys.index("energy_drift_over_E0") < keys.index("energy_drift_over_scale")


# ---- frequencies from a sampling that resolves the motion --------------------------
# fig22 (the article's bilinear case, θ̇0 = 1 rad/s): its dominant frequencies, from
# the independent check of the library (a run sampled far finer than the motion)
FIG22_F_U, FIG22_F_THETA = 33.96, 21.83


def _fig22(t_end, n_points=2001):
    from flangedyn.presets import PRESETS
    p = PRESETS["fig22"]
    return fd.simulate(p.system(), p.initial(), t_end=t_end, n_points=n_points)


def test_a_long_coarse_run_reports_the_frequencies_of_the_motion_not_its_alias():
    r = _fig22(100.0)          # 2001 instants over 100 s: 20 a second for a 34 Hz motion
    resolution = 1.0 / 100.0   # the record's: 1 / T
    info = summary(r, predictability_horizon=False)
    f = info["dominant_frequency_hz"]
    assert f["u"] == pytest.approx(FIG22_F_U, abs=resolution)
    assert f["theta"] == pytest.approx(FIG22_F_THETA, abs=resolution)
    assert "re-run" in info["dominant_frequency_note"]["u"]
    # the output itself is what aliases: its samples read as they are give the alias ...
    alias = dominant_frequency(r.t, r.u).frequency_hz
    assert abs(alias - FIG22_F_U) > 10
    # ... unless the caller says how fast the signal can be: then no number
    fmax = analysis.highest_frequency_hz(r.system, r.initial)
    honest = dominant_frequency(r.t, r.u, max_frequency_hz=fmax)
    assert honest.frequency_hz is None and "aliasing" in honest.reason
    # the run itself: its frequencies from a sampling that resolves it
    peaks = analysis.dominant_frequencies(r)
    assert peaks["theta"].frequency_hz == pytest.approx(FIG22_F_THETA, abs=resolution)
    assert peaks["u"].frequency_hz == pytest.approx(FIG22_F_U, abs=resolution)


def test_an_output_that_resolves_the_motion_is_read_as_it_is():
    r = _fig22(1.0)            # 2000 instants a second: > 20 per period of 38.4 Hz
    fs = analysis.frequency_sampling(r)
    assert not fs.resampled and fs.samples_per_period >= analysis.SAMPLES_PER_PERIOD
    peaks = analysis.dominant_frequencies(r)
    assert peaks["u"].reason == "" and peaks["theta"].reason == ""
    assert peaks["u"].frequency_hz == pytest.approx(FIG22_F_U, abs=1.0)   # 1 s: 1 Hz


def test_beyond_the_cap_the_frequency_is_null_with_a_note():
    r = _fig22(400.0)          # resolving 400 s needs 20 × 38.4 × 400 > 2**18 instants
    info = summary(r, predictability_horizon=False)
    assert info["dominant_frequency_hz"] == {"u": None, "theta": None}
    note = info["dominant_frequency_note"]["u"]
    assert "cap" in note and f"{analysis.MAX_FREQUENCY_POINTS}" in note and "alias" in note
    # the same at a lower cap on a run that the default cap resolves
    r = _fig22(100.0)
    p = analysis.resolved_frequency(r, "u", max_points=10_000)
    assert p.frequency_hz is None and "over the cap of 10000" in p.reason


def test_frequencies_stop_at_an_escape():
    from flangedyn.presets import PRESETS
    p = PRESETS["fig17"]
    r = fd.simulate(p.system(), theta_dot0=20.0, t_end=1.0)
    assert r.status == "escaped" and r.past_escape.any()
    fs = analysis.frequency_sampling(r)
    assert fs.t[-1] <= r.t_escape and fs.t.size == r.escape_index
