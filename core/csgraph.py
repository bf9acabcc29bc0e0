"""scipy.sparse.csgraph's compiled functions without the rest of the package: ``connected_components``,
``dijkstra``.

``import scipy.sparse.csgraph`` runs the package's ``__init__``, which also imports the graph Laplacian and
with it scipy.sparse.linalg and scipy.linalg (BLAS, LAPACK, ARPACK...): about 45 modules and 0.05-0.1 s of CPU
beyond scipy.sparse, of which a run needs the connected components (the voxels' parts, the lattice's
pieces) and Dijkstra's paths (the skeleton's repair).  The attributes of this module load just the four
modules those take -- ``_tools`` and ``_validation`` (the input checks), ``_traversal``, ``_shortest_path`` --
from their files, in that order (:func:`towerskel.core.spatial.scipy_module`), so the functions are scipy's
own (``scipy.sparse.csgraph.connected_components is towerskel.core.csgraph.connected_components`` once the
package is imported too) and every answer is scipy's.

    from towerskel.core.csgraph import connected_components    # loads its modules on first use
"""

from __future__ import annotations

#: the modules, in the order they are loaded (each one's imports of the earlier ones find them)
_MODULES = ("_tools", "_validation", "_traversal", "_shortest_path")

#: attribute -> the module that defines it
_WHERE = {"connected_components": "_traversal", "dijkstra": "_shortest_path"}


def __getattr__(attr: str):
    where = _WHERE.get(attr)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")
    from .spatial import scipy_module

    for sub in _MODULES[: _MODULES.index(where) + 1]:
        mod = scipy_module(f"scipy.sparse.csgraph.{sub}")
    value = getattr(mod, attr)
    globals()[attr] = value  # the next lookup is a plain attribute
    return value
