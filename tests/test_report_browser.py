"""The report as a browser shows it: rendered headless in Chromium, every image loads, the
page logs no error, and at 1,400 px the comparison is on the first screen with no horizontal
scroll. Skipped where no Chromium or Chrome is on PATH (.ci/run installs one)."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import NamedTuple

import pytest

from orchestrator.cli import main

BROWSER = next(
    (found for name in ("chromium", "chromium-browser", "google-chrome", "chrome") if (found := shutil.which(name))),
    None,
)
pytestmark = pytest.mark.skipif(BROWSER is None, reason="no chromium or chrome on PATH")

SWEEP = """
name = "browser"
record = ["plant.x", "plant.theta", "controller.F"]
[simulation]
stop_time = 0.5
[sweep.axes]
system = { values = ["cart_pendulum_nstsmc", "cart_pendulum_lqr"] }
"plant.theta0" = { values = [0.1, 0.2] }
[metrics]
"plant.theta" = { target = 0.0, band = 1e-2 }
"controller.F" = { effort = true }
"""


class Rendered(NamedTuple):
    """What the browser saw of a page: its images by file name and whether each drew."""

    images: dict[str, bool]
    console_errors: list[str]
    failed_requests: list[str]


def render(page_path: Path) -> Rendered:
    """Open ``page_path`` headless, wait until it and its images have loaded, and report."""
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    failed: list[str] = []
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=BROWSER)
        try:
            page = browser.new_page()
            page.on("console", lambda message: message.type == "error" and errors.append(message.text))
            page.on("pageerror", lambda error: errors.append(str(error)))
            page.on("requestfailed", lambda request: failed.append(request.url))
            page.goto(page_path.resolve().as_uri(), wait_until="load")
            drawn = page.evaluate(
                "Array.from(document.images).map(i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0])"
            )
        finally:
            browser.close()
    return Rendered({Path(src).name: ok for src, ok in drawn}, errors, failed)


@pytest.fixture(scope="module")
def reported(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("browser")
    (folder / "browser.toml").write_text(SWEEP)
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(folder)
        assert main(["browser.toml", "--workers", "1", "--out", "out"]) == 0
        assert main(["report", "out"]) == 0
    return folder / "out"


def test_every_image_loads_without_console_errors(reported: Path) -> None:
    seen = render(reported / "report.html")
    written = {path.name for path in reported.rglob("*.png")}
    assert seen.images, "the report shows no image"
    assert set(seen.images) == written, "the page and the folder disagree on the figures"
    assert [name for name, ok in seen.images.items() if not ok] == []
    assert seen.console_errors == [] and seen.failed_requests == []


WINDOW = {"width": 1400, "height": 900}  # the reader's window of issue 28: 1,400 px wide


def test_the_comparison_is_on_the_first_screen_without_a_horizontal_scroll(reported: Path, tmp_path: Path) -> None:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=BROWSER)
        try:
            page = browser.new_page(viewport=WINDOW)
            page.goto((reported / "report.html").resolve().as_uri(), wait_until="load")
            shot = page.screenshot(path=tmp_path / "first-screen.png")
            width = page.evaluate("[document.documentElement.scrollWidth, document.documentElement.clientWidth]")
            box = page.locator("#comparison").bounding_box()
            # The configuration comes last, collapsed.
            last = page.evaluate("[document.body.lastElementChild.tagName, document.body.lastElementChild.open]")
        finally:
            browser.close()
    assert shot[:8] == b"\x89PNG\r\n\x1a\n"
    assert width[0] <= width[1] == WINDOW["width"], f"the page is {width[0]} px wide in a {width[1]} px window"
    assert box is not None and box["y"] >= 0 and box["y"] + box["height"] <= WINDOW["height"], box
    assert last == ["DETAILS", False]


def test_a_missing_image_is_caught(reported: Path, tmp_path: Path) -> None:
    """The check above can fail: the same page with one figure deleted names that figure."""
    copy = tmp_path / "copy"
    shutil.copytree(reported, copy)
    victim = sorted(copy.rglob("*.png"))[0]
    victim.unlink()
    seen = render(copy / "report.html")
    assert [name for name, ok in seen.images.items() if not ok] == [victim.name]
    assert any(url.endswith(victim.name) for url in seen.failed_requests)
