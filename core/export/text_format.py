"""The TowerSkel lattice text format (``.txt``), version 1.

A plain, line-oriented file meant for awk, pandas, spreadsheets and people.
It round-trips: :func:`read_lattice_text` gives back the :class:`Lattice`
that :func:`write_lattice_text` wrote (same nodes to better than 1e-9 m, same
edges in the same order and orientation, classes, node kinds, point and voxel
counts, followed paths, offset and meta header).

Layout
------
* Line 1 is the signature ``# towerskel-lattice 1`` (format name, version).
* Header lines ``#: key = value``; ``value`` is JSON (numbers, ``"strings"``,
  lists, objects).  Structural keys: ``format``, ``version``, ``units``
  (always ``"m"``), ``coordinates`` (always ``"global"``), ``offset``
  (``[ox, oy, oz]``), ``nodes``, ``beams``, ``path_points`` (row counts,
  checked on reading when present -- delete a count line after editing rows
  by hand).  Every other key is a meta entry (parameters, source file, ...);
  a meta key that clashes with a structural one is written as ``meta.<key>``.
* Other lines starting with ``#`` are comments; blank lines are ignored.
* Data rows: one per line, whitespace-separated, first word the row type::

      node  id x y z degree points kind
      beam  id a b length voxels class
      path  beam seq x y z
      attr  beam <value per declared attribute>

  ``x y z`` are real-world (global) metres written with full float64
  precision (``repr``): ``local = global - offset``.  ``kind`` is
  ``end | junction | joint | other``; ``class`` is a member class
  (``leg``, ``diagonal``, ...) or ``-`` when unclassified.  ``degree`` and
  ``length`` (straight node-to-node, metres) are informational: they are
  recomputed on reading.  ``path`` rows give a beam's followed polyline,
  ends included, in ``seq`` order; a beam with no path rows is the straight
  segment between its nodes (straight beams are not written as paths).
* Per-beam attributes (:attr:`Lattice.edge_attrs`, e.g. each member's evidence:
  ``support support_points residual longest_gap origin``, see
  :mod:`towerskel.core.evidence`) are declared in the header line
  ``#: beam_attrs = {"support": "float", ..., "origin": "str"}`` (name -> type,
  in column order; types ``float``, ``int``, ``str``) and given in one ``attr``
  row per beam: ``attr beam v1 v2 ...``.  Floats are written exactly (``repr``;
  ``nan`` for none), a ``str`` value is one word (``-`` for empty).  A file
  without them is read as before; a beam without an ``attr`` row gets empty
  values (``nan``, ``0``, ``""``).  The beam rows themselves never change, so
  scripts that read them keep working.

Node and beam ids need not be ``0..n-1`` (hand-edited files): rows are sorted
by id and renumbered; beams refer to node ids, paths to beam ids.

Reading with pandas::

    import pandas as pd
    t = pd.read_csv("lattice.txt", sep=r"\\s+", comment="#", header=None, names=range(8))
    nodes = t[t[0] == "node"].iloc[:, 1:8]
    nodes.columns = ["id", "x", "y", "z", "degree", "points", "kind"]

With awk: ``awk '$1 == "beam" && $7 == "leg" {s += $5} END {print s}' lattice.txt``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic_write import atomic_output
from ..errors import InputFileError
from ..lattice import check_coordinates, NODE_KIND_NAMES, Lattice
from ..report import json_safe

FORMAT_NAME = "towerskel-lattice"
FORMAT_VERSION = 1
SIGNATURE = f"# {FORMAT_NAME} {FORMAT_VERSION}"

#: Header keys that describe the file itself rather than the lattice's meta.
STRUCTURAL_KEYS = ("format", "version", "units", "coordinates", "offset", "nodes", "beams", "path_points",
                   "beam_attrs")
#: the types a beam attribute may have, and how each is written
ATTR_TYPES = ("float", "int", "str")

NO_CLASS = "-"
_KIND_CODES = {name: code for code, name in NODE_KIND_NAMES.items()}


# ------------------------------------------------------------------ helpers
def _dumps(value: Any) -> str:
    return json.dumps(json_safe(value), ensure_ascii=False, separators=(", ", ": "))


def _f(x: float) -> str:
    """Shortest text that reads back as the same float64."""
    return repr(float(x))


def _header_key(key: str) -> str:
    key = str(key)
    if not key or any(c.isspace() for c in key) or "=" in key:
        raise ValueError(f"header key {key!r} must be a non-empty word without '=' or spaces")
    if key in STRUCTURAL_KEYS or key.startswith("meta."):
        return "meta." + key
    return key


def _attr_type(col: np.ndarray) -> str:
    return "str" if col.dtype.kind in "USO" else "int" if col.dtype.kind in "iub" else "float"


def _attr_word(value, typ: str, name: str) -> str:
    if typ == "float":
        return _f(value) if math.isfinite(float(value)) else "nan"
    if typ == "int":
        return str(int(value))
    text = str(value)
    if not text:
        return NO_CLASS
    if any(ch.isspace() for ch in text) or text == NO_CLASS or text.startswith("#"):
        raise ValueError(f"beam attribute {name} value {text!r} cannot be written (spaces, '#' or '-')")
    return text


# ------------------------------------------------------------------ writer
def write_lattice_text(lattice: Lattice, path, header: dict | None = None, include_paths: bool = True,
                       coords=None) -> Path:
    """Write ``lattice`` to ``path`` in the TowerSkel text format.

    ``header`` entries (parameters, source file, ...) are written after the
    lattice's own ``meta`` and win over it on equal keys; reading the file
    back gives ``meta == {**lattice.meta, **header}`` (JSON-normalised: tuples
    become lists, numpy scalars Python numbers).  Paths are written for every
    beam whose polyline is not just its two end nodes, unless
    ``include_paths`` is false.  Returns the path written.  ``coords``: the lattice's coordinates as
    text when made already for its DXF too (:class:`~.coord_text.CoordinateText`).
    """
    path = Path(path)
    lat = lattice
    lat.validate()
    meta = {**lat.meta, **(header or {})}
    off = lat.offset
    gnodes = lat.nodes + off
    deg = lat.degree()
    lengths = lat.edge_lengths()

    from .coord_text import CoordinateText

    coords = CoordinateText.of(lat, coords)
    path_rows: list[str] = []
    if include_paths:
        for k, (a, b) in enumerate(lat.edges):
            p = lat.edge_paths[k]
            if len(p) == 2 and np.array_equal(p[0], lat.nodes[a]) and np.array_equal(p[1], lat.nodes[b]):
                continue
            if coords is not None:  # the same texts, made once for this file and the DXF
                t = coords.path(k)
                path_rows.extend(f"path {k} {s} {t[3 * s]} {t[3 * s + 1]} {t[3 * s + 2]}" for s in range(len(p)))
                continue
            gp = (p + off).tolist()  # Python floats: repr is _f's text, without a numpy scalar per number
            path_rows.extend(f"path {k} {s} {x!r} {y!r} {z!r}" for s, (x, y, z) in enumerate(gp))

    for c in lat.edge_class:
        if c and (any(ch.isspace() for ch in c) or c == NO_CLASS or c.startswith("#")):
            raise ValueError(f"member class {c!r} cannot be written (spaces, '#' or '-')")

    attr_names = list(lat.edge_attrs)
    for name in attr_names:
        if not name or any(ch.isspace() for ch in name) or "=" in name or name.startswith("#"):
            raise ValueError(f"beam attribute name {name!r} cannot be written (spaces, '=' or '#')")
    attr_types = {n: _attr_type(lat.edge_attrs[n]) for n in attr_names}

    lines = [
        SIGNATURE,
        "# TowerSkel lattice: nodes (joints) and beams (members). Specification: docs/formats.md (towerskel).",
        "# Coordinates are real-world (global) metres; local = global - offset.",
        *inferred_comment(lat),
        f"#: format = {_dumps(FORMAT_NAME)}",
        f"#: version = {FORMAT_VERSION}",
        '#: units = "m"',
        '#: coordinates = "global"',
        f"#: offset = [{_f(off[0])}, {_f(off[1])}, {_f(off[2])}]",
        f"#: nodes = {lat.n_nodes}",
        f"#: beams = {lat.n_edges}",
        f"#: path_points = {len(path_rows)}",
    ]
    if attr_names:
        lines.append(f"#: beam_attrs = {_dumps(attr_types)}")
    for key, value in meta.items():
        text = _dumps(value)
        if "\n" in text or "\r" in text:
            raise ValueError(f"header value for {key!r} spans lines")
        lines.append(f"#: {_header_key(key)} = {text}")

    lines.append("#")
    lines.append("# node id x y z degree points kind")
    kinds = lat.node_kind
    if coords is not None:
        t = coords.nodes
        for i in range(lat.n_nodes):
            kind = NODE_KIND_NAMES.get(int(kinds[i]), str(int(kinds[i])))
            lines.append(f"node {i} {t[3 * i]} {t[3 * i + 1]} {t[3 * i + 2]} {deg[i]} {lat.node_points[i]} {kind}")
    else:
        for i, (x, y, z) in enumerate(gnodes.tolist()):  # Python floats: repr is _f's text
            kind = NODE_KIND_NAMES.get(int(kinds[i]), str(int(kinds[i])))
            lines.append(f"node {i} {x!r} {y!r} {z!r} {deg[i]} {lat.node_points[i]} {kind}")
    lines.append("#")
    lines.append("# beam id a b length voxels class")
    for k, (a, b) in enumerate(lat.edges):
        cls = lat.edge_class[k] or NO_CLASS
        lines.append(f"beam {k} {a} {b} {lengths[k]:.6f} {lat.edge_voxels[k]} {cls}")
    if path_rows:
        lines.append("#")
        lines.append("# path beam seq x y z")
        lines.extend(path_rows)
    if attr_names:
        lines.append("#")
        lines.append("# attr beam " + " ".join(attr_names))
        cols = [(lat.edge_attrs[n].tolist(), attr_types[n], n) for n in attr_names]
        for k in range(lat.n_edges):
            lines.append(f"attr {k} " + " ".join(_attr_word(c[k], t, n) for c, t, n in cols))

    with atomic_output(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(lines))
        fh.write("\n")
    return path


def inferred_comment(lat) -> list[str]:
    """The header's plain words for the beams the points do not back (one comment line, none when every beam is
    measured or the lattice carries no evidence): which rows say so, to check before any analysis."""
    if "origin" not in lat.edge_attrs or not lat.n_edges:
        return []
    from ..evidence import inferred_mask, origins

    inferred = inferred_mask(lat)
    if not inferred.any():
        return []
    why: dict = {}
    for o in origins(lat)[inferred].tolist():
        why[o] = why.get(o, 0) + 1
    kinds = ", ".join(f"{n} {o}" for o, n in sorted(why.items(), key=lambda kv: (-kv[1], kv[0])))
    return [f"# {int(inferred.sum())} of the {lat.n_edges} beams are inferred ({kinds}), the points do not back "
            "them: their attr rows' origin is not 'measured'; check them before any analysis."]


# ------------------------------------------------------------------ reader
class _Bad(Exception):
    def __init__(self, lineno: int, message: str):
        self.lineno, self.message = lineno, message


def _num(tok: str, what: str, lineno: int, integer: bool = False):
    try:
        if integer:
            v = int(tok)
        else:
            v = float(tok)
            if not math.isfinite(v):
                raise ValueError
    except ValueError:
        raise _Bad(lineno, f"{what} {tok!r} is not {'an integer' if integer else 'a finite number'}") from None
    return v


def read_lattice_text(path) -> Lattice:
    """Read a file written by :func:`write_lattice_text` (or by hand, same rules).

    Raises :class:`InputFileError` naming the file and the line for a missing,
    foreign or malformed file.
    """
    from ..io.common import check_file

    path = Path(path)
    check_file(path, "a TowerSkel lattice text file", missing="no such file", empty_ok=True)  # never open a pipe
    if path.is_dir():
        raise InputFileError("is a folder, expected a TowerSkel lattice text file", path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte order mark (Windows editors) is not part of line 1
    except UnicodeDecodeError:
        raise InputFileError("not a text file (not UTF-8)", path) from None
    except OSError as exc:
        raise InputFileError(f"cannot read: {exc.strerror or exc}", path) from None
    try:
        lattice = _parse(text.splitlines())
    except _Bad as bad:
        raise InputFileError(f"line {bad.lineno}: {bad.message}", path) from None
    return check_coordinates(lattice, path)


def _parse(lines: list[str]) -> Lattice:
    _check_signature(lines)
    rows = _Rows()
    for lineno, raw in enumerate(lines[1:], start=2):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#:"):
            _header_line(lineno, line, rows.header)
        elif not line.startswith("#"):
            tok = line.split()
            read_row = _ROW_READERS.get(tok[0])
            if read_row is None:
                raise _Bad(lineno, f"unknown row type {tok[0]!r} (expected node, beam, path, attr, or a '#' comment)")
            read_row(lineno, tok, rows)
    offset, coords = _check_header(rows)
    shift = offset if coords == "global" else np.zeros(3)
    index, xyz, node_points, node_kind = _node_arrays(rows.nodes, shift)
    edges, voxels, classes, epaths = _beam_arrays(rows, index, xyz, shift)
    edge_attrs = _attr_arrays(rows)
    return Lattice(
        nodes=xyz,
        edges=np.array(edges, dtype=np.int64).reshape(-1, 2),
        offset=offset,
        node_points=node_points,
        node_kind=node_kind,
        edge_paths=epaths,
        edge_voxels=np.array(voxels, dtype=np.int64),
        edge_class=classes,
        meta=_meta(rows.header),
        edge_attrs=edge_attrs,
    )


class _Rows:
    """What the lines of a file say, before any cross-check: header values and node, beam and path rows,
    each with the line it came from."""

    def __init__(self):
        self.header: dict[str, tuple[int, Any]] = {}  # key -> (line, value)
        self.nodes: dict[int, tuple[int, list]] = {}  # id -> (line, [xyz, points, kind code])
        self.beams: dict[int, tuple[int, list]] = {}  # id -> (line, [a, b, voxels, class])
        self.paths: dict[int, list[tuple[int, int, tuple]]] = {}  # beam id -> [(seq, line, xyz)]
        self.n_path_points = 0
        self.attrs: dict[int, tuple[int, list[str]]] = {}  # beam id -> (line, the value words)


def _check_signature(lines: list[str]) -> None:
    """The first line must be ``# towerskel-lattice <version>`` of a version this reader knows."""
    if not lines or not lines[0].strip():
        raise _Bad(1, "empty file, expected the signature line '# towerskel-lattice 1'")
    sig = lines[0].split()
    if len(sig) < 3 or sig[0] != "#" or sig[1] != FORMAT_NAME:
        raise _Bad(1, f"not a TowerSkel lattice text file (first line should be {SIGNATURE!r})")
    try:
        version = int(sig[2])
    except ValueError:
        raise _Bad(1, f"format version {sig[2]!r} is not a number") from None
    if version > FORMAT_VERSION or version < 1:
        raise _Bad(1, f"format version {version} is not supported (this TowerSkel reads version {FORMAT_VERSION})")


def _header_line(lineno: int, line: str, header: dict) -> None:
    """A ``#: key = value`` line into ``header`` (each key once, the value JSON)."""
    body = line[2:]
    if "=" not in body:
        raise _Bad(lineno, "header line needs 'key = value'")
    key, _, value = body.partition("=")
    key = key.strip()
    if not key:
        raise _Bad(lineno, "header line without a key")
    if key in header:
        raise _Bad(lineno, f"header key {key!r} appears twice (first on line {header[key][0]})")
    try:
        header[key] = (lineno, json.loads(value.strip()))
    except json.JSONDecodeError:
        raise _Bad(lineno, f"header value for {key!r} is not valid JSON: {value.strip()[:60]!r}") from None


def _node_row(lineno: int, tok: list[str], rows: _Rows) -> None:
    """``node id x y z [degree [points [kind]]]``."""
    if len(tok) < 5:
        raise _Bad(lineno, f"node row needs at least 'node id x y z', got {len(tok)} fields")
    nid = _num(tok[1], "node id", lineno, integer=True)
    if nid in rows.nodes:
        raise _Bad(lineno, f"node id {nid} appears twice (first on line {rows.nodes[nid][0]})")
    xyz = [_num(t, "coordinate", lineno) for t in tok[2:5]]
    points = _num(tok[6], "points", lineno, integer=True) if len(tok) > 6 else 0
    if len(tok) > 5:
        _num(tok[5], "degree", lineno, integer=True)
    kname = tok[7] if len(tok) > 7 else "other"
    if kname in _KIND_CODES:
        kcode = _KIND_CODES[kname]
    else:
        try:
            kcode = int(kname)
        except ValueError:
            raise _Bad(lineno, f"node kind {kname!r} is not one of {', '.join(_KIND_CODES)}") from None
    if len(tok) > 8:
        raise _Bad(lineno, f"node row has {len(tok)} fields, expected 8")
    rows.nodes[nid] = (lineno, [xyz, points, kcode])


def _beam_row(lineno: int, tok: list[str], rows: _Rows) -> None:
    """``beam id a b [length [voxels [class]]]``."""
    if len(tok) < 4:
        raise _Bad(lineno, f"beam row needs at least 'beam id a b', got {len(tok)} fields")
    if len(tok) > 7:
        raise _Bad(lineno, f"beam row has {len(tok)} fields, expected 7")
    bid = _num(tok[1], "beam id", lineno, integer=True)
    if bid in rows.beams:
        raise _Bad(lineno, f"beam id {bid} appears twice (first on line {rows.beams[bid][0]})")
    a = _num(tok[2], "node id", lineno, integer=True)
    b = _num(tok[3], "node id", lineno, integer=True)
    if len(tok) > 4:
        _num(tok[4], "length", lineno)
    voxels = _num(tok[5], "voxels", lineno, integer=True) if len(tok) > 5 else 0
    cls = tok[6] if len(tok) > 6 else NO_CLASS
    rows.beams[bid] = (lineno, [a, b, voxels, "" if cls == NO_CLASS else cls])


def _path_row(lineno: int, tok: list[str], rows: _Rows) -> None:
    """``path beam seq x y z``."""
    if len(tok) != 6:
        raise _Bad(lineno, f"path row needs 'path beam seq x y z', got {len(tok)} fields")
    bid = _num(tok[1], "beam id", lineno, integer=True)
    seq = _num(tok[2], "seq", lineno, integer=True)
    xyz = tuple(_num(t, "coordinate", lineno) for t in tok[3:6])
    rows.paths.setdefault(bid, []).append((seq, lineno, xyz))
    rows.n_path_points += 1


def _attr_row(lineno: int, tok: list[str], rows: _Rows) -> None:
    """``attr beam v1 v2 ...`` (checked against the header's ``beam_attrs`` once all lines are read)."""
    if len(tok) < 2:
        raise _Bad(lineno, "attr row needs 'attr beam' and the values")
    bid = _num(tok[1], "beam id", lineno, integer=True)
    if bid in rows.attrs:
        raise _Bad(lineno, f"attr row for beam {bid} appears twice (first on line {rows.attrs[bid][0]})")
    rows.attrs[bid] = (lineno, tok[2:])


_ROW_READERS = {"node": _node_row, "beam": _beam_row, "path": _path_row, "attr": _attr_row}


def _attr_value(word: str, typ: str, name: str, lineno: int):
    if typ == "str":
        return "" if word == NO_CLASS else word
    if typ == "int":
        return _num(word, name, lineno, integer=True)
    if word.lower() == "nan":
        return float("nan")
    return _num(word, name, lineno)


def _attr_arrays(rows: _Rows) -> dict:
    """The beams' attributes declared by ``beam_attrs``, in beam id order (empty values for a beam without
    an ``attr`` row)."""
    if "beam_attrs" not in rows.header:
        if rows.attrs:
            lineno = min(line for line, _ in rows.attrs.values())
            raise _Bad(lineno, "attr rows without a '#: beam_attrs = {...}' header line declaring their columns")
        return {}
    hline, decl = rows.header["beam_attrs"]
    if not (isinstance(decl, dict) and all(isinstance(t, str) and t in ATTR_TYPES for t in decl.values())):
        raise _Bad(hline, 'beam_attrs must map each attribute to its type ("float", "int" or "str"), e.g. '
                          '{"support": "float", "origin": "str"}')
    names, types = list(decl), list(decl.values())
    empty = {"float": float("nan"), "int": 0, "str": ""}
    cols: list[list] = [[] for _ in names]
    for bid, (lineno, words) in rows.attrs.items():
        if bid not in rows.beams:
            raise _Bad(lineno, f"attr row for beam {bid}, which is not in the file")
        if len(words) != len(names):
            raise _Bad(lineno, f"attr row has {len(words)} values, the header declares {len(names)} "
                               f"({' '.join(names)})")
    for bid in sorted(rows.beams):
        got = rows.attrs.get(bid)
        for j, (name, typ) in enumerate(zip(names, types)):
            cols[j].append(empty[typ] if got is None else _attr_value(got[1][j], typ, name, got[0]))
    dtypes = {"float": np.float64, "int": np.int64, "str": object}
    out = {}
    for name, typ, col in zip(names, types, cols):
        arr = np.empty(len(col), dtype=dtypes[typ])
        arr[:] = col
        out[name] = arr
    return out


def _check_header(rows: _Rows):
    """(offset, coordinates) from the structural header keys, and the row counts checked against them."""
    header = rows.header
    if "offset" in header:
        lineno, off = header["offset"]
        if not (isinstance(off, list) and len(off) == 3 and all(isinstance(v, (int, float)) and math.isfinite(v) for v in off)):
            raise _Bad(lineno, "offset must be three finite numbers, e.g. [155000.0, 463000.0, 0.0]")
        offset = np.array(off, dtype=np.float64)
    else:
        offset = np.zeros(3)
    units = header["units"][1] if "units" in header else "m"
    if units != "m":
        raise _Bad(header["units"][0], f"units {units!r} are not supported (only metres, \"m\")")
    coords = header["coordinates"][1] if "coordinates" in header else "global"
    if coords not in ("global", "local"):
        raise _Bad(header["coordinates"][0], f"coordinates must be \"global\" or \"local\", not {coords!r}")
    for key, have in (("nodes", len(rows.nodes)), ("beams", len(rows.beams)), ("path_points", rows.n_path_points)):
        if key in header:
            lineno, want = header[key]
            if want != have:
                raise _Bad(lineno, f"header says {want} {key.replace('_', ' ')} but the file has {have} "
                                   f"(truncated? after editing rows by hand, fix or delete this line)")
    return offset, coords


def _meta(header: dict) -> dict:
    """The lattice's meta: every header key but the structural ones (``meta.<key>`` back to ``<key>``)."""
    meta = {}
    for key, (_, value) in header.items():
        if key in STRUCTURAL_KEYS:
            continue
        meta[key[5:] if key.startswith("meta.") else key] = value
    return meta


def _node_arrays(nodes: dict, shift: np.ndarray):
    """(index of each node id, local xyz, points, kind codes), nodes renumbered in id order."""
    node_ids = sorted(nodes)
    index = {nid: i for i, nid in enumerate(node_ids)}
    xyz = np.array([nodes[n][1][0] for n in node_ids], dtype=np.float64).reshape(-1, 3) - shift
    node_points = np.array([nodes[n][1][1] for n in node_ids], dtype=np.int64)
    node_kind = np.array([nodes[n][1][2] for n in node_ids], dtype=np.int8)
    return index, xyz, node_points, node_kind


def _beam_arrays(rows: _Rows, index: dict, xyz: np.ndarray, shift: np.ndarray):
    """(edges, voxels, classes, paths) in beam id order; every beam's nodes and every path's beam must exist."""
    paths = dict(rows.paths)
    edges, voxels, classes, epaths = [], [], [], []
    for bid in sorted(rows.beams):
        lineno, (a, b, vox, cls) = rows.beams[bid]
        for end in (a, b):
            if end not in index:
                raise _Bad(lineno, f"beam {bid} refers to node {end}, which is not in the file")
        if a == b:
            raise _Bad(lineno, f"beam {bid} joins node {a} to itself")
        ia, ib = index[a], index[b]
        edges.append((ia, ib))
        voxels.append(vox)
        classes.append(cls)
        path_rows = paths.pop(bid, None)
        epaths.append(xyz[[ia, ib]] if path_rows is None else _beam_path(bid, path_rows, shift))
    if paths:
        bid, path_rows = next(iter(paths.items()))
        raise _Bad(min(r[1] for r in path_rows), f"path rows for beam {bid}, which is not in the file")
    return edges, voxels, classes, epaths


def _beam_path(bid: int, path_rows: list, shift: np.ndarray) -> np.ndarray:
    """The local polyline of beam ``bid`` from its ``(seq, line, xyz)`` rows, in seq order
    (no seq twice, at least two points)."""
    path_rows = sorted(path_rows)
    seqs = [r[0] for r in path_rows]
    if len(set(seqs)) != len(seqs):
        dup = next(r for r, s in zip(path_rows, seqs) if seqs.count(s) > 1)
        raise _Bad(dup[1], f"path of beam {bid} repeats seq {dup[0]}")
    if len(path_rows) < 2:
        raise _Bad(path_rows[0][1], f"path of beam {bid} has a single point; a path needs at least two")
    return np.array([r[2] for r in path_rows], dtype=np.float64) - shift
