"""A shared machine: model files that try to leave their folder, and a cache others can reach.

Confinement: every path an MJCF makes MuJoCo read is combined and normalised as text, as
MuJoCo does, before the check; each case first shows that plain MuJoCo does read the
outside file (so the test proves a refusal of a real escape), then that the harness
refuses it in one line, exit 2, and that a sweep of it writes nothing.

The cache: folder and files private whatever the umask; a folder another user owns, or
that group or others may write, is refused (exit 2, one line saying how to fix it); files
planted by another user are never imported; a judged result read back from the cache is
judged again. The cases that need a second user create one (``useradd``) when the suite
runs as root, and are skipped, saying why, where no second user id can be had.
"""
from __future__ import annotations

import contextlib
import io
import os
import struct
import zlib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from crossval.cli import main
from crossval.core.errors import ModelError
from crossval.core.mjcf import ALLOW_OUTSIDE
from crossval.core.modelfile import check_confined

OUTSIDE_BODY = "planted_outside"


@pytest.fixture(autouse=True)
def _confined(monkeypatch):
    monkeypatch.setenv(ALLOW_OUTSIDE, "0")


def call(*args) -> tuple[int, str]:
    """``crossval ARGS`` in this process: (exit status, stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:
            code = exc.code
    return code, err.getvalue()


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# ------------------------------------------------------------------------- files outside
def _png(path: Path) -> None:
    raw = b"".join(b"\x00" + bytes([128] * 12) for _ in range(4))

    def chunk(tag, data):
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 4, 4, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def _outside_files(root: Path) -> None:
    """One file of each kind beside (not inside) the model's folder ``root/model``."""
    (root / "outside.xml").write_text(f'<mujoco><worldbody><body name="{OUTSIDE_BODY}">'
                                      '<geom size="0.1"/></body></worldbody></mujoco>')
    (root / "outside.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
                                      "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    _png(root / "outside.png")
    (root / "outside.bin").write_bytes(struct.pack("<ii", 2, 2) + np.ones(4, np.float32).tobytes())
    (root / "model").mkdir()


ESCAPE = "nothere/../../"                  # a folder that does not exist, then up: MuJoCo's text rule
ASSETS = {
    "include": '<include file="{p}outside.xml"/>',
    "mesh": '<asset><mesh name="m" file="{p}outside.obj"/></asset>',
    "texture": '<asset><texture name="t" type="2d" file="{p}outside.png"/></asset>',
    "hfield": '<asset><hfield name="h" size="1 1 1 0.1" file="{p}outside.bin"/></asset>',
}


def _model(root: Path, body: str, doctype: str = "") -> Path:
    m = root / "model" / "robot.xml"
    m.write_text(f'<?xml version="1.0"?>\n{doctype}<mujoco model="robot">\n  {body}\n'
                 '  <worldbody><geom size="0.1"/></worldbody>\n</mujoco>\n')
    return m


def _mujoco_reads_outside(m: Path, kind: str) -> None:
    """Plain MuJoCo reads the file outside: the refusal below is of a real escape."""
    model = mujoco.MjModel.from_xml_path(str(m))
    if kind == "include":
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OUTSIDE_BODY) >= 0
    else:
        assert {"mesh": model.nmesh, "texture": model.ntex, "hfield": model.nhfield}[kind] == 1


@pytest.mark.parametrize("kind", list(ASSETS))
def test_dot_dot_through_a_missing_folder_is_refused(tmp_path, kind):
    _outside_files(tmp_path)
    m = _model(tmp_path, ASSETS[kind].format(p=ESCAPE))
    _mujoco_reads_outside(m, kind)
    with pytest.raises(ModelError, match="outside the model's folder") as err:
        check_confined(m)
    assert f"{ESCAPE}outside" in str(err.value) and str(tmp_path / "outside") in str(err.value)


@pytest.mark.parametrize("kind", list(ASSETS))
def test_an_entity_in_a_path_is_refused_with_its_doctype(tmp_path, kind):
    """``&f;/../../`` reads as ``../`` to MuJoCo (it keeps ``&f;`` as text) but as an existing
    ``zz/../../`` to Python's parser: any DOCTYPE or entity declaration is refused."""
    _outside_files(tmp_path)
    m = _model(tmp_path, ASSETS[kind].format(p="&f;/../../"), '<!DOCTYPE mujoco [<!ENTITY f "zz">]>\n')
    _mujoco_reads_outside(m, kind)
    with pytest.raises(ModelError, match="line 2: a DOCTYPE or entity declaration"):
        check_confined(m, allow_outside=True)            # refused even where outside files are allowed


def test_an_entity_declared_in_an_included_file_is_refused(tmp_path):
    _outside_files(tmp_path)
    (tmp_path / "model" / "part.xml").write_text('<!DOCTYPE mujoco [<!ENTITY e "x">]>\n<mujoco/>')
    m = _model(tmp_path, '<include file="part.xml"/>')
    with pytest.raises(ModelError, match="part.xml: line 1: a DOCTYPE"):
        check_confined(m)


def test_a_compiler_folder_through_a_missing_folder_is_refused(tmp_path):
    _outside_files(tmp_path)
    m = _model(tmp_path, '<compiler meshdir="nothere/../.."/><asset><mesh name="m" '
                         'file="outside.obj"/></asset>')
    _mujoco_reads_outside(m, "mesh")
    with pytest.raises(ModelError, match="<compiler meshdir='nothere/../..'> resolves to"):
        check_confined(m)


def test_dot_dot_that_stays_inside_is_accepted_as_mujoco_reads_it(tmp_path):
    _outside_files(tmp_path)
    (tmp_path / "model" / "part.xml").write_text(f'<mujoco><worldbody><body name="{OUTSIDE_BODY}">'
                                                 '<geom size="0.1"/></body></worldbody></mujoco>')
    m = _model(tmp_path, '<include file="nothere/../part.xml"/>')
    _mujoco_reads_outside(m, "include")
    assert check_confined(m) == ((tmp_path / "model" / "part.xml").resolve(),)


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_run_and_sweep_of_an_escaping_model_are_refused_and_nothing_is_copied(tmp_path, command):
    """A sweep writes each variant's whole XML (includes inlined): one of this model would
    hold the outside file. It is refused before any variant exists."""
    _outside_files(tmp_path)
    m = tmp_path / "model" / "robot.xml"
    m.write_text(f'<mujoco model="shell_pendulum">\n  <include file="{ESCAPE}outside.xml"/>\n</mujoco>\n')
    out = tmp_path / "sweep"
    args = (["sweep", "shell_pendulum", "--set", "pendulum.mass=1.5:2:2", "--jobs", "1",
             "--out", out] if command == "sweep" else ["run", "shell_pendulum", "--quick"])
    code, err = call(*args, "--model", m, "--quiet")
    assert code == 2 and f"<include file='{ESCAPE}outside.xml'> resolves to" in one_line(err)
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == [
        "model", "outside.bin", "outside.obj", "outside.png", "outside.xml"]


# --------------------------------------------------------------------------------- the cache
from analytic.held import codegen, store  # noqa: E402
from analytic.held.private import CacheFolderError  # noqa: E402

from privileges import NOBODY, open_tmpdir, unprivileged  # noqa: E402

PLANAR = Path(__file__).resolve().parents[1] / "models_xml" / "shell_pendulum.xml"
RUN = ["run", "shell_pendulum", "--scenario", "open_loop", "--quick", "--quiet", "--jobs", "1"]


def _mode(p: Path) -> int:
    return os.stat(p).st_mode & 0o777


def _second_user() -> int:
    """A user id other than ours that owns files here: ``nobody`` when we are root (who can
    give files away); else skip (only root can make a file another user's)."""
    if os.geteuid() != 0:
        pytest.skip("making a file another user's needs root (chown); run the suite as root "
                    "to test a cache folder that belongs to someone else")
    return NOBODY


def _tiny_rhs():
    import sympy as sp
    x, u, k = sp.symbols("x u k")
    return codegen.compile_rhs([-k * x + u], [x], [u], [k], tag="tiny")


def test_the_cache_is_created_private_under_umask_000(tmp_path, monkeypatch):
    """Folder (and the parents it creates) 0700, entries 0600, numba's folder and files too."""
    root = tmp_path / "new" / "cache"
    monkeypatch.setenv(store.ENV_VAR, str(root))
    old = os.umask(0)
    try:
        rhs = _tiny_rhs()
    finally:
        os.umask(old)
    out = np.zeros(1)
    rhs(0.0, np.array([2.0]), np.array([1.0]), np.array([3.0]), out)
    assert out[0] == -5.0
    entry, = [p for p in root.iterdir() if p.name.startswith("tiny_")]
    compiled = sorted((root / "__pycache__").iterdir())
    assert compiled and {_mode(p) for p in compiled} == {0o600}
    assert [_mode(root.parent), _mode(root), _mode(root / "__pycache__"), _mode(entry)] == \
           [0o700, 0o700, 0o700, 0o600]


@pytest.mark.parametrize("mode,named", [(0o777, "writable by group and others (mode 0777)"),
                                        (0o770, "writable by its group (mode 0770)"),
                                        (0o703, "writable by others (mode 0703)")])
def test_a_cache_folder_others_may_write_is_refused_at_once(tmp_path, monkeypatch, mode, named):
    root = tmp_path / "shared"
    root.mkdir()
    os.chmod(root, mode)
    monkeypatch.setenv(store.ENV_VAR, str(root))
    code, err = call(*RUN)
    assert code == 2
    assert one_line(err) == (f"crossval: error: {root}: the cache folder is {named}: anyone of "
                             f"them could plant code in it; run `chmod 700 {root}` if it is "
                             "yours, or set CROSSVAL_CACHE_DIR to a folder of your own")
    assert sorted(os.listdir(root)) == []


@pytest.mark.parametrize("kind", ["a-file", "unwritable"])
def test_a_cache_folder_that_is_a_file_or_unwritable_is_exit_2(tmp_path, monkeypatch, kind):
    if kind == "a-file":
        root = tmp_path / "cache"
        root.write_text("not a folder")
        monkeypatch.setenv(store.ENV_VAR, str(root))
        code, err = call(*RUN)
        assert code == 2 and "the cache folder is not a folder" in one_line(err)
        return
    with open_tmpdir() as d:                     # a folder the unprivileged user owns, read-only
        root = d / "cache"
        root.mkdir(mode=0o500)
        os.chown(root, NOBODY, NOBODY) if os.geteuid() == 0 else None
        os.chmod(root, 0o500)
        monkeypatch.setenv(store.ENV_VAR, str(root))

        def as_nobody():
            code, err = call(*RUN)
            raise RuntimeError(f"{code}\n{err}")
        _, text = unprivileged(as_nobody)
    code, err = text.split("\n", 1)
    assert code == "2" and "the cache folder cannot be written" in one_line(err), text


def test_a_cache_folder_of_another_user_is_refused_and_its_code_never_runs(tmp_path, monkeypatch):
    """Another user made the cache folder, world-writable, and planted a generated module with a
    correct checksum header: refused before any import (the planted code would leave a mark)."""
    uid = _second_user()
    root, mark = tmp_path / "theirs", tmp_path / "planted-code-ran"
    root.mkdir()
    monkeypatch.setenv(store.ENV_VAR, str(tmp_path / "mine"))
    name = store.cached("planting", lambda: "x = 1\n", tag="tiny").path.name    # a real entry name
    body = f"open({str(mark)!r}, 'w').write('ran')\nrhs = None\n"
    (root / name).write_text(store.HEADER + store._digest(body) + "\n" + body)
    for p in (root, root / name):
        os.chown(p, uid, uid)
    os.chmod(root, 0o777)
    monkeypatch.setenv(store.ENV_VAR, str(root))
    code, err = call(*RUN)
    assert code == 2 and f"{root}: the cache folder belongs to " in one_line(err)
    assert "not to you: code in it would run as you" in err and not mark.exists()
    os.chmod(root, 0o755)                        # not writable by others: still not ours
    with pytest.raises(CacheFolderError, match="belongs to"):
        store.cache_dir()


def test_a_file_planted_in_the_cache_is_never_read(tmp_path, monkeypatch):
    """An entry, or numba's index of a generated module (a pickle: loading it runs code), that
    someone else owns in our own folder (it was once open to them) is refused, never loaded."""
    uid = _second_user()
    monkeypatch.setenv(store.ENV_VAR, str(tmp_path / "cache"))
    _tiny_rhs()
    entry, = [p for p in store.cache_dir().iterdir() if p.name.startswith("tiny_")]
    index, = [p for p in (entry.parent / "__pycache__").iterdir() if p.suffix == ".nbi"]
    os.chown(index, uid, uid)
    import sys
    sys.modules.pop(entry.stem, None)             # a new process would import it again
    with pytest.raises(CacheFolderError, match=f"{index}: numba's compiled file belongs to"):
        _tiny_rhs()
    os.chown(index, 0, 0)
    os.chown(entry, uid, uid)
    with pytest.raises(CacheFolderError, match=f"{entry}: the cache file belongs to"):
        _tiny_rhs()


def test_an_edited_cached_check_cannot_produce_a_pass(tmp_path, monkeypatch):
    """A cached check record edited to 0.5 against its 1e-12 tolerance, ``passed`` left true and
    the checksum header recomputed, is judged again when read: it fails."""
    import json

    from crossval.core import checkcache
    from crossval.core.contract import Checks
    from crossval.core.records import Tolerance, judge
    monkeypatch.setenv(store.ENV_VAR, str(tmp_path / "cache"))
    source = checkcache.key_source("edited", [], params=(1.0,))

    def compute():
        return Checks([judge("s", "derivation", "print", "derived", "m", 1e-13,
                             Tolerance(1e-12, "the print's own rounding"), 1.0)])
    assert checkcache.cached_checks("edited", source, compute).records[0].verdict == "ok"
    path, = store.cache_dir().glob("checks_edited_*.json")
    doc = json.loads(store._read_verified(path))
    assert doc["records"][0]["passed"] is True
    doc["records"][0]["value"] = 0.5
    body = json.dumps(doc)
    path.write_text(store.HEADER + store._digest(body) + "\n" + body)
    served = checkcache.cached_checks("edited", source, compute).records[0]
    assert checkcache.CACHED_NOTE in served.note           # served from the file, not recomputed
    assert (served.value, served.tolerance, served.passed, served.verdict) == (0.5, 1e-12, False,
                                                                              "fail")
