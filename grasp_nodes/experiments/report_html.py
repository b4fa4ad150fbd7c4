"""DIR/index.html: the reproduction report (REPORT.md) as one page a browser opens offline.

The Markdown is rendered by markdown-it-py (CommonMark + tables; raw HTML in the text is
escaped, not passed through). The page is self-contained: inline CSS, no scripts, no fonts or
anything else fetched, images by their relative paths in DIR (the report's PNG plots), and a
Content-Security-Policy that forbids the browser any other load, so "opens offline" is also
what the browser enforces. Headings get ids and a table of contents links the sections.
"""

from __future__ import annotations

import html
import os
import re
from pathlib import Path, PurePosixPath

from markdown_it import MarkdownIt
from markdown_it.token import Token

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.experiments.sweep import write_atomic

HTML_FILE = "index.html"

# 'self' does not cover file: URLs in every browser, so images name the scheme as well
CSP = ("default-src 'none'; img-src 'self' file: data:; style-src 'unsafe-inline'; "
       "base-uri 'none'; form-action 'none'")

STYLE = """
body { font: 15px/1.5 system-ui, sans-serif; margin: 0 auto; max-width: 70rem;
       padding: 1rem 2rem 4rem; color: #1b1b1b; background: #fff; }
nav { border: 1px solid #ddd; background: #fafafa; padding: .5rem 1rem; margin: 1rem 0; }
nav ol { margin: .25rem 0; padding-left: 1.5rem; }
h1 { font-size: 1.6rem; } h2 { font-size: 1.25rem; margin-top: 2.5rem;
       border-bottom: 1px solid #ccc; padding-bottom: .2rem; }
table { border-collapse: collapse; margin: .75rem 0; font-size: 13px; }
th, td { border: 1px solid #bbb; padding: .25rem .5rem; text-align: left;
         vertical-align: top; }
th { background: #eef1f4; } tbody tr:nth-child(even) { background: #f7f7f7; }
img { max-width: 100%; height: auto; border: 1px solid #eee; }
code { background: #f2f2f2; padding: 0 .2rem; border-radius: 3px; }
"""


def _markdown() -> MarkdownIt:
    # "html": False escapes any HTML in the report's text (thesis quotes, labels) as text
    return MarkdownIt("commonmark", {"html": False}).enable("table")


def _slug(text: str, used: set[str]) -> str:
    base = re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"
    slug, n = base, 1
    while slug in used:
        n += 1
        slug = f"{base}-{n}"
    used.add(slug)
    return slug


def _images(tokens: list[Token]) -> list[str]:
    return [c.attrGet("src") or "" for t in tokens if t.type == "inline"
            for c in (t.children or []) if c.type == "image"]


def check_image(src: str, out_dir: Path) -> None:
    """An image must be a file under DIR, named relatively: anything else would not load
    offline, or not from another copy of DIR."""
    p = PurePosixPath(src)
    if not src or "://" in src or src.startswith(("/", "data:")) or ".." in p.parts:
        raise ConfigError(f"report image {src!r} is not a relative path inside {out_dir}")
    if not (out_dir / p).is_file():
        raise ConfigError(f"report image {src!r} does not exist in {out_dir}")


def render(markdown_text: str, title: str) -> tuple[str, list[str]]:
    """(the page, the image paths it references) for `markdown_text`."""
    md = _markdown()
    tokens = md.parse(markdown_text)
    used: set[str] = set()
    toc = []
    for i, t in enumerate(tokens):
        if t.type == "heading_open":
            text = tokens[i + 1].content
            t.attrSet("id", _slug(text, used))
            if t.tag == "h2":
                toc.append((t.attrGet("id"), md.renderInline(text)))
    body = md.renderer.render(tokens, md.options, {})
    nav = ""
    if toc:
        items = "\n".join(f'<li><a href="#{sid}">{label}</a></li>' for sid, label in toc)
        nav = f'<nav aria-label="Sections"><strong>Sections</strong>\n<ol>\n{items}\n</ol></nav>\n'
    # the table of contents goes after the title and the introduction (the first h2's place)
    first_h2 = body.find("<h2")
    body = body[:first_h2] + nav + body[first_h2:] if first_h2 >= 0 else body + nav
    page = ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<meta http-equiv=\"Content-Security-Policy\" content=\"{CSP}\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n"
            f"<body>\n<main>\n{body}</main>\n</body>\n</html>\n")
    return page, _images(tokens)


def write_html(out_dir: str | os.PathLike, markdown_text: str, title: str) -> Path:
    """Write DIR/index.html from the report's Markdown; ConfigError if an image it names is
    not a file under DIR (the page would show a broken image)."""
    out = Path(out_dir)
    page, images = render(markdown_text, title)
    for src in images:
        check_image(src, out)
    path = out / HTML_FILE
    write_atomic(path, page)
    return path


__all__ = ["HTML_FILE", "check_image", "render", "write_html"]
