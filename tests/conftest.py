"""Shared fixtures: model paths, figure cleanup, and edited model copies written to tmp_path."""
from __future__ import annotations

import functools
import os
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

# MuJoCo reads MUJOCO_GL once, at its first import: headless rendering (animation tests)
os.environ.setdefault("MUJOCO_GL", "egl")
# the reports the tests build check the equations at 50 states per model (test_equations.py
# checks every bundled model at 1,000; a report's own default is 1,000)
os.environ.setdefault("CROSSVAL_EQUATION_STATES", "50")

import matplotlib
import mujoco
import numpy as np
import pytest

from crossval.core.mjcf import spec_to_xml

matplotlib.use("Agg")


def _warning_to_stderr(message: str) -> None:
    """MuJoCo's warning as its default handler prints it, without its MUJOCO_LOG.TXT: the tests
    write nothing into the repository (the warning counters the harness reads are kept)."""
    print(f"WARNING: {message}", file=sys.stderr, flush=True)


mujoco.set_mju_user_warning(_warning_to_stderr)

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models_xml"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt
    plt.close("all")


# ----------------------------------------------------------------- edited copies of a model
# Test variants are built by editing attributes, never by replacing literal text: through
# MjSpec where MuJoCo can write the result, else (NaN/inf, values MuJoCo's compiler refuses)
# by editing one attribute of the parsed XML, and a syntax error is written by hand.


def _fields(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Every array and scalar of a compiled model and of its options, names included."""
    out = {}
    for obj, prefix in ((model, ""), (model.opt, "opt.")):
        for name in dir(obj):
            if name.startswith("_"):
                continue
            value = getattr(obj, name)
            if isinstance(value, (np.ndarray, bytes, int, float)):
                out[prefix + name] = np.asarray(value)
    return out


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))


@functools.lru_cache(maxsize=8)
def _unedited(base: str, mtime_ns: int) -> dict[str, np.ndarray]:
    """The compiled fields of ``base`` written, unedited, by the same writer as the variants."""
    xml = spec_to_xml(mujoco.MjSpec.from_file(base), where=f"{base} (unedited)")
    return _fields(mujoco.MjModel.from_xml_string(xml))


def write_edited(base: Path, edit: Callable[[mujoco.MjSpec], object], out: Path) -> Path:
    """Write ``base`` edited by ``edit(spec)`` through MjSpec to ``out``, at full precision.

    The written file is compiled and compared with ``base`` written unedited by the same
    writer: an edit that changes no compiled field (a value the model already holds, an edit
    the writer drops) raises AssertionError instead of silently testing the unedited model.
    Edits the writer cannot express (MuJoCo compiles the spec to write it) belong to
    :func:`write_xml_edited`.
    """
    base = Path(base)
    spec = mujoco.MjSpec.from_file(str(base))
    edit(spec)
    out.write_text(spec_to_xml(spec, where=f"{base.name} edited"))
    got = _fields(mujoco.MjModel.from_xml_path(str(out)))
    want = _unedited(str(base), base.stat().st_mtime_ns)
    changed = [k for k in want.keys() | got.keys()
               if k not in want or k not in got or not _same(want[k], got[k])]
    assert changed, f"the edit of {base.name} changed no compiled field: it did not happen"
    return out


def write_xml_edited(base: Path, xpath: str, attr: str, value: str, out: Path) -> Path:
    """Write ``base`` with attribute ``attr`` of the one element at ``xpath`` set to ``value``.

    Structured editing of one attribute of the parsed file (comments kept), for what MjSpec
    cannot write honestly: MuJoCo's XML writer drops NaN attributes and writes an inf
    timestep as 0, and it compiles the spec first, so a value its compiler refuses (a zero
    mass, a negative size) cannot be written through it. ``xpath`` is relative to
    ``<mujoco>`` and must match one element that has ``attr`` with another value.
    """
    base = Path(base)
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    tree = ET.parse(base, parser)
    hits = tree.getroot().findall(xpath)
    assert len(hits) == 1, f"{xpath} matches {len(hits)} elements of {base.name}, not one"
    old = hits[0].get(attr)
    assert old is not None, f"{xpath} of {base.name} has no {attr}=: update the test to the model"
    assert old != value, f"{xpath} {attr}={old!r} of {base.name} already holds the edit"
    hits[0].set(attr, value)
    tree.write(out)
    written = ET.parse(out).getroot().findall(xpath)
    assert len(written) == 1 and written[0].get(attr) == value, f"{out}: the edit was not written"
    return out


def spec_set(kind: str, name: str, attr: str, value) -> Callable[[mujoco.MjSpec], None]:
    """The MjSpec edit ``spec.<kind>(name).<attr> = value`` (``spec.body("pendulum").mass = 2.5``)."""
    def edit(spec: mujoco.MjSpec) -> None:
        element = getattr(spec, kind)(name)
        assert element is not None, f"no {kind} '{name}' in the spec"
        setattr(element, attr, value)
    return edit


def spec_edits(*edits: Callable[[mujoco.MjSpec], object]) -> Callable[[mujoco.MjSpec], None]:
    """Several MjSpec edits applied in turn, as one."""
    def edit(spec: mujoco.MjSpec) -> None:
        for e in edits:
            e(spec)
    return edit


#: a deliberately malformed MJCF (a closing tag that does not match), written by hand:
#: no structured editor writes an XML syntax error
MALFORMED_XML = """<mujoco model="malformed">
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
  </worldbody>
</mujoc>
"""


@pytest.fixture
def edited(tmp_path):
    """``edited(base, edit, name="variant.xml")``: :func:`write_edited` into ``tmp_path``."""

    def make(base: Path, edit: Callable[[mujoco.MjSpec], object], name: str = "variant.xml") -> Path:
        return write_edited(base, edit, tmp_path / name)

    return make


@pytest.fixture
def xml_edited(tmp_path):
    """``xml_edited(base, xpath, attr, value, name="variant.xml")``: :func:`write_xml_edited`."""

    def make(base: Path, xpath: str, attr: str, value: str, name: str = "variant.xml") -> Path:
        return write_xml_edited(base, xpath, attr, value, tmp_path / name)

    return make


@pytest.fixture
def malformed(tmp_path) -> Path:
    """A file holding :data:`MALFORMED_XML`."""
    out = tmp_path / "malformed.xml"
    out.write_text(MALFORMED_XML)
    return out


def pytest_addoption(parser):
    parser.addoption("--variants", action="append", default=[], metavar="DIR",
                     help="also cross-validate every *.xml in DIR (repeatable); "
                          "models_xml/variants is always included")


def pytest_generate_tests(metafunc):
    """One ``(variant_file, scenario)`` case per file and scenario of the file's system.

    A file no system recognises, or one outside the analytic model, gets one case
    with scenario None: the test then fails with the recognition error, or checks
    the file is declared outside (a bad file is never silently dropped).
    """
    if "variant_file" in metafunc.fixturenames:
        from crossval.core.errors import CrossvalError
        from crossval.systems import get_system, recognise
        folders = [MODELS / "variants"] + [Path(d) for d in metafunc.config.getoption("variants")]
        for d in folders[1:]:
            if not d.is_dir():
                raise pytest.UsageError(f"--variants {d}: not a folder")
        files = sorted({p.resolve() for d in folders for p in Path(d).glob("*.xml")})
        cases, ids = [], []
        for f in files:
            try:
                system = get_system(recognise(f))
                scenarios = tuple(system.scenarios(system.load(f), quick=True))
            except CrossvalError:
                scenarios = (None,)
            for sc in scenarios:
                cases.append((f, sc))
                ids.append(f"{f.stem}-{sc}")
        metafunc.parametrize("variant_file,scenario", cases, ids=ids)


# Hypothesis: a small example count in the default run, more under a profile:
#   HYPOTHESIS_PROFILE=thorough make test

from hypothesis import HealthCheck, settings  # noqa: E402
from hypothesis.configuration import set_hypothesis_home_dir  # noqa: E402

# Hypothesis keeps caches (its constants, an example database) in a .hypothesis/ folder of the
# working directory, here the repository: they go to a temporary folder, removed after the run
_HYPOTHESIS_HOME = tempfile.mkdtemp(prefix="crossval-tests-hypothesis-")
set_hypothesis_home_dir(_HYPOTHESIS_HOME)


def pytest_unconfigure(config):
    shutil.rmtree(_HYPOTHESIS_HOME, ignore_errors=True)


# no example database (database=None): it would be a .hypothesis/ folder in the repository, and the
# tests write nothing there (the default profile is derandomized: it has nothing to replay)
settings.register_profile("default", max_examples=4, deadline=None, derandomize=True, database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("thorough", max_examples=60, deadline=None, database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
