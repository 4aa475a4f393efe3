"""Backbones (flangedyn.dynamics.backbone) and the amplitude spectrum (analysis.spectrum)."""

import json
import math

import numpy as np
import pytest

import flangedyn as fd
from helpers import run_cli
from flangedyn.analysis import dominant_frequency, natural_frequencies_hz, spectrum
from flangedyn.dynamics import backbone, backbone_cost
from flangedyn.presets import PRESETS


def preset(name):
    p = PRESETS[name]
    return p.system(), p.initial()


@pytest.mark.parametrize("J", [2500.0, 1000.0])
def test_bilinear_backbone_is_flat(J):
    # f(λδ) = λ f(δ): the motion from λ θ̇0 is λ times the motion from θ̇0
    s = fd.System(1000.0, J, 1.0, fd.make_spring("bilinear", a=19_045e3, b=29_130e3))
    impacts = [0.1, 0.5, 1.0, 4.0]
    bb = backbone(s, fd.State(), impacts)
    assert bb.status == ("ok",) * 4
    np.testing.assert_allclose(bb.energy_J, 0.5 * J * np.square(impacts), rtol=1e-14)
    ft = bb.f_theta_hz
    assert np.all(np.isfinite(ft))
    np.testing.assert_allclose(ft, ft[0], rtol=1e-9)
    if J == 2500.0:     # coupled: u moves too, at its own (flat) frequency
        np.testing.assert_allclose(bb.f_u_hz, bb.f_u_hz[0], rtol=1e-9)
        assert abs(bb.f_u_hz[0] - ft[0]) > 1.0
    # between the zones' natural frequencies
    nat = [f for fs in natural_frequencies_hz(s).values() for f in fs]
    assert min(nat) <= ft[0] <= max(nat)


@pytest.mark.parametrize("name, impacts", [("fig17", [0.5, 3.0, 5.0]),
                                           ("fig30", [0.5, 2.0, 3.0])])
def test_polynomial_backbone_matches_long_runs_and_moves(name, impacts):
    s, _ = preset(name)
    bb = backbone(s, fd.State(), impacts)
    for v, fu, ft in zip(impacts, bb.f_u_hz, bb.f_theta_hz):
        r = fd.simulate(s, fd.State(theta_dot=v), t_end=10.0, n_points=20001)
        amp = max(np.abs(r.delta1).max(), np.abs(r.delta2).max())
        long_u = dominant_frequency(r.t, r.u, scale=amp).frequency_hz
        long_t = dominant_frequency(r.t, r.theta, scale=amp / s.L).frequency_hz
        assert fu == pytest.approx(long_u, rel=1e-5)
        assert ft == pytest.approx(long_t, rel=1e-5)
    # the frequency depends on the energy, far beyond the estimates' agreement
    assert abs(bb.f_u_hz[-1] - bb.f_u_hz[0]) > 1e-3 * bb.f_u_hz[0]


def test_backbone_reports_no_motion_and_escape():
    s, _ = preset("fig13")
    bb = backbone(s, fd.State(), [0.0, 1.0, 200.0])
    assert math.isnan(bb.f_theta_hz[0]) and bb.note[0] == "no motion"
    assert bb.status[1] == "ok" and np.isfinite(bb.f_theta_hz[1])
    assert bb.status[2] == "escaped" and math.isnan(bb.f_theta_hz[2])
    d = bb.as_dict()
    assert d["f_theta_hz"][0] is None and d["theta_dot0"] == [0.0, 1.0, 200.0]


def test_backbone_runs_sampled_too_coarsely_read_the_motion_not_its_alias(monkeypatch):
    # a backbone run's output is capped (MAX_SECTION_POINTS); at a cap of 2001 a
    # 100 s fig22 run has 20 instants a second for a 34 Hz motion. fig22's dominant
    # frequencies, from the independent check: 33.96 Hz (u), 21.83 Hz (θ)
    from flangedyn.dynamics import backbones   # where the backbone reads the cap
    monkeypatch.setattr(backbones, "MAX_SECTION_POINTS", 2001)
    s, st = preset("fig22")
    bb = backbone(s, st, [1.0], t_end=100.0)
    assert bb.f_u_hz[0] == pytest.approx(33.96, abs=0.01)       # 1/T = 0.01 Hz
    assert bb.f_theta_hz[0] == pytest.approx(21.83, abs=0.01)
    assert "re-run" in bb.note[0]


def test_backbone_runs_resolve_the_motion_themselves():
    # sampled at >= 20 instants per period of the fastest motion: read as they are
    from flangedyn.analysis import SAMPLES_PER_PERIOD, highest_frequency_hz
    from flangedyn.dynamics.backbones import _backbone_points
    s, st = preset("fig22")
    n = _backbone_points(s, st, 10.0, None)
    assert (n - 1) / (10.0 * highest_frequency_hz(s, st)) >= SAMPLES_PER_PERIOD
    bb = backbone(s, st, [1.0], t_end=10.0)
    assert bb.note == ("",) and bb.f_u_hz[0] == pytest.approx(33.96, abs=0.1)


@pytest.mark.parametrize("values", [[], [math.nan], "x", np.ones(1001)])
def test_backbone_bad_impacts(values):
    s, st = preset("fig22")
    with pytest.raises(ValueError, match="theta_dot0"):
        backbone(s, st, values)


def test_backbone_cost_is_the_sum():
    s, st = preset("fig22")
    c = backbone_cost(s, st, [1.0, 2.0])
    one = backbone_cost(s, st, [1.0])
    assert c.seconds == pytest.approx(2 * one.seconds)


def test_spectrum_of_a_sinusoid():
    # linear springs after an impact: θ = (θ̇0/ω) sin ωt, u ≡ 0
    s, st = preset("fig12")
    w = math.sqrt(2 * s.spring.a * s.L**2 / s.J)
    f = w / (2 * math.pi)
    # a record holding exactly 40 periods puts f on a bin
    n = 4001
    t_end = 40 / f * (n - 1) / n
    r = fd.simulate(s, st, t_end=t_end, n_points=n)
    sp = spectrum(r)
    i = int(np.argmax(sp.theta_rad))
    assert sp.frequency_hz[i] == pytest.approx(f, rel=1e-9)
    assert sp.theta_rad[i] == pytest.approx(st.theta_dot / w, rel=1e-3)
    assert np.max(sp.u_m) == 0.0 and sp.u_mean_m == 0.0
    assert sp.resolution_hz == pytest.approx(1 / (n * t_end / (n - 1)))
    assert sp.natural_frequencies_hz == natural_frequencies_hz(s)
    # zero padding: the same peak, closer bins
    padded = spectrum(r, pad=4)
    assert padded.frequency_hz.size == 4 * n // 2 + 1
    assert np.max(padded.theta_rad) == pytest.approx(sp.theta_rad[i], rel=1e-9)


def test_spectrum_peaks_at_the_dominant_frequencies():
    s, st = preset("fig22")
    r = fd.simulate(s, st, t_end=4.0, n_points=8001)
    sp = spectrum(r, pad=8)
    amp = max(np.abs(r.delta1).max(), np.abs(r.delta2).max())
    for arr, x, sc in ((sp.u_m, r.u, amp), (sp.theta_rad, r.theta, amp / s.L)):
        peak = sp.frequency_hz[int(np.argmax(arr))]
        assert peak == pytest.approx(dominant_frequency(r.t, x, scale=sc).frequency_hz, rel=2e-3)
    json.dumps(sp.as_dict())


def test_spectrum_bad_input():
    s, st = preset("fig22")
    with pytest.raises(ValueError, match="8 output"):
        spectrum(fd.simulate(s, st, t_end=0.01, n_points=5))
    with pytest.raises(ValueError, match="pad"):
        spectrum(fd.simulate(s, st, t_end=0.1, n_points=101), pad=0)




def test_backbone_cli_json():
    proc = run_cli("backbone", "--preset", "fig17", "--theta-dot0", "0.5:3:3", "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    for key in ("theta_dot0", "f_u_hz", "f_theta_hz", "energy_J", "parameters"):
        assert key in info
    assert info["theta_dot0"] == [0.5, 1.75, 3.0]
    bb = backbone(*preset("fig17"), [0.5, 1.75, 3.0])
    assert info["f_u_hz"] == bb.f_u_hz.tolist() and info["energy_J"] == bb.energy_J.tolist()
    assert "theta_dot0" not in info["parameters"]


@pytest.mark.parametrize("spec, needle", [("1:2", "START:STOP:COUNT"), ("a,b", "START"),
                                          ("1:2:0", "COUNT"), ("1:2:5000", "COUNT"),
                                          ("1,nan", "finite"), ("1,5000", "θ̇0")])
def test_backbone_cli_bad_input(spec, needle):
    proc = run_cli("backbone", "--preset", "fig22", "--theta-dot0", spec)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert needle in proc.stderr and "Traceback" not in proc.stderr


def test_backbone_cli_is_bounded():
    proc = run_cli("backbone", "--preset", "fig26", "--theta-dot0", "1:2:500", "--t-end", "100")
    assert proc.returncode == 2 and "--max-seconds" in proc.stderr
