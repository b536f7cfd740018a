"""Output folders and files that are never lost, mixed or half written.

:class:`OutputFolder` is the one way ``crossval report`` and ``crossval sweep``
write a folder of results::

    with OutputFolder(args.out, tool="crossval report", force=args.force) as out:
        ...                                   # long work; write into out.path(name)
        out.commit()                          # the results appear only now

Guarantees, and how they are kept:

* **Checked before the work.** Entering refuses (:class:`UsageError`, one
  line naming the folder) a path that is a symbolic link, that exists and is
  not a folder, whose parent cannot be written, or a folder holding entries
  this tool did not write. A folder's own files are those listed in its
  manifest ``.crossval-manifest.json`` (relative paths, subfolders included);
  an empty folder is fine. ``force=True`` accepts foreign entries but never
  touches them: only the tool's own files are replaced or removed, and a new
  file whose name is taken by a foreign entry stops the commit (the new
  results are then kept in a visible sibling ``NAME.unsaved-*`` and named).
* **Symbolic links are refused, never followed**: a link as the folder
  itself, or anywhere inside it, is foreign; nothing is written or deleted
  through one. (Resolving the link once was the alternative; refusing is
  simpler to explain and cannot surprise.)
* **One run at a time**: an exclusive ``fcntl.flock`` on ``.NAME.crossval.lock``
  beside the folder; a second run into the same folder fails at once. The lock
  file names the process that took it: a lock still held although that process
  is gone (orphaned workers of a killed run hold it) is stale and taken over.
  Forked workers close the lock at once (:data:`crossval.core.atomic.WORKER_CLOSES`)
  and die with their parent (:func:`crossval.core.scheduler.die_with_parent`).
* **Staged, then committed**: the caller writes into a hidden sibling
  ``.NAME.staging-*`` (same file system, mode ``0o777 & ~umask``, not
  mkdtemp's 0700). On an exception, ``KeyboardInterrupt``, SIGTERM or SIGHUP
  (handlers that record the signal and raise are installed while the folder is
  open and restored on exit, :mod:`crossval.core.interrupts`) the staging folder
  is removed and the target is exactly as it was: the previous complete result,
  or nothing. A signal whose exception something swallowed (a fork hook prints
  it as "Exception ignored") is still recorded: the commit raises it again.
* **Commit.** A folder that does not exist yet appears by one ``rename`` of
  the staging folder: atomic as a whole. Into an existing folder every file
  moves by ``os.replace`` (atomic per file): first a manifest listing the old
  and the new files with ``"complete": false``, then the new files, then the
  old manifest's files that this run did not write are removed (never
  anything else, never through a link), and the new manifest with
  ``"complete": true`` comes last. SIGINT/SIGTERM/SIGHUP are deferred over
  the commit (a signal then acts just after it). The remaining window is
  a SIGKILL, a power loss or an I/O error between the first and the last
  ``os.replace``: the folder then mixes old and new files, each one whole,
  and its manifest (``complete: false``) lists all of them, so the next run
  can still replace them all.

  A whole-folder swap (rename the old folder away, the staged one in) was
  considered and not chosen: without ``renameat2(RENAME_EXCHANGE)``, which the
  standard library does not offer, it is two renames with a moment when the
  folder is missing; it would carry off files a user added during the run;
  and it cannot be done for ``--out .`` (the shell's working folder).

A folder written before manifests existed (an old ``report/`` or sweep) has
no manifest, so all of it is foreign: remove it once. A killed run (SIGKILL)
leaves its marked staging folder and lock file; the next run into the same
folder removes them.

Limits: POSIX only (``fcntl``); the checks protect against mistakes, not
against a hostile process racing the commit; signal handlers are installed
only from the main thread.
"""
from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import tempfile
from pathlib import Path, PurePosixPath

from . import interrupts
from .atomic import WORKER_CLOSES, _signals_deferred, _umask, replace_atomically
from .atomic import atomic_write_bytes, atomic_write_text, check_writable_file  # noqa: F401
from .errors import UsageError
from .folder_contents import (MANIFEST, ancestors, foreign_entries, read_manifest, real_dirs,
                              relative, scan)
from .siblings import LockHeld, stem, take_lock

_STAGING_MARK = ".crossval-staging"
_FORMAT = 1
_LISTED = 3          # foreign entries named in a refusal message
_MKDTEMP_SUFFIX = re.compile(r"[a-z0-9_]{8}")   # what tempfile.mkdtemp appends


def _write_json(path: Path, doc: dict) -> None:
    replace_atomically(path, json.dumps(doc, indent=1).encode(), 0o666 & ~_umask())


def _fsync(path: Path, directory: bool = False) -> None:
    fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if directory else 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class OutputFolder:
    """A results folder written only as a whole, by one run at a time.

    Parameters
    ----------
    path : str or Path
        The output folder (``--out``); ``.`` is allowed.
    tool : str
        Who writes it, e.g. ``"crossval sweep"``; recorded in the manifest, and
        a folder written by another tool counts as foreign.
    force : bool
        Accept a folder holding foreign entries; they are kept untouched.

    Attributes
    ----------
    staging : Path
        The hidden sibling folder to write into while the run lasts.
    """

    def __init__(self, path: str | os.PathLike, tool: str = "crossval report", force: bool = False):
        self.given = os.fspath(path)
        self.target = Path(os.path.abspath(self.given))
        self._stem = stem(self.target.name)       # for the names beside it: short enough
        self.tool = tool
        self.force = force
        self.staging: Path | None = None
        self._lock_fd: int | None = None
        self._lock_path: Path | None = None
        self._handlers: dict = {}
        self._watch: tuple[int, int] | None = None
        self._created_parents: list[Path] = []
        self._committed = False

    # -- entering ---------------------------------------------------------------------------
    def __enter__(self) -> OutputFolder:
        try:
            self._check_path()
            self._make_parent()
            self._lock()
            self._check_contents()
            self._remove_dead_staging()
            self._stage()
            self._install_handlers()
        except BaseException:
            self._close()
            raise
        return self

    def _fail(self, message: str):
        raise UsageError(f"{self.given}: {message}")

    def _check_path(self) -> None:
        t = self.target
        if t == t.parent:
            self._fail("the file-system root cannot be an output folder")
        if t.is_symlink():
            self._fail(f"is a symbolic link (to {os.readlink(t)}); crossval never writes or deletes "
                       "through a link: give the real folder")
        if os.path.lexists(t) and not t.is_dir():
            self._fail("exists and is not a folder")

    def _make_parent(self) -> None:
        missing = []
        p = self.target.parent
        while not os.path.lexists(p):
            missing.append(p)
            p = p.parent
        if not p.is_dir():
            self._fail(f"{p} is not a folder")
        for d in reversed(missing):
            try:
                os.mkdir(d)
            except OSError as exc:
                self._fail(f"cannot create the folder {d}: {exc.strerror}")
            self._created_parents.append(d)

    def _lock(self) -> None:
        self._lock_path = self.target.parent / f".{self._stem}.crossval.lock"
        try:
            fd = take_lock(self._lock_path, self.tool)
        except LockHeld as exc:
            who = f" by process {exc.owner}" if exc.owner is not None else ""
            self._fail(f"another crossval run is writing this folder (lock {self._lock_path} "
                       f"is held{who}); wait for it to finish or choose another folder")
        except OSError as exc:
            self._fail(f"cannot write into its parent folder {self.target.parent} "
                       f"({exc.strerror})")
        if fd is None:
            self._fail(f"could not take the lock {self._lock_path}")
        self._lock_fd = fd
        WORKER_CLOSES.add(fd)

    def _check_contents(self) -> None:
        t = self.target
        if not t.exists():
            return
        if not os.access(t, os.W_OK | os.X_OK):
            self._fail("the folder is not writable")
        tool, own, problem = read_manifest(t)
        notes = [problem] if problem else []
        if tool is not None and tool != self.tool:
            notes.append(f"it holds the output of {tool}")
            own = set()
        foreign = foreign_entries(t, own)
        if foreign and not self.force:
            shown = ", ".join(foreign[:_LISTED]) + (", ..." if len(foreign) > _LISTED else "")
            why = f" ({'; '.join(notes)})" if notes else ""
            self._fail(f"holds {len(foreign)} entries {self.tool} did not write{why}: {shown}; "
                       "choose another folder or remove them (with --force only crossval's own "
                       "files are replaced, the others are kept)")

    def _remove_dead_staging(self) -> None:
        """Staging folders of killed runs (marked, and ours: we hold the lock)."""
        prefix = f".{self._stem}.staging-"
        for e in os.scandir(self.target.parent):
            if (e.name.startswith(prefix) and _MKDTEMP_SUFFIX.fullmatch(e.name[len(prefix):])
                    and e.is_dir(follow_symlinks=False)
                    and os.path.isfile(os.path.join(e.path, _STAGING_MARK))):
                shutil.rmtree(e.path, ignore_errors=True)

    def _stage(self) -> None:
        self.staging = Path(tempfile.mkdtemp(dir=self.target.parent,
                                             prefix=f".{self._stem}.staging-"))
        os.chmod(self.staging, 0o777 & ~_umask())
        (self.staging / _STAGING_MARK).write_text(f"{os.getpid()}\n")

    def _install_handlers(self) -> None:
        # handlers that record the signal before raising (an ignored signal stays ignored):
        # an interrupt swallowed somewhere (a fork hook) still stops the commit
        self._watch = interrupts.begin()
        self._handlers = interrupts.install()

    # -- writing ----------------------------------------------------------------------------
    def path(self, name: str | os.PathLike) -> Path:
        """Where to write ``name`` (a relative path, subfolders allowed) during the run."""
        if self.staging is None:
            raise RuntimeError("OutputFolder.path() outside an open, uncommitted folder")
        rel = relative(name)
        if rel in (MANIFEST, _STAGING_MARK):
            raise ValueError(f"{rel} is reserved for the output folder itself")
        p = self.staging / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def _staged(self) -> list[str]:
        files, other = scan(self.staging)
        if other:
            raise RuntimeError(f"only regular files can be committed, not {other[:_LISTED]}")
        return sorted(files - {_STAGING_MARK})

    def commit(self) -> list[str]:
        """Move the staged files into place; return their relative paths."""
        if self.staging is None or self._committed:
            raise RuntimeError("OutputFolder.commit() twice or outside the with-block")
        with _signals_deferred():
            interrupts.raise_pending()          # an interrupt that something swallowed
            new = self._staged()
            (self.staging / _STAGING_MARK).unlink()
            for rel in new:
                _fsync(self.staging / rel)
            if not self._rename_whole(new):
                self._replace_files(new)
            self.staging = None
            self._committed = True
            interrupts.note_commit(self.given)
        return new

    def _manifest(self, files, complete: bool) -> dict:
        return {"tool": self.tool, "format": _FORMAT, "complete": complete, "files": sorted(files)}

    def _rename_whole(self, new: list[str]) -> bool:
        if os.path.lexists(self.target):
            return False
        _write_json(self.staging / MANIFEST, self._manifest(new, True))
        try:
            os.rename(self.staging, self.target)
        except OSError as exc:            # someone created the folder meanwhile
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR):
                raise
            (self.staging / MANIFEST).unlink()
            return False
        _fsync(self.target.parent, directory=True)
        return True

    def _replace_files(self, new: list[str]) -> None:
        t = self.target
        self._check_path()
        tool, own, _ = read_manifest(t)
        own = own if tool == self.tool else set()
        if not self.force and foreign_entries(t, own):
            self._keep_unsaved("entries it did not write appeared in the folder during the run")
        clash = [r for r in new if not real_dirs(t, r) or (os.path.lexists(t / r) and (
            r not in own or (t / r).is_symlink() or not (t / r).is_file()))]
        if clash:
            self._keep_unsaved(f"{len(clash)} new files would replace entries it did not write: "
                               + ", ".join(clash[:_LISTED]))
        _write_json(t / MANIFEST, self._manifest(own | set(new), False))
        for rel in new:
            (t / rel).parent.mkdir(parents=True, exist_ok=True)
            os.replace(self.staging / rel, t / rel)
        keep = set(new) | ancestors(new)
        for rel in sorted(own - set(new)):
            p = t / rel
            if real_dirs(t, rel) and p.is_file() and not p.is_symlink():
                p.unlink()
            for d in PurePosixPath(rel).parents:          # emptied own subfolders
                if d.parts and d.as_posix() not in keep:
                    with contextlib.suppress(OSError):
                        os.rmdir(t / d)
        _write_json(t / MANIFEST, self._manifest(new, True))
        _fsync(t, directory=True)
        shutil.rmtree(self.staging, ignore_errors=True)

    def _keep_unsaved(self, why: str):
        keep = Path(tempfile.mkdtemp(dir=self.target.parent, prefix=f"{self._stem}.unsaved-"))
        os.rename(self.staging, keep)
        self.staging = None
        self._fail(f"not updated: {why}; this run's results are in {keep}")

    # -- leaving ----------------------------------------------------------------------------
    def __exit__(self, exc_type, exc, tb) -> bool:
        committed = self._committed
        self._close()
        if exc_type is None and not committed:
            raise RuntimeError(f"{self.given}: OutputFolder closed without commit(); "
                               "nothing was written")
        return False

    def _close(self) -> None:
        """Remove the staging folder, release the lock, then restore the signal handlers."""
        try:
            with _signals_deferred():         # a signal now acts after the cleanup
                self._cleanup()
        finally:
            interrupts.restore(self._handlers)
            self._handlers = {}
            if self._watch is not None:
                interrupts.end(self._watch)
                self._watch = None

    def _cleanup(self) -> None:
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None
        if self._lock_fd is not None:
            with contextlib.suppress(OSError):
                os.unlink(self._lock_path)        # while still holding it: see _lock
            WORKER_CLOSES.discard(self._lock_fd)
            os.close(self._lock_fd)
            self._lock_fd = None
        if not self._committed:                   # parents this run made, if still empty
            for d in reversed(self._created_parents):
                with contextlib.suppress(OSError):
                    os.rmdir(d)
        self._created_parents = []
