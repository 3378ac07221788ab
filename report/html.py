"""Small HTML building blocks shared by the report page and the gate page.

The pages are static: figures are inline ``data:`` PNG images, styles are inline, there is no
script and nothing is fetched, so a page reads the same from a mail attachment, a CI artifact
or a file on disk. Every text goes through :func:`esc`.
"""

from __future__ import annotations

import base64
import html
import math
import platform
import struct
import subprocess
from collections.abc import Iterable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from edsr.outputs import write_text_atomically

#: The page every report and gate page is written to, in its ``--out`` / ``--report`` directory.
PAGE_NAME = "index.html"

#: Distributions whose versions a page states.
VERSIONED = ("edsr-suite", "numpy", "scipy", "numba", "cvxpy", "clarabel", "quadprog",
             "hypothesis", "cma", "mcap", "matplotlib")

CSS = """
*{box-sizing:border-box}
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#1b1b1b;
 background:#fafafa;line-height:1.4}
main{max-width:1000px;margin:0 auto;padding:16px 20px;background:#fff}
h1{font-size:1.5em;margin:0.2em 0}h2{border-bottom:2px solid #ddd;padding-bottom:2px;
 margin-top:1.6em}h3{margin-bottom:0.3em}
.verdict{font-size:1.1em;padding:10px 14px;border-radius:6px;border-left:8px solid}
.v-unsafe,.v-fail{background:#fdecea;border-color:#c62828}
.v-not_established{background:#fff8e1;border-color:#f9a825}
.v-consistent,.v-pass{background:#e8f5e9;border-color:#2e7d32}
nav a{margin-right:12px}
table{border-collapse:collapse;width:100%;margin:6px 0 12px;font-size:0.88em}
th,td{border:1px solid #ddd;padding:3px 6px;text-align:left;vertical-align:top;
 overflow-wrap:break-word}
th{background:#f0f0f0}
code,pre{font-family:ui-monospace,Menlo,Consolas,monospace;font-size:0.85em;overflow-wrap:anywhere}
pre{white-space:pre-wrap;background:#f4f4f4;padding:8px;border-radius:4px}
figure{margin:10px 0}img{max-width:100%;height:auto;display:block}
figcaption{font-size:0.85em;color:#555}
.bad{color:#c62828;font-weight:600}.good{color:#2e7d32}.dim{color:#777}
dl.legend{font-size:0.85em;margin:6px 0 12px}
dl.legend dt{font-weight:600;float:left;clear:left;margin-right:6px}
dl.legend dd{margin:0 0 3px 0;overflow-wrap:anywhere}
"""


def esc(text: Any) -> str:
    """HTML-escaped ``str(text)``."""
    return html.escape(str(text), quote=True)


def num(v: Any, digits: int = 4) -> str:
    """A number as a short string (``inf``, ``-inf``, ``nan`` spelled out; None as ``-``)."""
    if v is None:
        return "-"
    if isinstance(v, bool) or not isinstance(v, int | float):
        return str(v)
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if v != v else ("inf" if v > 0 else "-inf")
    return f"{v:.{digits}g}"


def png_size(data: bytes) -> tuple[int, int]:
    """(width, height) in pixels from a PNG's IHDR chunk."""
    width, height = struct.unpack(">II", data[16:24])
    return int(width), int(height)


def figure(data: bytes, *, alt: str, caption: str = "", fig_id: str = "") -> str:
    """A ``<figure>`` with the PNG inline as a data URI (its pixel size stated)."""
    w, h = png_size(data)
    src = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
    ident = f' id="{esc(fig_id)}"' if fig_id else ""
    cap = f"<figcaption>{caption}</figcaption>" if caption else ""
    return (f'<figure{ident}><img src="{src}" alt="{esc(alt)}" width="{w}" height="{h}">'
            f"{cap}</figure>")


def table(header: Sequence[str], rows: Iterable[Sequence[str]], *, cls: str = "") -> str:
    """A table; cells are inserted as given (escape them with :func:`esc`)."""
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    attr = f' class="{cls}"' if cls else ""
    return f"<table{attr}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def link(href: str, text: str | None = None) -> str:
    """A relative link to a file beside the page."""
    return f'<a href="{esc(href)}">{esc(text or href)}</a>'


def code(text: str) -> str:
    return f"<code>{esc(text)}</code>"


def legend(words: Iterable[tuple[str, str]]) -> str:
    """What each verdict word of a section means: ``(word, meaning)`` as a definition list."""
    items = "".join(f"<dt>{esc(w)}</dt><dd>{esc(m)}</dd>" for w, m in words)
    return f'<dl class="legend">{items}</dl>'


def status(ok: bool, good: str, bad: str) -> str:
    cls, text = ("good", good) if ok else ("bad", bad)
    return f'<span class="{cls}">{esc(text)}</span>'


def versions() -> dict[str, str]:
    """Python, the platform, the installed versions of :data:`VERSIONED`, and the git commit of
    the source tree when it is a git work tree (``+dirty`` with uncommitted changes)."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in VERSIONED:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    root = Path(__file__).resolve().parents[1]
    try:
        sha = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
                             capture_output=True, text=True, timeout=10, check=True).stdout
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10, check=True).stdout
        out["git commit"] = sha.strip() + ("+dirty" if dirty.strip() else "")
    except (OSError, subprocess.SubprocessError):
        out["git commit"] = "not a git work tree"
    return out


def page(title: str, body: str) -> str:
    """The whole document: no script, no external resource."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{esc(title)}</title><style>{CSS}</style></head>"
            f"<body><main>{body}</main></body></html>\n")


def write_page(path: Path, title: str, body: str) -> Path:
    """Write the page atomically (temporary name, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomically(path, page(title, body))
    return path
