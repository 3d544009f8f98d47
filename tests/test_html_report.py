"""Every committed report folder's ``index.html``, in headless Chromium: it loads with no console
message, links only files that exist (nothing on the network), and is what the code writes from
the folder today. Screenshots go to ``.state/screenshots/`` (one per page)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from browser import local_links, remote_links, render

from collabot.report.html import write_html_report

ROOT = Path(__file__).resolve().parents[1]
SCREENSHOTS = ROOT / ".state" / "screenshots"
# every report folder (and a paper report's sections): a folder under reports/ that holds Markdown
PAGES = sorted({p.parent for pattern in ("*/*.md", "*/*/*.md") for p in (ROOT / "reports").glob(pattern)
                if "runs" not in p.parts and "history" not in p.parts})

pytestmark = pytest.mark.slow


def test_every_report_folder_has_its_page():
    names = {p.relative_to(ROOT / "reports").as_posix() for p in PAGES}
    assert {"paper", "paper/table3", "robustness", "scaling"} <= names
    assert [p for p in PAGES if not (p / "index.html").is_file()] == []


@pytest.mark.parametrize("folder", PAGES, ids=lambda p: p.relative_to(ROOT / "reports").as_posix())
def test_a_report_page_renders_offline(folder: Path, tmp_path: Path):
    page = folder / "index.html"
    shot = SCREENSHOTS / (folder.relative_to(ROOT / "reports").as_posix().replace("/", "-") + ".png")
    rendered = render(page, shot)
    assert rendered.console == [], rendered.console
    assert shot.read_bytes()[:4] == b"\x89PNG"
    assert "<table" in rendered.dom
    missing = [link for link in local_links(page) if not (folder / link).exists()]
    assert missing == []
    assert remote_links(page) == []
    if "id=\"gallery\"" in page.read_text():
        total = page.read_text().count('class="card ')
        assert f"{total} of {total} episodes" in rendered.dom
        failures = page.read_text().count('class="card failure"')
        filtered = render(page, tmp_path / "failures.png", "episodes?outcome=failure")
        assert f"{failures} of {total} episodes" in filtered.dom and filtered.console == []


@pytest.mark.parametrize("folder", PAGES, ids=lambda p: p.relative_to(ROOT / "reports").as_posix())
def test_a_committed_page_is_what_the_code_writes(folder: Path, tmp_path: Path):
    copy = tmp_path / folder.name
    shutil.copytree(folder, copy, ignore=shutil.ignore_patterns("*.mp4"))
    for video in folder.rglob("*.mp4"):  # the page checks that a video exists, not its content
        target = copy / video.relative_to(folder)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.touch()
    assert write_html_report(copy).read_text() == (folder / "index.html").read_text(), \
        f"run `collabot html {folder.relative_to(ROOT)}` and commit the page"
