"""Connected components of items joined by pairs: the one place this is computed.

Used wherever a lattice, a set of chains or a set of voxels is split into
its connected parts (scipy's ``connected_components`` on a sparse matrix,
so the work is linear in items + pairs).
"""

from __future__ import annotations

import numpy as np


def component_labels(n: int, pairs) -> np.ndarray:
    """Component label (0 .. k-1) of each of ``n`` items joined by ``pairs`` (an (m, 2) integer array).

    Labels follow scipy's numbering (the component of item 0 is 0, new labels in
    item order).  ``n == 0`` gives an empty array; items in no pair are their own component.
    """
    from scipy.sparse import coo_matrix
    from .csgraph import connected_components  # scipy's, without the package's __init__ (scipy.linalg)

    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = np.asarray(pairs)
    if pairs.dtype != np.int32:  # int32 pairs (a grid's voxel pairs) are used as they are: half the memory
        pairs = pairs.astype(np.int64, copy=False)
    pairs = pairs.reshape(-1, 2)
    # bool weights: a pair given twice is still one edge, and the matrix before scipy's own float copy
    # holds one byte per pair
    graph = coo_matrix((np.ones(len(pairs), dtype=bool), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def find_root(parent: np.ndarray, i: int) -> int:
    """The root of item ``i`` in the union-find forest ``parent`` (``parent[r] == r`` at a root), halving the
    path on the way: the one copy of this loop for the places that join items one pair at a time."""
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i
