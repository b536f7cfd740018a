"""The report page's style sheet and script, inlined by :func:`crossval.core.render.render_html`.

One page with no external file: the tables sort on a header click (numeric
cells carry ``data-v``; a cell without a number, ``-``, stays last in either
direction), each section has a filter box whose matches update each group's
counts, a link to a case group opens it (and its parents), and the verdict
cells are coloured (pass, FAIL, outside, outside as expected, informational).
Numbers never wrap.
"""

CSS = (
    "body{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;line-height:1.4;color:#222}"
    "table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0}td,th{border:1px solid #ccc;"
    "padding:2px 6px;vertical-align:top}th{background:#eef;cursor:pointer;user-select:none}"
    "th[aria-sort=ascending]::after{content:' \u25b2'}th[aria-sort=descending]::after{content:' \u25bc'}"
    "table.summary td:nth-child(3){min-width:12em}table.summary td:nth-child(6){min-width:9em}"
    "div.wide{overflow-x:auto}span.n{white-space:nowrap}td.num{white-space:nowrap;text-align:right;font-variant-numeric:tabular-nums}"
    "td.num.misses{background:#fde4e4;font-weight:bold}td.num.meets{background:#e6f4e6}"
    "tr.fail td{background:#fde4e4}td.verdict{font-weight:bold;text-align:center}"
    "tr.outside td{background:#fff4d6}td.verdict.v-pass,.key.v-pass{background:#2e7d32;color:#fff}"
    "td.verdict.v-fail,.key.v-fail{background:#c62828;color:#fff}td.verdict.v-info,.key.v-info{background:#e0e0e0}"
    "td.verdict.v-outside,.key.v-outside{background:#f9a825}"
    "td.verdict.v-expected,.key.v-expected{background:#fde7a9;color:#5d4300}"
    "dl.legend{display:grid;grid-template-columns:max-content 1fr;gap:2px 10px;font-size:0.85em;margin:0.5em 0}"
    "dl.legend dt{margin:0}dl.legend dd{margin:0}.key{display:inline-block;padding:0 6px;font-weight:bold;"
    "border-radius:2px;background:#e0e0e0}"
    "details.anchors{font-size:0.85em}details.file summary{font-weight:normal}details.file ul{margin:0.2em 0;"
    "padding-left:1.2em}"
    "table.errata tr.erratum td{background:#fde4e4;font-weight:bold}table.errata tr.ocr td{background:#fff8e1}"
    "img,video{max-width:100%}figure{margin:1em 0}"
    "figcaption{font-size:0.8em;color:#555}code{background:#f4f4f4}"
    "details{margin:0.4em 0}summary{cursor:pointer;font-weight:bold}"
    "input.filter{width:24em;padding:3px;margin:0.3em 0}.totals,.meta{color:#444}"
)

#: Sorting (click a header), the per-section filter box with its counts, links that open their group.
SCRIPT = r"""
"use strict";
function missing(cell) {
  return cell.dataset.v === undefined && ["-", ""].includes(cell.textContent.trim());
}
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
  [...body.rows].sort((r, s) => {
    const a = r.cells[col], b = s.cells[col], ma = missing(a), mb = missing(b);
    if (ma !== mb) return ma ? 1 : -1;                 // "-" last, whichever the direction
    return (asc ? 1 : -1) * cmp(a, b);
  }).forEach((r) => body.appendChild(r));
}
function countsText(rows) {
  const n = {pass: 0, fail: 0, outside: 0, expected: 0, info: 0};
  rows.forEach((r) => { n[r.className] = (n[r.className] || 0) + 1; });
  const out = n.outside + n.expected;
  return n.pass + " ok, " + n.fail + " FAIL, " +
    (out ? out + " outside" + (n.expected ? " (" + n.expected + " as expected)" : "") + ", " : "") +
    n.info + " informational";
}
function filterCases(box) {
  const q = box.value.trim().toLowerCase();
  box.closest("section").querySelectorAll("details.cases").forEach((d) => {
    const rows = [...d.querySelectorAll("tbody tr")];
    const shown = [];
    rows.forEach((r) => {
      const hit = !q || r.textContent.toLowerCase().includes(q);
      r.hidden = !hit;
      if (hit) shown.push(r);
    });
    const counts = d.querySelector("summary .counts");
    if (counts) counts.textContent = q ? shown.length + " of " + rows.length + " match: " + countsText(shown)
                                       : countsText(rows);
    d.open = q ? shown.length > 0 : d.dataset.defaultOpen === "true";
  });
}
function openTarget(hash) {
  const id = decodeURIComponent((hash || "").replace(/^#/, ""));
  const el = id && document.getElementById(id);
  if (!el) return;
  for (let d = el; d; d = d.parentElement) if (d.tagName === "DETAILS") d.open = true;
}
document.querySelectorAll("table.sortable th").forEach((th) =>
  th.addEventListener("click", () => sortBy(th)));
document.querySelectorAll("input.filter").forEach((box) =>
  box.addEventListener("input", () => filterCases(box)));
document.querySelectorAll('a[href^="#"]').forEach((a) =>
  a.addEventListener("click", () => openTarget(a.getAttribute("href"))));
window.addEventListener("hashchange", () => openTarget(location.hash));
openTarget(location.hash);
"""
