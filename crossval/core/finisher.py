"""The background thread that finishes a report's plans while the pool goes on."""
from __future__ import annotations


class Finisher:
    """One background thread that calls ``fn(*args)`` for each :meth:`put`, in order.

    The thread starts at the first :meth:`put`, i.e. after the pool has forked its
    workers (the scheduler forks them all at its first submission, and not again);
    :meth:`close` waits for it and re-raises the first exception ``fn`` raised.
    """

    def __init__(self, fn):
        import queue
        self._fn, self._queue, self._error, self._thread = fn, queue.Queue(), None, None
        self._cancelled = False

    def _loop(self):
        while True:
            item = self._queue.get()
            if item is None:
                return
            if self._error is None and not self._cancelled:
                try:
                    self._fn(*item)
                except BaseException as exc:       # noqa: BLE001 - re-raised by close()
                    self._error = exc

    def put(self, *args):
        if self._thread is None:
            import threading
            self._thread = threading.Thread(target=self._loop, name="crossval-finisher", daemon=True)
            self._thread.start()
        self._queue.put(args)

    def close(self, cancel: bool = False):
        """Wait for the thread; ``cancel``: skip what is still queued and raise nothing."""
        self._cancelled = cancel
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
        if self._error is not None and not cancel:
            raise self._error
