import json

import numpy as np
import pytest

import flangedyn as fd
from helpers import run_cli
from flangedyn.cli import main
from flangedyn.presets import PRESETS
from flangedyn.result import CSV_COLUMNS




def test_csv_round_trip_equals_library(tmp_path):
    out = tmp_path / "r.csv"
    proc = run_cli("simulate", "--preset", "fig22", "--theta-dot0", "2", "--L", "0.9",
                   "--points", "501", "--t-end", "0.5", "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    header = out.read_text().splitlines()[0]
    assert header == ",".join(CSV_COLUMNS)
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data.shape == (501, len(CSV_COLUMNS))
    p = PRESETS["fig22"]
    s = fd.System(1000.0, 2500.0, 0.9, fd.make_spring("bilinear", **p.coefficients))
    r = fd.simulate(s, theta_dot0=2.0, t_end=0.5, n_points=501)
    for i, c in enumerate(CSV_COLUMNS):
        np.testing.assert_array_equal(data[:, i], r.columns()[c].astype(float), err_msg=c)
    assert info["status"] == "ok" and info["solver"] == "exact-modal"
    assert info["parameters"]["L"] == 0.9 and info["parameters"]["theta_dot0"] == 2.0
    assert info["switches"] == [sw.as_dict() for sw in r.switches]


def test_json_has_every_field():
    proc = run_cli("simulate", "--model", "cubic", "--J", "1000", "--json")
    info = json.loads(proc.stdout)
    for key in ("status", "message", "solver", "solve_seconds", "energy_drift",
                "energy_drift_over_E0", "energy_scale_J", "energy_drift_over_scale",
                "predictability_horizon_s", "zones_visited", "switches", "dominant_frequency_hz",
                "natural_frequencies_hz", "max_abs", "parameters"):
        assert key in info
    assert set(info["max_abs"]) == {"u", "theta", "delta1", "delta2"}
    assert set(info["dominant_frequency_hz"]) == {"u", "theta"}
    assert info["parameters"]["c"] == fd.Cubic().c and info["parameters"]["J"] == 1000
    assert 0 < info["solve_seconds"] < 1 and info["energy_drift"] < 1e-10


def test_linear_json_reports_no_axial_frequency():
    info = json.loads(run_cli("simulate", "--preset", "fig12", "--json").stdout)
    assert info["dominant_frequency_hz"]["u"] is None
    assert info["max_abs"]["u"] == 0.0


def test_escape_status_on_the_command_line():
    info = json.loads(run_cli("simulate", "--preset", "fig13", "--theta-dot0", "200",
                              "--json").stdout)
    assert info["status"] == "escaped" and info["t_stop"] < 1
    # the instant of the escape is a key of its own, and the one the message names
    assert 0 < info["t_escape"] <= info["t_stop"]
    assert f"at t = {info['t_escape']:.6g} s" in info["message"]


def test_no_escape_gives_a_null_instant():
    info = json.loads(run_cli("simulate", "--preset", "fig22", "--t-end", "0.2",
                              "--json").stdout)
    assert info["status"] == "ok" and info["t_escape"] is None


@pytest.mark.parametrize("args, needle", [
    (["--J", "0"], "J must"), (["--m", "-5"], "m must"), (["--L", "nan"], "L must"),
    (["--m", "abc"], "--m"), (["--model", "quartic"], "--model"),
    (["--preset", "fig99"], "--preset"), (["--points", "1"], "--points"),
    (["--t-end", "-1"], "t_end"), (["--model", "linear", "--c", "3"], "coefficient c"),
    (["--model", "bilinear", "--b", "-2"], "b must"), (["--formulation", "x"], "--formulation"),
    (["--theta-dot0", "inf"], "theta_dot0"),
])
def test_bad_input_exit_2_one_line(args, needle, capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", *args])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_bad_input_in_a_subprocess_has_no_traceback():
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-m", "flangedyn.cli", "simulate", "--J", "-3"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "flangedyn: error: J must be finite and > 0 kg·m², got -3.0"


def test_explicit_flags_override_preset():
    info = json.loads(run_cli("simulate", "--preset", "fig17", "--J", "1000", "--a", "1e7",
                              "--json").stdout)
    p = info["parameters"]
    assert p["J"] == 1000 and p["a"] == 1e7 and p["b"] == PRESETS["fig17"].coefficients["b"]


def test_presets_listing():
    proc = run_cli("presets", "--json")
    rows = json.loads(proc.stdout)
    assert set(rows) == set(PRESETS)
    assert {"fig12", "fig13", "fig16", "fig17", "fig20", "fig22", "fig26", "fig29",
            "fig30", "fig33"} <= set(rows)
    assert rows["fig16"]["u_dot0"] == 0.5 and rows["fig16"]["theta_dot0"] == 0.5
    text = run_cli("presets").stdout
    assert all(name in text for name in PRESETS)


def test_sweep_command_writes_the_table(tmp_path):
    out = tmp_path / "s.csv"
    proc = run_cli("sweep", "--preset", "fig22", "--vary", "L=0.5:2:3", "--vary",
                   "theta_dot0=1,2", "--t-end", "0.3", "--points", "601", "--out", str(out),
                   "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    assert "6/6 runs" in proc.stderr  # the progress bar
    lines = out.read_text().splitlines()
    assert lines[0] == ("L,theta_dot0,f_u_hz,f_theta_hz,zones_visited,axial_ratio,switches,"
                        "energy_drift,status")
    assert len(lines) == 7 and all(line.endswith(",ok") for line in lines[1:])


@pytest.mark.parametrize("args, needle", [
    (["--vary", "Q=1,2"], "must be one of"), (["--vary", "L=1:2"], "START:STOP:COUNT"),
    (["--vary", "L=1,2", "--J", "-1"], "J must"),
])
def test_sweep_bad_input_exit_2(args, needle, tmp_path):
    proc = run_cli("sweep", "--preset", "fig22", "--out", str(tmp_path / "x.csv"), *args)
    assert proc.returncode == 2 and needle in proc.stderr and proc.stderr.count("\n") == 1


CHAOTIC = ["--model", "bilinear", "--a", "19045e3", "--b", "19045e6", "--m", "1000",
           "--J", "2500", "--L", "1", "--theta-dot0", "1"]


def test_json_predictability_horizon_finite_for_chaos_null_when_regular():
    chaos = json.loads(run_cli("simulate", *CHAOTIC, "--json").stdout)
    h = chaos["predictability_horizon_s"]
    assert isinstance(h, float) and 0 < h < 0.8
    regular = json.loads(run_cli("simulate", "--preset", "fig22", "--json").stdout)
    assert "predictability_horizon_s" in regular and regular["predictability_horizon_s"] is None


def test_text_summary_says_how_long_the_motion_is_predictable(capsys):
    assert main(["simulate", *CHAOTIC]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("predictable for ~"))
    h = float(line.split("~")[1].split(" s")[0])
    assert 0 < h < 0.8 and "only statistically meaningful" in line
    assert main(["simulate", "--preset", "fig22"]) == 0
    assert "stays predictable over the run" in capsys.readouterr().out


def test_text_summary_headline_energy_is_over_e0(capsys):
    assert main(["simulate", "--preset", "fig17", "--theta-dot0", "18"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("energy error"))
    assert line.startswith("energy error max|E − E0| / |E0| ") and "E_scale" in line
