"""What every reader shares: the raw result, class filter, NaN policy, checks.

A format reader returns a :class:`RawCloud` (global float64 coordinates plus
whatever attributes the file holds); :func:`finish` turns it into the
:class:`~towerskel.core.cloud.PointCloud` every stage sees:

1. class filter (``classes=[15]``): keep the points whose classification code
   is listed; an empty result names the classes the file does hold;
2. NaN/inf policy: points with any non-finite coordinate are *dropped* and
   counted in ``PointCloud.dropped_nonfinite``; a file with no finite point
   at all is refused; points beyond :data:`MAX_COORDINATE` are dropped with a
   warning (a file with nothing else is refused);
3. at least :data:`MIN_POINTS` points must remain;
4. optional ``max_points``: a deterministic (seed 0) random subset, in file order;
5. local offset: ``PointCloud.from_global`` (whole-metre minimum corner when
   the cloud lies farther than 1 km from the origin).
"""

from __future__ import annotations

import errno
import dataclasses
import os
from dataclasses import dataclass

import numpy as np

from ..cloud import PointCloud, choose_offset
from ..errors import InputFileError

#: Fewer points than this cannot make a lattice worth computing.
MIN_POINTS = 5
#: Points with a coordinate beyond this (metres) are not on Earth (projected grids and Earth-centred
#: coordinates stay within 10^7 m): dropped, counted and said, like NaN points.
MAX_COORDINATE = 1e8


@dataclass
class RawCloud:
    xyz: np.ndarray  # (N, 3) float64, global coordinates as stored in the file
    colors: np.ndarray | None = None  # (N, 3) uint8
    intensity: np.ndarray | None = None  # (N,)
    classification: np.ndarray | None = None  # (N,) uint8
    crs: str | None = None
    float32_coords: bool = False  # the file stores x, y, z in single (or half) precision
    unit: str | None = None  # the length unit the file's CRS declares (towerskel.core.units key; None: metres)


def fail(path, message: str) -> InputFileError:
    """An InputFileError for ``path`` (caller raises it)."""
    return InputFileError(message, path)


def check_file(path) -> None:
    """Refuse a missing, unreadable, empty or special (pipe, device) file with a clear message."""
    import stat

    p = os.fspath(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise fail(p, "symbolic link loop: the path never reaches a file") from None
        if os.path.islink(p):
            raise fail(p, "broken symbolic link: the file it points to was not found") from None
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            raise fail(p, "file not found") from None
        raise fail(p, f"cannot read file: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        return
    if not stat.S_ISREG(st.st_mode):
        kind = ("a named pipe (FIFO)" if stat.S_ISFIFO(st.st_mode) else
                "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "a special file")
        raise fail(p, f"is {kind}, not a regular file: give a point cloud file")
    try:
        size = os.path.getsize(p)
    except OSError as exc:
        raise fail(p, f"cannot read file: {exc.strerror or exc}") from None
    if size == 0:
        raise fail(p, "file is empty (0 bytes)")
    if not os.access(p, os.R_OK):
        raise fail(p, "file is not readable (permission denied)")


def _classes_present(codes: np.ndarray, counts: np.ndarray | None = None) -> str:
    """"2 (10 pts), 6 (3 pts)": the codes present (with ``counts``: the codes and their point counts)."""
    if counts is None:
        vals, counts = np.unique(codes, return_counts=True)
    else:
        vals, counts = np.asarray(codes), np.asarray(counts)
    shown = ", ".join(f"{int(v)} ({int(c)} pts)" for v, c in zip(vals[:20], counts[:20]))
    return shown + (", ..." if len(vals) > 20 else "") if len(vals) else "none"


def _subset(raw: RawCloud, keep: np.ndarray) -> RawCloud:
    pick = lambda a: None if a is None else a[keep]  # noqa: E731
    return RawCloud(raw.xyz[keep], pick(raw.colors), pick(raw.intensity), pick(raw.classification), raw.crs,
                    raw.float32_coords, raw.unit)


def finish(path, raw: RawCloud, classes=None, max_points: int | None = None,
           min_points: int = MIN_POINTS, units: str | None = None) -> PointCloud:
    """Apply the unit, class filter, NaN policy and size checks; return the PointCloud."""
    p = os.fspath(path)
    unit, factor, unit_notes = length_unit(units, raw.unit)
    if factor != 1.0:
        raw = dataclasses.replace(raw, xyz=raw.xyz * factor)
    xyz = raw.xyz
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise fail(p, f"internal: reader produced coordinates of shape {xyz.shape}")
    n_file = len(xyz)
    if n_file == 0:
        raise fail(p, "file holds no points")

    if classes is not None:
        wanted = np.unique(np.asarray(list(np.atleast_1d(classes)), dtype=np.int64))
        if raw.classification is None:
            raise no_classification(p, wanted)
        keep = np.isin(raw.classification, wanted)
        n_keep = int(keep.sum())
        if n_keep == 0:
            raise no_class_points(p, wanted, _classes_present(raw.classification))
        if n_keep < n_file:
            raw = _subset(raw, keep)
        xyz = raw.xyz

    # NaN/inf: min and max propagate them, so a finite bounding box means every point is finite
    lo, hi = _bounds(xyz)
    dropped = 0
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        finite = np.isfinite(xyz).all(axis=1)
        n_finite = int(finite.sum())
        dropped = len(xyz) - n_finite
        if n_finite == 0:
            raise all_nonfinite(p, len(xyz))
        raw = _subset(raw, finite)
        lo, hi = _bounds(raw.xyz)

    far = 0
    if np.abs(lo).max() > MAX_COORDINATE or np.abs(hi).max() > MAX_COORDINATE:
        near = (np.abs(raw.xyz) <= MAX_COORDINATE).all(axis=1)
        far = len(raw.xyz) - int(near.sum())
        if far == len(raw.xyz):
            raise all_far(p)
        raw = _subset(raw, near)
        lo, hi = _bounds(raw.xyz)
    n = len(raw.xyz)
    if n < min_points:
        raise too_few(p, n, dropped, min_points)

    if max_points is not None and n > max_points:
        if max_points < min_points:
            raise fail(p, f"max_points={max_points} is below the minimum of {min_points} points")
        idx = np.sort(np.random.default_rng(0).choice(n, size=int(max_points), replace=False))
        raw = _subset(raw, idx)
        lo, hi = _bounds(raw.xyz)

    # same offset rule as PointCloud.from_global, computed from the bounds already known,
    # subtracted in place (the reader's array is ours): one pass less over millions of points
    xyz = raw.xyz
    if xyz.dtype != np.float64 or not xyz.flags.c_contiguous or not xyz.flags.owndata:
        xyz = np.array(xyz, dtype=np.float64, order="C")
    offset = choose_offset(np.stack([lo, hi]))
    if offset.any():
        xyz -= offset
    return PointCloud(
        xyz=xyz,
        offset=offset,
        source=p,
        colors=raw.colors,
        intensity=raw.intensity,
        classification=raw.classification,
        dropped_nonfinite=dropped,
        crs=raw.crs,
        warnings=unit_notes + _precision_warnings(raw.float32_coords, lo, hi) + far_warnings(far),
        source_unit=unit,
    )


def length_unit(units: str | None, declared: str | None) -> tuple[str | None, float, list[str]]:
    """(unit, metres per unit, the note for the report) of a cloud: ``units`` as given, else what the file's
    CRS declares (see ``towerskel.core.units``); (None, 1.0, []) for metres."""
    from ..units import UNITS, check_units, long_name

    given = check_units(units)
    unit = given if given is not None else declared
    if unit in (None, "m"):
        return None, 1.0, []
    why = "as given" if given is not None else "the file's CRS says so"
    return unit, UNITS[unit], [f"coordinates in {long_name(unit)} ({why}): scaled to metres (x {UNITS[unit]:.10g}); "
                               "every output is in metres"]


# the reader's words for what it drops and refuses (also said by ``towerskel.core.stream``)
def no_classification(path, wanted) -> InputFileError:
    return fail(path, f"a class filter ({', '.join(map(str, wanted))}) was given but the file has no classification")


def no_class_points(path, wanted, present: str) -> InputFileError:
    return fail(path, f"no points of class {', '.join(map(str, wanted))} (classes in file: {present})")


def all_nonfinite(path, n: int) -> InputFileError:
    return fail(path, f"all {n} points have NaN or infinite coordinates")


def all_far(path) -> InputFileError:
    return fail(path, f"every point has a coordinate beyond ±{MAX_COORDINATE:.0e} m: not a point cloud on Earth "
                      "(wrong units or a corrupt file?)")


def too_few(path, n: int, dropped: int, min_points: int) -> InputFileError:
    extra = f" ({dropped} NaN/inf points dropped)" if dropped else ""
    return fail(path, f"only {n} point{'s' if n != 1 else ''}{extra}; at least {min_points} are needed")


def far_warnings(far: int) -> list[str]:
    return ([f"{far} point{'s' if far != 1 else ''} with a coordinate beyond ±{MAX_COORDINATE:.0e} m dropped "
             "(not on Earth: a corrupt value or wrong units)"] if far else [])


def _precision_warnings(float32_coords: bool, lo, hi) -> list[str]:
    """A note when single-precision coordinates are rounded coarser than a millimetre in the file."""
    if not float32_coords:
        return []
    reach = float(np.max(np.abs(np.stack([lo, hi]))))
    if not reach > 0:
        return []
    step = 2.0 ** (np.floor(np.log2(reach)) - 23)  # spacing of float32 values just below ``reach``
    if step <= 1e-3:
        return []
    return [f"coordinates are stored as 32-bit floats: at {reach:,.0f} m they are rounded to {step * 1000:.0f} mm "
            "steps in the file (store double precision, or coordinates in a local frame)"]


def _bounds(xyz: np.ndarray):
    """Per-axis min and max (NaN propagates) in one contiguous pass each.

    ``xyz.min(axis=0)`` runs an inner loop of length 3; folding 1024 rows
    into one row of 3072 values gives long inner loops (about 3x faster).
    """
    n = len(xyz)
    fold = 1024
    k = (n // fold) * fold
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    if k and xyz.flags.c_contiguous:
        a = xyz[:k].reshape(-1, 3 * fold)
        lo = a.min(axis=0).reshape(fold, 3).min(axis=0)
        hi = a.max(axis=0).reshape(fold, 3).max(axis=0)
    else:
        k = 0
    if k < n:
        lo = np.minimum(lo, np.array([xyz[k:, c].min() for c in range(3)]))
        hi = np.maximum(hi, np.array([xyz[k:, c].max() for c in range(3)]))
    return lo, hi


def colors_to_uint8(r, g, b) -> np.ndarray:
    """Stack colour channels into (N, 3) uint8, rescaling 16-bit or 0..1 float data."""
    c = np.stack([np.asarray(r), np.asarray(g), np.asarray(b)], axis=1)
    if c.dtype == np.uint8:
        return np.ascontiguousarray(c)
    if np.issubdtype(c.dtype, np.floating):
        finite = c[np.isfinite(c)]
        hi = float(finite.max()) if finite.size else 0.0
        scale = 255.0 if hi <= 1.0 else (255.0 / 65535.0 if hi > 255 else 1.0)
        return np.clip(np.rint(np.nan_to_num(c) * scale), 0, 255).astype(np.uint8)
    c = c.astype(np.int64)
    hi = int(c.max()) if c.size else 0
    if hi > 255:  # 16-bit colour (LAS, ushort PLY)
        c = c >> 8
    return np.clip(c, 0, 255).astype(np.uint8)
