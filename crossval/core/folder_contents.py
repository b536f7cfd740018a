"""What an output folder holds: its own files (the manifest), foreign entries, links unfollowed.

A folder written by :class:`crossval.core.outputs.OutputFolder` lists its own
files, by relative POSIX path, in its manifest :data:`MANIFEST`; everything
else in it is *foreign* and is never written, moved or deleted.  The walks
here never follow a symbolic link: a link is reported as an entry of its own.
"""
from __future__ import annotations

import json
import os
from pathlib import Path, PurePosixPath

MANIFEST = ".crossval-manifest.json"


def relative(name: str | os.PathLike) -> str:
    """A normalized relative POSIX path inside a folder, or ValueError."""
    rel = PurePosixPath(os.fspath(name))
    if rel.is_absolute() or not rel.parts or any(p in ("..", ".", "") for p in rel.parts):
        raise ValueError(f"not a plain relative path inside the output folder: {name!r}")
    return rel.as_posix()


def walk(root: Path, enter):
    """``(relative path, kind)`` of every entry under ``root``, kind one of ``"file"``, ``"dir"``,
    ``"link"``, ``"other"`` or ``"unreadable"`` (a folder that cannot be listed). Symlinks are
    never followed; a folder is entered only when ``enter(rel)`` is true."""
    stack = [""]
    while stack:
        sub = stack.pop()
        try:
            entries = list(os.scandir(root / sub if sub else root))
        except OSError:
            yield sub or ".", "unreadable"
            continue
        for e in entries:
            rel = f"{sub}/{e.name}" if sub else e.name
            if e.is_symlink():
                yield rel, "link"
            elif e.is_dir(follow_symlinks=False):
                yield rel, "dir"
                if enter(rel):
                    stack.append(rel)
            else:
                yield rel, "file" if e.is_file(follow_symlinks=False) else "other"


def scan(root: Path) -> tuple[set[str], list[str]]:
    """Regular files under root, and anything else (links, FIFOs, unreadable folders)."""
    files, other = set(), []
    for rel, kind in walk(root, lambda rel: True):
        if kind == "file":
            files.add(rel)
        elif kind != "dir":
            other.append(rel)
    return files, other


def foreign_entries(root: Path, own: set[str]) -> list[str]:
    """Entries of root that are not its own files or the folders holding them.

    Only own folders are entered, so a foreign folder is named once and a
    large foreign tree (``--out .`` in a project) is not walked.
    """
    ours = ancestors(own)
    bad = [rel for rel, kind in walk(root, lambda rel: rel in ours)
           if not (kind == "dir" and rel in ours)
           and not (kind == "file" and (rel in own or rel == MANIFEST))]
    return sorted(bad)


def ancestors(rels) -> set[str]:
    return {p.as_posix() for r in rels for p in PurePosixPath(r).parents if p.parts}


def read_manifest(folder: Path) -> tuple[str | None, set[str], str]:
    """(tool, own files, problem) of a folder's manifest; no manifest: (None, set(), "")."""
    path = folder / MANIFEST
    if not os.path.lexists(path):
        return None, set(), ""
    if path.is_symlink() or not path.is_file():
        return None, set(), f"{MANIFEST} is not a regular file"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        files = {relative(f) for f in doc["files"]}
        return str(doc["tool"]), files - {MANIFEST}, ""
    except (OSError, ValueError, KeyError, TypeError):
        return None, set(), f"{MANIFEST} is unreadable"


def real_dirs(root: Path, rel: str) -> bool:
    """Every folder on the way from root to rel's parent is absent or a real folder (no link)."""
    p = root
    for part in PurePosixPath(rel).parts[:-1]:
        p = p / part
        if os.path.lexists(p) and (p.is_symlink() or not p.is_dir()):
            return False
    return True
