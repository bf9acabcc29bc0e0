"""PLY reader: ascii, binary little and big endian.

Only the ``vertex`` element is kept: ``x y z`` of any PLY scalar type (read as
float64), ``red green blue`` (uint8; 16-bit or 0..1 float colours rescaled),
``intensity`` / ``scalar_intensity`` and ``classification`` /
``scalar_classification`` when present, in any property order.  Other
elements (faces, edges, ...) are skipped, before or after the vertices,
including their list properties.  Binary data are read with one structured
``np.frombuffer``; ascii with one ``np.fromstring`` over the vertex block.
The usual big file (binary, native byte order, only ``double x y z``) is
read straight into the float64 array the pipeline uses, with no other copy.
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputFileError
from .common import RawCloud, class_codes, colors_to_uint8, fail, float_bits, shown

SCALAR_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
MAX_HEADER_BYTES = 1 << 20

_INTENSITY_NAMES = ("intensity", "scalar_intensity", "scalar_intensities")
_CLASS_NAMES = ("classification", "scalar_classification", "class", "label")
_COLOR_NAMES = (("red", "green", "blue"), ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue"))


@dataclass
class Prop:
    name: str
    dtype: str  # numpy type code without byte order ("f4")
    count_dtype: str | None = None  # set for list properties


@dataclass
class Element:
    name: str
    count: int
    props: list = field(default_factory=list)

    @property
    def has_lists(self) -> bool:
        return any(p.count_dtype for p in self.props)


@dataclass
class Header:
    fmt: str
    elements: list
    data_start: int  # byte offset of the first data byte
    n_lines: int  # header lines (for ascii line numbers)


#: The header's last line: ``end_header`` on a line of its own (a comment may mention the word).
END_HEADER = re.compile(rb"(?:^|\n)end_header[ \t]*\r?\n")
_END_HEADER_AT_END = re.compile(rb"(?:^|\n)end_header[ \t]*\r?$")


def parse_header(path, blob: bytes) -> Header:
    if not blob.startswith(b"ply"):
        raise fail(path, "not a PLY file (it does not start with 'ply')")
    m = END_HEADER.search(blob[:MAX_HEADER_BYTES])
    if m is None:
        m = _END_HEADER_AT_END.search(blob[:MAX_HEADER_BYTES])
        if m is None or m.end() != len(blob):
            raise fail(path, "malformed PLY header: no 'end_header' line")
    try:
        text = blob[: m.start() + 1].decode("ascii")  # through the newline before end_header
    except UnicodeDecodeError:
        raise fail(path, "malformed PLY header: non-ASCII bytes before 'end_header'") from None
    lines = text.replace("\r", "").split("\n")
    fmt = None
    elements: list[Element] = []
    for lineno, line in enumerate(lines[1:], start=2):
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        key = words[0]
        if key == "format":
            if len(words) < 2 or words[1] not in FORMATS:
                raise fail(path, f"malformed PLY header: unknown format on line {lineno}: '{line.strip()}' "
                                 f"(expected one of {', '.join(FORMATS)})")
            fmt = words[1]
        elif key == "element":
            if len(words) != 3 or not re.fullmatch(r"\d+", words[2]):
                raise fail(path, f"malformed PLY header: bad element line {lineno}: '{line.strip()}'")
            elements.append(Element(words[1], int(words[2])))
        elif key == "property":
            if not elements:
                raise fail(path, f"malformed PLY header: property before any element on line {lineno}")
            if len(words) == 5 and words[1] == "list":
                ct, it = SCALAR_TYPES.get(words[2]), SCALAR_TYPES.get(words[3])
                if ct is None or it is None or ct[0] == "f":
                    raise fail(path, f"malformed PLY header: bad list property on line {lineno}: '{line.strip()}'")
                elements[-1].props.append(Prop(words[4], it, ct))
            elif len(words) == 3 and words[1] in SCALAR_TYPES:
                if any(q.name == words[2] for q in elements[-1].props):
                    raise fail(path, f"malformed PLY header: property '{words[2]}' of element '{elements[-1].name}' "
                                     f"is declared twice (line {lineno}): which one holds the data is ambiguous")
                elements[-1].props.append(Prop(words[2], SCALAR_TYPES[words[1]]))
            else:
                raise fail(path, f"malformed PLY header: bad property on line {lineno}: '{line.strip()}'")
        else:
            raise fail(path, f"malformed PLY header: unexpected line {lineno}: '{shown(line.strip(), 60)}'")
    if fmt is None:
        raise fail(path, "malformed PLY header: no 'format' line")
    return Header(fmt, elements, m.end(), len(lines) + 1)


def _find(names, wanted):
    low = {n.lower(): n for n in names}
    for w in wanted:
        if w in low:
            return low[w]
    return None


def _raw_from_fields(path, get, names) -> RawCloud:
    """Build the RawCloud from per-property column access ``get(name)``."""
    xyz_names = [_find(names, (a,)) for a in ("x", "y", "z")]
    if None in xyz_names:
        raise fail(path, f"PLY vertex element has no x, y, z properties (it has: {', '.join(names)})")
    xyz = np.empty((len(get(xyz_names[0])), 3), dtype=np.float64)
    bits = 0
    for k, n in enumerate(xyz_names):
        col = np.asarray(get(n))
        bits = max(bits, float_bits(col.dtype))
        xyz[:, k] = col
    colors = None
    for trio in _COLOR_NAMES:
        found = [_find(names, (c,)) for c in trio]
        if None not in found:
            colors = colors_to_uint8(*(get(n) for n in found))
            break
    inten = _find(names, _INTENSITY_NAMES)
    cls = _find(names, _CLASS_NAMES)
    codes, problem = (None, None) if cls is None else class_codes(path, get(cls), cls)
    return RawCloud(
        xyz=xyz,
        colors=colors,
        intensity=None if inten is None else np.asarray(get(inten), dtype=np.float32),
        classification=codes,
        float_bits=bits,
        class_problem=problem,
    )


# ---------------------------------------------------------------- binary ----

def _fixed_dtype(el: Element, order: str, list_counts=None) -> np.dtype:
    """Structured dtype of one row; list properties need their (constant) count."""
    fields = []
    for k, p in enumerate(el.props):
        if p.count_dtype:
            fields.append((f"__n{k}", order + p.count_dtype))
            fields.append((f"__l{k}", order + p.dtype, (int(list_counts[k]),)))
        else:
            fields.append((f"__p{k}", order + p.dtype))
    return np.dtype(fields)


def _element_bytes(path, el: Element, data: bytes, pos: int, order: str):
    """(byte length, structured array or None) of element ``el`` starting at ``pos``.

    Fixed-size rows are viewed in one go.  Rows with list properties are
    first tried as constant-length (all faces triangles, say): one vectorized
    view and a check of every count.  Otherwise rows are walked one by one.
    """
    if not el.has_lists:
        dt = _fixed_dtype(el, order)
        return el.count * dt.itemsize, dt
    if el.count == 0:
        return 0, None
    # constant-count attempt, counts taken from the first row
    counts, o = {}, pos
    for k, p in enumerate(el.props):
        size = np.dtype(p.dtype).itemsize
        if p.count_dtype:
            csize = np.dtype(p.count_dtype).itemsize
            if o + csize > len(data):
                raise _short(path, el, 0)
            c = int(np.frombuffer(data, order + p.count_dtype, 1, o)[0])
            counts[k] = c
            o += csize + c * size
        else:
            o += size
    dt = _fixed_dtype(el, order, counts)
    if pos + el.count * dt.itemsize <= len(data):
        arr = np.frombuffer(data, dt, el.count, pos)
        if all((arr[f"__n{k}"] == c).all() for k, c in counts.items()):
            return el.count * dt.itemsize, dt
    # variable-length rows: walk them (only other elements; vertices are never like this in practice)
    o = pos
    sizes = [(np.dtype(p.count_dtype).itemsize if p.count_dtype else 0, np.dtype(p.dtype).itemsize, p)
             for p in el.props]
    for row in range(el.count):
        for csize, size, p in sizes:
            if p.count_dtype:
                if o + csize > len(data):
                    raise _short(path, el, row)
                c = int(np.frombuffer(data, order + p.count_dtype, 1, o)[0])
                o += csize + c * size
            else:
                o += size
        if o > len(data):
            raise _short(path, el, row)
    return o - pos, None


def _short(path, el: Element, complete: int):
    return fail(path, f"truncated PLY: the header declares {el.count} '{el.name}' rows but the file ends "
                      f"after {complete} (file cut short, or the header overstates the count)")


def _read_binary(path, data: bytes, hdr: Header) -> RawCloud:
    order = FORMATS[hdr.fmt]
    pos = hdr.data_start
    vertex = None
    for el in hdr.elements:
        nbytes, dt = _element_bytes(path, el, data, pos, order)
        avail = len(data) - pos
        if el.name == "vertex" and vertex is None:
            if dt is None and el.count:
                raise fail(path, "PLY vertex element with variable-length list properties is not supported")
            if nbytes > avail:
                complete = max(avail, 0) // dt.itemsize if dt.itemsize else 0
                raise fail(path, f"truncated PLY: the header declares {el.count} vertices "
                                 f"({nbytes} bytes) but only {max(avail, 0)} bytes follow "
                                 f"({complete} complete vertices): the file is cut short or the "
                                 "header overstates the vertex count")
            arr = np.frombuffer(data, dt, el.count, pos) if el.count else np.zeros(0, dt)
            vertex = (el, arr)
        elif nbytes > avail:
            raise fail(path, f"truncated PLY: the file ends inside the '{el.name}' element "
                             f"(the header declares {el.count} rows)")
        pos += nbytes
    if vertex is None:
        raise fail(path, "PLY file has no 'vertex' element")
    el, arr = vertex
    extra = len(data) - pos
    row = arr.dtype.itemsize
    if row and extra >= row:  # a few padding bytes are tolerated, whole rows are not
        if hdr.elements[-1] is el and extra % row == 0:
            raise fail(path, f"the header declares {el.count} vertices but the file holds "
                             f"{el.count + extra // row}: the header understates the vertex count")
        raise fail(path, f"{extra} unexpected bytes after the last element: the header's counts "
                         "do not match the data")
    names = [p.name for p in el.props]
    key = {p.name: (f"__l{k}" if p.count_dtype else f"__p{k}") for k, p in enumerate(el.props)}
    return _raw_from_fields(path, lambda n: arr[key[n]], names)


# ----------------------------------------------------------------- ascii ----

def _read_ascii(path, data: bytes, hdr: Header) -> RawCloud:
    base = hdr.data_start
    clean = (data.find(b"\r", base) == -1 and data.find(b"\n\n", base) == -1
             and not data.startswith(b"\n", base) and data.endswith(b"\n"))
    if clean:  # the common case: no copy of the body
        body = data
    else:
        body = data[base:].replace(b"\r", b"")
        body = re.sub(rb"\n[ \t]*(?=\n)", b"", body).lstrip(b"\n")  # blank lines carry no rows
        if not body.endswith(b"\n"):
            body += b"\n"
        base = 0
    nl = np.flatnonzero(np.frombuffer(body, np.uint8, offset=base) == 10) + base
    n_lines = len(nl)
    declared = sum(el.count for el in hdr.elements)
    line0 = 0
    vertex = None
    for el in hdr.elements:
        if el.name == "vertex" and vertex is None:
            vertex = (el, line0)
        line0 += el.count
    if vertex is None:
        raise fail(path, "PLY file has no 'vertex' element")
    el, first = vertex
    only_vertices = len(hdr.elements) == 1
    if n_lines != declared:
        what = (f"the header declares {el.count} vertices but the file holds {n_lines} data lines"
                if only_vertices else
                f"the header declares {declared} data lines ({', '.join(f'{e.count} {e.name}' for e in hdr.elements)}) "
                f"but the file holds {n_lines}")
        if n_lines < declared:
            raise fail(path, f"{what}: the file is cut short or the header overstates the count")
        raise fail(path, f"{what}: the header understates the count")
    if el.has_lists:
        raise fail(path, "ascii PLY vertex element with list properties is not supported")
    if el.count == 0:
        return RawCloud(np.zeros((0, 3)))
    start = base if first == 0 else int(nl[first - 1]) + 1
    stop = int(nl[first + el.count - 1])
    block = body[start:stop]
    nprop = len(el.props)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        values = np.fromstring(block, dtype=np.float64, sep=" ")
    expected = el.count * nprop
    if values.size != expected:
        # locate the culprit line: a non-numeric token or a row of the wrong length
        lines = block.split(b"\n")
        for i, ln in enumerate(lines):
            toks = ln.split()
            if len(toks) != nprop:
                raise fail(path, f"vertex line {i + 1} (file line {hdr.n_lines + first + i}) has "
                                 f"{len(toks)} values, the header declares {nprop} properties")
            try:
                [float(t) for t in toks]
            except ValueError:
                bad = next(t for t in toks if not _is_number(t))
                raise fail(path, f"non-numeric value '{shown(bad)}' on vertex line "
                                 f"{i + 1} (file line {hdr.n_lines + first + i})") from None
        raise fail(path, f"vertex data hold {values.size} numbers, expected {expected}")
    ragged = _first_ragged_line(block, nprop)
    if ragged is not None:  # the right total, spread over lines of other lengths: the columns would shift
        i, k = ragged
        raise fail(path, f"vertex line {i + 1} (file line {hdr.n_lines + first + i}) has {k} values, the header "
                         f"declares {nprop} properties")
    table = values.reshape(el.count, nprop)
    names = [p.name for p in el.props]
    col = {p.name: k for k, p in enumerate(el.props)}
    types = {p.name: p.dtype for p in el.props}

    def get(n):
        c = table[:, col[n]]
        return c if types[n] == "f8" else c.astype(types[n])  # 'float' means float32, as in binary

    return _raw_from_fields(path, get, names)


def _first_ragged_line(block: bytes, nprop: int, piece: int = 1 << 24):
    """(line index, values on it) of the first line of ``block`` (lines joined by newlines) that does not hold
    ``nprop`` values, or None; vectorized, ``piece`` bytes at a time (cut at line ends).  Values split by
    single spaces with none at a line's ends (what writers write) are counted as spaces + 1."""
    a = np.frombuffer(block, np.uint8)
    plain = b"\t" not in block and b"\r" not in block and b"\v" not in block and b"\f" not in block
    pos, line0 = 0, 0
    while pos < len(a):
        end = len(a) if pos + piece >= len(a) else pos + piece
        if end < len(a):
            nl = block.rfind(b"\n", pos, end)
            end = nl + 1 if nl >= pos else block.find(b"\n", end) + 1 or len(a)
        part = a[pos:end]
        breaks = np.flatnonzero(part == 10)
        starts = np.concatenate([[0], breaks + 1])
        starts = starts[starts < len(part)]
        space = part == 32
        simple = plain and not (space[1:] & space[:-1]).any() and not space[starts].any() \
            and not space[breaks[breaks > 0] - 1].any() and not space[-1]
        if simple:
            counts = np.add.reduceat(space.view(np.uint8), starts) + 1  # (no dtype=: that path is 20x slower)
        else:
            space |= (part == 9) | (part == 10) | (part == 13) | (part == 11) | (part == 12)
            token = ~space
            token[1:] &= space[:-1]  # the first byte of each value
            counts = np.add.reduceat(token.view(np.uint8), starts)
        bad = np.flatnonzero(counts != nprop)
        if len(bad):
            return line0 + int(bad[0]), int(counts[bad[0]])
        line0 += len(starts)
        pos = end
    return None


def _is_number(tok: bytes) -> bool:
    try:
        float(tok)
        return True
    except ValueError:
        return False


def _read_plain_xyz(path, f, size: int, head: bytes, mapped: bool = False) -> RawCloud | None:
    """The common big file -- binary, native byte order, one ``vertex`` element of
    exactly ``double x, y, z`` -- read straight into its (N, 3) float64 array
    (no intermediate buffer, no column copies); ``mapped``: the file's bytes
    mapped copy-on-write instead (private and writable, nothing read into new
    memory until a page is written).  ``None`` when the file is not like that
    (or is damaged: the general reader then words the error)."""
    if END_HEADER.search(head[:MAX_HEADER_BYTES]) is None:
        return None
    try:
        hdr = parse_header(path, head)
    except InputFileError:
        return None
    order = FORMATS[hdr.fmt]
    native = "<" if np.little_endian else ">"
    if order != native or len(hdr.elements) != 1:
        return None
    el = hdr.elements[0]
    if el.name != "vertex" or [(p.name, p.dtype, p.count_dtype) for p in el.props] != \
            [("x", "f8", None), ("y", "f8", None), ("z", "f8", None)]:
        return None
    extra = size - hdr.data_start - el.count * 24
    if el.count == 0 or extra < 0 or extra >= 24:  # truncated or overlong: let the general reader say so
        return None
    if mapped:
        import mmap

        view = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_COPY)
        xyz = np.frombuffer(view, dtype=np.float64, count=3 * el.count, offset=hdr.data_start).reshape(-1, 3)
        return RawCloud(xyz=xyz, mapped=True)
    xyz = np.empty((el.count, 3), dtype=np.float64)
    f.seek(hdr.data_start)
    if f.readinto(memoryview(xyz).cast("B")) != xyz.nbytes:
        return None
    return RawCloud(xyz=xyz)


def read_ply(path: str | os.PathLike, mapped: bool = False) -> RawCloud:
    """Read the vertex element of a PLY file (ascii or binary); ``mapped``: the common big file (binary
    ``double x, y, z``, :func:`_read_plain_xyz`) mapped copy-on-write, not read."""
    p = os.fspath(path)
    try:
        with open(p, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            head = f.read(min(size, 1 << 16))
            raw = _read_plain_xyz(p, f, size, head, mapped) if size > len(head) else None
            if raw is not None:
                return raw
            f.seek(0)
            data = f.read()
    except OSError as exc:
        raise fail(p, f"cannot read file: {exc.strerror or exc}") from None
    hdr = parse_header(p, data)
    if hdr.fmt == "ascii":
        return _read_ascii(p, data, hdr)
    return _read_binary(p, data, hdr)
