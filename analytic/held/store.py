"""The verified disk cache of generated code and cached checks: one folder, keyed files.

Rules
-----
* Folder: ``$CROSSVAL_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/rolling-crossval``,
  else ``~/.cache/rolling-crossval``.
* An entry is one file ``<tag>_<first 40 hex digits of the key><suffix>``; the key
  is the SHA-256 of a *key source* that must contain everything the text depends
  on (:func:`analytic.held.codegen.package_key_source` puts the whole text of the
  derivation's modules and the package versions in it), so a changed derivation
  can never be served stale text.
* Privacy (:mod:`analytic.held.private`): the folder is created 0700 and every file
  0600 whatever the umask; a folder that is not the user's own or that group or
  others may write is refused (:class:`CacheFolderError`, one line saying how to
  fix it), and so is an entry file, or a numba file of a generated module, that
  someone else owns or may write: the cache holds code that is imported.
* Integrity: the first line of every entry holds the SHA-256 of the rest; a file
  that does not match is rebuilt, never used.
* Writes are atomic: a temporary file in the same folder, then ``os.replace``.
* Use: a hit sets the entry's modification time to now, so that
  :func:`prune` can remove what has not been used for a while.  numba keeps its
  compiled code of a generated module in ``__pycache__/<stem>.*`` beside it;
  :func:`remove` deletes those files with their entry.
* Only entries are ever removed: a file in the folder without the header line is
  not the cache's and is left alone.
"""
from __future__ import annotations

import hashlib
import os
import re
import stat
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .private import FILE_MODE, CacheFolderError, check_entry, private_folder  # noqa: F401

ENV_VAR = "CROSSVAL_CACHE_DIR"
HEADER = "# rolling-crossval cache, sha256 of the rest: "
_NAME = re.compile(r"^[A-Za-z_]\w*_[0-9a-f]{40}\.\w+$")
_DAY = 86400.0


def cache_dir() -> Path:
    """The cache folder (see module docstring); created (mode 0700) if missing, else checked
    (:func:`analytic.held.private.private_folder`)."""
    env = os.environ.get(ENV_VAR)
    if env:
        root = Path(env)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        root = Path(base) / "rolling-crossval"
    return private_folder(root)


def key_of(key_source: str) -> str:
    """Hex SHA-256 of ``key_source``."""
    return hashlib.sha256(key_source.encode()).hexdigest()


@dataclass(frozen=True)
class CacheEntry:
    """A verified cache file: ``path``, its ``text`` (without the header), ``key``,
    and ``built``: True if ``build`` ran on this call (missing or corrupted file)."""

    path: Path
    text: str
    key: str
    built: bool


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _read_verified(path: Path) -> str | None:
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        check_entry(path, fd)                       # someone else's file is never read
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        with os.fdopen(fd, "r") as fh:
            fd = -1
            raw = fh.read()
    except (OSError, UnicodeDecodeError):
        return None
    finally:
        if fd >= 0:
            os.close(fd)
    head, sep, body = raw.partition("\n")
    if not sep or not head.startswith(HEADER) or head[len(HEADER):] != _digest(body):
        return None
    return body


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        os.fchmod(fd, FILE_MODE)
        with os.fdopen(fd, "w") as fh:
            fh.write(HEADER + _digest(text) + "\n" + text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def cached(key_source: str, build: Callable[[], str], *, tag: str = "gen",
           suffix: str = ".py") -> CacheEntry:
    """Text for ``key_source`` from the cache, or from ``build()`` (then stored).

    Parameters
    ----------
    key_source : str
        Everything the text depends on; hashed into the file name.
    build : callable () -> str
        Produces the text on a miss or when the stored file fails its check.
    tag : str
        File-name prefix (letters, digits, underscores: generated modules
        are imported under it).
    suffix : str
        File-name extension.
    """
    if not tag.isidentifier():
        raise ValueError(f"tag must be an identifier, got {tag!r}")
    key = key_of(key_source)
    path = cache_dir() / f"{tag}_{key[:40]}{suffix}"
    text = _read_verified(path)
    if text is not None:
        try:
            os.utime(path)                 # last use, for prune()
        except OSError:
            pass                           # a read-only cache still serves
        return CacheEntry(path, text, key, False)
    text = build()
    if not isinstance(text, str):
        raise TypeError(f"build() must return str, got {type(text).__name__}")
    _write_atomic(path, text)
    return CacheEntry(path, text, key, True)


@dataclass(frozen=True)
class StoredEntry:
    """One entry on disk: its file, numba's compiled files of it, bytes in all, last use [s]."""

    path: Path
    compiled: tuple[Path, ...]
    size: int
    last_used: float

    def age_days(self, now: float | None = None) -> float:
        return ((time.time() if now is None else now) - self.last_used) / _DAY


def entries(root: Path | None = None) -> list[StoredEntry]:
    """Every entry of the cache folder (files with the cache's name and header), oldest use first."""
    root = cache_dir() if root is None else Path(root)
    pycache = root / "__pycache__"
    compiled = sorted(pycache.iterdir()) if pycache.is_dir() else []
    out = []
    for path in sorted(root.iterdir()):
        if not (path.is_file() and not path.is_symlink() and _NAME.match(path.name)):
            continue
        if _read_verified(path) is None:
            continue
        mine = tuple(p for p in compiled if p.name.startswith(path.stem + ".") and p.is_file()
                     and not p.is_symlink())
        st = path.stat()
        out.append(StoredEntry(path, mine, st.st_size + sum(p.stat().st_size for p in mine),
                               st.st_mtime))
    return sorted(out, key=lambda e: e.last_used)


def remove(entry: StoredEntry) -> None:
    """Delete an entry and numba's compiled files of it (a file already gone is no error)."""
    for path in (entry.path, *entry.compiled):
        path.unlink(missing_ok=True)


def prune(older_than_days: float | None, root: Path | None = None) -> list[StoredEntry]:
    """Remove the entries not used for more than ``older_than_days`` (None: every entry)."""
    if older_than_days is not None and not older_than_days >= 0:
        raise ValueError(f"older_than_days must be >= 0, not {older_than_days}")
    now = time.time()
    gone = [e for e in entries(root) if older_than_days is None or e.age_days(now) > older_than_days]
    for e in gone:
        remove(e)
    return gone
