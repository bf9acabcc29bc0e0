"""``read_cloud``: pick the reader from the extension or the folder layout."""

from __future__ import annotations

import os
from pathlib import Path

from ..cloud import PointCloud
from ..errors import InputFileError
from .common import MIN_POINTS, check_file, fail, finish

#: extension -> format name (what the user sees in messages and the README)
SUPPORTED_EXTENSIONS = {
    ".ply": "PLY (ascii / binary)",
    ".las": "LAS",
    ".laz": "LAZ",
    ".xyz": "text x y z",
    ".txt": "text x y z",
    ".csv": "text x,y,z",
    ".pts": "text x y z",
    ".npy": "NumPy N x 3",
}
#: besides files: a COLMAP model folder (points3D.bin/.txt) or workspace (sparse/0, dense/fused.ply)
COLMAP_FOLDER = "COLMAP model or workspace folder"


def supported_formats_text() -> str:
    return ", ".join(SUPPORTED_EXTENSIONS) + f", or a {COLMAP_FOLDER}"


def _reader_for(path: Path):
    from . import colmap, las, ply, xyz

    if path.is_dir():
        return colmap.read_colmap
    if path.name.lower() in ("points3d.bin", "points3d.txt"):
        return lambda p: colmap.read_model(Path(p).parent)
    ext = path.suffix.lower()
    return {
        ".ply": ply.read_ply,
        ".las": las.read_las,
        ".laz": las.read_las,
        ".xyz": xyz.read_xyz,
        ".txt": xyz.read_xyz,
        ".csv": xyz.read_xyz,
        ".pts": xyz.read_xyz,
        ".npy": xyz.read_npy,
    }.get(ext)


def probe_cloud(path: str | os.PathLike) -> None:
    """Refuse, before any work is done, a cloud file that :func:`read_cloud` would refuse on its name or its
    header (missing, unreadable, of an unknown type, a PLY or LAS/LAZ header that is not one): reads the
    header only, never the points.  A file that passes may still be refused by :func:`read_cloud` for what
    its points hold (too few, all far, truncated data)."""
    p = Path(os.fspath(path)).expanduser()
    check_file(p)
    if p.is_dir():
        return
    if _reader_for(p) is None:
        raise fail(p, f"unknown file type '{p.suffix or '(none)'}': supported are {supported_formats_text()}")
    ext = p.suffix.lower()
    if ext == ".ply":
        from .ply import MAX_HEADER_BYTES, parse_header

        try:
            with open(p, "rb") as f:
                head = f.read(MAX_HEADER_BYTES)
        except OSError as exc:
            raise fail(p, f"cannot read file: {exc.strerror or exc}") from None
        parse_header(p, head)
    elif ext in (".las", ".laz"):
        from .las import open_header

        open_header(os.fspath(p))


def read_cloud(path: str | os.PathLike, classes=None, max_points: int | None = None,
               min_points: int = MIN_POINTS, units: str | None = None, mapped: bool = False) -> PointCloud:
    """Read a point cloud file (or COLMAP folder) into a :class:`PointCloud`.

    ``classes``: keep only points whose classification code is listed (LAS/LAZ,
    or a PLY with a ``classification`` property).  Points with NaN/inf
    coordinates are dropped and counted in ``dropped_nonfinite``.
    ``max_points``: keep a deterministic random subset of at most that many.
    ``min_points``: refuse clouds with fewer points (default 5).
    ``units``: the coordinates' length unit (``towerskel.core.units.UNITS``: m, cm, mm, ft, us-ft, in),
    scaled to metres; None: what a LAS/LAZ file's CRS declares, else metres.
    ``mapped``: a binary PLY of ``double x, y, z`` (what TowerSkel writes) is mapped from the file copy-on-write,
    not read into new memory (for a caller that only reads the points while the file stays as it is: the
    comparison of run folders).
    Every problem is an :class:`InputFileError` naming the file.
    """
    from ..units import check_units

    check_units(units)  # a bad unit is the caller's mistake, said before the file is read
    p = Path(os.fspath(path)).expanduser()
    check_file(p)
    reader = _reader_for(p)
    if reader is None:
        ext = p.suffix or "(none)"
        raise fail(p, f"unknown file type '{ext}': supported are {supported_formats_text()}")
    try:
        raw = reader(p, mapped=True) if mapped and p.suffix.lower() == ".ply" and not p.is_dir() else reader(p)
        return finish(p, raw, classes=classes, max_points=max_points, min_points=min_points, units=units)
    except InputFileError:
        raise
    except MemoryError:
        raise fail(p, "not enough memory to read this cloud (try max_points or a smaller file)") from None
    except Exception as exc:  # anything unexpected from numpy/laspy/pycolmap: one line, with the file
        text = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise fail(p, f"cannot read the file ({type(exc).__name__}: {text})") from None
