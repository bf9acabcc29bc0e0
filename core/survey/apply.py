"""Apply a :class:`Similarity` to a point cloud or a lattice, keeping float64 offsets right.

Both keep *local* coordinates beside a float64 offset.  The result gets a
new offset chosen like :meth:`PointCloud.from_global` would (the minimum
corner floored to whole metres when the result lies far from the origin),
unless ``offset`` is given — pass the same one to a cloud and its lattice
to keep them in one local frame.  Global coordinates are never formed: the
computation is ``s R (local + (offset - c_src)) + (c_dst - new_offset)``.
"""

from __future__ import annotations

import numpy as np

from ..cloud import OFFSET_TRIGGER_M, PointCloud
from ..lattice import Lattice
from .similarity import Similarity

CHUNK = 1_000_000


def _transformed_bounds(t: Similarity, xyz: np.ndarray, offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact bounding box of the transformed points, in global survey coordinates."""
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for s in range(0, len(xyz), CHUNK):
        g = t.apply(xyz[s:s + CHUNK], offset=offset)
        lo = np.minimum(lo, g.min(axis=0))
        hi = np.maximum(hi, g.max(axis=0))
    return lo, hi


def offset_for(t: Similarity, xyz: np.ndarray, offset) -> np.ndarray:
    """The offset :func:`PointCloud.from_global` would choose for the transformed points."""
    offset = np.asarray(offset, dtype=np.float64)
    if len(xyz) == 0:
        g = t.apply(np.zeros((1, 3)), offset=offset)[0]
        return np.floor(g) if np.abs(g).max() > OFFSET_TRIGGER_M else np.zeros(3)
    lo, hi = _transformed_bounds(t, xyz, offset)
    if max(np.abs(lo).max(), np.abs(hi).max()) <= OFFSET_TRIGGER_M:
        return np.zeros(3)
    return np.floor(lo)


def _local(t: Similarity, xyz: np.ndarray, offset, new_offset) -> np.ndarray:
    out = np.empty((len(xyz), 3), dtype=np.float64)
    for s in range(0, len(xyz), CHUNK):
        out[s:s + CHUNK] = t.apply_local(xyz[s:s + CHUNK], offset, new_offset)
    return out


def transform_cloud(cloud: PointCloud, t: Similarity, offset=None) -> PointCloud:
    """A new cloud in the survey frame (attributes copied; ``crs`` cleared unless the transform names one)."""
    new_off = offset_for(t, cloud.xyz, cloud.offset) if offset is None else np.asarray(offset, dtype=np.float64)
    return PointCloud(
        xyz=_local(t, cloud.xyz, cloud.offset, new_off),
        offset=new_off,
        source=cloud.source,
        colors=None if cloud.colors is None else cloud.colors.copy(),
        intensity=None if cloud.intensity is None else cloud.intensity.copy(),
        classification=None if cloud.classification is None else cloud.classification.copy(),
        dropped_nonfinite=cloud.dropped_nonfinite,
        crs=t.meta.get("crs"),
    )


def transform_lattice(lattice: Lattice, t: Similarity, offset=None) -> Lattice:
    """A new lattice in the survey frame: nodes and every edge path moved; ``meta['georef']`` records it."""
    new_off = offset_for(t, lattice.nodes, lattice.offset) if offset is None else np.asarray(offset, dtype=np.float64)
    meta = dict(lattice.meta)
    meta["georef"] = {"scale": t.scale, "matrix": t.matrix().tolist()}
    return Lattice(
        nodes=t.apply_local(lattice.nodes, lattice.offset, new_off),
        edges=lattice.edges.copy(),
        offset=new_off,
        node_points=lattice.node_points.copy(),
        node_kind=lattice.node_kind.copy(),
        edge_paths=[t.apply_local(p, lattice.offset, new_off) for p in lattice.edge_paths],
        edge_voxels=lattice.edge_voxels.copy(),
        edge_class=list(lattice.edge_class),
        meta=meta,
    )
