"""Open a page of `rigidity view` in headless Chromium and time it: from navigation to the first
frame drawn, then 20 frames of the animation. Usage: python open.py PAGE.html [SCREENSHOT.png]."""

import pathlib
import shutil
import sys
import time

from playwright.sync_api import sync_playwright

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]

page_path = pathlib.Path(sys.argv[1]).resolve()
with sync_playwright() as p:
    browser = p.chromium.launch(executable_path=shutil.which("chromium"), args=FLAGS)
    page = browser.new_page(viewport={"width": 1200, "height": 800})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    t0 = time.perf_counter()
    page.goto(page_path.as_uri() + (sys.argv[3] if len(sys.argv) > 3 else ""), timeout=60000)
    page.wait_for_function("window.rigidityView && window.rigidityView.ready", timeout=60000)
    t_open = time.perf_counter() - t0
    f0 = page.evaluate("window.rigidityView.frames")
    t1 = time.perf_counter()
    page.wait_for_function(f"window.rigidityView.frames >= {f0 + 20}", timeout=60000)
    t_frames = time.perf_counter() - t1
    phase = page.evaluate("window.rigidityView.phase")
    if len(sys.argv) > 2:
        page.screenshot(path=sys.argv[2])
    browser.close()
size = page_path.stat().st_size / 1e6
print(f"{page_path.name}: {size:.1f} MB, open to first frame {t_open:.2f} s, "
      f"20 animation frames in {t_frames:.2f} s ({20 / t_frames:.1f} frames/s), "
      f"phase {phase:.2f}, errors {errors}")
