"""The cache folder is private: created 0700, files 0600, refused when someone else could write it.

The cache holds generated Python modules, which are imported, and numba's compiled
files of them (``__pycache__/<stem>.*``: an index that numba unpickles, and machine
code), so whoever can write the folder can run code as every user of it. Hence:

* :func:`private_folder` creates a missing folder (and missing parents) with mode
  0700 whatever the umask, and refuses, with :class:`CacheFolderError` (one line
  that says how to fix it), a folder that is not a folder, is not the user's own, is
  writable by its group or by others, or cannot be written; a symbolic link to it
  must be the user's own too. numba's ``__pycache__`` inside is held to the same rules.
* :func:`check_entry` refuses an entry file (opened) that is not the user's own:
  such a file is never read (the user's own gets mode 0600).
* :func:`protect_compiled` gives numba's files of a module mode 0600 (numba writes
  them under the umask) and refuses files of that module planted by anyone else,
  before the module is imported.

What is checked is ownership and permission bits, the same rules ssh applies to
``~/.ssh``; they protect against other users, not against the user's own processes.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path

FOLDER_MODE = 0o700
FILE_MODE = 0o600
PYCACHE = "__pycache__"
_LOOSE = stat.S_IWGRP | stat.S_IWOTH


class CacheFolderError(Exception):
    """The cache folder, or a file in it, cannot be trusted or used (exit status 2)."""


def _owner_name(uid: int) -> str:
    try:
        import pwd
        return f"{pwd.getpwuid(uid).pw_name} (uid {uid})"
    except (ImportError, KeyError):
        return f"uid {uid}"


def _mkdir_private(path: Path) -> None:
    missing = []
    p = path
    while not os.path.lexists(p):
        missing.append(p)
        p = p.parent
    for d in reversed(missing):
        try:
            os.mkdir(d, FOLDER_MODE)
        except FileExistsError:
            continue
        except OSError as exc:
            raise CacheFolderError(f"{path}: cannot create the cache folder ({exc.strerror}); set "
                                   "CROSSVAL_CACHE_DIR to a folder you can write") from None
        os.chmod(d, FOLDER_MODE)            # mkdir's mode is reduced by the umask, not raised


def _refuse_loose(path: Path, st: os.stat_result, what: str, fix: str,
                  not_mine: str | None = None) -> None:
    """CacheFolderError if ``st`` is not the user's own (``not_mine`` says what to do, default
    ``fix``) or if group or others may write it (``fix`` says what to do)."""
    me = os.geteuid()
    if st.st_uid != me:
        raise CacheFolderError(f"{path}: {what} belongs to {_owner_name(st.st_uid)}, not to you: "
                               f"code in it would run as you; {not_mine or fix}")
    if st.st_mode & _LOOSE:
        raise CacheFolderError(f"{path}: {what} is writable by "
                               + ("group and others" if st.st_mode & stat.S_IWOTH and
                                  st.st_mode & stat.S_IWGRP else
                                  "others" if st.st_mode & stat.S_IWOTH else "its group")
                               + f" (mode {stat.S_IMODE(st.st_mode):04o}): anyone of them could "
                               f"plant code in it; {fix}")


def private_folder(path: str | os.PathLike, variable: str = "CROSSVAL_CACHE_DIR") -> Path:
    """``path`` as a private cache folder: created 0700 if missing, else checked.

    ``variable`` is the environment variable the messages tell the user to set.

    Raises
    ------
    CacheFolderError
        One line naming the folder, what is wrong and how to fix it.
    """
    path = Path(path)
    _mkdir_private(path)
    other = f"set {variable} to a folder of your own"
    try:
        link = os.lstat(path)
        st = os.stat(path)
    except OSError as exc:
        raise CacheFolderError(f"{path}: the cache folder cannot be reached ({exc.strerror}); "
                               f"{other}") from None
    if stat.S_ISLNK(link.st_mode) and link.st_uid != os.geteuid():
        raise CacheFolderError(f"{path}: the cache folder is a symbolic link that belongs to "
                               f"{_owner_name(link.st_uid)}; {other}")
    if not stat.S_ISDIR(st.st_mode):
        raise CacheFolderError(f"{path}: the cache folder is not a folder; remove it, or {other}")
    _refuse_loose(path, st, "the cache folder", f"run `chmod 700 {path}` if it is yours, or {other}",
                  other)
    if not os.access(path, os.W_OK | os.X_OK):
        raise CacheFolderError(f"{path}: the cache folder cannot be written; make it writable "
                               f"(chmod 700), or {other}")
    pycache = path / PYCACHE
    try:
        pst = os.lstat(pycache)
    except FileNotFoundError:
        pst = None
    if pst is not None:
        if not stat.S_ISDIR(pst.st_mode):
            raise CacheFolderError(f"{pycache}: numba's cache folder is not a folder; remove it")
        _refuse_loose(pycache, pst, "numba's cache folder", f"remove it (rm -r {pycache})")
    return path


def _refuse_foreign_file(path: Path, st: os.stat_result, what: str) -> None:
    """A file in the (private, checked) folder: someone else's is refused; the user's own with
    a mode looser than 0600 (written under a loose umask) only needs :data:`FILE_MODE`."""
    if st.st_uid != os.geteuid():
        _refuse_loose(path, st, what, "remove it (the cache must be yours alone)")


def check_entry(path: Path, fd: int) -> None:
    """Refuse the opened cache file ``fd`` if it is someone else's; make the user's own 0600."""
    st = os.fstat(fd)
    _refuse_foreign_file(path, st, "the cache file")
    if stat.S_IMODE(st.st_mode) != FILE_MODE:
        os.fchmod(fd, FILE_MODE)


def protect_compiled(folder: Path, stem: str) -> list[Path]:
    """numba's files of module ``stem`` in ``folder/__pycache__``: checked, then made 0600.

    Creates ``__pycache__`` with mode 0700 if it is missing (so that numba does not
    create it under the umask). Returns the files.
    """
    pycache = folder / PYCACHE
    _mkdir_private(pycache)
    _refuse_loose(pycache, os.lstat(pycache), "numba's cache folder",
                  f"remove it (rm -r {pycache})")
    with os.scandir(pycache) as it:
        mine = [(Path(e.path), e.stat(follow_symlinks=False)) for e in it
                if e.name.startswith(stem + ".")]
    out = []
    for p, st in mine:
        if not stat.S_ISREG(st.st_mode):
            raise CacheFolderError(f"{p}: not a regular file in numba's cache folder; remove it")
        _refuse_foreign_file(p, st, "numba's compiled file")
        if stat.S_IMODE(st.st_mode) != FILE_MODE:
            os.chmod(p, FILE_MODE)
        out.append(p)
    return out
