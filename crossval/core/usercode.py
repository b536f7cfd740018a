"""Telling a user's error from the tool's: an exception raised in a user's own code.

A user's system file (``--systems FILE.py``) and what it imports run inside the harness:
``to_mujoco``, the observers, premises, a closed form, a ``validate``, a derivation.  An
exception raised there is the user's to fix, not a bug of the tool: :func:`blame` turns it
into a :class:`UserCodeError` (exit status 2) whose one line names the user's file, line and
function and the exception, keeping the full traceback for ``--debug``.  It runs where the
exception is raised (a worker process included, so the frames are still there) and the
result crosses the process boundary whole.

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
    """``exc`` as the user's (a :class:`UserCodeError`) if it was raised in user code;
    otherwise ``exc`` itself, its traceback kept as text in ``crossval_traceback``."""
    if isinstance(exc, (CrossvalError, KeyboardInterrupt, SystemExit)):
        return exc
    frames = traceback.extract_tb(exc.__traceback__)
    user = [f for f in frames if is_user_file(f.filename)]
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    if not user:
        try:
            exc.crossval_traceback = text
        except AttributeError:            # an exception type with __slots__: nothing to keep
            pass
        return exc
    f = user[-1]
    what = " ".join(f"{type(exc).__name__}: {exc}".split())
    return UserCodeError(f"{f.filename}, line {f.lineno}, in {f.name}: {what} (an error in your "
                         "code; --debug prints its traceback)", text)
