"""``crossval cache``: where the derivation cache is, what it holds, and removing old entries.

The cache (:mod:`analytic.held.store`) keeps the generated code of every
derivation and the cached derivation checks, keyed by their sources: each edit
of a derivation adds entries and leaves the old ones behind.  A hit marks an
entry as used, so ``--prune DAYS`` removes what no run has needed for that
long; ``--clear`` removes every entry (the next run derives and compiles
again).  Files in the folder that are not entries are never touched.
"""
from __future__ import annotations

import argparse
from collections import Counter

DESCRIPTION = ("Show where the derivation cache is and what it holds: the generated code of "
               "every derivation and the cached derivation checks, keyed by their sources. Each "
               "edit of a derivation adds entries and leaves the old ones behind; a run that uses "
               "an entry marks it, so --prune DAYS removes what no run has needed for that long, "
               "and --clear removes every entry (the next run derives and compiles again). Files "
               "in the folder that are not entries are never touched.")


def add_parser(sub) -> None:
    c = sub.add_parser("cache", help="show the derivation cache; remove entries no run has used",
                       description=DESCRIPTION)
    how = c.add_mutually_exclusive_group()
    how.add_argument("--prune", type=float, default=None, metavar="DAYS",
                     help="remove the entries not used for more than DAYS days")
    how.add_argument("--clear", action="store_true", help="remove every entry")


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e5 else f"{n / 1e3:.1f} kB"


def _entries(n: int) -> str:
    return f"{n} {'entry' if n == 1 else 'entries'}"


def _group(path) -> str:
    """``shell_pendulum_C`` of ``shell_pendulum_C_<40 hex>.py``."""
    return path.stem.rsplit("_", 1)[0]


def run(args: argparse.Namespace) -> int:
    from analytic.held import store

    from .core.errors import UsageError
    root = store.cache_dir()
    if args.clear or args.prune is not None:
        if args.prune is not None and not args.prune >= 0:
            raise UsageError(f"--prune {args.prune:g}: DAYS must be zero or more")
        gone = store.prune(None if args.clear else args.prune)
        left = store.entries()
        print(f"{root}: removed {_entries(len(gone))} ({_size(sum(e.size for e in gone))}); "
              f"{len(left)} left ({_size(sum(e.size for e in left))})")
        return 0
    held = store.entries()
    print(f"cache folder: {root}  (set CROSSVAL_CACHE_DIR to move it)")
    if not held:
        print("no entries")
        return 0
    print(f"{_entries(len(held))}, {_size(sum(e.size for e in held))}; "
          f"least recently used {held[0].age_days():.0f} days ago")
    counts = Counter(_group(e.path) for e in held)
    for name, n in sorted(counts.items()):
        print(f"  {name:34s} {_entries(n):>11s}")
    print("an edited derivation leaves its old entries behind: `crossval cache --prune 30` removes "
          "those no run has used for 30 days")
    return 0
