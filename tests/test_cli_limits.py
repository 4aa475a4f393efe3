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
    # an endless file refused at all is a file read to its size limit only (the
    # timeout is a guard against a hang, not a measure of speed)
    p, _ = run("fit", "/dev/zero", "--model", "cubic", timeout=120)
    assert p.returncode == 2 and "larger than" in p.stderr and "Traceback" not in p.stderr


def test_fit_refuses_junk_in_one_line(tmp_path):
    f = tmp_path / "junk.csv"
    f.write_bytes(bytes(range(256)) * 100)
    p, _ = run("fit", str(f), "--model", "cubic")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr


def test_an_unreachable_scheduler_is_one_line_within_ten_seconds(tmp_path):
    """Refused in one line after the scheduler timeout (5 s), not dask's own 30 s:
    the time beyond what the same sweep takes without a scheduler (the command's own
    start and runs, measured now: a loaded machine starts Python slowly) stays under
    the 5 s and a margin."""
    from flangedyn.executor import SCHEDULER_TIMEOUT
    q, base = run("sweep", "--preset", "fig22", "--vary", "L=1,2", "--workers", "1",
                  "--out", str(tmp_path / "b.csv"), timeout=60)
    assert q.returncode == 0, q.stderr
    p, seconds = run("sweep", "--preset", "fig22", "--vary", "L=1,2", "--scheduler",
                     "tcp://127.0.0.1:1", "--out", str(tmp_path / "s.csv"), timeout=60)
    assert p.returncode == 2 and "cannot reach the dask scheduler" in p.stderr
    assert "Traceback" not in p.stderr and p.stderr.count("\n") == 1, p.stderr
    assert seconds - base < float(SCHEDULER_TIMEOUT.rstrip("s")) + 5, (seconds, base)


def test_sweep_checks_its_output_before_running(tmp_path, capsys, monkeypatch):
    import flangedyn.sweep
    out = tmp_path / "missing" / "s.csv"

    def no_run(*a, **k):
        raise AssertionError("a run started before the output was checked")
    # refused before 400 runs, not after
    monkeypatch.setattr(flangedyn.sweep, "simulate", no_run)
    with pytest.raises(SystemExit) as e:
        main(["sweep", "--preset", "fig22", "--vary", "L=0.5:4:400", "--out", str(out)])
    assert e.value.code == 2 and "--out: cannot write" in capsys.readouterr().err


def _one_line_error(capsys, *args):
    with pytest.raises(SystemExit) as e:
        main(list(args))
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("flangedyn: error: ")
    return err


def test_a_sweep_of_a_trillion_values_is_refused_at_parse_time(tmp_path, capsys):
    # the values were built (np.linspace) before any check: a MemoryError traceback
    err = _one_line_error(capsys, "sweep", "--vary", "L=0.5:1:1000000000000",
                          "--out", str(tmp_path / "s.csv"))
    assert "--vary L: COUNT must be from 1 to 100000, got 1000000000000" in err


def test_a_sweep_grid_too_large_is_refused_before_it_is_built(tmp_path, capsys):
    # each count is allowed, their product is not: refused as a grid, not as a run
    err = _one_line_error(capsys, "sweep", "--vary", "L=0.5:1:1000", "--vary",
                          "m=100:200:1000", "--out", str(tmp_path / "s.csv"))
    assert "the grid has 1e+06 runs (1000 × 1000), over this limit of 100000" in err
    assert "lower the --vary COUNTs" in err


def test_a_long_simulate_is_refused_for_its_memory():
    # within the time budget (~40 s of solver work) but ~10^7 switches: 3-5 GB of
    # dicts and ~450 MB of JSON; refused before it starts (a real process: the one
    # the user runs)
    p, _ = run("simulate", "--t-end", "1e5", "--json", timeout=20)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "of memory" in p.stderr and "over this limit of 500 MB" in p.stderr
    assert "lower t_end to about" in p.stderr and "raise --max-memory-mb" in p.stderr
    assert p.stdout == ""


def _advised(err, knob):
    import re
    return re.search(rf"lower {knob} to about ([0-9.e+]+)", err).group(1)


def test_the_memory_refusal_names_a_knob_that_works(capsys):
    # switches: lower --t-end as advised, or raise --max-memory-mb
    args = ["simulate", "--t-end", "2000", "--json"]
    err = _one_line_error(capsys, *args, "--max-memory-mb", "150")
    assert "of memory" in err and "over this limit of 150 MB" in err
    assert "raise --max-memory-mb" in err
    t_ok = _advised(err, "t_end")
    assert 100 < float(t_ok) < 2000
    assert main(["simulate", "--t-end", t_ok, "--json", "--max-memory-mb", "150"]) == 0
    assert main([*args, "--max-memory-mb", "400"]) == 0
    capsys.readouterr()
    # points: lower --points as advised
    err = _one_line_error(capsys, "simulate", "--points", "200001", "--max-memory-mb", "50")
    n_ok = int(float(_advised(err, "--points")))
    assert 2 <= n_ok < 200001
    assert main(["simulate", "--points", str(n_ok), "--max-memory-mb", "50"]) == 0
    err = _one_line_error(capsys, "simulate", "--max-memory-mb", "0")
    assert "--max-memory-mb must be > 0" in err
