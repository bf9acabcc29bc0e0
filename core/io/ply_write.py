"""Write a point cloud as PLY (binary little endian by default).

Coordinates are written in *global* (real-world) coordinates: a
:class:`~towerskel.core.cloud.PointCloud` has its offset added back.  Double
precision is the default so georeferenced clouds (10^5..10^6 m) keep their
millimetres; ``double=False`` writes float32 (fine for local coordinates only).
"""

from __future__ import annotations

import os

import numpy as np

from ..cloud import PointCloud
from ..errors import InputFileError
from ..export.outputs import atomic_output


def write_ply(
    path: str | os.PathLike,
    cloud_or_global_xyz,
    colors: np.ndarray | None = None,
    binary: bool = True,
    double: bool = True,
    intensity: np.ndarray | None = None,
) -> None:
    """Write points (a PointCloud or an (N, 3) array of global xyz) to ``path``.

    ``colors`` (N, 3) uint8 become ``red green blue`` uchar properties (taken
    from the cloud when not given); ``intensity`` (N,) becomes a float
    property.  ``binary=False`` writes ASCII with full double precision.
    """
    if isinstance(cloud_or_global_xyz, PointCloud):
        cloud = cloud_or_global_xyz
        xyz = cloud.global_xyz()
        colors = cloud.colors if colors is None else colors
        intensity = cloud.intensity if intensity is None else intensity
    else:
        xyz = np.asarray(cloud_or_global_xyz, dtype=np.float64)
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            raise InputFileError(f"write_ply needs an (N, 3) array of points, got shape {xyz.shape}", path)
    n = len(xyz)
    fields = [("x", "<f8" if double else "<f4"), ("y", "<f8" if double else "<f4"), ("z", "<f8" if double else "<f4")]
    if colors is not None:
        colors = np.asarray(colors)
        if colors.shape != (n, 3):
            raise InputFileError(f"colors must have shape ({n}, 3), got {colors.shape}", path)
        if colors.dtype != np.uint8:
            colors = np.clip(np.rint(colors), 0, 255).astype(np.uint8)
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    if intensity is not None:
        intensity = np.asarray(intensity, dtype=np.float32).reshape(-1)
        if intensity.shape != (n,):
            raise InputFileError(f"intensity must have {n} values, got {intensity.shape[0]}", path)
        fields += [("intensity", "<f4")]
    rec = np.empty(n, dtype=fields)
    rec["x"], rec["y"], rec["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    if colors is not None:
        rec["red"], rec["green"], rec["blue"] = colors[:, 0], colors[:, 1], colors[:, 2]
    if intensity is not None:
        rec["intensity"] = intensity

    ply_type = {"<f8": "double", "<f4": "float", "u1": "uchar"}
    header = ["ply", f"format {'binary_little_endian' if binary else 'ascii'} 1.0", "comment written by TowerSkel",
              f"element vertex {n}"]
    header += [f"property {ply_type[t]} {name}" for name, t in fields]
    header += ["end_header"]
    head = ("\n".join(header) + "\n").encode("ascii")
    try:
        with atomic_output(path, "wb") as f:  # <name>.part, renamed when complete
            f.write(head)
            if binary:
                f.write(rec.tobytes())
            else:
                fmt = []
                for name, t in fields:
                    fmt.append("%d" if t == "u1" else ("%.17g" if t == "<f8" else "%.9g"))
                np.savetxt(f, rec, fmt=" ".join(fmt))
    except OSError as exc:
        raise InputFileError(f"cannot write PLY: {exc.strerror or exc}", path) from None
