"""Single output files written whole or not at all (``crossval run --json FILE``).

Check the path with :func:`check_writable_file` *before* the run, then write
with :func:`atomic_write_text`: a temporary file in the same folder, flushed
to disk, then ``os.replace`` -- a reader sees the old content or the new,
never a part. SIGINT, SIGTERM and SIGHUP are deferred over the write, so no
temporary file is left behind either (only SIGKILL or a power loss can).
:mod:`crossval.core.outputs` re-exports these helpers.
"""
from __future__ import annotations

import contextlib
import os
import signal
import stat
import tempfile
import threading
from pathlib import Path

from . import interrupts
from .errors import UsageError
from .interrupts import SIGNALS

#: file descriptors a forked worker closes first (:mod:`crossval.core.scheduler`): an output
#: folder's lock, which a worker must not hold (it would outlive a killed run otherwise)
WORKER_CLOSES: set[int] = set()


def _umask() -> int:
    """The process umask, read without changing it where Linux allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)          # elsewhere: set and restore (not thread-safe)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def _signals_deferred():
    """Hold SIGINT/SIGTERM/SIGHUP over a short critical section; they act right after it.

    In the main thread the handlers are swapped for one that only records the
    signal (Python runs signal handlers in the main thread whichever thread
    the kernel picked, so masking would not be enough once tqdm or a pool
    has started threads); afterwards the previous handlers are restored and
    each recorded signal is handed to its handler (or re-raised for the
    default action). Elsewhere the signals are masked for this thread.
    """
    if threading.current_thread() is not threading.main_thread():
        old = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
        try:
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        return
    pending: list[int] = []
    saved = {}
    for s in SIGNALS:
        h = signal.getsignal(s)
        if h is not None and h != signal.SIG_IGN:     # None: installed outside Python; leave it
            saved[s] = h
            signal.signal(s, lambda signum, frame: pending.append(signum))
    try:
        yield
    finally:
        for s, h in saved.items():
            signal.signal(s, h)
        for s in dict.fromkeys(pending):
            if callable(saved[s]):
                saved[s](s, None)
            else:
                signal.raise_signal(s)


def replace_atomically(path: Path, data: bytes, mode: int) -> None:
    """Write ``data`` beside ``path``, fsync it, give it ``mode`` and ``os.replace`` it in."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.tmp-")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def check_writable_file(path: str | os.PathLike) -> Path:
    """Refuse, before any work, a file path that cannot be written atomically.

    A folder, a symbolic link, a special file, a missing or unwritable parent
    folder, or a read-only existing file raise :class:`UsageError` (one line,
    naming the path). The parent is probed by creating and removing a
    temporary file in it: honest for read-only file systems and ACLs, where
    permission bits mislead.

    Returns
    -------
    Path
        The absolute path.
    """
    p = Path(os.path.abspath(os.fspath(path)))
    shown = os.fspath(path)
    try:
        st = os.lstat(p)
    except (FileNotFoundError, NotADirectoryError):
        st = None
    except OSError as exc:
        raise UsageError(f"{shown}: cannot be reached ({exc.strerror})") from None
    if st is not None and stat.S_ISLNK(st.st_mode):
        raise UsageError(f"{shown}: is a symbolic link; give the file itself")
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise UsageError(f"{shown}: is a folder, not a file")
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise UsageError(f"{shown}: is not a regular file")
    parent = p.parent
    if not parent.is_dir():
        what = "is not a folder" if os.path.lexists(parent) else "does not exist (make it first)"
        raise UsageError(f"{shown}: {parent} {what}")
    try:
        fd, probe = tempfile.mkstemp(dir=parent, prefix=f".{p.name}.probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise UsageError(f"{shown}: cannot write into the folder {parent} ({exc.strerror})") from None
    if st is not None and not os.access(p, os.W_OK):
        raise UsageError(f"{shown}: the file is read-only")
    return p


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` whole or not at all; an existing file keeps its mode.

    Returns
    -------
    Path
        The absolute path written.
    """
    p = check_writable_file(path)
    mode = (os.stat(p).st_mode & 0o777) if p.exists() else (0o666 & ~_umask())
    with _signals_deferred():
        interrupts.raise_pending()              # an interrupt that something swallowed
        replace_atomically(p, data, mode)
        interrupts.note_commit(os.fspath(path))
    return p


def atomic_write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> Path:
    """:func:`atomic_write_bytes` for text."""
    return atomic_write_bytes(path, text.encode(encoding))
