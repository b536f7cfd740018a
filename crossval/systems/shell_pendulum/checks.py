"""The derivation against the print: Appendix 1 of Ylikorpi et al., entry by entry."""
from __future__ import annotations

import time
from pathlib import Path

from crossval.core.contract import Checks
from crossval.core.records import Erratum, Tolerance, judge

from .scenarios import SYSTEM

#: symbolic identities evaluated in floating point at seeded random states
DERIVATION_TOL = Tolerance(1e-12, "symbolic identity evaluated in double precision at 25 "
                                  "seeded random states")


def cached_derivation_checks() -> Checks:
    """:func:`derivation_checks`, from the disk cache while the derivation's sources are unchanged."""
    import analytic.shell_pendulum as analytic_package

    from crossval.core.checkcache import cached_checks, key_source
    here = Path(__file__).resolve().parent
    source = key_source(SYSTEM, [Path(analytic_package.__file__).parent, here])
    return cached_checks(SYSTEM, source, derivation_checks)


def derivation_checks() -> Checks:
    """Derived vs printed entries of Appendix 1, and the energy route check, as records too."""
    # sympy: imported on a cache miss only (see cached_derivation_checks)
    from analytic.shell_pendulum.derivation import compare_with_handbook, energy_route_mismatch
    from analytic.shell_pendulum.formulations import FORMULATIONS
    from analytic.shell_pendulum.handbook import OCR_FIXES
    rows: list[Erratum] = []
    records = []
    for name in FORMULATIONS:
        t0 = time.perf_counter()
        cmp = compare_with_handbook(name)
        routes = energy_route_mismatch(name)
        wall = time.perf_counter() - t0
        for c in cmp:
            if c.printed == "0" and c.derived == "0":
                continue
            rows.append(Erratum(SYSTEM, f"Appendix 1 {name})", c.entry, c.printed, c.derived,
                                "agrees" if c.agrees else "erratum",
                                f"max relative difference {c.max_rel_diff:.1e} at 25 seeded random "
                                "states" + ("" if c.agrees else "; the derived entry is used")))
        worst = max(c.max_rel_diff for c in cmp)
        records.append(judge(SYSTEM, "derivation", f"handbook_{name}", f"derived_{name}",
                             "entry_max_rel_diff", worst,
                             Tolerance(1e-12, "all 18 eq.-5 entries at 25 seeded random states"),
                             wall))
        records.append(judge(SYSTEM, "derivation", f"printed_energies_{name}",
                             f"physical_energies_{name}", "energy_max_rel_diff",
                             max(routes.values()),
                             Tolerance(1e-12, "T and V as printed vs mapped from the observables"),
                             wall))
    for form, printed, read in OCR_FIXES:
        rows.append(Erratum(SYSTEM, f"Appendix 1 {form}", "OCR", printed, read, "ocr-noise",
                            "typesetting/OCR artefact; the derivation agrees with the repaired "
                            "reading"))
    return Checks(records, rows)
