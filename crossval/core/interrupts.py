"""Interrupts that cannot be lost: each SIGINT, SIGTERM and SIGHUP is recorded before it raises.

Python runs a signal's handler in the main thread between two bytecodes, wherever
that is. Inside a fork hook (``os.register_at_fork``: logging's, random's, a
library's), a ``__del__`` or a weakref callback, the exception the handler raises
is printed as "Exception ignored" and the run goes on as if nothing had happened.
The handler installed here first records the signal, then raises
(``KeyboardInterrupt`` for SIGINT, ``SystemExit(128 + n)`` for the others).
Whatever swallows the exception, the record stays:

* :func:`raise_pending` raises it again; :class:`crossval.core.outputs.OutputFolder`
  and :func:`crossval.core.atomic.atomic_write_bytes` call it just before they
  commit, so an interrupted run leaves the previous result or nothing;
* the command line ends with ``128 + n`` (130 for Ctrl-C) when a signal is recorded.

Only signals received while a watch is open count (:func:`begin`, :func:`end`): the
command line watches for its whole run, an output folder from opening to closing.

A signal that is ignored when :func:`install` runs (``nohup``) stays ignored.
"""
from __future__ import annotations

import contextlib
import signal
import threading

SIGNALS = tuple(s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None))
                if s is not None)

#: every signal :func:`handler` received, in order (a process-wide record)
_PENDING: list[int] = []
#: what was committed (an output folder, a file), in order (:func:`note_commit`)
_COMMITTED: list[str] = []
#: the marks of the open watches (:func:`begin`): (signals, commits) recorded before each
_WATCHES: list[tuple[int, int]] = []


def handler(signum, frame) -> None:
    """Record ``signum``, then raise what it means (see the module docstring)."""
    _PENDING.append(signum)
    raise_signal_exception(signum)


def raise_signal_exception(signum: int) -> None:
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise SystemExit(128 + signum)


def replaceable(current) -> bool:
    """Whether a handler is Python's default (or none): one :func:`install` may replace."""
    return current in (signal.SIG_DFL, signal.default_int_handler)


def install() -> dict:
    """Put :func:`handler` on every signal of :data:`SIGNALS` still at its default.

    Returns the replaced handlers (``{signal: old}``), for :func:`restore`. Only from the
    main thread (elsewhere nothing is installed).
    """
    if threading.current_thread() is not threading.main_thread():
        return {}
    old = {}
    for s in SIGNALS:
        current = signal.getsignal(s)
        if replaceable(current):
            old[s] = current
            signal.signal(s, handler)
    return old


def restore(old: dict) -> None:
    for s, h in old.items():
        signal.signal(s, h)


def begin() -> tuple[int, int]:
    """Open a watch: :func:`pending` counts the signals from now on until :func:`end`.

    Returns the watch's mark. Watches nest: a signal counts if it came after the
    earliest open watch began (a command's, then its output folder's), so a signal
    received, and swallowed, before an output folder opened still stops its commit,
    while one left from an earlier, finished use (a test) does not.
    """
    mark = (len(_PENDING), len(_COMMITTED))
    _WATCHES.append(mark)
    return mark


def end(mark: tuple[int, int]) -> None:
    """Close the watch :func:`begin` returned ``mark`` for."""
    with contextlib.suppress(ValueError):
        _WATCHES.remove(mark)


def pending() -> int | None:
    """The first signal received during the open watches, or None (also when none is open)."""
    if not _WATCHES:
        return None
    new = _PENDING[min(m[0] for m in _WATCHES):]
    return new[0] if new else None


def raise_pending() -> None:
    """Raise the exception of :func:`pending`'s signal again (nothing if there is none)."""
    signum = pending()
    if signum is not None:
        raise_signal_exception(signum)


def note_commit(what: str) -> None:
    """Record that ``what`` (an output folder, a file) was committed, whole."""
    _COMMITTED.append(what)


def committed_since(mark: tuple[int, int]) -> list[str]:
    """What was committed since the watch ``mark`` began (an interrupt's message says it)."""
    return _COMMITTED[mark[1]:]


def stop_children(grace: float = 5.0) -> None:
    """Kill every child process multiprocessing still knows, and reap it.

    Called when an interrupt ends the run: the workers are not daemons, so at exit
    multiprocessing joins each one still alive, and a worker that a signal caught
    between its fork and its pool's bookkeeping would hold the exit for ever (seen
    once, as a hang after "interrupted; nothing was written" had been printed).
    """
    import multiprocessing as mp
    for p in mp.active_children():
        with contextlib.suppress(Exception):
            p.kill()
    for p in mp.active_children():
        p.join(grace)
