"""One documented public API: every name ``crossval.api`` exports is in docs/api.md, and the
examples (and the skeleton ``crossval new`` writes) import nothing of the project but those."""
from __future__ import annotations

import ast
from pathlib import Path

import crossval.api as api

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "api.md").read_text()


def test_every_public_name_is_documented():
    missing = [n for n in api.__all__ if f"`{n}" not in DOC and f" {n}(" not in DOC]
    assert not missing, missing
    for n in api.__all__:
        assert hasattr(api, n), n


def test_examples_and_the_skeleton_import_only_the_public_api():
    files = sorted((ROOT / "examples").rglob("*.py"))
    files += sorted((ROOT / "crossval" / "templates" / "robot").glob("*.py.tmpl"))
    bad = []
    for f in files:
        text = f.read_text().replace("{{name}}", "robot")
        for module, name in _project_imports(text):
            if module != "crossval.api" or (name and name not in api.__all__):
                bad.append(f"{f.relative_to(ROOT)}: {module} {name}")
    assert not bad, bad


def _project_imports(text: str) -> list[tuple[str, str]]:
    """(module, name) of every import of the project's packages in a file's text."""
    out = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in (
                "crossval", "analytic"):
            out += [(node.module, a.name) for a in node.names]
        elif isinstance(node, ast.Import):
            out += [(a.name, "") for a in node.names if a.name.split(".")[0] in ("crossval", "analytic")]
    return out
