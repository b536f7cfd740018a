"""The project's layering and per-system folder contract, checked (as the menagerie checks its models)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the file names every built-in system folder has (crossval/systems/<robot>/)
SYSTEM_FILES = {"__init__.py", "system.py", "model.py", "twin.py", "scenarios.py",
                "comparisons.py", "checks.py", "equations.py", "figures.py", "section.py"}
BUILTIN = ("shell_pendulum", "sphericle", "butterfly")


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


@pytest.mark.parametrize("path", sorted((ROOT / "analytic").rglob("*.py")),
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_analytic_is_pure_physics(path):
    """analytic/ imports neither mujoco nor the harness (anywhere in the module, not only at the top)."""
    bad = _imports(path) & {"mujoco", "crossval"}
    assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}"


@pytest.mark.parametrize("path", sorted((ROOT / "crossval" / "core").glob("*.py")),
                         ids=lambda p: p.name)
def test_core_names_no_robot(path):
    """The harness core knows no robot: no import of a system package or a robot's analytic model."""
    text = path.read_text()
    for robot in BUILTIN:
        assert f"systems.{robot}" not in text and f"analytic.{robot}" not in text, (path.name, robot)


@pytest.mark.parametrize("robot", BUILTIN)
def test_every_system_folder_has_the_same_files(robot):
    folder = ROOT / "crossval" / "systems" / robot
    assert folder.is_dir(), f"{robot} is not a package folder"
    missing = SYSTEM_FILES - {p.name for p in folder.glob("*.py")}
    assert not missing, f"{robot}: missing {sorted(missing)}"


_OUTSIDE = __import__("re").compile(r"(^|[^\w.])/(work|tmp|home|root|farm)/|\.\./shared/|shared/seeds")


@pytest.mark.parametrize("folder", ["README.md", "models_xml", "analytic", "crossval", "docs",
                                    "examples"])
def test_no_path_outside_the_project(folder):
    """Sources are cited bibliographically; no machine or workplace path reaches a user."""
    root = ROOT / folder
    files = [root] if root.is_file() else [p for p in root.rglob("*")
                                            if p.is_file() and p.suffix in (".py", ".md", ".xml")]
    bad = [f"{p.relative_to(ROOT)}:{i}" for p in files
           for i, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
           if _OUTSIDE.search(line)]
    assert not bad, bad[:10]
