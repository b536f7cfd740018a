"""Telling a user's error from the tool's: an exception raised in a user's own code.

A user's system file (``--systems FILE.py``) and what it imports run inside the harness:
``to_mujoco``, the observers, premises, a closed form, a ``validate``, a derivation.  An
exception raised there is the user's to fix, not a bug of the tool.  :func:`blame` runs where
the exception is raised (a worker process included, so the frames are still there): it keeps
the exception as it is (a caller of the API catches what its code raised) and attaches the
user's frame and the traceback text, which cross the process boundary with it.  The command
line then shows it as a :class:`UserCodeError` (:func:`as_user_error`): one line naming the
user's file, line and function and the exception, exit status 2, the traceback for
``--debug``.

"User code" is any file outside this project's packages, the Python installation (its
standard library and site-packages) and the derivation cache (generated code).  An exception
with no such frame is the tool's: it keeps its traceback text (``crossval_traceback``) so
that the parent can print the worker's frames, not its own.
"""
from __future__ import annotations

import sys
import sysconfig
import traceback
from functools import cache
from pathlib import Path

from .errors import CrossvalError


class UserCodeError(CrossvalError):
    """An exception raised in a user's own code: the user's to fix (exit status 2)."""

    def __init__(self, message: str, details: str = ""):
        self.message = " ".join(str(message).split())
        self.details = details
        super().__init__(self.message)

    def __reduce__(self):
        return (type(self), (self.message, self.details))


@cache
def _not_user() -> tuple[str, ...]:
    """Folders whose files are not a user's: the project's packages, Python's own, the cache."""
    import analytic
    import crossval
    roots = {Path(crossval.__file__).resolve().parent, Path(analytic.__file__).resolve().parent}
    for key in ("stdlib", "platstdlib", "purelib", "platlib"):
        path = sysconfig.get_paths().get(key)
        if path:
            roots.add(Path(path).resolve())
    for prefix in {sys.prefix, sys.base_prefix, sys.exec_prefix}:
        roots.add(Path(prefix).resolve() / "lib")
    try:
        from analytic.held.store import cache_dir
        roots.add(cache_dir().resolve())
    except Exception:            # noqa: BLE001 - no cache folder: nothing generated to exclude
        pass
    return tuple(str(r) + "/" for r in roots)


def is_user_file(filename: str) -> bool:
    """Whether a frame's file is a user's (not the project's, Python's, or generated)."""
    if not filename or filename.startswith("<"):
        return False
    path = str(Path(filename).resolve())
    return not path.startswith(_not_user())


def blame(exc: BaseException) -> BaseException:
    """``exc`` itself, with ``crossval_user`` (``"file, line N, in func"`` of the innermost
    frame in user code, or None) and ``crossval_traceback`` (its traceback text) attached,
    unless it already has them (blamed where it was raised)."""
    if isinstance(exc, (CrossvalError, KeyboardInterrupt, SystemExit)) or \
            getattr(exc, "crossval_traceback", None) is not None:
        return exc
    user = [f for f in traceback.extract_tb(exc.__traceback__) if is_user_file(f.filename)]
    try:
        exc.crossval_user = (f"{user[-1].filename}, line {user[-1].lineno}, in {user[-1].name}"
                             if user else None)
        exc.crossval_traceback = "".join(
            traceback.format_exception(type(exc), exc, exc.__traceback__))
    except AttributeError:                # an exception type with __slots__: nothing kept
        pass
    return exc


def as_user_error(exc: BaseException) -> UserCodeError | None:
    """The :class:`UserCodeError` of an exception raised in user code (None if it was not)."""
    blame(exc)
    where = getattr(exc, "crossval_user", None)
    if not where:
        return None
    what = " ".join(f"{type(exc).__name__}: {exc}".split())
    return UserCodeError(f"{where}: {what} (an error in your code; --debug prints its traceback)",
                         getattr(exc, "crossval_traceback", ""))
