"""scipy.spatial's compiled classes without the rest of the package: ``cKDTree``, ``ConvexHull``, ``QhullError``.

``import scipy.spatial`` runs the package's ``__init__``, which also imports the distance functions,
the rotations (scipy.special, scipy.linalg), Voronoi, the geometric slerp...: about 0.3 s of CPU, of
which a run needs only the KD-tree (0.1 s: its extension module and scipy.sparse) and, for the clean
lattice's leg hulls, Qhull (0.09 s more).  The attributes of this module load just those extension
modules from their files (as :func:`towerskel.core.skeleton._lee_kernel` loads scikit-image's kernel)
and register them under their own names, so a later ``import scipy.spatial`` reuses them: the classes
are scipy's own (``scipy.spatial.cKDTree is towerskel.core.spatial.cKDTree``), and every answer is
scipy's.  When the files are not where scipy keeps them (another layout, a frozen build) the public
import is used.

    from towerskel.core.spatial import cKDTree          # loads the KD-tree's module on first use
"""

from __future__ import annotations

import sys
import threading

_LOCK = threading.Lock()
_DONE: dict = {}  # extension module name -> the module, once loaded and run

#: attribute -> the scipy.spatial extension module that defines it
_WHERE = {"cKDTree": "_ckdtree", "ConvexHull": "_qhull", "QhullError": "_qhull"}


def _extension(sub: str):
    """The module ``scipy.spatial.<sub>`` (an extension module), loaded without the package's __init__."""
    return scipy_module(f"scipy.spatial.{sub}")


def scipy_module(name: str):
    """The module ``name`` of scipy (``"scipy.spatial._ckdtree"``; an extension module or a Python file),
    loaded from its file without its package's ``__init__`` (the module's own imports of modules already
    loaded so, by their full names, find them: load those first), and registered under its name so a later
    import of the package reuses it.  The public import when the file is not where scipy keeps it."""
    mod = _DONE.get(name)
    if mod is not None:
        return mod
    # scipy's own __init__ first, before any module lock is held: the file's imports need it anyway, and an
    # ``import scipy.spatial`` in another thread running that __init__ while this thread held a module's lock
    # could meet it in a lock cycle, which Python breaks by handing one thread a partly run module
    import scipy  # noqa: F401

    with _LOCK:  # one load at a time: a Cython module registers itself in sys.modules before it is run
        mod = _DONE.get(name)
        if mod is None:
            try:
                mod = _load_file(name)
            except Exception:  # noqa: BLE001 - any layout surprise: the public route
                mod = None
            if mod is None:
                import importlib

                mod = importlib.import_module(name)
            _DONE[name] = mod
    return mod


def _load_file(name: str):
    import importlib.machinery
    import importlib.util
    import os

    spec = importlib.util.find_spec("scipy")
    if spec is None or not spec.submodule_search_locations:
        return None
    *packages, sub = name.split(".")[1:]
    folder = os.path.join(list(spec.submodule_search_locations)[0], *packages)
    for suffix in importlib.machinery.EXTENSION_SUFFIXES + [".py"]:
        path = os.path.join(folder, sub + suffix)
        if os.path.exists(path):
            break
    else:
        return None
    # the import system's own lock for this name: an ``import scipy.spatial`` in another thread waits for
    # this load and then finds the module registered, instead of loading the extension a second time
    manager = getattr(importlib._bootstrap, "_ModuleLockManager", None)  # noqa: SLF001
    if manager is None:
        return None
    with manager(name):  # (an import in another thread holds it until its module has run)
        mod = sys.modules.get(name)
        if mod is not None:
            return mod
        loader = (importlib.machinery.SourceFileLoader if path.endswith(".py")
                  else importlib.machinery.ExtensionFileLoader)(name, path)
        mspec = importlib.util.spec_from_file_location(name, path, loader=loader)
        try:
            mod = importlib.util.module_from_spec(mspec)
            if path.endswith(".py"):  # as the import system does: registered while it runs, marked as
                mspec._initializing = True  # running (an import elsewhere then waits for the lock held here)
                sys.modules[name] = mod
            loader.exec_module(mod)
        except BaseException:
            sys.modules.pop(name, None)  # not half a module for the next import to find
            raise
        finally:
            mspec._initializing = False
        sys.modules[name] = mod
    return mod


def __getattr__(attr: str):
    sub = _WHERE.get(attr)
    if sub is None:
        raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")
    value = getattr(_extension(sub), attr)
    globals()[attr] = value  # the next lookup is a plain attribute
    return value
