"""The small Markdown subset the report uses, in both directions.

Writing: :func:`cell` and :func:`table` make GitHub-flavoured pipe tables
whose cells are escaped (``|`` as ``\\|``, ``<``, ``>`` and ``&`` as HTML
entities, line breaks as spaces), so a cell never splits a row.

Reading: :func:`to_html` converts the subset the systems write into an HTML
fragment: ``#`` headings, paragraphs (consecutive lines join), ``*``/``-``
lists, pipe tables (``\\|`` is a literal pipe inside a cell), images on a
line of their own ``![alt](file)``, and inline ``**bold**``, ```code``` and
``[text](url)``. Every piece of text is HTML-escaped; nothing else of
Markdown is interpreted.
"""
from __future__ import annotations

import html
import re

_SEPARATOR = re.compile(r"\|?\s*:?-+:?\s*(\|\s*:?-+:?\s*)*\|?")
_IMAGE = re.compile(r"!\[(.*?)\]\((.+?)\)")
_HEADING = re.compile(r"(#{1,6}) (.*)")
_BOLD = re.compile(r"\*\*(.+?)\*\*")
_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
_UNESCAPED_PIPE = re.compile(r"(?<!\\)\|")
_CODE = re.compile(r"`([^`]*)`")
_HELD = re.compile("\0(\\d+)\0")


def cell(value: object) -> str:
    """One Markdown table cell: escaped so that it stays one cell on GitHub."""
    text = " ".join(str(value).split())
    return html.escape(text, quote=False).replace("|", "\\|")


def table(header: list[str], rows: list[list[object]]) -> list[str]:
    """Lines of a pipe table; every cell goes through :func:`cell`."""
    line = lambda cells: "| " + " | ".join(cell(c) for c in cells) + " |"  # noqa: E731
    out = [line(header), "|" + "---|" * len(header)]
    for r in rows:
        if len(r) != len(header):
            raise ValueError(f"table row has {len(r)} cells for {len(header)} columns: {r!r}")
        out.append(line(r))
    return out


def split_row(line: str) -> list[str]:
    """The cells of one pipe-table line, ``\\|`` turned back into ``|``."""
    s = line.strip()
    if s.startswith("|"):
        s = s[1:]
    if s.endswith("|") and not s.endswith("\\|"):
        s = s[:-1]
    return [c.strip().replace("\\|", "|") for c in _UNESCAPED_PIPE.split(s)]


def _emphasis(text: str) -> str:
    """Escape plain text, then turn ``**x**`` into bold and ``[t](u)`` into links."""
    s = html.escape(text, quote=False)
    s = _BOLD.sub(r"<b>\1</b>", s)
    return _LINK.sub(lambda m: f'<a href="{html.escape(html.unescape(m.group(2)))}">{m.group(1)}</a>', s)


_EXPONENT_NUMBER = re.compile(r"(?<![\w.])(-?\d+(?:\.\d+)?e[-+]?\d+)")
_TAG = re.compile(r"(<[^>]+>)")


def nowrap_numbers(fragment: str) -> str:
    """Numbers with an exponent (``1.78e-14``) in an HTML fragment kept whole on a line: a browser
    may break after the exponent's hyphen. Tags are left alone."""
    parts = _TAG.split(fragment)
    return "".join(p if i % 2 else _EXPONENT_NUMBER.sub(r'<span class="n">\1</span>', p)
                   for i, p in enumerate(parts))


def inline(text: str) -> str:
    """Inline Markdown to HTML: code spans first (their content is literal), then the rest.

    A code span is set aside while the emphasis is found, so that ``**bold with `code`**``
    is bold around its code; an unmatched backtick stays a backtick.
    """
    text = text.replace("\0", "")
    codes: list[str] = []

    def keep(m):
        codes.append(m.group(1))
        return f"\0{len(codes) - 1}\0"

    s = nowrap_numbers(_emphasis(_CODE.sub(keep, text)))
    return _HELD.sub(lambda m: f"<code>{html.escape(codes[int(m.group(1))], quote=False)}</code>", s)


def _table_html(lines: list[str]) -> str:
    """A pipe table (header, separator, body) to ``<table>``; a missing separator is tolerated."""
    rows = [ln for ln in lines if not _SEPARATOR.fullmatch(ln.strip())]
    head, body = rows[0], rows[1:]
    th = "".join(f"<th>{inline(c)}</th>" for c in split_row(head))
    trs = ["<tr>" + "".join(f"<td>{inline(c)}</td>" for c in split_row(r)) + "</tr>" for r in body]
    return f"<table><thead><tr>{th}</tr></thead><tbody>" + "".join(trs) + "</tbody></table>"


def _block_kind(line: str) -> str:
    s = line.strip()
    if not s:
        return "blank"
    if s.startswith("|"):
        return "table"
    if s.startswith(("* ", "- ")):
        return "list"
    if _HEADING.fullmatch(s):
        return "heading"
    if _IMAGE.fullmatch(s):
        return "image"
    return "para"


def _block_html(kind: str, lines: list[str]) -> str:
    if kind == "table":
        return _table_html(lines)
    if kind == "list":
        return "<ul>" + "".join(f"<li>{inline(ln.strip()[2:])}</li>" for ln in lines) + "</ul>"
    if kind == "heading":
        m = _HEADING.fullmatch(lines[0].strip())
        n = len(m.group(1))
        return f"<h{n}>{inline(m.group(2))}</h{n}>"
    if kind == "image":
        m = _IMAGE.fullmatch(lines[0].strip())
        return (f'<figure><img src="{html.escape(m.group(2))}" alt="{html.escape(m.group(1))}">'
                "</figure>")
    return "<p>" + inline(" ".join(ln.strip() for ln in lines)) + "</p>"


def to_html(text: str) -> str:
    """Convert the Markdown subset described in the module docstring to an HTML fragment."""
    blocks: list[tuple[str, list[str]]] = []
    for line in text.splitlines():
        kind = _block_kind(line)
        if kind == "blank":
            blocks.append(("blank", []))
        elif blocks and blocks[-1][0] == kind and kind in ("table", "list", "para"):
            blocks[-1][1].append(line)
        else:
            blocks.append((kind, [line]))
    return "\n".join(_block_html(k, ls) for k, ls in blocks if k != "blank")
