"""What ``crossval run`` prints: the agreement table, the headline block, the parameters read,
the closing counts."""
from __future__ import annotations


def table(records) -> str:
    from .core.report_model import metric_unit
    rows = [("scenario", "reference", "candidate", "metric", "value", "unit", "tolerance", "verdict")]
    for r in records:
        tol = "-" if r.tolerance is None else ("≥" if r.bound == "min" else "≤") + f"{r.tolerance:.3g}"
        verdict = {"ok": "ok", "fail": "FAIL", "info": "-", "outside": "OUTSIDE"}[r.verdict]
        rows.append((r.scenario, r.reference, r.candidate, r.metric, f"{r.value:.3e}", metric_unit(r.metric),
                     tol, verdict))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in rows)


def headline_block(system, result) -> str:
    """The headlines of the scenarios that ran: whole run, raw, against their anchors."""
    heads = system.section(result).headlines
    if not heads:
        return ""
    lines = ["headlines (each scenario's whole run, raw signal, against its anchor):"]
    for h in heads:
        unit = " (a ratio)" if h.unit == "1" else f" {h.unit}"
        against = (f"margin {h.margin:.3g}, {'meets' if h.met else 'MISSES'} {h.anchor} ({h.anchor_kind})"
                   if h.margin is not None else f"{h.anchor} ({h.anchor_kind})")
        lines.append(f"  {h.scenario}: {h.quantity} = {h.value:.3g}{unit}; {against}")
    return "\n".join(lines)


def parameters_line(system, path, params) -> str:
    """What was read from ``path``: every number of the analytic model's parameters."""
    import dataclasses
    import numpy as np
    if dataclasses.is_dataclass(params):
        items = [(f.name, getattr(params, f.name)) for f in dataclasses.fields(params)]
    else:
        names = getattr(getattr(system, "model", None), "param_names", None) or [
            f"p{i}" for i in range(len(np.atleast_1d(params)))]
        items = list(zip(names, np.atleast_1d(params)))

    def show(v):
        if isinstance(v, (bool, str)) or v is None:
            return None
        if isinstance(v, (int, float, np.floating, np.integer)):
            return f"{float(v):.6g}"
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            return None
        return "(" + ", ".join(f"{x:.6g}" for x in a.ravel()) + ")" if 0 < a.size <= 9 else None
    shown = [f"{k} = {t}" for k, v in items if (t := show(v)) is not None]
    return f"parameters read from {path}: " + ", ".join(shown)


def closing(cases) -> str:
    """``12 ok, 3 informational, 0 fail, 1 outside (1 as expected) of 16 cases``: every verdict apart.

    ``cases`` are records or their JSON dictionaries.
    """
    get = (lambda c, k: c[k]) if cases and isinstance(cases[0], dict) else getattr  # noqa: E731
    verdicts = [get(c, "verdict") for c in cases]
    expected = sum(get(c, "verdict") == "outside" and get(c, "expected") for c in cases)
    out = (f"{verdicts.count('ok')} ok, {verdicts.count('info')} informational, {verdicts.count('fail')} fail, "
           f"{verdicts.count('outside')} outside")
    return out + (f" ({expected} as expected)" if expected else "") + f" of {len(cases)} cases"
