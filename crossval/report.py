"""Writing the agreement report: summary.json, report.md, index.html and figures."""
from __future__ import annotations

import html
import json
import platform
import re
import time
from pathlib import Path

import mujoco
import numpy as np
import scipy

from .records import ReportSection


def write_report(out_dir: Path, sections: list[ReportSection], total_wall: float) -> dict:
    """Write the three report files; return the summary dictionary."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cases = [c for s in sections for c in s.cases]
    summary = {
        "mujoco_version": mujoco.__version__,
        "numpy_version": np.__version__,
        "scipy_version": scipy.__version__,
        "python_version": platform.python_version(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "wall_s": total_wall,
        "passed": all(c.passed for c in cases),
        "systems": {s.system: {"wall_s": s.wall_s, "figures": s.figures,
                               "passed": all(c.passed for c in s.cases)} for s in sections},
        "cases": [c.to_json() for c in cases],
        "errata": [e.to_json() for s in sections for e in s.errata],
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1))
    md = ["# Cross-validation report",
          "",
          f"MuJoCo {mujoco.__version__}, NumPy {np.__version__}, SciPy {scipy.__version__}, "
          f"Python {platform.python_version()}. Total {total_wall:.1f} s. "
          f"{sum(c.passed for c in cases)} of {len(cases)} cases pass.",
          ""]
    for s in sections:
        md += [f"## {s.title}", "", s.markdown, ""]
    text = "\n".join(md)
    (out_dir / "report.md").write_text(text)
    (out_dir / "index.html").write_text(markdown_to_html(text, "Cross-validation report"))
    return summary


_INLINE = [(re.compile(r"\*\*(.+?)\*\*"), r"<b>\1</b>"), (re.compile(r"`(.+?)`"), r"<code>\1</code>")]


def _inline(s: str) -> str:
    s = html.escape(s, quote=False)
    for pat, rep in _INLINE:
        s = pat.sub(rep, s)
    return s


def markdown_to_html(text: str, title: str) -> str:
    """Minimal Markdown (headings, paragraphs, lists, tables, images) to a standalone page."""
    out, table, items = [], None, None

    def flush():
        nonlocal table, items
        if table is not None:
            head, *body = [r for r in table if not re.fullmatch(r"\|?[-|: ]+\|?", r)]
            cells = lambda r: [c.strip() for c in r.strip().strip("|").split("|")]  # noqa: E731
            out.append("<table><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in cells(head)) + "</tr>")
            for r in body:
                out.append("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in cells(r)) + "</tr>")
            out.append("</table>")
            table = None
        if items is not None:
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in items) + "</ul>")
            items = None

    for line in text.splitlines():
        img = re.fullmatch(r"!\[(.*?)\]\((.+?)\)", line.strip())
        if line.startswith("|"):
            if items is not None:
                flush()
            table = (table or []) + [line]
            continue
        if line.startswith("* ") or line.startswith("- "):
            if table is not None:
                flush()
            items = (items or []) + [line[2:]]
            continue
        flush()
        if m := re.match(r"(#+) (.*)", line):
            n = len(m.group(1))
            out.append(f"<h{n}>{_inline(m.group(2))}</h{n}>")
        elif img:
            out.append(f'<p><img src="{html.escape(img.group(2))}" alt="{html.escape(img.group(1))}"></p>')
        elif line.strip():
            out.append(f"<p>{_inline(line)}</p>")
    flush()
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
             "table{border-collapse:collapse;font-size:0.85em}td,th{border:1px solid #ccc;"
             "padding:2px 6px}img{max-width:100%}code{background:#f4f4f4}")
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(out) + "\n</body></html>\n")
