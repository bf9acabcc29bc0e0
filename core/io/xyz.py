"""Plain-text clouds (.xyz .txt .csv .pts) and NumPy arrays (.npy).

Text: one point per line, separated by whitespace, commas or semicolons
(guessed from the first data line).  An optional header line is detected
when the first line is not numeric; when it names ``x y z`` those columns are
used (any order, e.g. ``id,x,y,z``) and ``r g b`` / ``red green blue`` and
``intensity`` columns are kept.  Without a header the first three columns
are x, y, z and the rest is ignored.  A first line holding a single integer
(the point count some exporters write) is skipped.  Lines starting with
``#`` or ``//`` are comments; a comment line just before the data that names
the columns (CloudCompare's ``//X,Y,Z,R,G,B``) counts as a header.
"""

from __future__ import annotations

import io
import os
import re
import warnings
from dataclasses import dataclass

import numpy as np

from .common import RawCloud, colors_to_uint8, fail, float_bits, shown

_NUM = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$|^[+-]?(nan|inf|infinity)$", re.I)


def _split(line: str, delim: str | None) -> list[str]:
    return [t.strip() for t in line.split(delim)] if delim else line.split()


#: A UTF-8 byte order mark (Excel and Windows tools write one): skipped, never part of the first value or name.
BOM = b"\xef\xbb\xbf"
_COMMENTS = ("#", "//")
#: Column names read as x, y and z besides the letters themselves.
_AXIS_NAMES = {"x": ("x", "easting", "east"), "y": ("y", "northing", "north"),
               "z": ("z", "height", "elevation", "elev", "altitude", "alt")}


@dataclass
class TextLayout:
    """Where a text cloud's numbers are: lines to skip, the delimiter, the columns read and their roles."""

    skip: int
    delim: str | None
    use: list
    cols: dict  # "xyz" -> 3 column numbers, "rgb" -> 3, "intensity" -> 1
    bom: bool = False  # the file starts with a UTF-8 byte order mark (3 bytes to skip)
    declared: int | None = None  # the point count of a count line (PTS), checked against the rows read
    count_line: int = 0  # its line number


#: the first line of the lattice text format (towerskel.core.export.text_format.SIGNATURE, not imported: the
#: readers stay apart from the exports)
LATTICE_SIGNATURE = "# towerskel-lattice"


def _uncomment(line: str) -> str:
    """The line without an inline comment (``1 2 3 # note``): numbers hold neither '#' nor '//'."""
    for mark in _COMMENTS:
        k = line.find(mark)
        if k >= 0:
            line = line[:k]
    return line.strip()


def open_text(p: str):
    """The file for reading as text (latin-1: any byte is a character), past a UTF-8 byte order mark."""
    f = open(p, "rb")
    if f.read(3) != BOM:
        f.seek(0)
    return io.TextIOWrapper(f, encoding="latin-1", newline=None)


def text_layout(path) -> TextLayout:
    """The layout of a text cloud, from its first lines (see the module doc); errors name the file."""
    p = os.fspath(path)
    try:
        with open(p, "rb") as raw:
            bom = raw.read(3) == BOM
        with open_text(p) as f:
            head_lines = []
            for line in f:
                head_lines.append(line)
                s = _uncomment(line)
                if s:
                    break
                if len(head_lines) > 1000:
                    break
    except OSError as exc:
        raise fail(p, f"cannot read file: {exc.strerror or exc}") from None
    if any("\x00" in ln for ln in head_lines):
        raise fail(p, "not a text point cloud (the file holds binary data)")
    if head_lines and head_lines[0].lstrip("\ufeff").startswith(LATTICE_SIGNATURE):
        raise fail(p, "a TowerSkel lattice (text format), not a point cloud: give the cloud it was made from (clean "
                      "takes a raw lattice with --raw, inspect and convert take a lattice as it is)")
    skip = len(head_lines) - 1  # comment/blank lines before the first content line
    first = _uncomment(head_lines[-1]) if head_lines else ""
    if not first:
        raise fail(p, "text file holds no data lines")
    delim = ";" if ";" in first else ("," if "," in first else None)
    toks = _split(first, delim)
    names = None
    if delim == ";" and any(re.fullmatch(r"[+-]?\d+,\d+", t) for t in toks):
        raise fail(p, "numbers with decimal commas (e.g. '1,5') are not supported: use '.' as decimal mark")
    ws = first.split()
    if len(ws) >= 3 and all(re.fullmatch(r"[+-]?\d+(,\d+)?", t) for t in ws) and any("," in t for t in ws):
        raise fail(p, "numbers with decimal commas (e.g. '165,8') are not supported: use '.' as decimal mark")
    declared, count_line = None, 0
    if not all(_NUM.match(t) for t in toks if t):
        names = [t.strip().strip('"').strip("'").lower() for t in toks]
        skip += 1
    elif len(toks) == 1 and re.fullmatch(r"\d+", toks[0]):
        skip += 1  # point count line
        declared, count_line = int(toks[0]), skip
    if names is None and len(head_lines) > 1:
        # a commented header such as CloudCompare's "//X,Y,Z,R,G,B" names the columns too
        comment = head_lines[-2].strip().lstrip("#/").strip()
        cand = [t.strip().strip('"').strip("'").lower() for t in _split(comment, delim)]
        if len(cand) == len(toks) and all(k in cand for k in ("x", "y", "z")):
            names = cand
    cols = {"xyz": [0, 1, 2]}
    if names is not None:
        idx = {n: k for k, n in enumerate(names)}
        axes = [next((idx[a] for a in _AXIS_NAMES[axis] if a in idx), None) for axis in "xyz"]
        if None not in axes:
            cols["xyz"] = axes
        elif any(a is not None for a in axes):  # some axes named, not all: which column is the rest?
            missing = [axis for axis, a in zip("xyz", axes) if a is None]
            raise fail(p, f"the header line names no {' and no '.join(missing)} column (it has: "
                          f"{', '.join(names)[:120]}): name the x, y and z columns")
        for trio in (("r", "g", "b"), ("red", "green", "blue")):
            if all(k in idx for k in trio):
                cols["rgb"] = [idx[k] for k in trio]
                break
        for k in ("intensity", "i", "scalar_intensity"):
            if k in idx:
                cols["intensity"] = [idx[k]]
                break
    use = sorted({c for v in cols.values() for c in v})
    return TextLayout(skip=skip, delim=delim, use=use, cols=cols, bom=bom, declared=declared, count_line=count_line)


def check_count(path, layout: TextLayout, rows: int) -> None:
    """A count line (PTS) must give the number of rows that follow it."""
    if layout.declared is None or layout.declared == rows:
        return
    if rows < layout.declared:
        raise fail(path, f"line {layout.count_line} declares {layout.declared:,} points but the file holds "
                         f"{rows:,}: it is cut short, or the count is wrong")
    raise fail(path, f"line {layout.count_line} declares {layout.declared:,} points but the file holds {rows:,} "
                     "(several scans in one file, or a wrong count): fix or delete the count line")


def rows_to_raw(table: np.ndarray, layout: TextLayout) -> RawCloud:
    """The parsed columns ``layout.use`` of a text cloud as a RawCloud."""
    cols = layout.cols
    where = {c: k for k, c in enumerate(layout.use)}
    xyz = np.ascontiguousarray(table[:, [where[c] for c in cols["xyz"]]])
    colors = None
    if "rgb" in cols:
        rgb = table[:, [where[c] for c in cols["rgb"]]]
        colors = colors_to_uint8(rgb[:, 0], rgb[:, 1], rgb[:, 2])
    inten = table[:, where[cols["intensity"][0]]].astype(np.float32) if "intensity" in cols else None
    return RawCloud(xyz=xyz, colors=colors, intensity=inten)


def read_xyz(path: str | os.PathLike) -> RawCloud:
    p = os.fspath(path)
    layout = text_layout(p)
    try:
        with warnings.catch_warnings(), open_text(p) as f:
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data": handled below
            table = np.loadtxt(f, delimiter=layout.delim, skiprows=layout.skip, usecols=layout.use,
                               comments=_COMMENTS, dtype=np.float64, ndmin=2)
    except ValueError:
        raise fail(p, _first_bad_line(p, layout.skip, layout.delim, layout.use)) from None
    except OSError as exc:
        raise fail(p, f"cannot read text cloud: {exc.strerror or exc}") from None
    if len(table) == 0:
        raise fail(p, "text file has a header but no data lines")
    check_count(p, layout, len(table))
    return rows_to_raw(table, layout)


def _first_bad_line(path, skip: int, delim, use) -> str:
    """Find the first line numpy could not parse (error path only) and say what is wrong."""
    need = max(use) + 1
    with open_text(os.fspath(path)) as f:
        for lineno, line in enumerate(f, start=1):
            s = _uncomment(line)
            if lineno <= skip or not s:
                continue
            toks = _split(s, delim)
            if len(toks) < need:
                return f"line {lineno} has {len(toks)} column{'s' if len(toks) != 1 else ''}, {need} are needed"
            for c in use:
                try:
                    float(toks[c])
                except ValueError:
                    return f"non-numeric value '{shown(toks[c])}' on line {lineno}, column {c + 1}"
    return "cannot parse the text cloud (inconsistent columns)"


def read_npy(path: str | os.PathLike) -> RawCloud:
    """An (N, >=3) numeric array (first three columns are x, y, z) or a structured array with x, y, z."""
    p = os.fspath(path)
    try:
        arr = np.load(p, allow_pickle=False, mmap_mode="r")
    except (ValueError, OSError, EOFError) as exc:
        raise fail(p, f"not a valid .npy file: {' '.join(str(exc).split())[:160]}") from None
    if arr.dtype.names:
        low = {n.lower(): n for n in arr.dtype.names}
        if not all(k in low for k in "xyz"):
            raise fail(p, f".npy structured array has no x, y, z fields (fields: {', '.join(arr.dtype.names)})")
        xyz = np.stack([np.asarray(arr[low[k]], dtype=np.float64).reshape(-1) for k in "xyz"], axis=1)
        return RawCloud(xyz=xyz)
    if not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool) or np.issubdtype(arr.dtype, np.complexfloating):
        raise fail(p, f".npy array has non-numeric dtype {arr.dtype}")
    check_npy_shape(p, arr.shape)
    return RawCloud(xyz=np.array(arr[:, :3], dtype=np.float64), float_bits=float_bits(arr.dtype))


#: A 2-D array with more columns than this and fewer rows than columns holds its points in columns.
NPY_MAX_COLUMNS = 16


def check_npy_shape(p, shape) -> None:
    """An N x 3 (or wider) array of one point per row; a 3 x N one is said to be transposed."""
    if len(shape) == 2 and shape[0] >= 3 and shape[1] > max(shape[0], NPY_MAX_COLUMNS):
        raise fail(p, f".npy array is {shape[0]} x {shape[1]}: one point per column, it looks transposed "
                      f"(save the array's .T: N x 3, one point per row)")
    if len(shape) != 2 or shape[1] < 3:
        raise fail(p, f".npy array must be N x 3 (or wider), got shape {tuple(shape)}")
