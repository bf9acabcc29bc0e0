"""Cloud files read block by block, never whole: the reading half of ``towerskel.core.stream``.

:func:`open_chunked` returns a :class:`ChunkedFile` whose :meth:`~ChunkedFile.blocks` yields
:class:`~.common.RawCloud` blocks of at most ``chunk_points`` points, in file order, with the same
float64 coordinates (and classification codes) the whole-file reader gives:

* **LAS / LAZ**: laspy's chunk iterator (``X * scale + offset`` per block, as for the whole file);
* **binary PLY** whose elements have fixed-size rows (the usual ``vertex`` file): the vertex rows
  are read block by block with ``readinto`` at their byte offset;
* **.npy** (N x 3 or wider, not structured): rows read block by block at the data offset;
* **text** (.xyz .txt .csv .pts): the layout is found as the whole-file reader finds it, then the
  file is parsed in blocks of whole lines (about ``chunk_points`` lines each).

Files are not memory-mapped: mapped pages count in the process's resident memory, and the point of
reading in blocks is that memory does not grow with the file.  Any other file (ascii PLY, a PLY
with list properties before its vertices or a size that does not match its header, a structured
.npy, COLMAP folders) gives ``None``: the caller reads it whole, which also words every problem of a
damaged file.
"""

from __future__ import annotations

import io
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from .common import RawCloud, fail, float_bits

#: Points per block: 24 MB of float64 coordinates, large enough that per-block overheads vanish.
CHUNK_POINTS = 1 << 20
#: Bytes of text parsed per block, per point of ``chunk_points`` (a line of x y z is about 30).
TEXT_BYTES_PER_POINT = 32


@dataclass
class ChunkedFile:
    """A cloud file that can be read block by block (any number of times)."""

    path: str
    kind: str  # "las", "ply", "npy", "text"
    declared_points: int | None  # what the header says (None: text, counted while reading)
    crs: str | None
    float_bits: int  # mantissa bits of the file's float coordinates narrower than double (0: not)
    has_classification: bool
    _blocks: Callable[[], Iterator[RawCloud]]
    unit: str | None = None  # the length unit the file's CRS declares (None: metres)

    def blocks(self) -> Iterator[RawCloud]:
        """The points in file order, in blocks (global coordinates, float64)."""
        return self._blocks()


def declared_points(path) -> int | None:
    """The point count a cloud file declares (header, array shape, or an estimate from a text file's
    size at 30 bytes per line), or None when it cannot be read in blocks."""
    try:
        cf = open_chunked(path)
    except Exception:  # a damaged file: the whole-file reader will say what is wrong
        return None
    if cf is None:
        return None
    if cf.declared_points is None:
        return os.path.getsize(cf.path) // 30
    return cf.declared_points


def open_chunked(path, chunk_points: int = CHUNK_POINTS) -> ChunkedFile | None:
    """A :class:`ChunkedFile` for ``path``, or None when its format is read whole (see the module doc)."""
    from .common import check_file

    p = Path(os.fspath(path))
    check_file(p)  # never open a pipe or a device (it would block), say what an empty or missing file is
    if p.is_dir():
        return None
    ext = p.suffix.lower()
    n = max(int(chunk_points), 1)
    if ext in (".las", ".laz"):
        return _las(os.fspath(p), n)
    if ext == ".ply":
        return _ply(os.fspath(p), n)
    if ext == ".npy":
        return _npy(os.fspath(p), n)
    if ext in (".xyz", ".txt", ".csv", ".pts"):
        return _text(os.fspath(p), n * TEXT_BYTES_PER_POINT)
    return None


# ------------------------------------------------------------------ LAS ----

def _las(p: str, n: int) -> ChunkedFile:
    import laspy

    from .las import _crs, crs_unit, is_lazrs_panic, open_header, points_error, short_error

    header, layout = open_header(p)
    declared = int(header.point_count)
    has_cls = "classification" in set(header.point_format.dimension_names)

    def blocks():
        got = 0
        try:
            with laspy.open(p) as reader:
                for pts in reader.chunk_iterator(n):
                    xyz = np.empty((len(pts), 3), dtype=np.float64)
                    xyz[:, 0], xyz[:, 1], xyz[:, 2] = pts.x, pts.y, pts.z
                    cls = np.asarray(pts.classification).astype(np.uint8) if has_cls else None
                    got += len(xyz)
                    yield RawCloud(xyz=xyz, classification=cls)
        except GeneratorExit:
            raise
        except BaseException as exc:
            if not (isinstance(exc, Exception) or is_lazrs_panic(exc)):
                raise
            raise points_error(p, exc, declared, layout) from None
        if got < declared:
            raise short_error(p, declared, got)

    return ChunkedFile(p, "las", declared, _crs(header), 0, has_cls, blocks, crs_unit(header))


# ------------------------------------------------------------------ PLY ----

def _ply(p: str, n: int) -> ChunkedFile | None:
    from .ply import FORMATS, MAX_HEADER_BYTES, _fixed_dtype, _raw_from_fields, parse_header

    size = os.path.getsize(p)
    with open(p, "rb") as f:
        head = f.read(min(size, MAX_HEADER_BYTES))
    if b"end_header" not in head:
        return None
    hdr = parse_header(p, head)
    order = FORMATS[hdr.fmt]
    if order is None or any(el.has_lists for el in hdr.elements):
        return None
    pos, start, vertex = hdr.data_start, None, None
    for el in hdr.elements:
        dt = _fixed_dtype(el, order)
        if el.name == "vertex" and vertex is None:
            start, vertex = pos, (el, dt)
        pos += el.count * dt.itemsize
    if vertex is None or not 0 <= size - pos < max(vertex[1].itemsize, 1):
        return None  # no vertices, or the size does not match the header: the whole-file reader says why
    el, dt = vertex
    names = [q.name for q in el.props]
    key = {q.name: f"__p{k}" for k, q in enumerate(el.props)}
    probe = _raw_from_fields(p, lambda name: np.zeros(0, dt)[key[name]], names)

    def blocks():
        with open(p, "rb") as f:
            f.seek(start)
            buf = np.empty(min(n, el.count), dtype=dt)
            for s in range(0, el.count, n):
                rows = buf[: min(n, el.count - s)]
                view = memoryview(rows).cast("B")
                if f.readinto(view) != len(view):
                    raise fail(p, f"truncated PLY: the file ends inside the vertex element (row {s})")
                yield _raw_from_fields(p, lambda name: rows[key[name]], names)

    has_cls = probe.classification is not None or probe.class_problem is not None
    return ChunkedFile(p, "ply", int(el.count), None, probe.float_bits, has_cls, blocks)


# ------------------------------------------------------------------ npy ----

def _npy(p: str, n: int) -> ChunkedFile | None:
    with open(p, "rb") as f:
        try:
            version = np.lib.format.read_magic(f)
            shape, fortran, dtype = np.lib.format._read_array_header(f, version)
        except Exception:
            return None
        start = f.tell()
    if (dtype.names or dtype.hasobject or fortran or len(shape) != 2 or shape[1] < 3
            or not (np.issubdtype(dtype, np.number) or dtype == bool) or np.issubdtype(dtype, np.complexfloating)):
        return None
    from .xyz import check_npy_shape

    check_npy_shape(p, shape)  # a transposed array: the whole reader's words
    rows, cols = int(shape[0]), int(shape[1])
    if os.path.getsize(p) < start + rows * cols * dtype.itemsize:
        return None
    bits = float_bits(dtype)

    def blocks():
        with open(p, "rb") as f:
            f.seek(start)
            buf = np.empty((min(n, rows), cols), dtype=dtype)
            for s in range(0, rows, n):
                part = buf[: min(n, rows - s)]
                view = memoryview(part).cast("B")
                if f.readinto(view) != len(view):
                    raise fail(p, f"truncated .npy: the file ends at row {s}")
                yield RawCloud(xyz=np.array(part[:, :3], dtype=np.float64), float_bits=bits)

    return ChunkedFile(p, "npy", rows, None, bits, False, blocks)


# ----------------------------------------------------------------- text ----

def _text(p: str, block_bytes: int) -> ChunkedFile:
    from .xyz import _COMMENTS, BOM, _first_bad_line, check_count, rows_to_raw, text_layout

    layout = text_layout(p)

    def blocks():
        rows = [0]
        with open(p, "rb") as f:
            if layout.bom:
                f.read(len(BOM))
            for _ in range(layout.skip):
                f.readline()
            rest = b""
            while True:
                data = f.read(block_bytes)
                if not data:
                    break
                data = rest + data
                cut = data.rfind(b"\n") + 1
                if cut == 0:
                    rest = data
                    continue
                rest = data[cut:]
                yield from _parse(data[:cut], rows)
            if rest.strip():
                yield from _parse(rest, rows)
        check_count(p, layout, rows[0])

    def _parse(chunk: bytes, rows: list):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # a block of comment lines holds no data
                table = np.loadtxt(io.StringIO(chunk.decode("latin-1")), delimiter=layout.delim,
                                   usecols=layout.use, comments=_COMMENTS, dtype=np.float64, ndmin=2)
        except ValueError:
            raise fail(p, _first_bad_line(p, layout.skip, layout.delim, layout.use)) from None
        rows[0] += len(table)
        if len(table):
            yield rows_to_raw(table, layout)

    return ChunkedFile(p, "text", None, None, 0, False, blocks)
