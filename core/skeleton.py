"""Stage 3 of the method: thin the kept voxels to a one-voxel-wide skeleton.

The kept voxels are written into a boolean volume cropped to their bounding
box (the rest of the grid is empty and would only cost time), thinned with
scikit-image's ``skeletonize`` (Lee, Kashyap & Chu 1994, the 3-D medial
axis thinning; scikit-image pads the volume by one voxel itself) and read
back as sparse grid indices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .voxels import FilteredVoxels


@dataclass
class Skeleton:
    """Skeleton voxels as grid indices (sorted by linear index)."""

    ijk: np.ndarray  # (S, 3) int64 grid indices
    box_lo: np.ndarray  # (3,) int64 grid index of the cropped box's first voxel
    box_shape: tuple[int, int, int]  # shape of the thinned volume

    @property
    def n_voxels(self) -> int:
        return len(self.ijk)


def thin_volume(volume: np.ndarray) -> np.ndarray:
    """Lee 1994 3-D thinning of a boolean volume (scikit-image)."""
    from skimage.morphology import skeletonize

    volume = np.asarray(volume, dtype=bool)
    if volume.ndim != 3:
        raise ValueError("thin_volume needs a 3-D volume")
    if not volume.any():
        return np.zeros_like(volume)
    return np.asarray(skeletonize(volume, method="lee"), dtype=bool)


def skeletonize_voxels(filtered: FilteredVoxels) -> Skeleton:
    """Thin the kept voxels of ``filtered`` (cropped to their bounding box)."""
    if filtered.n_kept == 0:
        return Skeleton(np.zeros((0, 3), dtype=np.int64), np.zeros(3, dtype=np.int64), (0, 0, 0))
    ijk = filtered.ijk()
    lo = ijk.min(axis=0)
    hi = ijk.max(axis=0)
    shape = tuple(int(v) for v in (hi - lo + 1))
    vol = np.zeros(shape, dtype=bool)
    rel = ijk - lo
    vol[rel[:, 0], rel[:, 1], rel[:, 2]] = True
    del rel, ijk
    sk = thin_volume(vol)
    del vol
    flat = np.flatnonzero(sk)  # C order == grid linear order inside the box
    sub = np.stack(np.unravel_index(flat, shape), axis=1).astype(np.int64) + lo
    return Skeleton(sub, lo.astype(np.int64), shape)
