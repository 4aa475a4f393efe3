"""The dashboard in a real browser (Debian's chromium via Playwright)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from playwright.sync_api import expect

import flangedyn as fd
from conftest import generation, open_app, source

pytestmark = pytest.mark.ui


def wait_generation_above(page, g, timeout=15000):
    page.wait_for_function(
        "(g) => { const m = window.Bokeh.documents[0].get_model_by_name('fd-src-time');"
        " return m.tags.length && m.tags[0] > g; }", arg=g, timeout=timeout)


def set_entry(page, css, value):
    box = page.locator(f"{css} input")
    box.fill(str(value))
    box.press("Enter")


def test_page_loads_without_console_errors_and_every_figure_renders(page, server,
                                                                    console_errors):
    open_app(page, server["url"])
    for css in (".fd-time", ".fd-u-theta", ".fd-delta", ".fd-summary"):
        expect(page.locator(css).first).to_be_visible()
    # every Bokeh figure drew a canvas with its data
    for name in ("fd-src-time", "fd-src-zones"):
        s = source(page, name)
        assert s is not None and len(next(iter(s["data"].values()))) > 0, name
    assert page.locator(".fd-time canvas").count() >= 4
    expect(page.locator(".fd-summary .fd-status")).to_have_text("ok")
    page.wait_for_timeout(500)
    assert console_errors == []


def test_stepping_the_impact_slider_changes_the_plotted_data(page, server):
    open_app(page, server["url"], "?preset=custom&model=linear")
    before = source(page, "fd-src-time")["data"]
    g = generation(page)
    handle = page.locator(".fd-theta_dot0 .noUi-handle")
    handle.focus()
    handle.press("ArrowRight")
    wait_generation_above(page, g)
    after = source(page, "fd-src-time")["data"]
    amp_before = max(abs(x) for x in before["Ltheta"])
    amp_after = max(abs(x) for x in after["Ltheta"])
    # linear springs: the rotation amplitude is proportional to θ̇0 (1.0 -> 1.1)
    assert amp_after / amp_before == pytest.approx(1.1, rel=1e-6)
    expect(page.locator(".fd-theta_dot0-entry input")).to_have_value(re.compile(r"^1\.1"))


def test_switching_to_bilinear_shows_the_four_zones(page, server):
    open_app(page, server["url"], "?preset=fig12")
    zones = set(source(page, "fd-src-zones")["data"]["zone"])
    assert zones == {"II", "IV"}  # linear springs under pure rotation
    g = generation(page)
    page.locator(".fd-model select").select_option("bilinear")
    wait_generation_above(page, g)
    zones = set(source(page, "fd-src-zones")["data"]["zone"])
    assert len(zones) >= 3 and zones <= {"I", "II", "III", "IV"}
    # the u–θ plane shades all four zones, labelled I–IV
    page.wait_for_timeout(300)
    labels = page.evaluate("""() => { const d = window.Bokeh.documents[0];
        const out = []; for (const m of d.all_models) {
          if (m.type === 'ColumnDataSource' && m.data.text) out.push(Array.from(m.data.text)); }
        return out; }""")
    assert ["I", "II", "III", "IV"] in labels
    expect(page.locator(".fd-zones")).to_contain_text("II")


def test_preset_sets_every_control(page, server):
    open_app(page, server["url"])
    g = generation(page)
    from flangedyn.presets import PRESETS
    page.locator(".fd-preset select").select_option(label=f"fig29 — {PRESETS['fig29'].title}")
    wait_generation_above(page, g)
    expect(page.locator(".fd-model select")).to_have_value("cubic")
    expect(page.locator(".fd-J-entry input")).to_have_value("1000")
    expect(page.locator(".fd-c input")).to_be_visible()
    expect(page.locator(".fd-spring1_only input")).to_be_checked()
    expect(page.locator(".fd-coupling")).to_contain_text("uncoupled")
    d2 = source(page, "fd-src-time")["data"]["delta2"]
    assert max(abs(x) for x in d2) == 0.0  # uncoupled, only spring 1 moving


def test_url_round_trip_restores_the_state(page, server):
    open_app(page, server["url"])
    g = generation(page)
    set_entry(page, ".fd-J-entry", 1234)
    wait_generation_above(page, g)
    page.locator(".fd-model select").select_option("quadratic")
    page.wait_for_function("() => location.search.includes('model=quadratic')")
    page.wait_for_function("() => location.search.includes('J=1234')")
    url = page.url
    data = source(page, "fd-src-time")["data"]
    page2 = page.context.new_page()
    open_app(page2, url)
    expect(page2.locator(".fd-J-entry input")).to_have_value("1234")
    expect(page2.locator(".fd-model select")).to_have_value("quadratic")
    np.testing.assert_array_equal(source(page2, "fd-src-time")["data"]["delta1"], data["delta1"])
    page2.close()


def test_bad_value_shows_a_message_and_the_page_stays_usable(page, server, console_errors):
    open_app(page, server["url"])
    good = source(page, "fd-src-time")["data"]["delta1"]
    set_entry(page, ".fd-J-entry", 0)
    msg = page.locator(".fd-message")
    expect(msg).to_be_visible()
    expect(msg).to_contain_text("J must be finite and > 0 kg·m²")
    # the last good figures stay
    assert source(page, "fd-src-time")["data"]["delta1"] == good
    g = generation(page)
    set_entry(page, ".fd-J-entry", 1500)
    wait_generation_above(page, g)
    expect(msg).to_be_hidden()
    # an escaping motion: partial motion, labelled
    page.locator(".fd-model select").select_option("quadratic")
    g = generation(page)
    set_entry(page, ".fd-theta_dot0-entry", 300)
    wait_generation_above(page, g)
    expect(msg).to_contain_text("escaped")
    expect(page.locator(".fd-status")).to_have_text("escaped")
    assert console_errors == []
    log = server["log"].read_text()
    assert "Traceback" not in log


def test_downloaded_csv_equals_the_library_result(page, server, tmp_path):
    open_app(page, server["url"], "?preset=fig17")
    g = generation(page)
    set_entry(page, ".fd-theta_dot0-entry", 2.5)
    wait_generation_above(page, g)
    with page.expect_download() as info:
        page.locator(".fd-download-csv button, .fd-download-csv a").first.click()
    path = tmp_path / "r.csv"
    info.value.save_as(path)
    lines = path.read_text().splitlines()
    assert lines[0] == ",".join(fd.CSV_COLUMNS)
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    from flangedyn.presets import PRESETS
    p = PRESETS["fig17"]
    r = fd.simulate(p.system(), theta_dot0=2.5, t_end=1.0, n_points=2001)
    for i, c in enumerate(fd.CSV_COLUMNS):
        np.testing.assert_array_equal(data[:, i], r.columns()[c].astype(float), err_msg=c)
    with page.expect_download() as info:
        page.locator(".fd-download-json button, .fd-download-json a").first.click()
    jpath = tmp_path / "s.json"
    info.value.save_as(jpath)
    import json
    summary = json.loads(jpath.read_text())
    assert summary["parameters"]["theta_dot0"] == 2.5 and summary["status"] == "ok"


def test_studies_tab_runs_a_study_and_a_click_loads_the_case(page, server, console_errors):
    open_app(page, server["url"])
    page.get_by_text("Studies", exact=True).click()
    count = page.locator(".fd-study-count1 input")
    count.fill("5")
    count.press("Enter")
    page.locator(".fd-study-run button").click()
    page.wait_for_function(
        "() => { const d = window.Bokeh.documents[0].get_model_by_name('fd-src-study');"
        " return d && d.data.x && d.data.x.length === 5; }", timeout=60000)
    expect(page.locator(".fd-study-info")).to_contain_text("R²")
    xs = source(page, "fd-src-study")["data"]["x"]
    assert xs[0] == pytest.approx(0.4) and xs[-1] == pytest.approx(4.0)
    assert console_errors == []
