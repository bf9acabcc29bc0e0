"""Stage 1 and 2 of the method: count points per voxel, keep the dense ones.

Voxelization follows the method exactly: ``r`` is the voxel side, the grid
origin is the cloud's minimum corner, a point ``(x, y, z)`` falls in voxel
``i = floor((x - min x) / r)`` (same for ``j``, ``k``) and the grid has
``floor((max - min) / r) + 1`` voxels along each axis.  A voxel's value is
the number of points in it.

The grid is never stored densely as floats.  :class:`VoxelGrid` holds the
*active* voxels only (sorted linear indices ``(i * ny + j) * nz + k`` and their
counts) plus, for every point, the number of its active voxel, so later
stages can gather per-voxel sums of coordinates without another pass over a
dense volume.  A resolution whose grid is too large for the 3-D thinning to
fit in memory is refused before anything is allocated.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError
from .stats import FilterStats, VoxelStats

#: Points closer than this (in voxel sides) below a voxel face count as on the face, and so in the
#: voxel above, as ``floor`` gives for a point exactly on it.  Quantized clouds (LAS stores
#: millimetres) put many points exactly on faces when ``r`` is a multiple of the quantum, and the same
#: point read from two formats can differ by one unit in the last place (1e-9 voxel at 10^6 m and
#: 1 cm voxels): without this, such points flip between voxels with the file format.  1e-7 voxel is
#: 5 nm at 5 cm: far below any scanner's precision, far above float64 rounding.
TIE_TOLERANCE = 1e-7

#: Bytes per grid voxel that the 3-D thinning needs at least: its one dense
#: bool box (the repair works on sorted voxel keys).  Used to refuse
#: resolutions up front; the skeleton stage's own budget
#: (``towerskel.core.budget``) adds what the kept voxels need before it starts.
SKELETON_BYTES_PER_VOXEL = 1

#: Above this many grid voxels the counts are computed by sorting the
#: points' voxel indices instead of a dense occupancy mask and lookup over
#: the grid (5 bytes per grid voxel).
DENSE_COUNT_MAX_VOXELS = 64_000_000
#: ... and when the grid has more than this many voxels per point (sorting
#: N indices is then cheaper than sweeping the whole grid).
DENSE_COUNT_VOXELS_PER_POINT = 20


def memory_limit_bytes() -> int:
    """The memory a single run may plan to use: half the physical RAM.

    ``TOWERSKEL_MEMORY_LIMIT_GB`` overrides it (tests, shared machines).
    """
    env = os.environ.get("TOWERSKEL_MEMORY_LIMIT_GB")
    if env:
        try:
            return int(float(env) * 1e9)
        except ValueError:
            pass
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        total = 8_000_000_000
    return int(total // 2)


def _g3(n) -> str:
    """``n`` to 3 significant digits, also an int far beyond float range (an absurd resolution's grid)."""
    try:
        return f"{float(n):.3g}"
    except OverflowError:
        e = len(str(int(n))) - 1
        return f"{int(n) // 10 ** (e - 2) / 100:.3g}e+{e}"


def _fmt_bytes(n: float) -> str:
    for unit, scale in (("EB", 10**18), ("PB", 10**15), ("TB", 10**12), ("GB", 10**9), ("MB", 10**6), ("kB", 10**3)):
        if n >= scale:
            return f"{_g3(n / scale) if n < 1e300 else _g3(int(n) // scale)} {unit}"
    return f"{int(n)} B"


def _fmt_count(n: int) -> str:
    if n >= 1e15:
        return _g3(n)
    for unit, scale in (("T", 1e12), ("G", 1e9), ("M", 1e6), ("k", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return str(n)


def check_resolution(resolution) -> float:
    """The resolution as a float, or :class:`ParameterError` when not a positive finite number."""
    try:
        r = float(resolution)
    except (TypeError, ValueError):
        raise ParameterError(f"resolution must be a number of metres, got {resolution!r}") from None
    if not np.isfinite(r) or r <= 0:
        raise ParameterError(f"resolution must be a positive number of metres, got {resolution!r}")
    return r


def check_threshold(threshold) -> int:
    """The threshold as an int >= 0, or :class:`ParameterError`."""
    try:
        t = float(threshold)
    except (TypeError, ValueError):
        raise ParameterError(f"threshold must be a whole number of points >= 0, got {threshold!r}") from None
    if not np.isfinite(t) or t < 0 or t != int(t):
        raise ParameterError(f"threshold must be a whole number of points >= 0, got {threshold!r}")
    return int(t)


def grid_dims(lo: np.ndarray, hi: np.ndarray, resolution: float) -> tuple[int, int, int]:
    """``floor((max - min) / r) + 1`` per axis (ties decided as :data:`TIE_TOLERANCE` says), as Python ints."""
    ext = (np.asarray(hi, dtype=np.float64) - np.asarray(lo, dtype=np.float64)) / resolution
    if not np.all(np.isfinite(ext)):
        raise ParameterError(f"resolution {resolution:g} m is too small for this cloud's extent")
    return tuple(int(v) + 1 for v in np.floor(ext + TIE_TOLERANCE))


def check_grid_fits(dims, resolution: float, limit: int | None = None) -> None:
    """Refuse a grid whose 3-D thinning would not fit in memory."""
    nx, ny, nz = (int(d) for d in dims)
    nvox = nx * ny * nz
    need = nvox * SKELETON_BYTES_PER_VOXEL
    limit = memory_limit_bytes() if limit is None else int(limit)
    if need <= limit:
        return
    # in logarithms: ``need`` is an exact int that may be far beyond float range
    coarser = resolution * math.exp((math.log(need) - math.log(limit)) / 3.0) * 1.01
    raise ParameterError(
        f"resolution {resolution:g} m gives a grid of {'×'.join(str(d) if d < 10**12 else _g3(d) for d in (nx, ny, nz))} = {_fmt_count(nvox)} voxels, "
        f"which would need about {_fmt_bytes(need)} for the 3-D thinning (limit {_fmt_bytes(limit)}); "
        f"use a coarser resolution (at least {coarser:.3g} m)"
    )


@dataclass
class FilteredVoxels:
    """The voxels of a grid that hold at least ``threshold`` points."""

    grid: "VoxelGrid"
    threshold: int
    keep: np.ndarray  # (K,) int64 indices into grid.linear / grid.counts, ascending

    @property
    def n_kept(self) -> int:
        return len(self.keep)

    def stats(self) -> FilterStats:
        accepted = int(self.grid.counts[self.keep].sum()) if self.n_kept else 0
        return FilterStats(self.threshold, self.n_kept, accepted, self.grid.n_points - accepted)

    def ijk(self) -> np.ndarray:
        """(K, 3) int64 grid indices of the kept voxels."""
        return self.grid.ijk(self.keep)


@dataclass
class VoxelGrid:
    """Active voxels of a cloud at one resolution (never a dense float grid)."""

    origin: np.ndarray  # (3,) float64 minimum corner of the cloud (local coordinates)
    resolution: float
    dims: tuple[int, int, int]  # (nx, ny, nz)
    linear: np.ndarray  # (A,) int64 sorted linear indices (i * ny + j) * nz + k of active voxels
    counts: np.ndarray  # (A,) int64 points per active voxel
    point_voxel: np.ndarray  # (N,) int32/int64 index into linear/counts for every point
    n_points: int
    xyz: np.ndarray | None = field(default=None, repr=False)  # the points (local), for centres of mass
    _sums: np.ndarray | None = field(default=None, repr=False)
    _pairs: np.ndarray | None = field(default=None, repr=False)
    _isolated: np.ndarray | None = field(default=None, repr=False)
    _parts: tuple | None = field(default=None, repr=False)  # (threshold, kept voxels, their Parts): remember_parts

    @property
    def n_active(self) -> int:
        return len(self.linear)

    @property
    def n_voxels(self) -> int:
        nx, ny, nz = self.dims
        return nx * ny * nz

    def ijk(self, which=None) -> np.ndarray:
        """(A, 3) int64 grid indices of the active voxels (or of ``which`` of them)."""
        lin = self.linear if which is None else self.linear[which]
        _, ny, nz = self.dims
        k = lin % nz
        t = lin // nz
        return np.stack([t // ny, t % ny, k], axis=1)

    def neighbour_pairs(self) -> np.ndarray:
        """(m, 2) indices of the 26-adjacent pairs of active voxels, each once (computed once per grid)."""
        if self._pairs is None:
            from .voxel_parts import neighbour_pairs

            self._pairs = neighbour_pairs(self.ijk(), dims=self.dims, presorted=True)
        return self._pairs

    def isolated(self) -> np.ndarray:
        """(A,) whether each active voxel has no active 26-neighbour (computed once per grid, from the
        voxels' runs: the automatic threshold's noise level and the quality check both use it)."""
        if self._isolated is None:
            from .voxel_parts import isolated_voxels

            self._isolated = isolated_voxels(self.linear, self.dims)
        return self._isolated

    def remember_parts(self, threshold: int, parts) -> None:
        """Keep the 26-connected parts (:class:`towerskel.core.voxel_parts.Parts`) of the voxels holding at
        least ``threshold`` points, found by the automatic threshold at the threshold it chose, for the noise
        removal of the same voxels (:meth:`parts_of`)."""
        self._parts = (int(threshold), int(np.count_nonzero(self.counts >= threshold)), parts)

    def parts_of(self, filtered: "FilteredVoxels"):
        """The remembered parts when ``filtered`` keeps exactly the voxels they were found on (every voxel
        holding at least their threshold, ascending), else None."""
        if self._parts is None or filtered.grid is not self:
            return None
        t, n, parts = self._parts
        keep = filtered.keep
        if max(filtered.threshold, 1) != max(t, 1) or len(keep) != n or len(parts.labels) != n:
            return None
        # n ascending distinct voxels holding >= t points, out of the n such voxels: those voxels
        if n and (int(self.counts[keep].min()) < t or (n > 1 and not bool((np.diff(keep) > 0).all()))):
            return None
        return parts

    def linear_index(self, ijk: np.ndarray) -> np.ndarray:
        ijk = np.asarray(ijk, dtype=np.int64).reshape(-1, 3)
        _, ny, nz = self.dims
        return (ijk[:, 0] * ny + ijk[:, 1]) * nz + ijk[:, 2]

    def active_index(self, ijk: np.ndarray) -> np.ndarray:
        """Index into the active arrays of each grid voxel ``ijk`` (-1 where not active)."""
        lin = self.linear_index(ijk)
        pos = np.searchsorted(self.linear, lin)
        pos = np.minimum(pos, max(self.n_active - 1, 0))
        ok = self.n_active > 0
        hit = (self.linear[pos] == lin) if ok else np.zeros(len(lin), bool)
        return np.where(hit, pos, -1)

    def voxel_sums(self) -> np.ndarray:
        """(A, 3) float64 sum of the local coordinates of the points in each active voxel (cached)."""
        if self._sums is None:
            if self.xyz is None:
                raise ValueError("this VoxelGrid was built without its points")
            self._sums = np.empty((self.n_active, 3))
            for c in range(3):
                self._sums[:, c] = np.bincount(self.point_voxel, weights=self.xyz[:, c], minlength=self.n_active)
        return self._sums

    def sums_of(self, which: np.ndarray) -> np.ndarray:
        """(len(which), 3) sum of the local coordinates of the points in the active voxels ``which``.

        Uses the cached :meth:`voxel_sums` when present, else gathers only
        the points of these voxels (one pass over the per-point voxel ids).
        """
        which = np.asarray(which, dtype=np.int64)
        if self._sums is not None:
            return self._sums[which]
        if self.xyz is None:
            raise ValueError("this VoxelGrid was built without its points")
        mark = np.zeros(self.n_active, dtype=bool)
        mark[which] = True
        pv = self.point_voxel
        halves = _halves(len(pv))
        found = [None] * len(halves)

        def select(s, e, i):  # the points in these voxels, of one half of the points
            hit = np.empty(e - s, dtype=bool)
            for b in range(s, e, _LOOKUP_BLOCK):  # block by block: the indices widened in the cache
                c = min(e, b + _LOOKUP_BLOCK)
                np.take(mark, pv[b:c], out=hit[b - s:c - s])
            found[i] = np.flatnonzero(hit)
            if s:
                found[i] += s

        in_threads(select, [(s, e, i) for i, (s, e) in enumerate(halves)])
        sel = found[0] if len(found) == 1 else np.concatenate(found)  # ascending: the points' order
        lut = np.zeros(self.n_active, dtype=np.intp)
        lut[which] = np.arange(len(which), dtype=np.intp)
        lab = lut[pv[sel]]  # the index type: each bincount below would copy narrower labels first
        pts = np.take(self.xyz, sel, axis=0)  # (P, 3): one gather (take's row copy, not fancy indexing)
        out = np.empty((len(which), 3))

        def column_sums(cols):  # one bincount per column whichever thread runs it: the same sums
            for c in cols:
                out[:, c] = np.bincount(lab, weights=pts[:, c], minlength=len(which))

        in_threads(column_sums, [((0, 2),), ((1,),)] if len(halves) > 1 else [((0, 1, 2),)])
        return out

    def centres_of_mass(self, which: np.ndarray) -> np.ndarray:
        """(len(which), 3) mean point of each active voxel in ``which``."""
        return self.voxel_sums()[which] / self.counts[which, None]

    def voxel_centres(self, ijk: np.ndarray) -> np.ndarray:
        return self.origin + (np.asarray(ijk, dtype=np.float64) + 0.5) * self.resolution

    def stats(self) -> VoxelStats:
        """The method's statistics row for this resolution."""
        a = self.n_active
        return VoxelStats(resolution=self.resolution, dims=tuple(int(v) for v in self.dims), active_voxels=a,
                          mean_points_per_voxel=(self.n_points / a) if a else 0.0,
                          max_points_per_voxel=int(self.counts.max()) if a else 0, points=self.n_points)

    def filter(self, threshold) -> FilteredVoxels:
        """Keep the voxels with ``count >= threshold`` (0 keeps every active voxel)."""
        t = check_threshold(threshold)
        if t <= 1:
            keep = np.arange(self.n_active, dtype=np.int64)
        else:
            keep = np.flatnonzero(self.counts >= t)
        return FilteredVoxels(self, t, keep)


_CHUNK = 1 << 16  # points per block: a block's coordinates stay in cache


def min_max(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis min and max of an (N, 3) array in one contiguous pass.

    ``xyz.min(axis=0)`` iterates with an inner loop of length 3 and is slow;
    folding 1024 rows into one row of 3072 values gives long inner loops.
    """
    n = len(xyz)
    fold = 1024
    k = (n // fold) * fold
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    if k:
        a = np.ascontiguousarray(xyz[:k]).reshape(-1, 3 * fold)
        lo = a.min(axis=0).reshape(fold, 3).min(axis=0)
        hi = a.max(axis=0).reshape(fold, 3).max(axis=0)
    if k < n:
        lo = np.minimum(lo, xyz[k:].min(axis=0))
        hi = np.maximum(hi, xyz[k:].max(axis=0))
    return lo, hi


def _linear_index(xyz: np.ndarray, lo: np.ndarray, r: float, ny: int, nz: int, dtype=np.int64,
                  out: np.ndarray | None = None) -> np.ndarray:
    """``(i * ny + j) * nz + k`` with ``i = floor((x - min x) / r)`` etc., block by block.

    ``dtype`` is the integer type of the result and of the per-block
    temporaries (int32 when the grid has fewer than 2**31 voxels: half the
    memory traffic).  The division stays in float64, so every point falls in
    exactly the voxel the formula gives — a point within :data:`TIE_TOLERANCE`
    of a voxel face counts as on it (see there).  ``out``: the array to fill
    (``len(xyz)`` of ``dtype``).
    """
    n = len(xyz)
    lin = np.empty(n, dtype=dtype) if out is None else out
    m = min(n, _CHUNK)
    t = np.empty(m)
    idx = np.empty(m, dtype=dtype)
    for s in range(0, n, _CHUNK):
        e = min(n, s + _CHUNK)
        tt, ii, out = t[:e - s], idx[:e - s], lin[s:e]
        for axis, size in ((0, None), (1, ny), (2, nz)):  # one axis at a time: short-lived, cache-sized blocks
            np.subtract(xyz[s:e, axis], lo[axis], out=tt)
            tt /= r
            tt += TIE_TOLERANCE  # a point on a voxel face goes up, as the exact formula says, at any offset
            if size is None:
                out[...] = tt  # tt >= 0, so the truncating cast is the floor
            else:
                ii[...] = tt
                out *= size
                out += ii
    return lin


#: from this many points on, the dense count and :meth:`VoxelGrid.sums_of` run their passes over the points
#: in two threads, half the points each (numpy releases the GIL in each of them), when a second core is free
#: (:func:`second_core_free`)
THREADED_COUNT_MIN_POINTS = 500_000


#: points per block of the dense count's passes over the points: each block's indices are widened to the
#: platform's index type while they are in the cache (numpy's indexing, ``take`` and ``bincount`` would
#: otherwise first copy a whole int32 array to int64, 8 bytes per point more); measured on 6.2 M points
#: (thread CPU, min of 9): marking 19 -> 10 ms, the lookup 25 -> 17 ms, the count 18 -> 13 ms
_MARK_BLOCK = 1 << 16
_LOOKUP_BLOCK = 1 << 16
_COUNT_BLOCK = 1 << 18


def _dense_counts(xyz, lo, r, ny, nz, nvox, lin_dtype, index_dtype):
    """The active voxels (ascending linear indices), their counts and every point's active voxel, with a
    dense one-byte occupancy mask and a dense lookup over the grid (5 bytes per grid voxel, no sort).

    The passes over the points -- their linear indices, marking their voxels, looking up each point's
    active voxel, counting -- run block by block (:data:`_MARK_BLOCK` ...), and on the two halves of the
    points at once in two threads when there are :data:`THREADED_COUNT_MIN_POINTS` of them and a second
    core is free (:func:`second_core_free`): the same arrays (each block's indices are the formula's, a
    voxel is marked whichever block marks it, the counts are whole numbers added)."""
    n = len(xyz)
    lin = np.empty(n, dtype=lin_dtype)
    occupied = np.zeros(nvox, dtype=bool)
    halves = _halves(n)

    def mark(s, e):
        for b in range(s, e, _MARK_BLOCK):
            c = min(e, b + _MARK_BLOCK)
            part = _linear_index(xyz[b:c], lo, r, ny, nz, lin_dtype, out=lin[b:c])
            occupied[part.astype(np.intp, copy=False)] = True  # True only: the same mask in any order

    in_threads(mark, halves)
    linear = np.flatnonzero(occupied)
    del occupied
    lut = np.empty(nvox, dtype=index_dtype)  # only read at occupied voxels
    lut[linear] = np.arange(len(linear), dtype=index_dtype)
    point_voxel = np.empty(n, dtype=index_dtype)
    counts = [None] * len(halves)

    def look_up(s, e):
        for b in range(s, e, _LOOKUP_BLOCK):  # in blocks: a block's temporary, not a copy of the whole
            c = min(e, b + _LOOKUP_BLOCK)
            np.take(lut, lin[b:c], out=point_voxel[b:c])

    def count(s, e, i):
        total = None
        for b in range(s, e, _COUNT_BLOCK):
            c = np.bincount(point_voxel[b:min(e, b + _COUNT_BLOCK)].astype(np.intp, copy=False),
                            minlength=len(linear))
            if total is None:
                total = c
            else:
                total += c
        counts[i] = total if total is not None else np.zeros(len(linear), dtype=np.int64)

    in_threads(look_up, halves)
    del lut, lin  # before the counts
    in_threads(count, [(s, e, i) for i, (s, e) in enumerate(halves)])
    total = counts[0]
    for c in counts[1:]:
        total += c
    return linear, total, point_voxel


def _halves(n: int) -> list:
    """``[(0, n)]``, or the two halves of ``range(n)`` when a pass over ``n`` points runs in two threads
    (:data:`THREADED_COUNT_MIN_POINTS`, :func:`second_core_free`)."""
    if n >= THREADED_COUNT_MIN_POINTS and second_core_free():
        return [(0, n // 2), (n // 2, n)]
    return [(0, n)]


def second_core_free() -> bool:
    """Whether a second thread of numpy passes should pay: the run may use two cores
    (:func:`towerskel.core.cpus.usable_cpus`) and the machine is not busy with other work: its load
    average over the last minute below the cores less one, or -- the average lags a minute behind, and
    still counts work that has ended (the user's previous run, a job just finished) -- below one core
    more than that while no thread of another process is running at this moment
    (:func:`others_running`, where the kernel tells).  On a machine whose cores are all taken the two
    halves wait for each other and for the other processes: measured on the 2-core development machine
    at load 6-7, voxelizing 6.2 M points took 1.2-1.7 times as long in two threads as in one.  Only the
    speed depends on it: each threaded pass computes what the one-thread pass computes."""
    from .cpus import available_cpus, usable_cpus

    if usable_cpus() < 2:
        return False
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # no load average (Windows): the cores are assumed free
        return True
    cpus = available_cpus()
    if load < cpus - 1 + 0.5:
        return True
    if load >= cpus + 0.5:  # more than every core busy on average: other work, whatever this moment shows
        return False
    others = others_running()
    return others is not None and others <= cpus - 2


def others_running(proc: str = "/proc") -> int | None:
    """Threads of other processes running (or ready to run) at this moment: the kernel's count of running
    threads (``/proc/loadavg``) less this process's own (``/proc/self/task``); None where there is no such
    count (not Linux)."""
    try:
        with open(f"{proc}/loadavg") as f:
            running = int(f.read().split()[3].split("/")[0])
        own = 0
        for task in os.listdir(f"{proc}/self/task"):
            try:
                with open(f"{proc}/self/task/{task}/stat") as f:
                    stat = f.read()
            except OSError:  # the thread has ended
                continue
            own += stat[stat.rindex(")") + 2:stat.rindex(")") + 3] == "R"
    except (OSError, ValueError, IndexError):
        return None
    return max(0, running - own)


def in_threads(fn, calls) -> None:
    """``fn(*args)`` for every ``args`` of ``calls``: the first on this thread, the others each in a
    thread of its own, all joined (an error is raised here).  For numpy passes that release the GIL,
    each computing what it computes on one thread."""
    if len(calls) == 1:
        fn(*calls[0])
        return
    from .background import Background

    others = [Background(fn, *a, name="towerskel-voxelize") for a in calls[1:]]
    try:
        fn(*calls[0])
    finally:
        for b in others:
            b.join()
    for b in others:
        b.result()  # the first thread's error, raised here


def voxelize(xyz, resolution, *, memory_limit: int | None = None, bounds=None) -> VoxelGrid:
    """Count the points of ``xyz`` (N×3, local metres) per voxel of side ``resolution``.

    Raises :class:`ParameterError` for a resolution that is not a positive
    number or whose grid would not fit in memory, and for an empty cloud.
    ``bounds``: ``min_max(xyz)`` when the caller has it already (a pass over
    the points saved).

    On a grid of moderate size (the usual case) the active voxels are found
    with a dense one-byte occupancy mask and a dense int32 lookup (5 bytes
    per grid voxel, no sort); the counts are then a ``bincount`` over the
    active voxels only (in two threads, half the points each, from
    :data:`THREADED_COUNT_MIN_POINTS` on).  Larger sparse grids sort the
    points' voxel indices.
    """
    r = check_resolution(resolution)
    xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    n = len(xyz)
    if n == 0:
        raise ParameterError("the cloud has no points to voxelize")
    lo, hi = min_max(xyz) if bounds is None else bounds  # NaN and inf propagate into the extremes
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ParameterError("the cloud has NaN or infinite coordinates")
    dims = grid_dims(lo, hi, r)
    check_grid_fits(dims, r, memory_limit)
    nx, ny, nz = dims
    nvox = nx * ny * nz
    lin_dtype = np.int32 if nvox < 2**31 else np.int64
    index_dtype = np.int32 if n < 2**31 else np.int64
    if nvox <= min(DENSE_COUNT_MAX_VOXELS, DENSE_COUNT_VOXELS_PER_POINT * n):
        linear, counts, point_voxel = _dense_counts(xyz, lo, r, ny, nz, nvox, lin_dtype, index_dtype)
    else:
        lin = _linear_index(xyz, lo, r, ny, nz, lin_dtype)
        order = np.argsort(lin, kind="stable")
        s = lin[order]
        start = np.flatnonzero(np.r_[True, s[1:] != s[:-1]])
        linear = s[start]
        counts = np.diff(np.r_[start, n])
        rank = np.repeat(np.arange(len(linear), dtype=index_dtype), counts)
        point_voxel = np.empty(n, dtype=index_dtype)
        point_voxel[order] = rank
        del order, s, rank
    return VoxelGrid(origin=lo, resolution=r, dims=dims, linear=linear.astype(np.int64, copy=False),
                     counts=counts.astype(np.int64, copy=False), point_voxel=point_voxel, n_points=n, xyz=xyz)
