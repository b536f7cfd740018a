"""The report page's style sheet and script, inlined by :func:`crossval.core.render.render_html`.

One page with no external file: the tables sort on a header click (numeric
cells carry ``data-v``), each section has a filter box, and the verdict cells
are coloured (pass, FAIL, outside, informational).
"""

CSS = (
    "body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;line-height:1.4;color:#222}"
    "table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0}td,th{border:1px solid #ccc;"
    "padding:2px 6px;vertical-align:top}th{background:#eef;cursor:pointer;user-select:none}"
    "th[aria-sort=ascending]::after{content:' \u25b2'}th[aria-sort=descending]::after{content:' \u25bc'}"
    "tr.fail td{background:#fde4e4}td.verdict{font-weight:bold;text-align:center}"
    "tr.outside td{background:#fff4d6}td.verdict.v-pass{background:#2e7d32;color:#fff}"
    "td.verdict.v-fail{background:#c62828;color:#fff}td.verdict.v-info{background:#e0e0e0}"
    "td.verdict.v-outside{background:#f9a825}"
    "img,video{max-width:100%}figure{margin:1em 0}"
    "figcaption{font-size:0.8em;color:#555}code{background:#f4f4f4}"
    "details{margin:0.4em 0}summary{cursor:pointer;font-weight:bold}"
    "input.filter{width:24em;padding:3px;margin:0.3em 0}.totals,.meta{color:#444}"
)

#: Sorting (click a header; numeric cells carry data-v) and the per-section filter box.
SCRIPT = r"""
"use strict";
function cmp(a, b) {
  const x = a.dataset.v, y = b.dataset.v;
  if (x !== undefined && y !== undefined) return Number(x) - Number(y);
  if ((x === undefined) !== (y === undefined)) return x === undefined ? 1 : -1;
  return a.textContent.localeCompare(b.textContent, undefined, {numeric: true});
}
function sortBy(th) {
  const table = th.closest("table"), col = th.cellIndex;
  const asc = th.getAttribute("aria-sort") !== "ascending";
  table.querySelectorAll("th").forEach((h) => h.removeAttribute("aria-sort"));
  th.setAttribute("aria-sort", asc ? "ascending" : "descending");
  const body = table.tBodies[0];
  [...body.rows].sort((r, s) => (asc ? 1 : -1) * cmp(r.cells[col], s.cells[col]))
    .forEach((r) => body.appendChild(r));
}
function filterCases(box) {
  const q = box.value.trim().toLowerCase();
  box.closest("section").querySelectorAll("details").forEach((d) => {
    let shown = 0;
    d.querySelectorAll("tbody tr").forEach((r) => {
      const hit = !q || r.textContent.toLowerCase().includes(q);
      r.hidden = !hit;
      shown += hit ? 1 : 0;
    });
    d.open = q ? shown > 0 : d.dataset.defaultOpen === "true";
  });
}
document.querySelectorAll("table.sortable th").forEach((th) =>
  th.addEventListener("click", () => sortBy(th)));
document.querySelectorAll("input.filter").forEach((box) =>
  box.addEventListener("input", () => filterCases(box)));
"""
