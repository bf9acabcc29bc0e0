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
#: A cloud all of whose points lie closer together than this (metres, on every axis) is refused.
MIN_EXTENT = 1e-3


@dataclass
class RawCloud:
    xyz: np.ndarray  # (N, 3) float64, global coordinates as stored in the file
    colors: np.ndarray | None = None  # (N, 3) uint8
    intensity: np.ndarray | None = None  # (N,)
    classification: np.ndarray | None = None  # (N,) uint8
    crs: str | None = None
    float_bits: int = 0  # the file stores x, y, z as floats of this many mantissa bits (23 single, 10 half; 0: not)
    unit: str | None = None  # the length unit the file's CRS declares (towerskel.core.units key; None: metres)
    class_problem: str | None = None  # why the file's classification was left out (values that are not codes)
    mapped: bool = False  # xyz is the file's bytes mapped copy-on-write (private: ours to change in place)


def class_codes(path, values, name: str = "classification"):
    """(uint8 codes, None) of a classification column, or (None, the problem) when it holds values that are
    not class codes 0-255 (a float property of 271 would wrap to 15)."""
    v = np.asarray(values)
    if v.dtype == np.uint8 or not len(v):
        return v.astype(np.uint8, copy=False), None
    if v.dtype.kind == "b":
        return v.astype(np.uint8), None
    ok = (v >= 0) & (v <= 255)
    if v.dtype.kind == "f":
        ok &= v == np.floor(v)  # NaN fails every comparison
    if ok.all():
        return v.astype(np.uint8), None
    bad = v[np.flatnonzero(~ok)[0]]
    return None, f"its '{name}' values are not class codes 0-255 (e.g. {bad:g})"


def fail(path, message: str) -> InputFileError:
    """An InputFileError for ``path`` (caller raises it)."""
    return InputFileError(message, path)


def shown(text, limit: int = 20) -> str:
    """A piece of a file quoted in a message: at most ``limit`` characters, control characters (a vertical tab,
    a carriage return: line breaks to a terminal) written as escapes, so the message stays one line."""
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    text = str(text)[:limit]
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


def name_too_long(path) -> str | None:
    """What is too long about ``path`` (a name beyond the file system's limit), or None."""
    p = os.fspath(path)
    limit = _name_max(os.path.dirname(p) or ".")
    for part in p.replace("\\", "/").split("/"):
        n = len(os.fsencode(part))
        if n > limit:
            return f"a name in the path is {n} bytes long, more than the {limit} the file system allows"
    return None


def _name_max(folder: str) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):  # no such folder (yet), or Windows
        return 255


def check_file(path, what: str = "a point cloud file", folder_ok: bool = True, missing: str = "file not found",
               empty_ok: bool = False) -> None:
    """Refuse, before anything opens it, a missing, unreadable, empty or special file (a pipe would block
    the reader, a device never ends, a kernel pseudo-file has no size), with one line naming the file.

    ``what``: what the caller expects (said when the path is something else); ``folder_ok``: a folder is
    accepted (a COLMAP workspace) or refused; ``missing``: the words for a path that does not exist;
    ``empty_ok``: an empty file is left to the reader (whose format may say what it lacks)."""
    import stat

    p = os.fspath(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise fail(p, "symbolic link loop: the path never reaches a file") from None
        if exc.errno == errno.ENAMETOOLONG:
            raise fail(p, f"file name too long: {name_too_long(p) or exc.strerror}") from None
        if os.path.islink(p):
            raise fail(p, "broken symbolic link: the file it points to was not found") from None
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            raise fail(p, missing) from None
        raise fail(p, f"cannot read file: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        if folder_ok:
            return
        raise fail(p, f"is a folder, not {what}")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a named pipe (FIFO)" if stat.S_ISFIFO(st.st_mode) else
                "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "a special file")
        raise fail(p, f"is {kind}, not a regular file: give {what}")
    if not os.access(p, os.R_OK):
        raise fail(p, "file is not readable (permission denied)")
    if st.st_size == 0:
        if _holds_data(p):  # /proc, /sys: size 0, content made when read
            target = os.path.realpath(p)
            raise fail(p, f"is a pseudo-file of the operating system ({target}: its size is not known, it is made "
                          f"as it is read), not {what}")
        if not empty_ok:
            raise fail(p, "file is empty (0 bytes)")


def _holds_data(p: str) -> bool:
    """A regular file whose size is 0 but which gives bytes when read (a kernel pseudo-file)."""
    try:
        with open(p, "rb") as fh:
            return bool(fh.read(1))
    except OSError:
        return False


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
    return dataclasses.replace(raw, xyz=raw.xyz[keep], colors=pick(raw.colors), intensity=pick(raw.intensity),
                               classification=pick(raw.classification))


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
            raise no_classification(p, wanted, raw.class_problem)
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
    check_extent(p, n, lo, hi)

    if max_points is not None and n > max_points:
        if max_points < min_points:
            raise fail(p, f"max_points={max_points} is below the minimum of {min_points} points")
        idx = np.sort(np.random.default_rng(0).choice(n, size=int(max_points), replace=False))
        raw = _subset(raw, idx)
        lo, hi = _bounds(raw.xyz)

    # same offset rule as PointCloud.from_global, computed from the bounds already known,
    # subtracted in place (the reader's array is ours): one pass less over millions of points
    xyz = raw.xyz
    if xyz.dtype != np.float64 or not xyz.flags.c_contiguous or not (xyz.flags.owndata or raw.mapped):
        xyz = np.array(xyz, dtype=np.float64, order="C")
    offset = choose_offset(np.stack([lo, hi]))
    if offset.any():
        xyz -= offset
    cloud = PointCloud(
        xyz=xyz,
        offset=offset,
        source=p,
        colors=raw.colors,
        intensity=raw.intensity,
        classification=raw.classification,
        dropped_nonfinite=dropped,
        crs=raw.crs,
        warnings=(unit_notes + _precision_warnings(raw.float_bits, lo, hi) + far_warnings(far)
                  + class_warnings(raw.class_problem)),
        source_unit=unit,
    )
    # the local bounds from the file's: x - offset rounds monotonically in x, so min(x - offset) is
    # exactly min(x) - offset (the automatic choice and the voxel grid need no pass of their own)
    cloud.know_bounds(np.asarray(lo, dtype=np.float64) - offset, np.asarray(hi, dtype=np.float64) - offset)
    return cloud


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
def no_classification(path, wanted, problem: str | None = None) -> InputFileError:
    if problem:
        return fail(path, f"a class filter ({', '.join(map(str, wanted))}) was given but {problem}: the classes "
                          "cannot be told apart")
    return fail(path, f"a class filter ({', '.join(map(str, wanted))}) was given but the file has no classification")


def class_warnings(problem: str | None) -> list[str]:
    return [f"the classification is left out: {problem}"] if problem else []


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


def check_extent(path, n: int, lo, hi) -> None:
    """Refuse a cloud whose points all lie within :data:`MIN_EXTENT` of each other: nothing to skeletonize,
    and the neighbour searches of the automatic parameters would meet every point at once (60 k identical
    points took 7 GB there)."""
    size = np.asarray(hi, dtype=np.float64) - np.asarray(lo, dtype=np.float64)
    if float(size.max()) < MIN_EXTENT:
        what = "at one place" if not size.any() else f"within {size.max():.3g} m ({' x '.join(f'{v:.3g}' for v in size)} m)"
        raise fail(path, f"all {n:,} points lie {what}: nothing to build a lattice from (identical points, "
                         "or coordinates scaled to nothing)")


def far_warnings(far: int) -> list[str]:
    return ([f"{far} point{'s' if far != 1 else ''} with a coordinate beyond ±{MAX_COORDINATE:.0e} m dropped "
             "(not on Earth: a corrupt value or wrong units)"] if far else [])


def float_bits(dtype) -> int:
    """The mantissa bits of a floating-point coordinate type narrower than double (23, 10), else 0."""
    dtype = np.dtype(dtype)
    return int(np.finfo(dtype).nmant) if dtype.kind == "f" and dtype.itemsize < 8 else 0


def _precision_warnings(bits: int, lo, hi) -> list[str]:
    """A note when single- or half-precision coordinates are rounded coarser than a millimetre in the file."""
    if not bits:
        return []
    reach = float(np.max(np.abs(np.stack([lo, hi]))))
    if not reach > 0:
        return []
    step = 2.0 ** (np.floor(np.log2(reach)) - bits)  # spacing of the file's floats just below ``reach``
    if step <= 1e-3:
        return []
    kind = {23: "32-bit", 10: "16-bit"}.get(bits, f"{bits + 1}-bit-mantissa")
    return [f"coordinates are stored as {kind} floats: at {reach:,.0f} m they are rounded to {step * 1000:.0f} mm "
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
