"""Modules a job will need, imported in a thread of their own beside its first stages.

A run spends 0.2-0.3 s importing scipy.spatial (the automatic parameters and the clean stage) and
as much importing matplotlib (the preview), while its first stages -- reading the file, binning the
points -- are numpy work and file reads that let another thread run.  :func:`preload` starts those
imports early; the stage that needs a module then finds it loaded, or waits on Python's import lock
for the rest of it.  Only modules the job will import anyway are preloaded (a module it would not
need costs its import time on a loaded machine); an import that fails is left for the stage that
needs it to report, as it would without the preload.
"""

from __future__ import annotations

import importlib
import threading


def preload(*modules: str) -> threading.Thread:
    """Import ``modules`` (dotted names, in order) in a new thread; returns the thread (started).

    Not a daemon thread: a job that ends early waits for the imports rather than stopping the
    interpreter in the middle of one."""

    def _load():
        for name in modules:
            try:
                importlib.import_module(name)
            except Exception:  # noqa: BLE001 - the stage that needs it imports it again and says why
                pass

    t = threading.Thread(target=_load, name="towerskel-preload", daemon=False)
    t.start()
    return t
