"""The mechanism's geometry, the energy view's energies, the planes' axes and labels,
and what the browser's player shares with Python (no browser here: tests/ui for that)."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import flangedyn as fd
from flangedyn_app.energy import energies
from flangedyn_app.mechanism import (FACTORS, GEOMETRY, auto_factor, body_outline, coarse_sampling,
                           geometry, nice_floor, spring_ends, zigzag, zone_picture)
from flangedyn_app.player import SPEEDS, STATIC, Flag
from flangedyn_app.response import PLANES, PhaseView, response_source
from flangedyn_app.state import FlangeState, clean
from flangedyn.presets import PRESETS
from flangedyn.system import ZONE_SPRINGS

PLAYER_JS = (STATIC / "player.js").read_text()


@pytest.mark.parametrize("u, theta, L, f", [(0.0, 0.0, 1.0, 1.0), (3e-3, 7e-3, 1.0, 20.0),
                                            (-2e-3, -4e-3, 2.5, 50.0), (1e-4, 0.0, 0.4, 500.0)])
def test_the_body_is_rigid_and_where_u_and_theta_put_it(u, theta, L, f):
    bx, by = body_outline(u, theta, L, f)
    g = GEOMETRY
    sides = [math.hypot(bx[(k + 1) % 4] - bx[k], by[(k + 1) % 4] - by[k]) for k in range(4)]
    assert sides == pytest.approx([2 * g["half_w"] * L, g["body_h"] * L] * 2, rel=1e-12)
    # its centre rose by f·u, it turned by f·θ (counter-clockwise: spring 1's end up)
    assert np.mean(bx) == pytest.approx(0.0, abs=1e-12)
    assert np.mean(by) == pytest.approx(g["rest"] * L + f * u, rel=1e-12)
    assert math.atan2(by[1] - by[0], bx[1] - bx[0]) == pytest.approx(f * theta, abs=1e-12)
    # each spring from its ground anchor to the body at ±L; for a small drawn turn
    # its end rose by f·δ (δ1 at +L, δ2 at −L)
    (g1, t1), (g2, t2) = spring_ends(u, theta, L, f)
    assert g1 == (L, 0.0) and g2 == (-L, 0.0)
    d1, d2 = u + L * theta, u - L * theta
    tol = L * (f * theta) ** 2 + 1e-12
    assert t1[1] - g["rest"] * L == pytest.approx(f * d1, abs=tol)
    assert t2[1] - g["rest"] * L == pytest.approx(f * d2, abs=tol)


def test_a_spring_is_a_zigzag_from_the_ground_to_the_body():
    xs, ys = zigzag((1.0, 0.0), (1.0, 0.9), 1.0)
    assert (xs[0], ys[0]) == (1.0, 0.0) and (xs[-1], ys[-1]) == (1.0, 0.9)
    assert len(xs) == 2 * GEOMETRY["coils"] + 4
    assert np.all(np.diff(ys) > 0)  # it climbs
    wiggle = np.array(xs[2:-2]) - 1.0
    assert np.all(np.abs(wiggle) == pytest.approx(GEOMETRY["coil_w"]))
    assert np.all(np.sign(wiggle[:-1]) != np.sign(wiggle[1:]))  # alternating
    geo = geometry(0.0, 0.0, 1.0, 1.0)
    assert len(geo["springs"]) == 2 and len(geo["body_x"]) == 4


def test_the_automatic_factor_shows_the_motion_without_turning_the_body_over():
    assert [nice_floor(x) for x in (0.7, 1, 1.9, 2, 4.99, 23.4, 999, 1000)] == \
        [0.5, 1, 1, 2, 2, 20, 500, 1000]
    for name in ("fig12", "fig22", "fig17", "fig26", "fig29"):
        p = PRESETS[name]
        res = fd.simulate(p.system(), p.initial(), t_end=p.t_end, n_points=2001)
        f = auto_factor(res)
        assert f in FACTORS or f < 1, (name, f)
        L = res.system.L
        d = max(np.abs(res.delta1).max(), np.abs(res.delta2).max())
        spring = (GEOMETRY["rest"] - GEOMETRY["body_h"] / 2) * L
        stretch, turn = f * d / spring, f * np.abs(res.theta).max()
        # within both limits, and a nice number at most 2.5 below the tighter one
        assert stretch <= 0.25 * (1 + 1e-12) and turn <= 0.3 * (1 + 1e-12), name
        assert max(stretch / 0.25, turn / 0.3) >= 1 / 2.5, name
    at_rest = fd.simulate(PRESETS["fig22"].system(), theta_dot0=0.0, t_end=0.1, n_points=11)
    assert auto_factor(at_rest) == 1.0


@pytest.mark.parametrize("zone", [1, 2, 3, 4])
def test_each_zone_picture_shows_its_springs_stretched_or_squeezed(zone):
    svg = zone_picture(zone)
    root = ET.fromstring(svg)  # well-formed
    ns = "{http://www.w3.org/2000/svg}"
    springs = [e for e in root.iter(f"{ns}path") if e.get("stroke") in ("#D55E00", "#56B4E9")]
    assert [e.get("stroke") == "#D55E00" for e in springs] == list(ZONE_SPRINGS[zone])
    assert root.find(f"{ns}text").text == ["I", "II", "III", "IV"][zone - 1]


def test_the_players_geometry_is_the_same_as_pythons():
    # app/static/player.js draws from the proportions it reads from fd-src-mech-info: every
    # one of them, and the same formulas (one zig-zag point per coil side and the ends)
    for key in GEOMETRY:
        assert f"{key}" in PLAYER_JS, key
    assert "2 * g.coils" in PLAYER_JS and "g.body_h * L / 2" in PLAYER_JS
    # the speed menu: every speed the Python side offers has a label there
    labels = re.search(r"SPEED_LABELS = \{(.*?)\}", PLAYER_JS, re.S).group(1)
    assert sorted(float(k) for k in re.findall(r"([0-9.]+):", labels)) == SPEEDS
    assert 0.02 in SPEEDS and SPEEDS[0] == 0.01 and SPEEDS[-1] == 1.0


def test_energies_are_kinetic_and_each_springs_potential_summing_to_the_results():
    for name in ("fig22", "fig17", "fig29"):
        p = PRESETS[name]
        res = fd.simulate(p.system(), p.initial(), t_end=p.t_end, n_points=2001)
        e = energies(res)
        s = res.system
        np.testing.assert_allclose(e["T"], 0.5 * (s.m * res.u_dot**2 + s.J * res.theta_dot**2))
        np.testing.assert_allclose(e["V1"], s.spring.potential(res.delta1, s.formulation))
        np.testing.assert_allclose(e["E"], res.energy, rtol=1e-12, atol=1e-12 * res.energy_scale)
        # flat to the reported drift
        assert np.abs(e["E"] - res.energy0).max() / res.energy_scale <= \
            res.energy_drift * (1 + 1e-9) + 1e-15
    damped = fd.simulate(fd.System(1000.0, 2500.0, 1.0, fd.make_spring("bilinear"),
                                   damping=2000.0), theta_dot0=1.0, t_end=0.5, n_points=2001)
    e = energies(damped)
    assert "EW" in e and np.ptp(e["EW"]) < 1e-2 * damped.energy0


def test_the_u_theta_plane_of_a_pure_rotation_shows_the_zones_not_a_1e_12_axis():
    st = FlangeState(preset="fig12")  # linear springs, pure rotation: u = 0
    view = PhaseView(state=st, source=response_source(), **PLANES["u-theta"])
    view.update(st.result, 1)
    res = st.result
    assert np.abs(res.u).max() == 0.0
    yr = view.y_follow.range
    assert yr.end - yr.start > 0.5 * res.system.L * np.abs(res.theta).max()


@pytest.mark.parametrize("preset", ["fig12", "fig22", "fig17", "fig26", "fig30"])
def test_all_four_zone_labels_lie_inside_the_visible_plane(preset):
    st = FlangeState(preset=preset)
    for key in PLANES:
        view = PhaseView(state=st, source=response_source(), **PLANES[key])
        view.update(st.result, 1)
        xr, yr = view.x_follow.range, view.y_follow.range
        d = view.labels.data
        assert d["text"] == ["I", "II", "III", "IV"]
        for x, y in zip(d["x"], d["y"]):
            assert xr.start < x < xr.end and yr.start < y < yr.end, (preset, key, x, y)


def test_numbers_without_float_noise():
    assert clean(1.2000000000000002) == 1.2 and clean(1000 * 1.2**2) == 1440.0
    assert clean(0.1 + 0.2) == 0.3 and clean(19045e3) == 19045e3
    st = FlangeState()
    st.L = 1.0 + 20 * 0.01
    assert st.L == 1.2
    st.make_uncoupled()
    assert st.J == 1440.0 and st.coupling == 1.0
    assert [Flag.deserialize(v) for v in ("1", "true", "0", "no", True)] == \
        [True, True, False, False, True]


def test_a_run_sampled_too_coarsely_to_play_says_so():
    p = PRESETS["fig22"]
    run = lambda t_end, n: fd.simulate(p.system(), p.initial(), t_end=t_end, n_points=n)  # noqa: E731
    assert coarse_sampling(run(1.0, 2001)) == ""
    assert "add output points" in coarse_sampling(run(1.0, 101))
    assert "shorten the run" in coarse_sampling(run(60.0, 20001))
