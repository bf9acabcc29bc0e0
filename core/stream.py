"""A cloud too large to hold: read in blocks, voxelized incrementally, sampled evenly.

Memory grows with the occupied voxels, not with the points or the bounding box.  A
:class:`StreamedCloud` reads its file (``towerskel.core.io.chunks``) once to learn what the
whole-file reader would: the points kept (class filter, NaN/inf, coordinates beyond the Earth),
their bounds, the local offset and the reader's warnings.  After that:

* :meth:`StreamedCloud.sample` reads it again and keeps every k-th point for each subset size asked
  for (the automatic parameters' measurements, the clean stage's line fits, the pictures): a
  :class:`~towerskel.core.cloud.PointCloud` marked as a sample (``total_points``, ``sample_index``)
  whose :meth:`~towerskel.core.cloud.PointCloud.even_subset` gives exactly the subsets the whole
  cloud gives;
* :meth:`StreamedCloud.voxelize` reads it again and accumulates, block by block, every occupied
  voxel's count and sum of coordinates: the :class:`~towerskel.core.voxels.VoxelGrid` of the whole
  cloud, without its points.  The sums are added point by point in file order (``np.add.at``), as
  the in-memory grid's ``bincount`` adds them, so the centres of mass -- and so the nodes, beams
  and members -- are the same to the last bit.

Voxel keys go through a dense int32 table over the grid when the grid is small enough
(:data:`~towerskel.core.voxels.DENSE_COUNT_MAX_VOXELS`), else through a dense table of 2 x 2 x 2 bricks
(:data:`BRICK_TABLE_MAX` of them at most) or, beyond it, a hash table of the occupied voxels.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from .cloud import PointCloud, choose_offset, even_step
from .errors import InputFileError, about
from .voxels import (DENSE_COUNT_MAX_VOXELS, VoxelGrid, _linear_index, check_grid_fits, check_resolution, grid_dims,
                     min_max)

#: Clouds whose file declares at least this many points are read in blocks by default
#: (``JobSpec.stream`` None); below it the whole cloud is read, which is faster.
STREAM_MIN_POINTS = 20_000_000
#: Points of the even sample kept as the stand-in for the whole cloud (pictures, member sizes).
SAMPLE_POINTS = 2_000_000


class NotStreamable(InputFileError):
    """The file's format is read whole (ascii PLY, COLMAP, unusual layouts)."""


@dataclass
class StreamedCloud:
    """A cloud file read in blocks; see the module doc."""

    path: str
    classes: list | None = None
    n_points: int = 0
    lo: np.ndarray = field(default_factory=lambda: np.zeros(3))  # local bounds (global - offset)
    hi: np.ndarray = field(default_factory=lambda: np.zeros(3))
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    crs: str | None = None
    dropped_nonfinite: int = 0
    warnings: list = field(default_factory=list)
    passes: int = 0  # reads of the file so far
    _file: object = field(default=None, repr=False)
    _sample: tuple | None = field(default=None, repr=False)  # (sizes, local xyz, indices) from the first pass
    source_unit: str | None = None  # the file's length unit when not metres (scaled to metres as read)
    _scale: float = 1.0
    _unit_notes: list = field(default_factory=list, repr=False)
    _class_problem: str | None = field(default=None, repr=False)  # why the classification is left out

    @classmethod
    def open(cls, path, classes=None, min_points: int | None = None, chunk_points: int | None = None,
             sample_sizes=None, progress=None, units: str | None = None) -> "StreamedCloud":
        """Read ``path`` once for its counts, bounds and offset (the checks of ``read_cloud``).

        ``sample_sizes``: also collect :meth:`sample` for them in that pass, where the file declares
        its point count and keeps every point (else :meth:`sample` reads the file again).
        ``progress(fraction)``: called after each block (here and in :meth:`sample`, :meth:`voxelize`);
        ``units``: the coordinates' length unit, as for ``read_cloud``."""
        from .io.chunks import CHUNK_POINTS, open_chunked
        from .io.common import MIN_POINTS, check_file, length_unit
        from .units import check_units

        check_units(units)
        p = os.fspath(path)
        check_file(p)
        with about(p):
            cf = open_chunked(p, chunk_points or CHUNK_POINTS)
        if cf is None:
            raise NotStreamable("this format is read whole, not in blocks", p)
        self = cls(path=p, classes=None if classes is None else list(np.atleast_1d(classes)), crs=cf.crs, _file=cf)
        self.source_unit, self._scale, self._unit_notes = length_unit(units, cf.unit)
        self._scan(MIN_POINTS if min_points is None else int(min_points), sample_sizes, progress)
        return self

    # -------------------------------------------------------------- reading

    def _filtered(self):
        """(global xyz, (points of the wanted classes, of them finite, of them kept), classification),
        block by block: the points ``read_cloud`` keeps, in file order."""
        from .io.common import MAX_COORDINATE, no_classification

        wanted = None if self.classes is None else np.unique(np.asarray(self.classes, dtype=np.int64))
        for raw in self._file.blocks():
            if raw.class_problem and self._class_problem is None:
                self._class_problem = raw.class_problem  # the whole reader's warning, from the first such block
            xyz = raw.xyz if self._scale == 1.0 else raw.xyz * self._scale  # in metres, as read_cloud scales
            if wanted is None:  # the usual block: finite bounds on Earth mean every point is kept
                lo, hi = min_max(xyz)
                if np.isfinite(lo).all() and np.isfinite(hi).all() and max(-lo.min(), hi.max()) <= MAX_COORDINATE:
                    yield xyz, (len(xyz),) * 3, raw.classification
                    continue
            keep = None
            if wanted is not None:
                if raw.classification is None:
                    raise no_classification(self.path, wanted, raw.class_problem)
                keep = np.isin(raw.classification, wanted)
            finite = np.isfinite(xyz).all(axis=1)
            near = (np.abs(np.where(finite[:, None], xyz, 0.0)) <= MAX_COORDINATE).all(axis=1)
            ok = finite & near if keep is None else keep & finite & near
            counts = (len(xyz) if keep is None else int(keep.sum()),
                      int((finite if keep is None else keep & finite).sum()), int(ok.sum()))
            yield (xyz if ok.all() else xyz[ok]), counts, raw.classification

    def _scan(self, min_points: int, sample_sizes=None, progress=None) -> None:
        from .io.common import (_classes_present, _precision_warnings, all_far, all_nonfinite, check_extent,
                                class_warnings, far_warnings, no_class_points, too_few)

        n_class = n_finite = n = 0
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        present = np.zeros(256, dtype=np.int64)  # points per class code (uint8)
        declared = self._file.declared_points
        picker = _Picker(declared, sample_sizes) if sample_sizes and declared and self.classes is None else None
        for xyz, (c, f, k), cls in self._filtered():
            n_class, n_finite, n = n_class + c, n_finite + f, n + k
            if self.classes is not None and cls is not None:
                present += np.bincount(cls, minlength=256)
            if len(xyz):
                blo, bhi = min_max(xyz)
                lo, hi = np.minimum(lo, blo), np.maximum(hi, bhi)
                if picker is not None:
                    picker.add(xyz)  # global for now: shifted to the offset once it is known
            if progress is not None and declared:
                progress(min(n_class / declared, 1.0) if self.classes is None else 0.5)
        self.passes += 1
        p = self.path
        if self.classes is not None and n_class == 0:
            codes = np.flatnonzero(present)
            raise no_class_points(p, sorted(set(self.classes)), _classes_present(codes, present[codes]))
        if n_class and n_finite == 0:
            raise all_nonfinite(p, n_class)
        if n_finite and n == 0:
            raise all_far(p)
        if n_class == 0:
            raise InputFileError("file holds no points", p)
        self.dropped_nonfinite = n_class - n_finite
        far = n_finite - n
        if n < min_points:
            raise too_few(p, n, self.dropped_nonfinite, min_points)
        check_extent(p, n, lo, hi)
        self.n_points = n
        self.offset = choose_offset(np.stack([lo, hi]))
        self.lo, self.hi = lo - self.offset, hi - self.offset
        if picker is not None and n == declared:  # every declared point kept: the sample is the one asked for
            xyz, idx = picker.result()
            if self.offset.any():
                xyz -= self.offset  # in place, as the reader does
            self._sample = (tuple(sample_sizes), xyz, idx)
        self.warnings = (self._unit_notes + _precision_warnings(self._file.float_bits, lo, hi)
                         + far_warnings(far) + class_warnings(self._class_problem))

    def local_blocks(self, progress=None):
        """The kept points' local coordinates (``global - offset``, as ``read_cloud`` gives), block by block."""
        off = self.offset
        shift = bool(off.any())
        seen = 0
        for xyz, _, _ in self._filtered():
            if shift:
                xyz = np.array(xyz, dtype=np.float64)  # our own copy, then in place as the reader does
                xyz -= off
            yield xyz
            seen += len(xyz)
            if progress is not None:
                progress(min(seen / max(self.n_points, 1), 1.0))
        self.passes += 1

    # ----------------------------------------------------------- products

    def sample(self, sizes=(SAMPLE_POINTS,), progress=None) -> PointCloud:
        """An even sample holding, for every ``n`` in ``sizes``, every ``ceil(N / n)``-th point."""
        if self._sample is not None and self._sample[0] == tuple(sizes):
            _, xyz, idx = self._sample
        else:
            picker = _Picker(self.n_points, sizes)
            with about(self.path):
                for block in self.local_blocks(progress):
                    picker.add(block)
            if picker.seen != self.n_points:
                raise InputFileError(f"the file changed while it was read ({self.n_points} points, then "
                                     f"{picker.seen})", self.path)
            xyz, idx = picker.result()
        return PointCloud(xyz=xyz, offset=self.offset.copy(), source=self.path, crs=self.crs,
                          dropped_nonfinite=self.dropped_nonfinite, warnings=list(self.warnings),
                          source_unit=self.source_unit, total_points=self.n_points, sample_index=idx)

    def voxelize(self, resolution, *, memory_limit: int | None = None,
                 dense_table_max: int = DENSE_COUNT_MAX_VOXELS, progress=None) -> VoxelGrid:
        """The whole cloud's grid at ``resolution`` (counts and coordinate sums; no points).

        ``dense_table_max``: grids of up to so many voxels find a point's voxel through a dense int32
        table (4 bytes per grid voxel), larger ones through a hash table of the occupied voxels."""
        r = check_resolution(resolution)
        dims = grid_dims(self.lo, self.hi, r)
        check_grid_fits(dims, r, memory_limit)
        acc = _Accumulator(dims, dense_table_max)
        with about(self.path):
            for xyz in self.local_blocks(progress):
                acc.add(xyz, _linear_index(xyz, self.lo, r, dims[1], dims[2], np.int64))
        if acc.n_points != self.n_points:
            raise InputFileError(f"the file changed while it was read ({self.n_points} points, then {acc.n_points})",
                                 self.path)
        linear, counts, sums = acc.result()
        return VoxelGrid(origin=self.lo.copy(), resolution=r, dims=dims, linear=linear, counts=counts,
                         point_voxel=None, n_points=self.n_points, xyz=None, _sums=sums)


class _Picker:
    """Every ``ceil(N / n)``-th point for each ``n`` of ``sizes``, collected block by block."""

    def __init__(self, n_total: int, sizes):
        self.steps = sorted({even_step(n_total, n) for n in sizes})
        self.seen = 0
        self.xyz, self.idx = [], []

    def add(self, xyz: np.ndarray) -> None:
        n = len(xyz)
        pick = np.zeros(n, dtype=bool)
        for s in self.steps:
            pick[(-self.seen) % s:: s] = True  # the global indices that are multiples of s
        self.xyz.append(xyz[pick])
        self.idx.append(np.flatnonzero(pick) + self.seen)
        self.seen += n

    def result(self):
        xyz = np.concatenate(self.xyz) if self.xyz else np.zeros((0, 3))
        idx = np.concatenate(self.idx) if self.idx else np.zeros(0, dtype=np.int64)
        return xyz, idx.astype(np.int64, copy=False)


class _KeyTable:
    """Voxel key (int64 >= 0) -> slot, a hash table with linear probing, looked up and filled a whole
    array at a time: memory grows with the occupied voxels (16 bytes per entry, at most half full),
    and a block of keys costs a few vectorized passes, not a sort."""

    _MUL = np.uint64(0x9E3779B97F4A7C15)  # Fibonacci hashing: the top bits of key x this constant

    def __init__(self, bits: int = 16):
        self.bits = bits
        self.keys = np.full(1 << bits, -1, dtype=np.int64)
        self.vals = np.zeros(1 << bits, dtype=np.int64)
        self.n = 0

    def _hash(self, keys: np.ndarray) -> np.ndarray:
        with np.errstate(over="ignore"):
            h = (keys.astype(np.uint64) * self._MUL) >> np.uint64(64 - self.bits)
        return h.astype(np.int64)

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        """The slot of each key, -1 where absent."""
        out = np.full(len(keys), -1, dtype=np.int64)
        pos = self._hash(keys)
        todo = np.arange(len(keys))
        mask = (1 << self.bits) - 1
        while len(todo):
            at = pos[todo]
            held = self.keys[at]
            hit = held == keys[todo]
            out[todo[hit]] = self.vals[at[hit]]
            todo = todo[~hit & (held >= 0)]  # neither found nor an empty place: probe on
            pos[todo] = (pos[todo] + 1) & mask
        return out

    def insert(self, keys: np.ndarray, vals: np.ndarray) -> None:
        """Add distinct keys not in the table."""
        if 2 * (self.n + len(keys)) > len(self.keys):  # at most half full: short probes
            old = self.keys >= 0
            ok, ov = self.keys[old], self.vals[old]
            while 2 * (self.n + len(keys)) > (1 << self.bits):
                self.bits += 1
            self.keys = np.full(1 << self.bits, -1, dtype=np.int64)
            self.vals = np.zeros(1 << self.bits, dtype=np.int64)
            self.n = 0
            self._place(ok, ov)
        self._place(keys, vals)

    def _place(self, keys: np.ndarray, vals: np.ndarray) -> None:
        pos = self._hash(keys)
        todo = np.arange(len(keys))
        mask = (1 << self.bits) - 1
        while len(todo):
            at = pos[todo]
            free = self.keys[at] < 0
            cand, where = todo[free], at[free]
            where, first = np.unique(where, return_index=True)  # one key per free place this round
            self.keys[where] = keys[cand[first]]
            self.vals[where] = vals[cand[first]]
            placed = np.zeros(len(keys), dtype=bool)
            placed[cand[first]] = True
            todo = todo[~placed[todo]]
            pos[todo] = (pos[todo] + 1) & mask
        self.n += len(keys)


#: grids beyond the dense table whose 2 x 2 x 2 bricks number at most this many find a voxel through a
#: dense int32 table of bricks (4 bytes per 8 grid voxels) and 8 slots per occupied brick; larger
#: ones through the hash table
BRICK_TABLE_MAX = 40_000_000


class _BrickTable:
    """Voxel key -> slot through a dense table of 2 x 2 x 2 bricks (the brick's place in ``sub``) and
    ``sub``, 8 slots per occupied brick: two look-ups a point, no probing, memory 4 bytes per 8 grid
    voxels plus 32 bytes per occupied brick."""

    def __init__(self, dims):
        self.nx, self.ny, self.nz = (int(d) for d in dims)
        self.by, self.bz = (self.ny + 1) // 2, (self.nz + 1) // 2
        self.table = np.full(((self.nx + 1) // 2) * self.by * self.bz, -1, dtype=np.int32)
        self.sub = np.full(8 * 1024, -1, dtype=np.int64)
        self.n_bricks = 0

    def places(self, lin: np.ndarray, grow: bool) -> np.ndarray:
        """Each key's place in ``sub`` (its brick's, allocated when new if ``grow``; -1 if absent)."""
        t, k = np.divmod(lin, self.nz)
        i, j = np.divmod(t, self.ny)
        brick = ((i >> 1) * self.by + (j >> 1)) * self.bz + (k >> 1)
        at = self.table[brick].astype(np.int64)
        if grow and (at < 0).any():
            new = at < 0
            fresh = np.unique(brick[new])
            need = 8 * (self.n_bricks + len(fresh))
            if need > len(self.sub):
                self.sub = np.concatenate([self.sub, np.full(max(need, 2 * len(self.sub)) - len(self.sub), -1,
                                                             dtype=np.int64)])
            self.table[fresh] = np.arange(self.n_bricks, self.n_bricks + len(fresh), dtype=np.int32)
            self.n_bricks += len(fresh)
            at[new] = self.table[brick[new]]
        return np.where(at >= 0, 8 * at + (i & 1) * 4 + (j & 1) * 2 + (k & 1), -1)


class _Accumulator:
    """Counts and coordinate sums of the occupied voxels, grown block by block."""

    def __init__(self, dims, dense_table_max: int):
        nvox = int(dims[0]) * int(dims[1]) * int(dims[2])
        self.lut = np.full(nvox, -1, dtype=np.int32) if nvox <= dense_table_max else None
        bricks = ((int(dims[0]) + 1) // 2) * ((int(dims[1]) + 1) // 2) * ((int(dims[2]) + 1) // 2)
        self.bricks = _BrickTable(dims) if self.lut is None and bricks <= BRICK_TABLE_MAX else None
        self.table = _KeyTable() if self.lut is None and self.bricks is None else None  # key -> slot
        self.n = 0  # occupied voxels so far (slots 0..n-1, in order of first appearance)
        self.keys = np.zeros(1024, dtype=np.int64)
        self.counts = np.zeros(1024, dtype=np.int64)
        self.sums = np.zeros((3, 1024))
        self.n_points = 0

    def _grow(self, new_keys: np.ndarray) -> np.ndarray:
        """Slots for keys not seen before (appended)."""
        k = len(new_keys)
        need = self.n + k
        if need > len(self.keys):
            cap = max(need, 2 * len(self.keys))
            self.keys = np.resize(self.keys, cap)
            self.counts = np.concatenate([self.counts[: self.n], np.zeros(cap - self.n, dtype=np.int64)])
            sums = np.zeros((3, cap))
            sums[:, : self.n] = self.sums[:, : self.n]
            self.sums = sums
        slots = np.arange(self.n, need, dtype=np.int64)
        self.keys[self.n: need] = new_keys
        self.n = need
        return slots

    def _slots(self, lin: np.ndarray) -> np.ndarray:
        if self.lut is not None:
            slot = self.lut[lin]
            new = slot < 0
            if new.any():
                fresh = np.unique(lin[new])
                self.lut[fresh] = self._grow(fresh)
                slot[new] = self.lut[lin[new]]
            return slot
        if self.bricks is not None:
            place = self.bricks.places(lin, grow=True)
            slot = self.bricks.sub[place]
            new = slot < 0
            if new.any():
                fresh = np.unique(lin[new])  # ascending: slots in order of first block, then key, as before
                self.bricks.sub[self.bricks.places(fresh, grow=False)] = self._grow(fresh)
                slot[new] = self.bricks.sub[place[new]]
            return slot
        slot = self.table.lookup(lin)
        new = slot < 0
        if new.any():
            lin_new = lin[new]
            fresh = np.unique(lin_new)  # ascending: slots in order of first block, then key, as before
            got = self._grow(fresh)
            self.table.insert(fresh, got)
            slot[new] = got[np.searchsorted(fresh, lin_new)]
        return slot

    def add(self, xyz: np.ndarray, lin: np.ndarray) -> None:
        if not len(lin):
            return
        slot = self._slots(lin)
        self.counts[: self.n] += np.bincount(slot, minlength=self.n)
        for c in range(3):  # point by point in order: the same sums as one bincount over the whole cloud
            np.add.at(self.sums[c], slot, xyz[:, c])
        self.n_points += len(lin)

    def result(self):
        order = np.argsort(self.keys[: self.n], kind="stable")
        linear = self.keys[: self.n][order]
        counts = self.counts[: self.n][order]
        sums = np.ascontiguousarray(self.sums[:, : self.n][:, order].T)
        return linear, counts, sums
