"""Make the README screenshots: serve the dashboard, open it in Debian's chromium,
show fig22 at t = 0.3 s (the mechanism turned, the cursors on), save

* docs/images/dashboard.png          the desktop, 1600×1000
* docs/images/dashboard-present.png  presentation mode (?present=1), 1280×720
* docs/images/dashboard-phone.png    a phone, 390×844
* docs/images/dynamics.png           the Dynamics tab of fig22, 1600×1250
* docs/images/bifurcation.png        a Studies bifurcation diagram (fig22, k−/k+ from 1 to 40,
                                200 values × 500 returns), 1600×1250

as palette PNGs (small enough for a repository). With ``--every-tab``: every tab at
1600×1000 (desk), in presentation mode at 1280×720 (present) and on a 390 px phone,
as assets/screenshots/{desk,present,phone}-<tab>.png (a Studies run, the Dynamics
views and the Article verdicts computed first; the phone's page scrolled to the tab).

Run: python scripts/screenshot.py [--url URL] [--only desktop|present|phone|dynamics|bifurcation]
     python scripts/screenshot.py --every-tab [--url URL]
"""

from __future__ import annotations

import argparse
import pathlib
import shutil
import subprocess
import sys

from browser import CHROMIUM_ARGS, free_port, wait_http
from playwright.sync_api import sync_playwright

ROOT = pathlib.Path(__file__).resolve().parent.parent
SHOTS = {  # name: (file, viewport, query)
    "desktop": ("dashboard.png", (1600, 1000), "?preset=fig22"),
    "present": ("dashboard-present.png", (1280, 720), "?preset=fig22&present=1"),
    "phone": ("dashboard-phone.png", (390, 844), "?preset=fig22"),
}
INSTANT = 0.3  # s: the instant shown


def _dynamics(page):
    page.get_by_text("Dynamics", exact=True).click()
    page.locator(".fd-dyn-backbone-note").filter(has_text="impacts").wait_for(timeout=120000)
    page.locator(".fd-dynamics").first.evaluate("(e) => e.scrollIntoView()")


def _bifurcation(page):
    page.get_by_text("Studies", exact=True).click()
    page.locator(".fd-study-p1 select").select_option("b/a")
    for k, v in {"start1": 1, "stop1": 40, "count1": 200, "returns": 500}.items():
        page.locator(f".fd-study-{k} input").fill(str(v))
        page.locator(f".fd-study-{k} input").press("Enter")
    page.wait_for_timeout(300)
    page.locator(".fd-study-run button").click()
    page.locator(".fd-study-bifurcation").first.wait_for(timeout=180000)
    page.locator(".fd-study-progress").first.wait_for(state="hidden", timeout=180000)
    page.locator(".fd-study-bifurcation").first.evaluate("(e) => e.scrollIntoView()")


#: the tabs' pictures: name -> (file, viewport, query, what to do on the page)
TABS = {"dynamics": ("dynamics.png", (1600, 1250), "?preset=fig22", _dynamics),
        "bifurcation": ("bifurcation.png", (1600, 1250), "?preset=fig22", _bifurcation)}


def serve(port: int) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-m", "flangedyn", "serve", "--port", str(port),
         "--address", "127.0.0.1", f"--allow-websocket-origin=127.0.0.1:{port}"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_http(f"http://127.0.0.1:{port}/dashboard")
    except RuntimeError:
        proc.kill()
        raise
    return proc


def small_png(path: pathlib.Path) -> None:
    """Rewrite ``path`` as a 128-colour palette PNG (a screenshot is mostly flat colour)."""
    from PIL import Image
    img = Image.open(path).convert("RGB")
    img.quantize(colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE) \
       .save(path, optimize=True)


def shoot(browser, url, name):
    if name in TABS:
        return shoot_tab(browser, url, name)
    file, (w, h), query = SHOTS[name]
    ctx = browser.new_context(viewport={"width": w, "height": h})
    # a return visit: the introduction was read and hidden
    ctx.add_init_script("localStorage.setItem('fd-intro-dismissed', '1')")
    page = ctx.new_page()
    page.goto(url + query)
    page.wait_for_selector(".fd-summary-body", timeout=60000)
    page.wait_for_selector(".fd-energy", timeout=60000)  # what is below the fold came too
    page.wait_for_function("() => window.fdPlayer && window.fdPlayer.frames > 0", timeout=30000)
    page.locator(".fd-time-cursor").evaluate(
        f"(e) => {{ e.value = '{INSTANT}'; e.dispatchEvent(new Event('input')); }}")
    page.wait_for_timeout(1500)
    out = ROOT / "docs" / "images" / file
    page.screenshot(path=str(out), full_page=False)
    ctx.close()
    small_png(out)
    print(out, f"{out.stat().st_size / 1024:.0f} KB")


def shoot_tab(browser, url, name):
    file, (w, h), query, action = TABS[name]
    ctx = browser.new_context(viewport={"width": w, "height": h})
    ctx.add_init_script("localStorage.setItem('fd-intro-dismissed', '1')")
    page = ctx.new_page()
    page.goto(url + query)
    page.wait_for_selector(".fd-summary-body", timeout=60000)
    action(page)
    page.wait_for_timeout(2500)
    out = ROOT / "docs" / "images" / file
    page.screenshot(path=str(out), full_page=False)
    ctx.close()
    small_png(out)
    print(out, f"{out.stat().st_size / 1024:.0f} KB")


#: the tabs in order, and what each shows once it is ready
EVERY_TAB = {"response": ("Response", ".fd-summary-body"),
             "studies": ("Studies", ".fd-study-run"),
             "compare": ("Compare", ".fd-compare-info table"),
             "flange": ("Flange", ".fd-flange-info"),
             "dynamics": ("Dynamics", ".fd-dyn-backbone-note"),
             "article": ("Article", ".fd-claim"),
             "notes": ("Notes", ".fd-model-notes")}
#: the three ways of looking at the page: name -> (viewport, query)
LOOKS = {"desk": ((1600, 1000), "?preset=fig22"),
         "present": ((1280, 720), "?preset=fig22&present=1"),
         "phone": ((390, 844), "?preset=fig22")}


def shoot_every_tab(browser, url, out_dir):
    out_dir.mkdir(parents=True, exist_ok=True)
    for look, ((w, h), query) in LOOKS.items():
        ctx = browser.new_context(viewport={"width": w, "height": h})
        ctx.add_init_script("localStorage.setItem('fd-intro-dismissed', '1')")
        page = ctx.new_page()
        page.goto(url + query)
        page.wait_for_selector(".fd-summary-body", timeout=60000)
        for tab, (header, ready) in EVERY_TAB.items():
            page.locator(".bk-tab").filter(has_text=header).first.click()
            page.locator(ready).first.wait_for(timeout=180000)
            if tab == "studies":  # a study run, so that its figures are there
                page.locator(".fd-study-run button").click()
                page.locator(".fd-study-info").filter(has_text="not ok").wait_for(timeout=180000)
            page.wait_for_timeout(2000)  # the last figures painted (a picture, not a test)
            page.locator(".bk-tab").filter(has_text=header).first.scroll_into_view_if_needed()
            out = out_dir / f"{look}-{tab}.png"
            page.screenshot(path=str(out), full_page=False)
            small_png(out)
            print(out, f"{out.stat().st_size / 1024:.0f} KB")
        ctx.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url")
    ap.add_argument("--only", choices=[*SHOTS, *TABS])
    ap.add_argument("--every-tab", action="store_true",
                    help="every tab, desk, presentation and phone, into assets/screenshots/")
    args = ap.parse_args()
    proc = None
    url = args.url
    if url is None:
        port = free_port()
        proc = serve(port)
        url = f"http://127.0.0.1:{port}/dashboard"
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=shutil.which("chromium"),
                                         args=CHROMIUM_ARGS)
            if args.every_tab:
                shoot_every_tab(browser, url, ROOT / "assets" / "screenshots")
            for name in ([] if args.every_tab else [args.only] if args.only else [*SHOTS, *TABS]):
                shoot(browser, url, name)
            browser.close()
    finally:
        if proc:
            proc.terminate()
            proc.wait(10)


if __name__ == "__main__":
    main()
