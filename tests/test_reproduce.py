"""`flangedyn reproduce`: the report, its claims and verdicts computed from the cases."""

import argparse
import json
import math
import re
from dataclasses import replace
from html.parser import HTMLParser
from pathlib import Path

import pytest

import flangedyn as fd
from flangedyn import reproduce as R
from flangedyn.presets import BILINEAR, LINEAR, PRESETS
from flangedyn.report.page import _public

REQUIRED_IDS = (
    "fig12-pure-rotation", "fig13-axial-and-transverse", "fig13-zones", "fig15-zone-threshold",
    "fig16-independent-springs", "fig17-no-axial", "fig17-zones", "fig20-coupled-springs",
    "fig22-zones", "fig25-f-proportional-L", "fig25-axial-f-independent-L", "fig26-no-axial",
    "fig26-zones", "fig28-zone-threshold", "fig30-zones", "periodic")
KEYS = ("id", "figure", "article_says", "computed", "verdict", "why")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The --quick report, written once through the command's own entry points."""
    out = tmp_path_factory.mktemp("report")
    parser = argparse.ArgumentParser()
    R.add_arguments(parser)
    args = parser.parse_args(["--out", str(out), "--quick"])
    assert R.run(args) == 0
    return out


@pytest.fixture
def fresh_cache():
    R.claims.cache_clear()
    yield
    R.claims.cache_clear()


def judge(claim_id, presets=PRESETS, settings=R.QUICK):
    return R.evaluate(R.CLAIMS_BY_ID[claim_id], R.Context(presets, settings))


class _Refs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs, self.tags = [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        for k, v in attrs:
            if k in ("src", "href", "srcset", "action", "data", "poster") and v is not None:
                self.refs.append(v)


def test_report_files(report):
    assert (report / "index.html").is_file() and (report / "claims.json").is_file()
    stems = {f.stem for f in R.FIGURES}
    for ext in ("png", "svg"):
        assert {p.stem for p in (report / "figures").glob(f"*.{ext}")} == stems


def test_html_is_self_contained(report):
    page = (report / "index.html").read_text(encoding="utf-8")
    parser = _Refs()
    parser.feed(page)
    assert parser.refs, "the page references its figures"
    for ref in parser.refs:
        assert not re.match(r"^\s*(https?:)?//", ref, re.IGNORECASE), ref
        assert not re.match(r"^\s*[a-z][a-z0-9+.-]*:", ref, re.IGNORECASE), ref   # no other scheme
        if not ref.startswith("#"):
            assert (report / ref).is_file(), ref                        # relative, present
    assert "@import" not in page and not re.search(r"url\(\s*['\"]?(https?:)?//", page)
    assert "script" not in parser.tags and "link" not in parser.tags
    # one section per figure group, every claim in it
    for group in R.GROUPS:
        assert f'<section id="{group}">' in page
    for c in R.CLAIMS:
        assert f'id="{c.id}"' in page


def test_claims_json_schema(report):
    data = json.loads((report / "claims.json").read_text(encoding="utf-8"))
    assert isinstance(data, list) and len(data) == len(R.CLAIMS)
    ids = [c["id"] for c in data]
    assert len(set(ids)) == len(ids)
    assert set(REQUIRED_IDS) <= set(ids)
    for c in data:
        assert set(KEYS) <= set(c), c["id"]
        assert c["verdict"] in R.VERDICTS
        assert isinstance(c["computed"], dict) and len(c["computed"]) > 1
        assert all(isinstance(c[k], str) and c[k] for k in ("id", "figure", "article_says",
                                                              "why"))
        assert c["why"].endswith(".") and not re.search(r"\.\s+[A-Z]", c["why"]), c["why"]
        assert c["preset"] in PRESETS and set(c["presets"]) <= set(PRESETS)
    # the file is the same computation the dashboard reads
    assert data == _public(R.claims(quick=True))


def test_verdict_of_each_kind():
    """holds, holds-partly, does-not-hold from the article's cases; cannot-tell when the
    run is too short for a Poincaré section to say anything."""
    assert judge("fig12-pure-rotation")["verdict"] == "holds"
    assert judge("fig13-zones")["verdict"] == "holds-partly"
    assert judge("fig17-no-axial")["verdict"] == "does-not-hold"
    short = judge("periodic", settings=replace(R.QUICK, t_long=0.2))
    assert short["verdict"] == "cannot-tell"
    from flangedyn.dynamics import MIN_RETURNS
    cases = short["computed"]["by_case"].values()
    assert all(c["returns"] < MIN_RETURNS and c["class"] == "undetermined" for c in cases)


def test_verdict_follows_a_monkeypatched_preset(monkeypatch, fresh_cache):
    """claims() reads the presets each time it computes: linear springs in the coupled
    case of Fig. 17 give no axial motion, and the verdict turns to holds."""
    before = {c["id"]: c for c in R.claims(quick=True)}["fig17-no-axial"]
    assert before["verdict"] == "does-not-hold"
    monkeypatch.setitem(PRESETS, "fig17", replace(PRESETS["fig17"], model="linear",
                                                  coefficients=LINEAR))
    R.claims.cache_clear()
    after = {c["id"]: c for c in R.claims(quick=True)}["fig17-no-axial"]
    assert after["verdict"] == "holds"
    assert after["computed"]["axial_ratio"] <= R.ZERO < before["computed"]["axial_ratio"]


def test_verdicts_follow_perturbed_cases():
    p = dict(PRESETS)
    # the mirrored law (stiffer in compression): the article's zones I, II, IV exactly
    p["fig13"] = replace(PRESETS["fig13"], coefficients={"a": -26_481e3, "b": 25_297e3})
    c = judge("fig13-zones", p)
    assert c["verdict"] == "holds" and c["computed"]["zones_visited"] == ["I", "II", "IV"]
    # L = 0.4 m is in a zone-III window: the "never zone III" claim fails there
    p["fig22"] = replace(PRESETS["fig22"], L=0.4)
    assert judge("fig24-never-zone-III", p)["verdict"] == "does-not-hold"
    # a stiff gasket (k-/k+ = 1000) makes the coupled bilinear case chaotic (model.md §9)
    p["fig22"] = replace(PRESETS["fig22"], coefficients={"a": BILINEAR["a"],
                                                         "b": 1000 * BILINEAR["a"]})
    st = judge("stable", p)
    assert st["verdict"] == "holds-partly"
    assert st["computed"]["by_case"]["fig22"]["horizon_s"] is not None
    assert all(v["horizon_s"] is None for k, v in st["computed"]["by_case"].items()
               if k != "fig22")


def test_formulation_is_reported_and_changes_the_headline():
    c = judge("fig26-no-axial")
    assert c["computed"]["formulation"] == "paper" and c["verdict"] == "does-not-hold"
    other = c["computed"]["other_formulation"]
    assert other["formulation"] == "load-curve" and other["verdict"] == "holds-partly"
    assert "load-curve formulation" in c["why"]
    p = dict(PRESETS, fig26=replace(PRESETS["fig26"], formulation="load-curve"))
    assert judge("fig26-no-axial", p)["verdict"] == "holds-partly"


def test_bisection_finds_the_escape_barrier():
    """The bisection the threshold claims use, on a threshold known in closed form: the
    uncoupled quadratic spring 2 (δ̇2(0) = −Lθ̇0) escapes once ½ M_δ11 (Lθ̇0)² exceeds the
    barrier V(δ*) = b³/(54a²) at δ* = −b/(3a) (paper formulation)."""
    p = PRESETS["fig13"]
    s = p.system()
    a, b = p.coefficients["a"], p.coefficients["b"]
    m11 = s.mass_matrix_delta[0, 0]
    expected = math.sqrt(2 * b**3 / (54 * a**2) / m11) / p.L

    def escapes(v):
        return fd.simulate(s, theta_dot0=v, t_end=0.3, n_points=301).status == "escaped"

    lo, hi = R.bisect(escapes, 10.0, 100.0, 14, log=True)
    assert not escapes(lo) and escapes(hi)
    assert abs(math.sqrt(lo * hi) / expected - 1) < 2e-3


def test_threshold_claims_say_there_is_none():
    c = judge("fig15-zone-threshold")
    assert c["verdict"] == "does-not-hold"
    assert c["computed"]["kind"] == "left-low-already"
    assert c["computed"]["zones_at_low_end"] == "II, III, IV"


def test_fig25_fit_and_outlier():
    f = judge("fig25-f-proportional-L")
    assert f["verdict"] == "holds" and f["computed"]["r2"] > 0.999
    ax = judge("fig25-axial-f-independent-L")
    assert ax["verdict"] == "holds-partly"
    assert [o["L_m"] for o in ax["computed"]["outliers"]] == [0.5]


def test_work_is_bounded():
    """A case that estimate_cost says is expensive is refused, and the claim says so."""
    c = judge("fig12-pure-rotation", settings=replace(R.QUICK, t_end=1e5, points_per_s=10))
    assert c["verdict"] == "cannot-tell" and "could not be run" in c["why"]


def test_every_claim_carries_its_cases():
    for c in R.CLAIMS:
        assert c.preset in PRESETS
        assert set(c.presets) <= set(PRESETS)
    assert len({c.id for c in R.CLAIMS}) == len(R.CLAIMS)


def test_committed_claims_are_the_full_report():
    """docs/claims.json is `flangedyn reproduce` (full) output: every claim, the schema."""
    path = Path(__file__).resolve().parent.parent / "docs" / "claims.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    assert [c["id"] for c in data] == [c.id for c in R.CLAIMS]
    for c in data:
        assert set(KEYS) <= set(c) and c["verdict"] in R.VERDICTS
    periodic = next(c for c in data if c["id"] == "periodic")
    assert periodic["computed"]["t_long_s"] == R.FULL.t_long


def test_bad_out_is_one_value_error(tmp_path):
    """The CLI turns a ValueError into one line and exit 2: --out over a file."""
    target = tmp_path / "file"
    target.write_text("x")
    parser = argparse.ArgumentParser()
    R.add_arguments(parser)
    with pytest.raises(ValueError, match="--out"):
        R.run(parser.parse_args(["--out", str(target), "--quick"]))
