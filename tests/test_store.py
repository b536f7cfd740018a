"""The disk cache's bookkeeping: what is an entry, last use, pruning, and ``crossval cache``.

Every test points ``CROSSVAL_CACHE_DIR`` at its own folder: the user's cache is never touched.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest
import sympy as sp

from analytic.held import codegen, store

DAY = 86400.0


@pytest.fixture
def root(monkeypatch, tmp_path):
    folder = tmp_path / "cache"
    monkeypatch.setenv(store.ENV_VAR, str(folder))
    return store.cache_dir()


def _age(path, days: float) -> None:
    t = time.time() - days * DAY
    os.utime(path, (t, t))


def test_a_hit_marks_the_entry_used(root):
    entry = store.cached("key", lambda: "value = 1\n", tag="t")
    _age(entry.path, 40)
    assert store.entries()[0].age_days() > 39
    assert not store.cached("key", lambda: "never built\n", tag="t").built
    assert store.entries()[0].age_days() < 1


def test_prune_removes_old_entries_and_their_compiled_files_and_nothing_else(root):
    old = store.cached("old", lambda: "a = 1\n", tag="t").path
    new = store.cached("new", lambda: "b = 2\n", tag="t").path
    _age(old, 40)
    pyc = root / "__pycache__"
    pyc.mkdir()
    (pyc / f"{old.stem}.rhs-12.py311.nbi").write_text("numba index")
    (pyc / f"{new.stem}.rhs-12.py311.nbi").write_text("numba index")
    foreign = [root / "notes.txt", root / f"t_{'0' * 40}.py", pyc / "someone_else.pyc"]
    for f in foreign:                      # the second has an entry's name but no header
        f.write_text("not the cache's")
    _age(foreign[1], 400)
    (root / "link.py").symlink_to(new)

    entries = store.entries()
    assert [e.path for e in entries] == [old, new]
    assert entries[0].compiled == (pyc / f"{old.stem}.rhs-12.py311.nbi",)
    gone = store.prune(30)
    assert [e.path for e in gone] == [old]
    assert not old.exists() and not (pyc / f"{old.stem}.rhs-12.py311.nbi").exists()
    assert new.exists() and (pyc / f"{new.stem}.rhs-12.py311.nbi").exists()
    assert all(f.read_text() == "not the cache's" for f in foreign)
    store.prune(None)                      # --clear
    assert not new.exists() and (root / "link.py").is_symlink()
    assert all(f.exists() for f in foreign)
    with pytest.raises(ValueError):
        store.prune(-1)


def test_a_pruned_generated_module_is_generated_and_compiled_again(root):
    x, u, w = sp.symbols("x u w")
    rhs = codegen.compile_rhs([-w * x + u], [x], [u], [w], tag="t_pruned")
    store.prune(None)
    assert store.entries() == []
    again = codegen.compile_rhs([-w * x + u], [x], [u], [w], tag="t_pruned")
    out = np.empty(1)
    again(0.0, np.array([1.0]), np.array([1.0]), np.array([3.0]), out)
    assert out[0] == -2.0 and len(store.entries()) == 1 and rhs is not None


def _cli(*args, env):
    return subprocess.run([sys.executable, "-m", "crossval.cli", "cache", *args], env=env,
                          capture_output=True, text=True, timeout=120)


def test_crossval_cache_lists_prunes_and_refuses_a_negative_age(root):
    env = {**os.environ, store.ENV_VAR: str(root)}
    store.cached("a", lambda: "a = 1\n", tag="shell_pendulum_C")
    _age(store.cached("b", lambda: "b = 1\n", tag="shell_pendulum_C").path, 50)
    shown = _cli(env=env)
    assert shown.returncode == 0 and "2 entries" in shown.stdout
    assert "shell_pendulum_C" in shown.stdout and "50 days ago" in shown.stdout
    pruned = _cli("--prune", "30", env=env)
    assert pruned.returncode == 0 and "removed 1 entry" in pruned.stdout and "1 left" in pruned.stdout
    bad = _cli("--prune", "-1", env=env)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--prune" in bad.stderr
    assert len(store.entries()) == 1
    cleared = _cli("--clear", env=env)
    assert cleared.returncode == 0 and store.entries() == []
