"""The package installs like a real one: a wheel, a fresh venv, any folder, the models found.

The wheel is built from this checkout and installed without dependencies into a
new venv in a temporary folder; the dependencies (MuJoCo, NumPy, ...) are taken
from the running interpreter's site-packages by a path entry, which adds them to
``sys.path`` without running their ``.pth`` files, so this checkout's editable
install is not seen.  The check is that the installed package finds its own
models and runs a quick case from a folder outside the checkout.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


#: what a copy of the checkout leaves out (the build writes build/ and *.egg-info into its source)
_NOT_SOURCES = shutil.ignore_patterns(".git", ".venv", "build", "*.egg-info", "__pycache__", ".pytest_cache",
                                      "report", "MUJOCO_LOG.TXT")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The wheel, built from a copy of the checkout (the build writes nothing into the repository),
    and the build's output."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=_NOT_SOURCES, symlinks=True)
    log = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-v",
                          "-w", str(tmp / "dist"), str(src)], check=True, capture_output=True, text=True)
    return tmp, next((tmp / "dist").glob("rolling_crossval-*.whl")), log.stdout + log.stderr


def test_the_build_gives_no_setuptools_warning(built):
    _, wheel, log = built
    assert "is absent from the `packages` configuration" not in log and "BuildBackendWarning" not in log
    import zipfile
    names = zipfile.ZipFile(wheel).namelist()
    assert "crossval_models/variants/offset_pendulum.xml" in names and "crossval_models/sphericle.xml" in names


@pytest.fixture(scope="module")
def installed(built):
    tmp, wheel, _ = built
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", site,
                    str(wheel)], check=True, capture_output=True)
    (Path(site) / "_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = tmp / "elsewhere"
    work.mkdir()
    return py, Path(site), work


def _run(py, work, *args):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    return subprocess.run([str(py), "-m", "crossval.cli", *args], cwd=work, env=env,
                          capture_output=True, text=True)


def test_wheel_carries_the_models_and_finds_them(installed):
    py, site, work = installed
    assert (site / "crossval_models" / "shell_pendulum.xml").is_file()
    out = _run(py, work, "models")
    assert out.returncode == 0, out.stderr
    assert str(site / "crossval_models" / "shell_pendulum.xml") in out.stdout
    assert str(ROOT) not in out.stdout            # not this checkout's files


def test_wheel_runs_a_quick_case_outside_the_checkout(installed):
    py, site, work = installed
    out = _run(py, work, "run", "shell_pendulum", "--scenario", "open_loop", "--quick", "--quiet")
    assert out.returncode == 0, out.stdout + out.stderr
    assert " 0 fail, 0 outside of " in out.stdout
    where = subprocess.run([str(py), "-c", "import crossval; print(crossval.__file__)"], cwd=work,
                           capture_output=True, text=True).stdout
    assert where.startswith(str(site))


def test_wheel_writes_a_skeleton_robot_that_runs(installed):
    """``crossval new`` from the wheel, outside the checkout: the template ships with the
    package, and the skeleton runs untouched."""
    py, site, work = installed
    out = _run(py, work, "new", "wheel_robot", "--out", "wheel_robot")
    assert out.returncode == 0, out.stderr
    assert (site / "crossval" / "templates" / "robot" / "NAME_system.py.tmpl").is_file()
    run = _run(py, work / "wheel_robot", "--systems", "wheel_robot_system.py", "run",
               "wheel_robot", "--jobs", "1", "--quiet")
    assert run.returncode == 0, run.stdout + run.stderr
