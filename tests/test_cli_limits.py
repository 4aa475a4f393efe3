"""The command line refuses what it cannot do, in one line, without a traceback,
and bounds every run before it starts (issue: one server a class can share)."""

import subprocess
import sys
import time

import pytest

from flangedyn.cli import main
from flangedyn.limits import RANGES


def run(*args, timeout=30):
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "flangedyn.cli", *args], capture_output=True,
                       text=True, timeout=timeout)
    return p, time.perf_counter() - t0


@pytest.mark.parametrize("args, says", [
    (["--t-end", "1e308"], "t_end must be from"),
    (["--L", "1e-308"], "L must be from"),
    (["--L", "1e300"], "L must be from"),
    (["--m", "1e-300"], "m must be from"),
    (["--a", "1e308", "--b", "1e308"], "a must be from"),
    (["--a", "1e30"], "a must be from"),
    (["--theta-dot0", "1e200"], "|L·θ̇0| must be from"),
    (["--model", "cubic", "--t-end", "90000"], "lower t_end to about"),
    (["--points", "20000000"], "--points must be from"),
    (["--max-seconds", "0"], "--max-seconds must be > 0"),
])
def test_simulate_refuses_in_one_line(args, says, capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", *args])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("flangedyn: error: ") and says in err
    assert "Traceback" not in err


def test_the_budget_flag_raises_the_limit(capsys):
    args = ["simulate", "--model", "cubic", "--t-end", "400", "--points", "11"]
    with pytest.raises(SystemExit):
        main([*args, "--max-seconds", "0.05"])
    assert "raise --max-seconds" in capsys.readouterr().err
    assert main([*args, "--max-seconds", "1000"]) == 0


def test_ranges_are_what_the_message_states(capsys):
    lo, hi, unit = RANGES["L"]
    assert main(["simulate", "--L", repr(hi), "--points", "11"]) == 0
    with pytest.raises(SystemExit):
        main(["simulate", "--L", repr(hi * 1.01)])
    assert f"from {lo:g} to {hi:g} {unit}" in capsys.readouterr().err


def test_fit_does_not_read_an_endless_file():
    p, seconds = run("fit", "/dev/zero", "--model", "cubic", timeout=20)
    assert p.returncode == 2 and "larger than" in p.stderr and "Traceback" not in p.stderr
    assert seconds < 10


def test_fit_refuses_junk_in_one_line(tmp_path):
    f = tmp_path / "junk.csv"
    f.write_bytes(bytes(range(256)) * 100)
    p, _ = run("fit", str(f), "--model", "cubic")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr


def test_an_unreachable_scheduler_is_one_line_within_ten_seconds(tmp_path):
    p, seconds = run("sweep", "--preset", "fig22", "--vary", "L=1,2", "--scheduler",
                     "tcp://127.0.0.1:1", "--out", str(tmp_path / "s.csv"), timeout=30)
    assert p.returncode == 2 and "cannot reach the dask scheduler" in p.stderr
    assert "Traceback" not in p.stderr and seconds < 10


def test_sweep_checks_its_output_before_running(tmp_path, capsys):
    out = tmp_path / "missing" / "s.csv"
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as e:
        main(["sweep", "--preset", "fig22", "--vary", "L=0.5:4:400", "--out", str(out)])
    assert e.value.code == 2 and "--out: cannot write" in capsys.readouterr().err
    assert time.perf_counter() - t0 < 2   # refused before 400 runs, not after
