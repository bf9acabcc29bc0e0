"""COLMAP models and workspaces (read with pycolmap).

Accepted folders, in the order they are looked for:

* a *model* folder holding ``points3D.bin`` or ``points3D.txt`` (with
  ``cameras`` and ``images``, and ``rigs``/``frames`` in COLMAP >= 3.12):
  the sparse points with their colours;
* a *workspace* folder: ``dense/fused.ply`` (or ``dense/<n>/fused.ply``, or
  ``fused.ply`` in the folder itself) is preferred, being the dense cloud;
  otherwise the sparse model ``sparse/0`` (or ``sparse`` itself, or the first
  numbered model under ``sparse/``).

A dense ``fused.ply`` is an ordinary PLY file (see :mod:`.ply`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .common import RawCloud, fail
from .ply import read_ply

MODEL_FILES = ("points3D.bin", "points3D.txt")


def is_model_dir(folder: Path) -> bool:
    return any((folder / f).is_file() for f in MODEL_FILES)


def _numbered(folder: Path) -> list[Path]:
    if not folder.is_dir():
        return []
    subs = [d for d in folder.iterdir() if d.is_dir() and d.name.isdigit()]
    return sorted(subs, key=lambda d: int(d.name))


def locate(folder: Path) -> tuple[str, Path]:
    """("model", dir) or ("ply", file) for a COLMAP folder; InputFileError otherwise."""
    if is_model_dir(folder):
        return "model", folder
    for ply in [folder / "dense" / "fused.ply"] + [d / "fused.ply" for d in _numbered(folder / "dense")] + [
        folder / "fused.ply"
    ]:
        if ply.is_file():
            return "ply", ply
    sparse = folder / "sparse"
    for cand in [sparse / "0", sparse] + _numbered(sparse):
        if is_model_dir(cand):
            return "model", cand
    raise fail(folder, "folder is not a COLMAP model or workspace (no points3D.bin/.txt, "
                       "sparse/0/ or dense/fused.ply found)")


def read_colmap(folder: str | os.PathLike) -> RawCloud:
    """Points of a COLMAP model or workspace folder."""
    kind, where = locate(Path(folder))
    if kind == "ply":
        return read_ply(where)
    return read_model(where)


def read_model(model_dir: str | os.PathLike) -> RawCloud:
    p = os.fspath(model_dir)
    try:
        import pycolmap
    except ImportError:
        raise fail(p, "reading a COLMAP model needs the 'pycolmap' package (pip install pycolmap)") from None
    for ext in (".bin", ".txt"):
        if os.path.isfile(os.path.join(p, "points3D" + ext)):
            missing = [f + ext for f in ("cameras", "images") if not os.path.isfile(os.path.join(p, f + ext))]
            if missing:
                raise fail(p, f"incomplete COLMAP model: {', '.join(missing)} missing beside points3D{ext}")
            break
    if os.path.isfile(os.path.join(p, "points3D.bin")):
        check_points3d_bin(os.path.join(p, "points3D.bin"))
    try:
        rec = pycolmap.Reconstruction(p)
    except Exception as exc:  # pycolmap raises ValueError/RuntimeError with C++ file:line prefixes
        msg = " ".join(str(exc).split())
        if msg.startswith("[") and "]" in msg:
            msg = msg[msg.index("]") + 1:].strip()
        raise fail(p, f"cannot read COLMAP model: {msg[:200] or type(exc).__name__}") from None
    n = rec.num_points3D()
    if n == 0:
        raise fail(p, "COLMAP model holds no 3-D points")
    xyz = np.empty((n, 3), dtype=np.float64)
    colors = np.empty((n, 3), dtype=np.uint8)
    for k, pt in enumerate(rec.points3D.values()):  # sparse models: 10^3..10^5 points
        xyz[k] = pt.xyz
        colors[k] = pt.color
    return RawCloud(xyz=xyz, colors=colors)


def check_points3d_bin(path: str) -> None:
    """Walk the records of a binary points3D file and refuse it when cut short or overlong.

    pycolmap can spend minutes on a truncated points3D.bin (it reads garbage
    track lengths), so the layout is checked first: uint64 count, then per
    point id (u64), xyz (3 f64), rgb (3 u8), error (f64), track length (u64)
    and that many (u32 image id, u32 point2D index) pairs.
    """
    import struct

    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 8:
        raise fail(path, "truncated points3D.bin: shorter than its 8-byte point count")
    (n,) = struct.unpack_from("<Q", data, 0)
    o, size = 8, len(data)
    unpack = struct.Struct("<Q").unpack_from
    for i in range(n):
        if o + 51 > size:
            raise fail(path, f"truncated points3D.bin: it declares {n} points but ends after {i}")
        (track,) = unpack(data, o + 43)
        o += 51 + 8 * track
        if o > size:
            raise fail(path, f"truncated points3D.bin: it declares {n} points but ends inside point {i + 1}")
    if o != size:
        raise fail(path, f"points3D.bin declares {n} points but holds {size - o} more bytes: "
                         "the count understates the data")
