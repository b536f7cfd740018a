"""The checks cache (crossval.core.checkcache): computed once, never stale, marked when served."""
from __future__ import annotations

import numpy as np
import pytest

from crossval.core import checkcache
from crossval.core.contract import Checks
from crossval.core.records import Erratum, Tolerance, judge


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("CROSSVAL_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _checks(value: float) -> Checks:
    return Checks([judge("s", "derivation", "print", "derived", "m", value, Tolerance(1e-12, "why"), 2.0),
                   judge("s", "derivation", "print", "derived", "n", float("nan"), None, 2.0)],
                  [Erratum("s", "eq. 1", "M11", "a+b", "a-b", "erratum", "at 25 states")])


def _package(tmp_path, text: str):
    pkg = tmp_path / "pkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "derivation.py").write_text(text)
    return pkg


def test_computed_once_then_served_with_a_note(cache, tmp_path):
    calls = []
    source = checkcache.key_source("s", [_package(tmp_path, "x = 1\n")], params=(1.0, 2.0))

    def compute():
        calls.append(1)
        return _checks(1.25e-13)
    first = checkcache.cached_checks("s", source, compute)
    second = checkcache.cached_checks("s", source, compute)
    assert len(calls) == 1
    assert first.records[0].note == "why"
    assert second.records[0].note == f"why ({checkcache.CACHED_NOTE}; computed in 2 s)"
    assert second.records[0].wall_s < 0.5 and first.records[0].wall_s == 2.0
    assert [r.value for r in second.records][0] == 1.25e-13 and np.isnan(second.records[1].value)
    assert [(r.passed, r.tolerance, r.verdict) for r in second.records] == \
           [(r.passed, r.tolerance, r.verdict) for r in first.records]
    assert second.errata == first.errata


def test_an_edited_source_or_other_parameters_recompute(cache, tmp_path):
    calls = []

    def compute():
        calls.append(1)
        return _checks(float(len(calls)))
    pkg = _package(tmp_path, "x = 1\n")
    a = checkcache.cached_checks("s", checkcache.key_source("s", [pkg], (1.0,)), compute)
    b = checkcache.cached_checks("s", checkcache.key_source("s", [pkg], (1.0 + 1e-16 * 2,)), compute)
    _package(tmp_path, "x = 2\n")
    c = checkcache.cached_checks("s", checkcache.key_source("s", [pkg], (1.0,)), compute)
    assert [a.records[0].value, b.records[0].value, c.records[0].value] == [1.0, 2.0, 3.0]


def test_a_corrupted_entry_is_recomputed(cache, tmp_path):
    source = checkcache.key_source("s", [_package(tmp_path, "x = 1\n")])
    checkcache.cached_checks("s", source, lambda: _checks(1.0))
    (entry,) = cache.glob("checks_s_*.json")
    entry.write_text(entry.read_text().replace("1.0", "9.0"))
    again = checkcache.cached_checks("s", source, lambda: _checks(1.0))
    assert again.records[0].value == 1.0 and again.records[0].note == "why"


def test_data_comes_back_bit_for_bit(cache, tmp_path):
    rng = np.random.default_rng(7)
    data = {"ripple": (np.linspace(-np.pi, np.pi, 9), rng.normal(size=(3, 4)) * 1e-7),
            "splits": {"n": 2000, "seed": 3, "scale": 0.1 + 0.2, "mixed": np.float64(1e-17)},
            "edge": np.array([np.nan, np.inf, -0.0, 5e-324]), "flags": np.array([True, False]),
            "counts": np.arange(4, dtype=np.int32), "names": ["a", "b"], "none": None}
    source = checkcache.key_source("s", [_package(tmp_path, "x = 1\n")])
    first = checkcache.cached_checks("s", source, lambda: Checks(data=data))
    again = checkcache.cached_checks("s", source, lambda: Checks(data={"never": 1}))
    assert first.data is data and set(again.data) == set(data)
    for a, b in ((again.data["ripple"][0], data["ripple"][0]), (again.data["ripple"][1], data["ripple"][1]),
                 (again.data["edge"], data["edge"]), (again.data["flags"], data["flags"]),
                 (again.data["counts"], data["counts"])):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    assert isinstance(again.data["ripple"], tuple) and again.data["names"] == ["a", "b"]
    assert again.data["splits"] == {"n": 2000, "seed": 3, "scale": 0.1 + 0.2, "mixed": 1e-17}
    assert again.data["none"] is None


def test_data_it_cannot_store_is_refused(cache, tmp_path):
    for bad in ({"a": object()}, {"a": np.array(["text"])}, {"a": {1: 2.0}}):
        with pytest.raises(ValueError, match="checks data"):
            checkcache.cached_checks("s", repr(bad), lambda: Checks(data=bad))


def test_the_key_holds_the_compiled_integrators_and_the_files_named(tmp_path):
    import inspect

    from analytic.held import codegen, kernels
    mjcf = tmp_path / "m.xml"
    mjcf.write_text("<mujoco/>")
    key = checkcache.key_source("s", [], files=[mjcf])
    assert inspect.getsource(kernels) in key and inspect.getsource(codegen) in key
    mjcf.write_text("<mujoco><option timestep='0.001'/></mujoco>")
    assert checkcache.key_source("s", [], files=[mjcf]) != key
