"""``flangedyn identify``: output and refusals (exit 2, one line, no traceback)."""

import json

import numpy as np
import pytest

import flangedyn as fd
from flangedyn.record import model_channel, read_record_csv, write_record_csv
from helpers import run_cli


@pytest.fixture(scope="module")
def record_csv(tmp_path_factory):
    s = fd.System(1000, 2500, 1, fd.make_spring("bilinear"), damping=6000.0)
    t = np.linspace(0, 0.6, 1200)
    r = fd.simulate(s, theta_dot0=1.0, t_eval=t)
    rng = np.random.default_rng(0)
    ch = {c: model_channel(r, c) for c in ("theta", "accel@1.2")}
    ch = {c: v + 0.02 * v.std() * rng.standard_normal(v.size) for c, v in ch.items()}
    path = tmp_path_factory.mktemp("rec") / "rec.csv"
    write_record_csv(path, t, ch)
    return path


def test_json_has_the_issue_fields_and_out_is_a_record(record_csv, tmp_path):
    out = tmp_path / "fitted.csv"
    p = run_cli("identify", str(record_csv), "--model", "bilinear", "--fit",
                "a,b,damping,theta_dot0", "--fix", "m=1000,J=2500,L=1", "--json",
                "--out", str(out))
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    for key in ("estimates", "stderr", "interval95"):
        assert set(d[key]) == {"a", "b", "damping", "zeta", "theta_dot0"}
    assert abs(d["estimates"]["a"] / 19_045e3 - 1) < 0.01
    assert abs(d["estimates"]["damping"] / 6000 - 1) < 0.05
    lo, hi = d["interval95"]["b"]
    assert lo < d["estimates"]["b"] < hi
    assert isinstance(d["warnings"], list)
    assert set(d["rms"]) == set(d["r2"]) == {"theta", "accel@1.2"}
    assert d["n_simulations"] > 0 and d["seconds"] > 0
    fitted = read_record_csv(out)
    assert fitted.names == ["theta", "accel@1.2"]
    measured = read_record_csv(record_csv)
    assert np.array_equal(fitted.t, measured.t)
    e = fitted.channels["theta"] - measured.channels["theta"]
    assert np.sqrt(np.mean(e * e)) == pytest.approx(d["rms"]["theta"], rel=1e-3)


def test_human_output_names_estimates_and_channels(record_csv):
    p = run_cli("identify", str(record_csv), "--fit", "a,b,theta_dot0",
                "--fix", "damping=6000")
    assert p.returncode == 0, p.stderr
    assert "a = 1.90" in p.stdout and "95 %" in p.stdout
    assert "accel@1.2: RMS residual" in p.stdout


def _write(tmp_path, text, name="bad.csv"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


ROWS = "".join(f"{i * 1e-3},{np.sin(i / 5):.6f}\n" for i in range(40))


@pytest.mark.parametrize("text, needle", [
    ("t,theta\n0,1\n0.2,2\n0.1,3\n" + "".join(f"{1 + i},{i % 4}\n" for i in range(20)),
     "times must increase strictly"),
    ("t,theta\n0,1\n0.1,NaN\n" + ROWS.replace("0.0", "1.0"), "not a finite number"),
    ("t,theta\n0,1\n0.1,2\n", "too short"),
    ("t,theta,u\n" + "".join(f"{i},{i % 3},{7}\n" for i in range(20)), "channel u is constant"),
    ("t,theta,force\n" + "".join(f"{i},{i % 3},{i}\n" for i in range(20)),
     "column 'force' is not a channel"),
    ("time,theta\n" + ROWS, "header must be t and one or more channels"),
    ("", "empty file"),
])
def test_bad_records_exit_2_with_one_line(tmp_path, text, needle):
    p = run_cli("identify", _write(tmp_path, text), "--fit", "a,b,theta_dot0")
    assert p.returncode == 2
    assert needle in p.stderr and p.stderr.count("\n") == 1, p.stderr
    assert p.stdout == ""


@pytest.mark.parametrize("args, needle", [
    (["--fit", "a,q"], "cannot fit 'q'"),
    (["--fix", "m=heavy"], "--fix m: not a number"),
    (["--fix", "m"], "expected NAME=VALUE"),
    (["--fix", "w=1"], "cannot fix w"),
    (["--fix", "m=-5"], "m must be"),
    (["--fit", "a,b", "--fix", "a=1e7"], "a is both fitted"),
    (["--max-seconds", "0.001"], "over this limit of 0.001 s: shorten the record"),
    (["--model", "spline"], "invalid choice"),
    (["--out", "/nonexistent/dir/x.csv"], "--out: cannot write"),
    (["--max-nfev", "0"], "max_nfev must be a positive integer"),
    (["--fix", "damping=10,zeta=0.1"], "give damping or zeta, not both"),
])
def test_bad_requests_exit_2_with_one_line(record_csv, args, needle):
    p = run_cli("identify", str(record_csv), *args)
    assert p.returncode == 2
    assert needle in p.stderr and p.stderr.count("\n") == 1, p.stderr


def test_missing_file_exits_2(tmp_path):
    p = run_cli("identify", str(tmp_path / "none.csv"))
    assert p.returncode == 2 and "cannot read" in p.stderr
