"""Modules a job will need, imported in a thread of their own beside its first stages.

A run spends about 0.2 s importing scipy's KD-tree and Qhull (the automatic parameters and the clean
stage; :mod:`towerskel.core.spatial`) and scipy.sparse.csgraph's functions (the voxels' parts;
:mod:`towerskel.core.csgraph`), while its first
stages -- reading the file, binning the points -- are numpy work and file reads that let another thread run.  :func:`preload` starts those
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
    ``"package.module:name"`` also looks up ``name`` in the module (a lazy attribute is loaded, e.g.
    :mod:`towerskel.core.spatial`'s classes).

    Not a daemon thread: a job that ends early waits for the imports rather than stopping the
    interpreter in the middle of one."""

    def _load():
        for name in modules:
            try:
                module, _, attr = name.partition(":")
                mod = importlib.import_module(module)
                if attr:
                    getattr(mod, attr)
            except Exception:  # noqa: BLE001 - the stage that needs it imports it again and says why
                pass

    t = threading.Thread(target=_load, name="towerskel-preload", daemon=False)
    t.start()
    return t
