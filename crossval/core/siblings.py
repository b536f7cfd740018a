"""What an output folder keeps beside itself: its lock, and names that fit the file system.

:class:`crossval.core.outputs.OutputFolder` writes ``.NAME.crossval.lock``, a staging
folder ``.NAME.staging-*`` and, when a commit cannot be made, ``NAME.unsaved-*`` beside
the folder ``NAME``. :func:`stem` shortens a long ``NAME`` for them (a file name has at
most 255 bytes, and a legal 240-byte ``NAME`` would overflow); :func:`take_lock` takes
the lock, and takes over a stale one.
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
from pathlib import Path

#: the longest stem kept whole: 255 bytes minus the longest suffix added (".staging-" and 8
#: characters, or ".crossval.lock", plus the leading dot), with room to spare
_KEEP = 200


def stem(name: str) -> str:
    """``name`` itself if short enough for the sibling names, else a prefix and a hash of it."""
    raw = os.fsencode(name)
    if len(raw) <= _KEEP:
        return name
    digest = hashlib.sha256(raw).hexdigest()[:16]
    return os.fsdecode(raw[:_KEEP - 17]).rstrip("\udcff") + "~" + digest


class LockHeld(Exception):
    """The lock is held by a live process (``owner``, None if the file names none)."""

    def __init__(self, owner: int | None):
        super().__init__(owner)
        self.owner = owner


def owner(fd: int) -> int | None:
    """The process id a lock file names (its first word), or None if it names none."""
    try:
        words = os.pread(fd, 64, 0).split()
        return int(words[0]) if words else None
    except (OSError, ValueError):
        return None


def alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie (another user's counts as alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[0] != b"Z"
    except (OSError, IndexError):
        return True


def take_lock(path: Path, tool: str) -> int | None:
    """An exclusive ``flock`` on ``path`` (created if missing); its descriptor, or None after
    10 tries lost to other runs.

    The file then names this process and ``tool``. A lock held by processes although the
    one it names is gone (orphaned workers of a killed run, or anything that inherited
    its descriptor) is stale: the file is unlinked and a new one taken (they keep the old
    inode). Raises :class:`LockHeld` if a live process holds it, OSError if the file
    cannot be opened.
    """
    for _ in range(10):
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            held_by = owner(fd)
            os.close(fd)
            if held_by is not None and not alive(held_by):
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(path)
                continue
            raise LockHeld(held_by) from None
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path, follow_symlinks=False))
        except FileNotFoundError:
            same = False
        if same:                      # not a lock file its previous holder just unlinked
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()} {tool}\n".encode())
            return fd
        os.close(fd)
    return None
