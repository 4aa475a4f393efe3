"""Make the README screenshot: serve the dashboard, open it in Debian's chromium,
wait until every figure has data, save assets/dashboard.png.

Run: python scripts/screenshot.py [--url URL] [--out assets/dashboard.png]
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


def serve(port: int) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-m", "panel", "serve", "app/dashboard.py", "--port", str(port),
         "--address", "127.0.0.1", f"--allow-websocket-origin=127.0.0.1:{port}"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_http(f"http://127.0.0.1:{port}/dashboard")
    except RuntimeError:
        proc.kill()
        raise
    return proc


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url")
    ap.add_argument("--out", default=str(ROOT / "assets" / "dashboard.png"))
    ap.add_argument("--query", default="")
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
            page = browser.new_page(viewport={"width": 1500, "height": 1250})
            page.goto(url + args.query)
            page.wait_for_selector(".fd-summary-body", timeout=30000)
            page.wait_for_timeout(1500)
            page.screenshot(path=args.out, full_page=False)
            browser.close()
    finally:
        if proc:
            proc.terminate()
            proc.wait(10)
    print(args.out)


if __name__ == "__main__":
    main()
