"""Headless Chromium for the HTML report tests: a page's DOM after its scripts ran, its console
messages, a screenshot, and the local files it links to."""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

CONSOLE = re.compile(r":CONSOLE[:(\d)]")


def chromium() -> str:
    """The browser the Makefile installs (Debian's ``chromium``)."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if path := shutil.which(name):
            return path
    raise FileNotFoundError("no chromium on PATH: `make setup` installs Debian's chromium package")


@dataclass(frozen=True)
class Rendered:
    dom: str
    console: list[str]


def _run(page: Path, fragment: str, *flags: str) -> subprocess.CompletedProcess:
    command = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
               "--allow-file-access-from-files", "--enable-logging=stderr", "--v=0", *flags,
               page.resolve().as_uri() + (f"#{fragment}" if fragment else "")]
    return subprocess.run(command, capture_output=True, text=True, timeout=120, check=False)


def render(page: Path, screenshot: Path, fragment: str = "") -> Rendered:
    """Load ``page`` (at ``#fragment``) twice: once for the DOM and console, once for a 1280-wide
    screenshot."""
    loaded = _run(page, fragment, "--dump-dom", "--virtual-time-budget=3000")
    console = [line for line in loaded.stderr.splitlines() if CONSOLE.search(line)]
    screenshot.parent.mkdir(parents=True, exist_ok=True)
    _run(page, fragment, f"--screenshot={screenshot.resolve()}", "--window-size=1280,2400", "--hide-scrollbars")
    return Rendered(loaded.stdout, console)


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.targets: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if name in ("href", "src") and value:
                self.targets.append(value)


def local_links(page: Path) -> list[str]:
    """Every href and src of ``page`` that names a file (not an anchor, not a URL with a scheme)."""
    parser = _Links()
    parser.feed(page.read_text())
    return [unquote(urlparse(t).path) for t in parser.targets if not t.startswith("#") and not urlparse(t).scheme]


def remote_links(page: Path) -> list[str]:
    """Every href and src of ``page`` that would leave the machine (http, https, protocol-relative)."""
    parser = _Links()
    parser.feed(page.read_text())
    return [t for t in parser.targets if t.startswith("//") or urlparse(t).scheme in ("http", "https")]
