"""DXF export (and import) of a lattice, with ezdxf.

The file is 3-D, in metres (``$INSUNITS = 6``) and in real-world coordinates:
every coordinate is ``local + offset`` computed in float64 and written with
full float64 precision, so georeferenced towers keep their millimetres.

Layers
------
``NODES``
    one POINT per node (colour 7, white/black).
``BEAMS``
    one straight LINE per beam, node ``a`` to node ``b`` (colour 4, cyan) --
    every beam when the lattice is unclassified (or ``by_class=False``),
    otherwise only the beams without a class.
``BEAMS_LEG``, ``BEAMS_DIAGONAL``, ``BEAMS_HORIZONTAL``, ``BEAMS_PLAN``, ``BEAMS_OTHER``
    with ``by_class=True`` and a classified lattice, the LINE of each beam goes
    on the layer of its member class (colours 1 red, 3 green, 5 blue,
    6 magenta, 8 grey); a class outside :data:`MEMBER_CLASSES` gets
    ``BEAMS_<CLASS>`` in colour 9.
``PATHS``
    with ``include_paths=True``, each beam's followed polyline (the centres
    of mass of its skeleton voxels) as a 3-D POLYLINE (colour 2, yellow).

Each entity carries XDATA under the application name ``TOWERSKEL``
(node id, points, kind; beam id and voxels; path's beam id) and the offset is
stored as the custom header property ``TOWERSKEL_OFFSET``, so
:func:`read_dxf` restores the lattice exactly.  CAD programs ignore both.

:func:`read_dxf` also reads DXF files from elsewhere (or edited in CAD):
LINEs (on any layer but ``PATHS``) become beams, their endpoints merged into
nodes within ``tolerance`` (default 1e-6 m), POINTs become nodes too, and
the member class comes from a ``BEAMS_<CLASS>`` layer name; a file without
LINEs gives one beam per 3-D POLYLINE instead.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from ..cloud import choose_offset
from ..errors import InputFileError
from ..lattice import MEMBER_CLASSES, NODE_KIND_NAMES, Lattice

APPID = "TOWERSKEL"
OFFSET_PROPERTY = "TOWERSKEL_OFFSET"
INSUNITS_METRES = 6

NODE_LAYER = "NODES"
BEAM_LAYER = "BEAMS"
PATH_LAYER = "PATHS"
CLASS_LAYER_PREFIX = "BEAMS_"

#: AutoCAD colour index per layer.
LAYER_COLOURS = {
    NODE_LAYER: 7,
    BEAM_LAYER: 4,
    PATH_LAYER: 2,
    "BEAMS_LEG": 1,
    "BEAMS_DIAGONAL": 3,
    "BEAMS_HORIZONTAL": 5,
    "BEAMS_PLAN": 6,
    "BEAMS_OTHER": 8,
}
OTHER_CLASS_COLOUR = 9


def class_layer(cls: str) -> str:
    """Layer name for the beams of member class ``cls`` (``""`` -> ``BEAMS``)."""
    if not cls:
        return BEAM_LAYER
    name = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in cls.upper())
    return CLASS_LAYER_PREFIX + name


def layer_class(layer: str) -> str:
    """Member class of a beam layer (inverse of :func:`class_layer`)."""
    up = layer.upper()
    if up.startswith(CLASS_LAYER_PREFIX) and len(up) > len(CLASS_LAYER_PREFIX):
        return up[len(CLASS_LAYER_PREFIX):].lower()
    return ""


def _tup(v) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def write_dxf(lattice: Lattice, path, include_paths: bool = True, by_class: bool = True) -> Path:
    """Write ``lattice`` as a 3-D DXF (metres, real-world coordinates). Returns the path.

    The file is written to ``<name>.part`` and renamed, so a failure never
    leaves half a file (nor clobbers an existing one).
    """
    import ezdxf

    path = Path(path)
    lat = lattice
    lat.validate()
    off = np.asarray(lat.offset, dtype=np.float64)
    gnodes = lat.nodes + off  # float64: millimetres survive at 10^6 m

    doc = ezdxf.new("R2010", setup=False)
    doc.units = INSUNITS_METRES
    doc.header["$MEASUREMENT"] = 1  # metric
    doc.header["$LUNITS"] = 2  # decimal
    doc.header.custom_vars.append(OFFSET_PROPERTY, " ".join(repr(float(v)) for v in off))
    if lat.meta.get("source"):
        doc.header.custom_vars.append("TOWERSKEL_SOURCE", str(lat.meta["source"])[:250])
    doc.appids.add(APPID)

    classified = by_class and any(lat.edge_class)
    beam_layers = [class_layer(c) if classified else BEAM_LAYER for c in lat.edge_class]
    wanted = [NODE_LAYER, BEAM_LAYER] + [class_layer(c) for c in MEMBER_CLASSES if classified]
    wanted += sorted(set(beam_layers) - set(wanted))
    if include_paths:
        wanted.append(PATH_LAYER)
    for name in wanted:
        doc.layers.add(name, color=LAYER_COLOURS.get(name, OTHER_CLASS_COLOUR))

    if lat.n_nodes:  # lets CAD programs "zoom extents" straight away
        doc.header["$EXTMIN"] = _tup(gnodes.min(axis=0))
        doc.header["$EXTMAX"] = _tup(gnodes.max(axis=0))

    msp_owner = doc.modelspace().block_record_handle
    handles = doc.entitydb.handles
    n_handles = lat.n_nodes + lat.n_edges
    if include_paths:
        n_handles += sum(len(p) + 2 for p in lat.edge_paths)
    first = int(handles.next(), 16)
    handles.reset("%X" % (first + n_handles))  # $HANDSEED lies beyond every entity we add
    entities = _entities_text(lat, gnodes, beam_layers, include_paths, first, msp_owner)

    buf = io.StringIO()
    doc.write(buf)
    text = buf.getvalue()
    marker = "\nENTITIES\n"
    at = text.find(marker)
    if at < 0:
        raise RuntimeError("ezdxf wrote no ENTITIES section")
    at += len(marker)
    tmp = path.with_name(path.name + ".part")
    try:
        with open(tmp, "w", encoding="utf-8", newline="\r\n" if "\r\n" in text[:200] else "\n") as fh:
            fh.write(text[:at])
            fh.write(entities)
            fh.write(text[at:])
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _entities_text(lat: Lattice, gnodes: np.ndarray, beam_layers: list[str], include_paths: bool,
                   first_handle: int, owner: str) -> str:
    """The DXF tags of every POINT, LINE and 3-D POLYLINE, as ezdxf would write them (but fast).

    ezdxf's object model costs ~0.2 ms per polyline vertex; big raw graphs have
    tens of thousands, so the entities are formatted directly.  The layout
    (subclass markers, owners, XDATA) is the one ezdxf writes for R2010.
    """
    r = repr
    out: list[str] = []
    h = first_handle
    for i in range(lat.n_nodes):
        x, y, z = gnodes[i].tolist()
        out.append(f"  0\nPOINT\n  5\n{h:X}\n330\n{owner}\n100\nAcDbEntity\n  8\n{NODE_LAYER}\n100\nAcDbPoint\n"
                   f" 10\n{r(x)}\n 20\n{r(y)}\n 30\n{r(z)}\n"
                   f"1001\n{APPID}\n1000\nnode\n1071\n{i}\n1071\n{int(lat.node_points[i])}\n"
                   f"1071\n{int(lat.node_kind[i])}\n")
        h += 1
    g = gnodes.tolist()
    for k, (a, b) in enumerate(lat.edges.tolist()):
        (x1, y1, z1), (x2, y2, z2) = g[a], g[b]
        out.append(f"  0\nLINE\n  5\n{h:X}\n330\n{owner}\n100\nAcDbEntity\n  8\n{beam_layers[k]}\n100\nAcDbLine\n"
                   f" 10\n{r(x1)}\n 20\n{r(y1)}\n 30\n{r(z1)}\n 11\n{r(x2)}\n 21\n{r(y2)}\n 31\n{r(z2)}\n"
                   f"1001\n{APPID}\n1000\nbeam\n1071\n{k}\n1071\n{int(lat.edge_voxels[k])}\n")
        h += 1
    if include_paths:
        off = np.asarray(lat.offset, dtype=np.float64)
        vhead = f"  0\nVERTEX\n  5\n%X\n330\n{owner}\n100\nAcDbEntity\n  8\n{PATH_LAYER}\n100\nAcDbVertex\n" \
                "100\nAcDb3dPolylineVertex\n 10\n%r\n 20\n%r\n 30\n%r\n 70\n32\n"
        for k, p in enumerate(lat.edge_paths):
            ph = h
            out.append(f"  0\nPOLYLINE\n  5\n{ph:X}\n330\n{owner}\n100\nAcDbEntity\n  8\n{PATH_LAYER}\n"
                       "100\nAcDb3dPolyline\n 66\n1\n 10\n0.0\n 20\n0.0\n 30\n0.0\n 70\n8\n"
                       f"1001\n{APPID}\n1000\npath\n1071\n{k}\n")
            h += 1
            gp = (p + off).tolist()
            out.append("".join(vhead % (h + j, x, y, z) for j, (x, y, z) in enumerate(gp)))
            h += len(gp)
            out.append(f"  0\nSEQEND\n  5\n{h:X}\n330\n{ph:X}\n100\nAcDbEntity\n  8\n{PATH_LAYER}\n")
            h += 1
    return "".join(out)


# ---------------------------------------------------------------- reading
def _xdata(entity):
    try:
        tags = entity.get_xdata(APPID)
    except Exception:  # DXFValueError when absent
        return None
    values = [t.value for t in tags]
    return values if values else None


def _merge(points: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Cluster points closer than ``tol`` (transitively). Returns (labels, representative index)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    # relabel clusters in order of first appearance; representative = first member
    first = np.full(labels.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(n))
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[labels].astype(np.int64), first[order]


def read_dxf(path, tolerance: float = 1e-6) -> Lattice:
    """Rebuild a lattice from a DXF file (see the module notes for the rules)."""
    import ezdxf

    path = Path(path)
    if not path.exists():
        raise InputFileError("no such file", path)
    if path.is_dir():
        raise InputFileError("is a folder, expected a DXF file", path)
    try:
        doc = ezdxf.readfile(path)
    except ezdxf.DXFStructureError as exc:
        raise InputFileError(f"not a valid DXF file ({str(exc).splitlines()[0] if str(exc) else 'structure error'})",
                             path) from None
    except OSError as exc:
        if "not a DXF file" in str(exc):
            raise InputFileError("not a DXF file", path) from None
        raise InputFileError(f"cannot read: {exc.strerror or exc}", path) from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise InputFileError(f"cannot read as DXF ({type(exc).__name__})", path) from None

    offset = None
    if doc.header.custom_vars.has_tag(OFFSET_PROPERTY):
        try:
            offset = np.array([float(v) for v in doc.header.custom_vars.get(OFFSET_PROPERTY).split()], dtype=np.float64)
            if offset.shape != (3,) or not np.all(np.isfinite(offset)):
                offset = None
        except ValueError:
            offset = None

    msp = doc.modelspace()
    point_xyz, point_info = [], []
    for e in msp.query("POINT"):
        point_xyz.append(_tup(e.dxf.location))
        x = _xdata(e)
        point_info.append(x if x and x[0] == "node" and len(x) >= 4 else None)
    lines, line_info, line_cls = [], [], []
    for e in msp.query("LINE"):
        if e.dxf.layer.upper() == PATH_LAYER:
            continue
        lines.append((_tup(e.dxf.start), _tup(e.dxf.end)))
        x = _xdata(e)
        line_info.append(x if x and x[0] == "beam" and len(x) >= 3 else None)
        line_cls.append(layer_class(e.dxf.layer))
    polys, poly_info, poly_layers = [], [], []
    for e in msp.query("POLYLINE"):
        if not e.is_3d_polyline:
            continue
        pts = np.array([_tup(v.dxf.location) for v in e.vertices], dtype=np.float64).reshape(-1, 3)
        if len(pts) < 2:
            continue
        polys.append(pts)
        poly_layers.append(e.dxf.layer)
        x = _xdata(e)
        poly_info.append(int(x[1]) if x and x[0] == "path" and len(x) >= 2 else None)
    if not lines and polys:  # a file of polylines only: each one is a beam
        for p, layer in zip(polys, poly_layers):
            lines.append((_tup(p[0]), _tup(p[-1])))
            line_info.append(None)
            line_cls.append(layer_class(layer))
        poly_for_line = list(range(len(polys)))
    else:
        poly_for_line = None

    ends = np.array([q for ln in lines for q in ln], dtype=np.float64).reshape(-1, 3)
    pts_global = np.vstack([np.array(point_xyz, dtype=np.float64).reshape(-1, 3), ends])
    if not np.all(np.isfinite(pts_global)):
        raise InputFileError("a POINT or LINE has a non-finite coordinate", path)
    if offset is None:
        offset = choose_offset(pts_global)
    local = pts_global - offset
    labels, rep = _merge(local, tolerance)
    n_nodes = len(rep)
    nodes = local[rep] if n_nodes else np.zeros((0, 3))
    node_points = np.zeros(n_nodes, dtype=np.int64)
    node_kind = np.zeros(n_nodes, dtype=np.int8)
    node_key = np.arange(n_nodes, dtype=np.int64)
    np_ = len(point_xyz)
    if np_ and all(info is not None for info in point_info):
        key = np.full(n_nodes, -1, dtype=np.int64)
        for j, info in enumerate(point_info):
            lab = labels[j]
            key[lab] = int(info[1])
            node_points[lab] = int(info[2])
            node_kind[lab] = int(info[3]) if int(info[3]) in NODE_KIND_NAMES else 0
        if np.all(key >= 0) and len(set(key.tolist())) == n_nodes:
            node_key = key
    order = np.argsort(node_key, kind="stable")
    renum = np.empty(n_nodes, dtype=np.int64)
    renum[order] = np.arange(n_nodes)
    nodes, node_points, node_kind = nodes[order], node_points[order], node_kind[order]

    edge_labels = renum[labels[np_:]].reshape(-1, 2) if lines else np.zeros((0, 2), dtype=np.int64)
    beam_key = np.arange(len(lines), dtype=np.int64)
    if lines and all(info is not None for info in line_info):
        keys = np.array([int(info[1]) for info in line_info], dtype=np.int64)
        if len(set(keys.tolist())) == len(keys):
            beam_key = keys
    paths_by_key = {}
    if poly_for_line is None:
        for p, key in zip(polys, poly_info):
            if key is not None:
                paths_by_key.setdefault(key, p)
    edges, paths, voxels, classes = [], [], [], []
    for j in np.argsort(beam_key, kind="stable"):
        a, b = edge_labels[j]
        if a == b:
            continue  # zero-length line (or shorter than the tolerance)
        edges.append((a, b))
        info = line_info[j]
        voxels.append(int(info[2]) if info is not None else 0)
        classes.append(line_cls[j])
        p = None
        if poly_for_line is not None:
            p = polys[poly_for_line[j]]
        elif info is not None and int(info[1]) in paths_by_key:
            p = paths_by_key[int(info[1])]
        paths.append(nodes[[a, b]] if p is None else p - offset)
    return Lattice(
        nodes=nodes,
        edges=np.array(edges, dtype=np.int64).reshape(-1, 2),
        offset=offset,
        node_points=node_points,
        node_kind=node_kind,
        edge_paths=paths,
        edge_voxels=np.array(voxels, dtype=np.int64),
        edge_class=classes,
        meta={"source": os.fspath(path)},
    )
