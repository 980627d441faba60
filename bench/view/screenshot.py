"""Screenshots of `rigidity view` pages in headless Chromium, for docs/view/.
Usage: python screenshot.py PAGE.html OUT.png [FRAGMENT], FRAGMENT the page's state
(e.g. "#pause=1&phase=0.25&mode=0&field=1")."""

import pathlib
import shutil
import sys

from playwright.sync_api import sync_playwright

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]

page_path, out = pathlib.Path(sys.argv[1]).resolve(), sys.argv[2]
fragment = sys.argv[3] if len(sys.argv) > 3 else "#pause=1&phase=0.25"
with sync_playwright() as p:
    browser = p.chromium.launch(executable_path=shutil.which("chromium"), args=FLAGS)
    page = browser.new_page(viewport={"width": 1100, "height": 660})
    page.goto(page_path.as_uri() + fragment)
    page.wait_for_function("window.rigidityView && window.rigidityView.ready", timeout=60000)
    page.screenshot(path=out)
    browser.close()
print("wrote", out)
