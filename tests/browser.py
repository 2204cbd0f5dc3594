"""Opens reports in headless Chromium (Debian's chromium and chromium-driver, installed by
scripts/setup) and reports what a reader would see: images that failed to load, interactive
plots that did not render, console errors; and saves a full-page screenshot."""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from selenium import webdriver
from selenium.webdriver.chrome.service import Service

_CHECK = """
const imgs = Array.from(document.images).map(i => ({
  alt: i.alt, width: i.naturalWidth, shown: i.getBoundingClientRect().width}));
const plots = [];
if (window.Bokeh) {
  for (const doc of Bokeh.documents) {
    for (const root of doc.roots()) {
      const view = Bokeh.index.get_one(root);
      const walk = (v) => {
        if (v.model.type === "Figure" || v.model.constructor.__name__ === "Figure") {
          const r = v.el.getBoundingClientRect();
          const canvas = v.canvas_view ? v.canvas_view.el.getBoundingClientRect() : r;
          plots.push({title: v.model.title ? v.model.title.text : "", width: canvas.width,
                      height: canvas.height});
        }
        for (const c of (v.child_views || [])) walk(c);
      };
      walk(view);
    }
  }
}
return {images: imgs, plots: plots, bokeh: !!window.Bokeh,
        height: document.documentElement.scrollHeight};
"""


@dataclass(frozen=True)
class Rendered:
    """What the browser showed of one page."""

    images: list[dict[str, object]]
    plots: list[dict[str, object]]
    console_errors: list[str]
    screenshot: Path


def chromium_available() -> bool:
    return shutil.which("chromium") is not None and shutil.which("chromedriver") is not None


def _start_browser(scratch: Path) -> webdriver.Chrome:
    """Headless Chromium with its own profile folder (no lock shared with another instance)
    and without /dev/shm (small in containers); a start that fails (seen once here: "Chrome
    instance exited") is tried once more, since it says nothing of the page."""
    from selenium.common.exceptions import SessionNotCreatedException

    for attempt in range(2):
        options = webdriver.ChromeOptions()
        options.binary_location = shutil.which("chromium") or "chromium"
        profile = tempfile.mkdtemp(prefix="chromium-", dir=scratch)
        for arg in (
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            f"--user-data-dir={profile}",
            "--window-size=1280,900",
        ):
            options.add_argument(arg)
        options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
        service = Service(executable_path=shutil.which("chromedriver"))
        try:
            return webdriver.Chrome(options=options, service=service)
        except SessionNotCreatedException:
            if attempt == 1:
                raise
    raise AssertionError("unreachable")


def open_report(page: Path, screenshot: Path) -> Rendered:
    """Loads ``page`` from disk, waits for its scripts, and measures it."""
    driver = _start_browser(screenshot.parent)
    try:
        driver.get(page.resolve().as_uri())
        driver.execute_async_script(
            "const done = arguments[arguments.length - 1];"
            "const ready = () => !window.Bokeh || Bokeh.documents.length > 0;"
            "const t0 = Date.now();"
            "(function wait(){ if (ready() || Date.now() - t0 > 20000) setTimeout(done, 500);"
            " else setTimeout(wait, 100); })();"
        )
        info = driver.execute_script(_CHECK)
        driver.set_window_size(1280, min(int(info["height"]) + 100, 16000))
        driver.save_screenshot(str(screenshot))
        errors = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    finally:
        driver.quit()
    return Rendered(info["images"], info["plots"], errors, screenshot)
