"""Lee (1994) 3-D thinning over the occupied voxels only, voxel for voxel scikit-image's result.

scikit-image's kernel (``skeletonize(method="lee")``, ported from ImageJ's Skeletonize3D) sweeps
the whole dense box on every sub-iteration -- six border directions per pass, as many passes as
the thickest member is voxels thick -- to find the border voxels it may delete.  On a fine grid of
a tower the box is mostly empty (at 2 cm, 73 M box voxels for 1 M kept ones) and those sweeps are
almost all the thinning's time.  :func:`thin_keys` runs the same algorithm on the list of
foreground voxels instead:

* each sub-iteration looks at the foreground voxels only (the list shrinks as voxels go), in
  ascending flat index -- scikit-image's scan order -- and collects the candidates with its three
  tests on the volume as it stands (not an end point, Euler invariant, simple: one 26-connected
  component among the 26 neighbours);
* then re-checks the candidates one by one in that order on the volume as it changes, deleting
  each that passes the re-check of the scikit-image installed (up to 0.26 the simple-point test
  alone, in its development source all three tests; :data:`VARIANTS`, found by a probe volume);
* the passes stop when six border directions in a row (four for a volume one voxel thick along its
  first axis) delete nothing.

The same candidates, in the same order, with the same tests, on the same volume: the result is
the installed scikit-image's, voxel for voxel (``tests/test_lee_sparse.py`` compares both on towers and random
volumes).  The component count grows one component as a bit mask of the 26 neighbour positions
instead of scikit-image's octree recursion: both count the 26-connected components of the
neighbours, which is all the test asks.

The kernel is compiled with numba when numba is installed (it is optional: the Blender extension
does not bundle it); without it :data:`AVAILABLE` is False and the skeleton stage uses
scikit-image's kernel, with the same result.  Compiling costs a few seconds once (cached on disk
next to this file, or in ``NUMBA_CACHE_DIR``); importing numba and loading the cached kernel
about 0.3-0.5 s per process, so it is used only for boxes of at least
:data:`MIN_BOX_VOXELS`, where the dense sweeps cost more than that.
"""

from __future__ import annotations

import os
import threading

import numpy as np

#: boxes (bordered) of at least this many voxels are thinned here when numba is installed; smaller
#: ones by scikit-image's kernel (its dense sweeps cost less than importing numba there)
MIN_BOX_VOXELS = 20_000_000

#: ``TOWERSKEL_SPARSE_LEE=0`` switches the sparse kernel off (scikit-image's kernel always),
#: ``=1`` uses it for every box (tests)
_ENV = "TOWERSKEL_SPARSE_LEE"

# skimage's neighbourhood numbering: index = (dp + 1) * 9 + (dc + 1) * 3 + (dr + 1), centre 13
_NB = np.array([(dp, dr, dc) for dp in (-1, 0, 1) for dc in (-1, 0, 1) for dr in (-1, 0, 1)], dtype=np.int64)

# column delta G_26 of table 2 of Lee et al. (1994), at the odd entries of a 256-entry table
_EULER_ODD = [1, -1, -1, 1, -3, -1, -1, 1, -1, 1, 1, -1, 3, 1, 1, -1, -3, -1, 3, 1, 1, -1, 3, 1, -1, 1, 1, -1,
              3, 1, 1, -1, -3, 3, -1, 1, 1, 3, -1, 1, -1, 1, 1, -1, 3, 1, 1, -1, 1, 3, 3, 1, 5, 3, 3, 1, -1,
              1, 1, -1, 3, 1, 1, -1, -7, -1, -1, 1, -3, -1, -1, 1, -1, 1, 1, -1, 3, 1, 1, -1, -3, -1, 3, 1,
              1, -1, 3, 1, -1, 1, 1, -1, 3, 1, 1, -1, -3, 3, -1, 1, 1, 3, -1, 1, -1, 1, 1, -1, 3, 1, 1, -1,
              1, 3, 3, 1, 5, 3, 3, 1, -1, 1, 1, -1, 3, 1, 1, -1]
EULER_LUT = np.zeros(256, dtype=np.int64)
EULER_LUT[1::2] = _EULER_ODD
# the seven neighbours of each octant, in the bit order of the Euler table (Lee et al., fig. 1)
OCTANTS = np.array([[2, 1, 11, 10, 5, 4, 14], [0, 9, 3, 12, 1, 10, 4], [8, 7, 17, 16, 5, 4, 14],
                    [6, 15, 7, 16, 3, 12, 4], [20, 23, 19, 22, 11, 14, 10], [18, 21, 9, 12, 19, 22, 10],
                    [26, 23, 17, 14, 25, 22, 16], [24, 25, 15, 16, 21, 22, 12]], dtype=np.int64)
#: scikit-image's border codes as (axis, step): 1 N (c - 1), 2 S (c + 1), 3 E (r + 1), 4 W (r - 1),
#: 5 U (p + 1), 6 B (p - 1)
BORDER_STEPS = {1: (2, -1), 2: (2, 1), 3: (1, 1), 4: (1, -1), 5: (0, 1), 6: (0, -1)}
#: the orders of the border directions and the re-check rules of scikit-image's versions: up to 0.26
#: (ImageJ's order, a candidate re-checked for simplicity only: it may then delete a voxel that has
#: just become an end point), and its development source (another order, all three tests again)
VARIANTS = (((4, 3, 2, 1, 5, 6), True), ((4, 2, 5, 3, 1, 6), False))


def _adjacency() -> tuple[np.ndarray, np.ndarray]:
    """For each of the 27 neighbourhood positions, the positions 26-adjacent to it (centre left out)."""
    adj = np.full((27, 26), -1, dtype=np.int64)
    n = np.zeros(27, dtype=np.int64)
    for a in range(27):
        for b in range(27):
            if a != b and a != 13 and b != 13 and np.abs(_NB[a] - _NB[b]).max() <= 1:
                adj[a, n[a]] = b
                n[a] += 1
    return adj, n


ADJ, N_ADJ = _adjacency()
#: the same as bit masks: bit b of ADJ_MASK[a] is set when position b is 26-adjacent to position a
ADJ_MASK = np.array([sum(1 << int(b) for b in ADJ[a, :N_ADJ[a]]) for a in range(27)], dtype=np.int64)


def _enabled(box_voxels: int) -> bool:
    flag = os.environ.get(_ENV, "")
    if flag == "0":
        return False
    return box_voxels >= (0 if flag == "1" else MIN_BOX_VOXELS)


_KERNEL = None
AVAILABLE: bool | None = None  # None: not tried yet
_LOAD_LOCK = threading.Lock()  # one load at a time (a preload thread and the skeleton stage)


_VARIANT = 0  # the index into VARIANTS of the installed scikit-image's kernel (found by _load)


def _probe() -> np.ndarray:
    """A volume that scikit-image's versions (:data:`VARIANTS`) thin differently: a flat 10 x 15 plate
    and a 3 x 3 x 12 bar with a 2 x 2 arm (bordered)."""
    vol = np.zeros((8, 14, 19), dtype=bool)
    vol[2, 2:12, 2:17] = True
    vol[4:7, 5:8, 3:15] = True
    vol[4:6, 8:12, 9:11] = True
    return vol


def _load():
    """The compiled kernel, or None without numba, or when it gives the installed scikit-image's
    result on :func:`_probe` under none of :data:`VARIANTS` (the one that does is used from then on,
    so that the result stays the installed scikit-image's).  One load at a time (:func:`preload_for`'s
    thread and the skeleton stage): the others wait for it."""
    if AVAILABLE is not None:
        return _KERNEL
    with _LOAD_LOCK:
        if AVAILABLE is None:
            _try_load()
    return _KERNEL


def _try_load() -> None:
    """Compile (or load) the kernel and find its variant; the module's state is set at the end only
    (AVAILABLE last), so a thread that sees it set sees the kernel and its variant."""
    global _KERNEL, AVAILABLE, _VARIANT
    try:
        kernel = _compile()
        from .skeleton import _thin_padded

        vol = _probe()
        want = np.flatnonzero(_thin_padded(vol.copy()))
        for v in range(len(VARIANTS)):
            d = vol.copy()
            if np.array_equal(_thin(kernel, v, d, np.flatnonzero(d)), want):
                _KERNEL, _VARIANT, AVAILABLE = kernel, v, True
                return
        _KERNEL, AVAILABLE = None, False
    except Exception:  # noqa: BLE001 - no numba (or a broken one): scikit-image's kernel does the work
        _KERNEL, AVAILABLE = None, False


def preload_for(box_voxels: int):
    """Load the kernel (numba and its cached compiled code: 0.3-0.7 s) in a thread, when a box of
    ``box_voxels`` will be thinned here and a second core is free
    (:func:`towerskel.core.voxels.second_core_free`): e.g. beside the automatic choice's grid, whose
    resolution gives the box before the grid is counted.  Returns the thread, or None."""
    if AVAILABLE is not None or not _enabled(box_voxels):
        return None
    from .voxels import second_core_free

    if not second_core_free():
        return None
    t = threading.Thread(target=_load, name="towerskel-lee-kernel", daemon=False)
    t.start()
    return t


def wanted(box_voxels: int) -> bool:
    """Whether a bordered box of ``box_voxels`` voxels is thinned by :func:`thin_keys`."""
    return _enabled(box_voxels) and _load() is not None


def thin_keys(dense: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Lee-thin the bordered C-contiguous bool box ``dense`` whose foreground voxels are ``keys``
    (ascending flat indices, all inside the border), in place; returns the skeleton's keys, ascending.
    Needs :func:`wanted` (numba)."""
    kernel = _load()
    if kernel is None:
        raise RuntimeError("the sparse Lee thinning needs numba")
    return _thin(kernel, _VARIANT, dense, keys)


def _thin(kernel, variant: int, dense: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """:func:`thin_keys` with the kernel and its variant (:data:`VARIANTS`) given."""
    if dense.dtype != np.bool_ or not dense.flags.c_contiguous or dense.ndim != 3:
        raise ValueError("thin_keys needs a C-contiguous 3-D bool box")
    shape = dense.shape
    s0, s1 = shape[1] * shape[2], shape[2]
    steps = np.array([_NB[i] @ np.array([s0, s1, 1]) for i in range(27)], dtype=np.int64)
    order, simple_only = VARIANTS[variant]
    border = np.array([(s0, s1, 1)[BORDER_STEPS[b][0]] * BORDER_STEPS[b][1] for b in order], dtype=np.int64)
    n_borders = 4 if shape[0] == 3 else 6
    keys = np.ascontiguousarray(keys, dtype=np.int64)
    return kernel(dense.reshape(-1).view(np.uint8), keys.copy(), steps, border, n_borders,
                  EULER_LUT, OCTANTS, ADJ_MASK, simple_only)


def _compile():
    from ._lee_numba import kernel  # numba compiles (or loads from its cache) on the first call

    return kernel
