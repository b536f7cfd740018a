"""Independent figures drawn side by side on forked processes.

A report section's figures, or a sweep's plots, are separate PNG files, each
drawn from results already in memory.  :func:`draw_parts` draws such parts on
``jobs`` forked processes (:func:`crossval.core.scheduler.execute`, which hands
them the parts through the fork: nothing is pickled but the file names they
return), longest first, and returns their names in the parts' order.

Forking a process that runs other threads can deadlock the child (a lock held
by another thread stays held in the copy; Python 3.12 warns about it), so the
parts are drawn one after the other when this process has other threads, when
``jobs`` is 1, or when there is a single part.  The files are the same either
way (Agg draws deterministically; ``tests/test_drawing.py`` compares the bytes).
"""
from __future__ import annotations

import threading
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Callable, Sequence


@dataclass(frozen=True)
class FigurePart:
    """``draw(out_dir) -> file names``: one or more figures that need nothing but memory.

    ``cost`` is a rough drawing time [s], for the longest-first order.
    """

    draw: Callable[[Path], list[str]]
    cost: float = 1.0

    @classmethod
    def one(cls, draw: Callable[..., str], *args, cost: float = 1.0) -> "FigurePart":
        """The part of one figure: ``draw(*args, out_dir)`` writes it and returns its file name."""
        return cls(partial(_single, draw, *args), cost)


def _single(draw, *args) -> list[str]:
    return [draw(*args)]


def _run(part: FigurePart, out_dir: Path, **needed) -> list[str]:
    return list(part.draw(out_dir))


def draw_parts(parts: Sequence[FigurePart], out_dir: str | Path, jobs: int = 1) -> list[str]:
    """Draw every part into ``out_dir``; the file names, in the order of ``parts``.

    A part that raises re-raises here (the first one, in the parts' order).
    """
    from . import scheduler

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if jobs <= 1 or len(parts) <= 1 or threading.active_count() > 1:
        return [name for part in parts for name in part.draw(out_dir)]
    done = scheduler.execute(
        [scheduler.Job(i, partial(_run, part, out_dir), part.cost) for i, part in enumerate(parts)],
        min(jobs, len(parts)))
    for i in range(len(parts)):
        if isinstance(done[i], scheduler.Failed):
            raise done[i].error
    return [name for i in range(len(parts)) for name in done[i]]
