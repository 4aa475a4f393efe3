"""The static flange model (a reconstruction) and fitting spring laws to curves."""

import json
import math

import numpy as np
import pytest

from flangedyn import cli
from flangedyn.fit import fit_spring, parse_curve_csv, read_curve_csv
from flangedyn.flange import Flange

# docs/model.md §7, the worked example: F [N] -> (a [mm], F_B [N], δ0 [µm], F/δ0 [N/m])
WORKED = {1_000: (1.086, 28_634, 1.383, 7.23e8), 10_000: (14.73, 30_361, 24.34, 4.11e8),
          20_000: (29.76, 40_162, 78.12, 2.56e8)}


@pytest.mark.parametrize("F", WORKED)
def test_static_model_reproduces_the_worked_example(F):
    a, fb, d0, k = WORKED[F]
    s = Flange().tension(F)
    assert s["a"] * 1e3 == pytest.approx(a, abs=0.006)
    assert s["F_B"] == pytest.approx(fb, abs=1.0)
    assert s["delta0"] * 1e6 == pytest.approx(d0, abs=0.006)
    assert F / s["delta0"] == pytest.approx(k, rel=0.002)
    # the compatibility equation holds at the solution
    assert abs(Flange()._residual(s["a"], F)) < 1e-15


def test_small_load_is_linear_and_compression_is_springs_in_series():
    fl = Flange()
    k1, _ = fl.stiffness(1e-3)
    k2, _ = fl.stiffness(1e-1)
    assert k1 == pytest.approx(k2, rel=1e-4)          # linear as F -> 0
    assert fl.tension(1e-3)["a"] < 1e-8                # l_C -> l_B
    kg = fl.E_g * fl.t_C * fl.l / fl.t_g
    kfl = fl.E_FL * fl.t_C * fl.l / fl.t_F
    assert fl.compression_stiffness == pytest.approx(1 / (1 / kg + 1 / kfl), rel=1e-14)
    c = fl.load_curve(F_max=5e3, n=41)
    comp = c["load_N"] < 0
    assert np.allclose(c["displacement_m"][comp], c["load_N"][comp] / fl.compression_stiffness,
                       rtol=1e-14)
    assert c["load_N"].size == 41 and np.all(np.diff(c["displacement_m"]) > 0)


@pytest.mark.parametrize("name,value", [("t_F", 0.0), ("E_B", -1.0), ("W_f", math.nan),
                                        ("F_B0", -5.0)])
def test_invalid_geometry_is_refused_naming_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        Flange(**{name: value})


KNOWN = {"linear": {"a": 3.0e8},
         "bilinear": {"a": 2.0e8, "b": 9.0e8},
         "quadratic": {"a": -4.0e12, "b": 3.0e8},
         "cubic": {"a": 5.0e16, "b": -2.0e12, "c": 3.0e8}}


@pytest.mark.parametrize("model", KNOWN)
@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_fit_recovers_known_coefficients(model, noise):
    from flangedyn import make_spring
    rng = np.random.default_rng(7)
    d = np.linspace(-2e-5, 2e-5, 401)
    d = d[d != 0]
    f = make_spring(model, **KNOWN[model]).load(d)
    f_noisy = f + noise * np.max(np.abs(f)) * rng.standard_normal(d.size)
    fit = fit_spring(d, f_noisy, model)
    # exact data: to round-off; 1 % noise on 400 points: each coefficient within
    # a few standard errors, which is below 5 % here
    tol = 1e-9 if noise == 0 else 0.05
    for k, v in KNOWN[model].items():
        assert fit.coefficients[k] == pytest.approx(v, rel=tol), k
    assert fit.r2 > (1 - 1e-12 if noise == 0 else 0.99)
    assert fit.max_residual_N == pytest.approx(np.max(np.abs(f_noisy - fit.predict(d))))


def test_fit_warns_of_a_load_maximum_and_a_soft_origin():
    d = np.linspace(-1e-4, 1e-4, 201)
    # k = 2aδ + b vanishes at δ = -b/(2a) = 5e-5 m: inside the data, a load maximum
    fit = fit_spring(d, -3e12 * d**2 + 3e8 * d, "quadratic")
    (w,) = [w for w in fit.warnings if "dF/dδ = 0" in w]
    assert w.startswith("load maximum inside the data") and "δ = 5e-05 m" in w
    # the dynamics' "barrier" (escape past the potential's maximum) is another
    # thing: the fit's warning must not use the word
    assert not any("barrier" in w for w in fit.warnings)
    # mirrored law: the turning point is in compression, the largest compressive load
    fit = fit_spring(d, 3e12 * d**2 + 3e8 * d, "quadratic")
    assert any(w.startswith("load minimum inside the data") and "δ = -5e-05 m" in w
               for w in fit.warnings)
    # turning point outside the data: no warning
    assert not fit_spring(d / 10, -3e12 * (d / 10)**2 + 3e8 * d / 10, "quadratic").warnings
    fit = fit_spring(d, -1e8 * d, "linear")
    assert any("not stiff" in w for w in fit.warnings)


def test_load_maximum_is_not_the_escape_barrier():
    """The fit's turning point (dF/dδ = 0) and the dynamics' barrier (f = 0, the
    potential's maximum) are different points, in both formulations."""
    from flangedyn import make_spring
    q = make_spring("quadratic", a=-3e12, b=3e8)
    d = np.linspace(-1e-4, 1.2e-4, 221)
    fit = fit_spring(d, q.load(d), "quadratic")
    (w,) = [w for w in fit.warnings if "dF/dδ = 0" in w]
    x = float(w.split("at δ = ")[1].split(" m")[0])
    assert x == pytest.approx(-q.b / (2 * q.a), rel=1e-3)      # 5e-5 m
    assert q.barriers("load-curve") == [pytest.approx(-q.b / q.a)]      # 1e-4 m
    assert q.barriers("paper") == [pytest.approx(-q.b / (3 * q.a))]    # 3.3e-5 m
    for barrier in (q.barriers("load-curve")[0], q.barriers("paper")[0]):
        assert abs(barrier - x) > 0.3 * x


@pytest.mark.parametrize("text,msg", [
    ("", "empty file"),
    ("x,y\n1,2\n", "header must be"),
    ("displacement_m,load_N\n", "no data rows"),
    ("displacement_m,load_N\n1e-5,1\nabc,2\n", "line 3: not a number"),
    ("displacement_m,load_N\n1e-5,1\n2e-5,\n", "line 3: missing value"),
    ("displacement_m,load_N\n1e-5,1\nnan,2\n", "not a finite"),
])
def test_bad_csv_gets_its_message(text, msg):
    with pytest.raises(ValueError, match=msg):
        parse_curve_csv(text)


def test_single_branch_data_is_refused_for_bilinear():
    d = np.linspace(1e-6, 1e-5, 10)
    with pytest.raises(ValueError, match="single-branch"):
        fit_spring(d, 1e8 * d, "bilinear")
    assert any("single-branch" in w for w in fit_spring(d, 1e8 * d, "linear").warnings)


def test_too_many_rows_is_refused():
    text = "displacement_m,load_N\n" + "".join(f"{i}e-9,{i}\n" for i in range(100_001))
    with pytest.raises(ValueError, match="at most 100000"):
        parse_curve_csv(text)


def test_cli_flange_then_fit_round_trip(tmp_path, capsys):
    out = tmp_path / "curve.csv"
    assert cli.main(["flange", "--out", str(out), "--f-max", "10000", "--points", "101"]) == 0
    d, f = read_curve_csv(str(out))
    assert d.size == 101
    capsys.readouterr()
    assert cli.main(["fit", str(out), "--model", "bilinear", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["model"] == "bilinear" and set(info["coefficients"]) == {"a", "b"}
    assert info["coefficients"]["b"] == pytest.approx(Flange().compression_stiffness, rel=1e-9)
    assert 0.9 < info["r2"] <= 1 and isinstance(info["warnings"], list)


def test_cli_fit_bad_data_exits_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("displacement_m,load_N\n1,2\nx,3\n")
    with pytest.raises(SystemExit) as e:
        cli.main(["fit", str(bad), "--model", "cubic"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "line 3" in err[0]


# ---- too few points, repeated displacements, implausible loads ---------------------
def test_one_point_is_too_few_for_any_law(tmp_path, capsys):
    one = tmp_path / "one.csv"
    one.write_text("displacement_m,load_N\n1e-5,100\n")
    with pytest.raises(SystemExit) as e:
        cli.main(["fit", str(one), "--model", "linear"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "too few points for a linear fit" in err and "R² = nan" not in err
    # each law needs one point more than its coefficients
    for model, n_coef in (("linear", 1), ("bilinear", 2), ("quadratic", 2), ("cubic", 3)):
        d = np.array([-2e-5, 1e-5, 2e-5, 3e-5][:n_coef])
        with pytest.raises(ValueError, match=f"too few points for a {model} fit"):
            fit_spring(d, 1e8 * d, model)
        d = np.array([-2e-5, 1e-5, 2e-5, 3e-5][:n_coef + 1])
        fit = fit_spring(d, 1e8 * d + 1e3 * d**2 / 1e-5, model)   # enough: R² a number
        assert math.isfinite(fit.r2)


def test_a_constant_load_is_refused_rather_than_r2_nan():
    d = np.array([1e-5, 2e-5, 3e-5])
    with pytest.raises(ValueError, match="all 3 loads are 5 N"):
        fit_spring(d, np.full(3, 5.0), "linear")


def test_repeated_displacements_are_fitted_by_least_squares():
    # repeated measurements at the same displacements: the least-squares slope
    # through the origin is Σ δF / Σ δ² (closed form, computed here independently)
    text = ("displacement_m,load_N\n1e-5,1000\n1e-5,1100\n1e-5,900\n2e-5,2100\n"
            "-1e-5,-3000\n-1e-5,-3100\n")
    d, f = parse_curve_csv(text)
    assert d.size == 6
    fit = fit_spring(d, f, "linear")
    assert fit.coefficients["a"] == pytest.approx(float(d @ f / (d @ d)), rel=1e-12)
    bil = fit_spring(d, f, "bilinear")
    t = d > 0
    assert bil.coefficients["a"] == pytest.approx(float(d[t] @ f[t] / (d[t] @ d[t])), rel=1e-12)
    assert bil.coefficients["b"] == pytest.approx(3050 / 1e-5, rel=1e-12)   # mean of the two
    # the quadratic's two coefficients from the normal equations
    X = np.column_stack([d**2, d])
    a, b = np.linalg.solve(X.T @ X, X.T @ f)
    q = fit_spring(d, f, "quadratic")
    assert q.coefficients["a"] == pytest.approx(a, rel=1e-9)
    assert q.coefficients["b"] == pytest.approx(b, rel=1e-9)


def test_too_few_distinct_displacements_counts_the_repeats():
    d = np.array([1e-5, 1e-5, 1e-5, 0.0])    # one displacement off 0, given 3 times
    with pytest.raises(ValueError, match="given 3 times") as e:
        fit_spring(d, np.array([1.0, 2.0, 3.0, 0.0]), "quadratic")
    assert "twice" not in str(e.value) and "2 distinct displacements" in str(e.value)


@pytest.mark.parametrize("F_max", [1e30, 1e9, 1e-6, 0.0, -5.0, math.inf, math.nan])
def test_implausible_largest_load_is_refused_with_its_range(F_max):
    with pytest.raises(ValueError, match=r"F_max .*from 0\.001 to 1e\+08 N"):
        Flange().load_curve(F_max=F_max)


def test_implausible_largest_load_on_the_command_line(tmp_path, capsys):
    out = tmp_path / "c.csv"
    with pytest.raises(SystemExit) as e:
        cli.main(["flange", "--out", str(out), "--f-max", "1e30"])
    assert e.value.code == 2 and not out.exists()
    assert "F_max" in capsys.readouterr().err
    # the ends of the range are accepted, and F_min is checked the same way
    assert Flange().load_curve(F_max=1e8, n=8)["load_N"].max() == 1e8
    with pytest.raises(ValueError, match="F_min"):
        Flange().load_curve(F_max=1e3, F_min=-1e30)
