"""Figures drawn side by side (crossval.core.drawing) are the figures drawn one by one."""
from __future__ import annotations

import os
import threading
from functools import partial

import numpy as np
import pytest

from crossval.core.drawing import FigurePart, draw_parts


def _plot(name: str, k: int, out_dir) -> list[str]:
    from crossval.core.figures import new_figure, save
    (out_dir / f"{name}.pid").write_text(str(os.getpid()))
    fig, ax = new_figure()
    t = np.linspace(0.0, 1.0, 500)
    ax.semilogy(t, 1e-9 + np.abs(np.sin(k * t)) * 10.0 ** -k)
    ax.set_title(f"part {k}")
    return [save(fig, out_dir, f"{name}.png")]


def _broken(out_dir) -> list[str]:
    raise ValueError("part 1 broke")


def _parts(n=3):
    return [FigurePart(partial(_plot, f"p{k}", k + 1), cost=float(k)) for k in range(n)]


def test_side_by_side_gives_the_same_files_in_the_parts_order(tmp_path):
    serial = draw_parts(_parts(), tmp_path / "serial", jobs=1)
    parallel = draw_parts(_parts(), tmp_path / "parallel", jobs=2)
    assert serial == parallel == ["p0.png", "p1.png", "p2.png"]
    for name in serial:
        assert (tmp_path / "serial" / name).read_bytes() == (tmp_path / "parallel" / name).read_bytes()
    pids = {(tmp_path / "parallel" / f"p{k}.pid").read_text() for k in range(3)}
    assert str(os.getpid()) not in pids                  # drawn by forked processes
    assert {(tmp_path / "serial" / f"p{k}.pid").read_text() for k in range(3)} == {str(os.getpid())}


def test_with_another_thread_running_the_parts_are_drawn_here(tmp_path):
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert draw_parts(_parts(2), tmp_path, jobs=2) == ["p0.png", "p1.png"]
    finally:
        stop.set()
        other.join()
    assert {(tmp_path / f"p{k}.pid").read_text() for k in range(2)} == {str(os.getpid())}


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_broken_part_raises_its_error(tmp_path, jobs):
    parts = [_parts(1)[0], FigurePart(_broken), *_parts(3)[1:]]
    with pytest.raises(ValueError, match="part 1 broke"):
        draw_parts(parts, tmp_path, jobs=jobs)


def test_run_many_finishes_the_last_plan_on_the_calling_thread():
    """Earlier plans are judged (and drawn) on the finisher thread while the pool runs; the
    last one after the pool, on the caller's thread, where forking processes is safe."""
    from crossval.core.harness import plan, run_many
    from crossval.systems import get_system

    system = get_system("shell_pendulum")
    plans = [plan(system, scenarios=["open_loop"], quick=True) for _ in range(2)]
    where = {}

    def on_result(i, result):
        where[i] = (threading.current_thread() is threading.main_thread(), threading.active_count())
    run_many(plans, 2, on_result=on_result)
    main = [i for i, (is_main, _) in where.items() if is_main]
    assert len(where) == 2 and len(main) == 1
    assert where[main[0]][1] == 1                         # no other thread left by then
