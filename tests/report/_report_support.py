"""Checks of a report page as a reader meets it: parsed HTML, and the page in headless Chromium.

:func:`page_problems` parses the HTML (no browser): every section present, every figure an
inline PNG, every link resolving to a file or an anchor, nothing fetched and no script.
:func:`render` opens the page in the distribution's Chromium through playwright (never
``playwright install``) and returns what a reader would notice: figures that did not load,
horizontal overflow (of the document, of any element beyond its container, or of an element's
content beyond its box), and a screenshot.
"""

from __future__ import annotations

import base64
import shutil
import tempfile
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

CHROMIUM = "/usr/bin/chromium"
#: Flags for a closed network (no background connections) and a root user in a container.
CHROMIUM_ARGS = ("--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@dataclass
class Parsed:
    ids: set[str] = field(default_factory=set)
    images: list[dict[str, str]] = field(default_factory=list)
    links: list[str] = field(default_factory=list)
    tags: set[str] = field(default_factory=set)
    external: list[str] = field(default_factory=list)
    text: list[str] = field(default_factory=list)


class _Parser(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.out = Parsed()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        self.out.tags.add(tag)
        if "id" in a:
            self.out.ids.add(a["id"])
        if tag == "img":
            self.out.images.append(a)
        if tag == "a" and "href" in a:
            self.out.links.append(a["href"])
        for key in ("src", "href"):
            v = a.get(key, "")
            if v.startswith(("http:", "https:", "//", "file:")):
                self.out.external.append(v)

    def handle_data(self, data: str) -> None:
        self.out.text.append(data)


def parse(text: str) -> Parsed:
    p = _Parser()
    p.feed(text)
    return p.out


@dataclass(frozen=True)
class Cell:
    """One table cell as a reader sees it: its text and the classes of the elements in it."""

    text: str
    classes: frozenset[str]


class _RowParser(HTMLParser):
    """The body rows of the tables inside the element ``id=section`` (and the classes of every
    element by id)."""

    def __init__(self, section: str) -> None:
        super().__init__(convert_charrefs=True)
        self.section, self.depth = section, 0   # depth > 0: inside the section
        self.rows: list[list[Cell]] = []
        self.classes: dict[str, frozenset[str]] = {}
        self._cell: tuple[list[str], set[str]] | None = None
        self._in_body = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        if "id" in a:
            self.classes[a["id"]] = frozenset(a.get("class", "").split())
        if self.depth:
            self.depth += tag not in _VOID
        elif a.get("id") == self.section:
            self.depth = 1
            return
        if not self.depth:
            return
        if tag == "tbody":
            self._in_body = True
        elif tag == "tr" and self._in_body:
            self.rows.append([])
        elif tag == "td" and self._in_body:
            self._cell = ([], set())
        elif self._cell is not None:
            self._cell[1].update(a.get("class", "").split())

    def handle_endtag(self, tag: str) -> None:
        if not self.depth:
            return
        self.depth -= tag not in _VOID
        if tag == "tbody":
            self._in_body = False
        elif tag == "td" and self._cell is not None:
            self.rows[-1].append(Cell("".join(self._cell[0]).strip(),
                                      frozenset(self._cell[1])))
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell[0].append(data)


_VOID = {"img", "br", "meta", "hr", "input", "link"}


def section_rows(text: str, section: str) -> list[list[Cell]]:
    """The body rows of every table in the element ``id=section`` of the HTML ``text``."""
    p = _RowParser(section)
    p.feed(text)
    return p.rows


def classes_of(text: str, ident: str) -> frozenset[str]:
    """The classes of the element ``id=ident`` of the HTML ``text``."""
    p = _RowParser("")
    p.feed(text)
    return p.classes[ident]


def page_problems(page: Path, sections: tuple[str, ...], *, figures: bool = True) -> list[str]:
    """Everything wrong with the page that can be seen without a browser (empty when fine);
    ``figures=False`` for a page that may have none (a passing gate's)."""
    text = page.read_text(encoding="utf-8")
    doc = parse(text)
    problems = [f"section #{s} missing" for s in sections if s not in doc.ids]
    if figures and not doc.images:
        problems.append("no figure")
    for i, img in enumerate(doc.images):
        src = img.get("src", "")
        if not src.startswith("data:image/png;base64,"):
            problems.append(f"figure {i} is not an inline PNG: {src[:40]!r}")
            continue
        data = base64.b64decode(src.split(",", 1)[1])
        if not data.startswith(PNG_MAGIC):
            problems.append(f"figure {i} is not PNG data")
        if not img.get("alt"):
            problems.append(f"figure {i} has no alt text")
    for href in doc.links:
        if href.startswith("#"):
            if href[1:] not in doc.ids:
                problems.append(f"anchor {href} has no target")
        elif not (page.parent / href).is_file():
            problems.append(f"link {href} points to no file")
    for tag in ("script", "iframe", "object", "embed", "link"):
        if tag in doc.tags:
            problems.append(f"<{tag}> on the page")
    problems += [f"external resource {u}" for u in doc.external]
    return problems


def chromium_missing() -> str | None:
    """Why the browser test cannot run here (None when it can)."""
    if not Path(CHROMIUM).is_file() and shutil.which("chromium") is None:
        return ("Chromium is not installed (Debian: apt-get install -y chromium "
                "chromium-driver; .ci/run installs it)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is missing (pip install -e '.[test]')"
    return None


_INSPECT = """() => {
  const images = [...document.images];
  const over = [];
  for (const el of document.querySelectorAll('body *')) {
    const parent = el.parentElement;
    if (!parent || getComputedStyle(el).display === 'none') continue;
    const w = el.getBoundingClientRect().width, pw = parent.getBoundingClientRect().width;
    const tag = el.tagName.toLowerCase();
    if (w > pw + 0.5) over.push(`${tag} ${w.toFixed(0)} > container ${pw.toFixed(0)}`);
    else if (el.clientWidth > 0 && el.scrollWidth > el.clientWidth + 1)
      over.push(`${tag} content ${el.scrollWidth} > box ${el.clientWidth}`);
  }
  return {
    images: images.length,
    broken: images.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt),
    scrollWidth: document.documentElement.scrollWidth,
    viewport: window.innerWidth,
    overflowing: over,
  };
}"""


def render(page: Path, screenshot: Path, *, width: int = 1100) -> dict[str, Any]:
    """Open ``page`` in headless Chromium; return the inspection and save a full-page PNG."""
    from playwright.sync_api import sync_playwright

    profile = tempfile.mkdtemp(prefix="edsr-report-chromium-")
    try:
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                profile, executable_path=shutil.which("chromium") or CHROMIUM,
                headless=True, args=list(CHROMIUM_ARGS), viewport={"width": width,
                                                                   "height": 900},
                java_script_enabled=True, offline=True)
            try:
                tab = ctx.new_page()
                tab.goto(page.resolve().as_uri(), wait_until="load")
                found: dict[str, Any] = tab.evaluate(_INSPECT)
                tab.screenshot(path=str(screenshot), full_page=True)
            finally:
                ctx.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    return found
