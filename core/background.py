"""Work done in a thread beside the job's main line, its result (or its exception) handed back when asked.

The job draws its preview picture this way while it writes the lattice files (the picture's PNG
encoding and the numpy work let the other thread run); :meth:`Background.result` waits for it and
returns what the function returned, or raises what it raised, in the caller's thread -- an error in
the picture surfaces exactly as it would have without the thread.
"""

from __future__ import annotations

import threading


class Background:
    """``fn(*args, **kwargs)`` started in a new thread (not a daemon: the interpreter waits for it)."""

    def __init__(self, fn, *args, name: str = "towerskel-background", **kwargs):
        self._value = None
        self._error: BaseException | None = None

        def run():
            try:
                self._value = fn(*args, **kwargs)
            except BaseException as exc:  # noqa: BLE001 - handed to the caller by result()
                self._error = exc

        self._thread = threading.Thread(target=run, name=name, daemon=False)
        self._thread.start()

    def join(self) -> None:
        """Wait for the work to end (whatever its outcome)."""
        self._thread.join()

    def result(self):
        """Wait, then the function's return value; its exception is raised here."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._value
