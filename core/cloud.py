"""The point cloud as every stage sees it.

Coordinates are float64 and *local*: ``xyz = global - offset``.  The offset is
kept in float64 beside the points and added back on export, so clouds in
national grids (10^5..10^6 m) lose nothing, and Blender (float32) only ever
sees small local numbers.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

#: A cloud whose coordinates reach beyond this (metres) gets a local offset.
OFFSET_TRIGGER_M = 1000.0


def choose_offset(global_xyz: np.ndarray) -> np.ndarray:
    """Offset for a cloud in global coordinates.

    The minimum corner rounded down to whole metres when any coordinate lies
    farther than :data:`OFFSET_TRIGGER_M` from the origin, else zero.  Whole
    metres keep the subtraction exact in float64.
    """
    if global_xyz.size == 0:
        return np.zeros(3)
    lo = global_xyz.min(axis=0)
    hi = global_xyz.max(axis=0)
    if max(np.abs(lo).max(), np.abs(hi).max()) <= OFFSET_TRIGGER_M:
        return np.zeros(3)
    return np.floor(lo)


def even_step(n_total: int, n: int) -> int:
    """Stride of the even subset of at most ``n`` of ``n_total`` points (1: all of them)."""
    n_total, n = int(n_total), max(int(n), 1)
    return 1 if n_total <= n else -(-n_total // n)


@dataclass
class PointCloud:
    """Points in local float64 coordinates plus optional per-point attributes."""

    xyz: np.ndarray  # (N, 3) float64, local = global - offset
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) float64
    source: str = ""
    colors: np.ndarray | None = None  # (N, 3) uint8
    intensity: np.ndarray | None = None  # (N,)
    classification: np.ndarray | None = None  # (N,) uint8
    dropped_nonfinite: int = 0  # points dropped by the reader for NaN/inf
    crs: str | None = None  # e.g. "EPSG:28992" when the file says so
    warnings: list = field(default_factory=list)  # reader's notes on the data (e.g. float32 rounding)
    #: When this cloud is an even *sample* of a larger one (a cloud read in chunks, see
    #: ``towerskel.core.stream``): the number of points of the whole cloud, and each kept point's
    #: index in it.  0 / None: this is the whole cloud.
    source_unit: str | None = None  # the file's length unit when it was not metres (scaled to metres on reading)
    total_points: int = 0
    sample_index: np.ndarray | None = field(default=None, repr=False)
    #: (the xyz array, its per-axis min, its max) once known (:meth:`bounds`); not copied by ``replace``
    _bounds: tuple | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        self.xyz = np.ascontiguousarray(self.xyz, dtype=np.float64).reshape(-1, 3)
        self.offset = np.asarray(self.offset, dtype=np.float64).reshape(3)

    @classmethod
    def from_global(cls, global_xyz: np.ndarray, offset: np.ndarray | None = None, **attrs) -> "PointCloud":
        """Build from global coordinates, choosing the offset unless given."""
        g = np.asarray(global_xyz, dtype=np.float64).reshape(-1, 3)
        off = choose_offset(g) if offset is None else np.asarray(offset, dtype=np.float64)
        return cls(xyz=g - off, offset=off, **attrs)

    def __len__(self) -> int:
        return len(self.xyz)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-axis min and max of ``xyz`` (:func:`towerskel.core.voxels.min_max`; NaN and inf propagate), measured
        once: the reader knows them (:meth:`know_bounds`), the automatic choice and the voxel grid use them.
        Measured again when ``xyz`` is another array; an array changed in place needs :meth:`know_bounds`."""
        b = self._bounds
        if b is None or b[0] is not self.xyz:
            from .voxels import min_max

            lo, hi = min_max(self.xyz)
            b = self._bounds = (self.xyz, lo, hi)
        return b[1].copy(), b[2].copy()

    def know_bounds(self, lo, hi) -> None:
        """Record ``xyz``'s per-axis min and max, measured by the caller (exactly :meth:`bounds`' figures)."""
        self._bounds = (self.xyz, np.asarray(lo, dtype=np.float64).reshape(3).copy(),
                        np.asarray(hi, dtype=np.float64).reshape(3).copy())

    @property
    def n_total(self) -> int:
        """Points of the whole cloud (``len(self)`` unless this is a sample of a larger one)."""
        return int(self.total_points) if self.sample_index is not None else len(self.xyz)

    @property
    def is_sample(self) -> bool:
        return self.sample_index is not None

    def even_subset(self, n: int) -> np.ndarray:
        """The local coordinates of every k-th point of the whole cloud, ``k = ceil(N / n)`` (all of them
        when ``N <= n``): the one rule for an even subset of at most ``n`` points.

        A sample cloud answers from the points it holds, which must include that subset (the stream
        collects the subsets its consumers ask for, see ``towerskel.core.stream``).
        """
        step = even_step(self.n_total, n)
        if self.sample_index is None:
            return self.xyz if step == 1 else self.xyz[::step]
        pick = self.sample_index % step == 0
        if int(pick.sum()) != -(-self.n_total // step):
            raise ValueError(f"this sample of {self.n_total} points does not hold every {step}-th point")
        return self.xyz[pick]

    def global_xyz(self) -> np.ndarray:
        return self.xyz + self.offset

    def xyz_at(self, offset) -> np.ndarray:
        """The coordinates local to ``offset`` (``global - offset``); ``self.xyz`` itself when the offsets are equal."""
        offset = np.asarray(offset, dtype=np.float64).reshape(3)
        if np.array_equal(offset, self.offset):
            return self.xyz
        return self.xyz + (self.offset - offset)

    def copy(self) -> "PointCloud":
        """A new cloud with every attribute; the per-point arrays are shared, the offset and warnings are copied."""
        return dataclasses.replace(self, offset=self.offset.copy(), warnings=list(self.warnings))

    def rebased(self, offset) -> "PointCloud":
        """The same points expressed at another offset, every attribute kept (a :meth:`copy` when it is the same)."""
        offset = np.array(offset, dtype=np.float64).reshape(3)
        return dataclasses.replace(self, xyz=self.xyz_at(offset), offset=offset, warnings=list(self.warnings))

    def subset(self, mask: np.ndarray) -> "PointCloud":
        """The points where ``mask`` is true (or at the given indices)."""
        pick = lambda a: None if a is None else a[mask]  # noqa: E731
        return PointCloud(
            xyz=self.xyz[mask],
            offset=self.offset.copy(),
            source=self.source,
            colors=pick(self.colors),
            intensity=pick(self.intensity),
            classification=pick(self.classification),
            dropped_nonfinite=self.dropped_nonfinite,
            crs=self.crs,
            warnings=list(self.warnings),
        )
