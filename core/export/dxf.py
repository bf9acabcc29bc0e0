"""DXF export and import of a lattice: the mapping between a lattice and ezdxf's entities.

The document is ezdxf's (``ezdxf.new("R2010")``): header, tables, layers,
the ``TOWERSKEL`` application id and the custom header properties are made
and written by ezdxf, and files are read with ezdxf's ``recover`` loader, so
every file passes ezdxf's audit and damaged files are repaired where ezdxf can.
:func:`write_dxf` takes the document's text from a stored copy of what ezdxf
writes (:mod:`.dxf_template`, checked against ezdxf by the tests), which
saves importing ezdxf (about 0.15 s) where the copy applies.

The file is 3-D, in metres (``$INSUNITS = 6``) and in real-world coordinates:
every coordinate is ``local + offset`` computed in float64 and written with
full float64 precision, so georeferenced towers keep their millimetres.

Layers
------
``NODES``
    one POINT per node (colour 7, white/black).
``BEAMS``
    one straight LINE per beam, node ``a`` to node ``b`` (colour 8, grey: the
    palette's unclassified neutral; it was 4, cyan, before 2026-12-25) --
    every beam when the lattice is unclassified (or ``by_class=False``),
    otherwise only the beams without a class.
``BEAMS_LEG``, ``BEAMS_DIAGONAL``, ``BEAMS_HORIZONTAL``, ``BEAMS_PLAN``, ``BEAMS_OTHER``, ``BEAMS_ARM``
    with ``by_class=True`` and a classified lattice, the LINE of each beam goes
    on the layer of its member class (leg 1 red, diagonal 5 blue,
    horizontal 3 green, plan 6 magenta, other 4 cyan, arm 192 purple: the hues of
    :mod:`towerskel.core.palette`; other was 8, grey, before 2026-12-25); a
    class outside :data:`MEMBER_CLASSES` gets ``BEAMS_<CLASS>`` in other's colour.
``<BEAM LAYER>_INFERRED`` (``BEAMS_LEG_INFERRED``, ..., ``BEAMS_INFERRED``)
    the LINE of each *inferred* member (its ``edge_attrs["origin"]`` is not
    ``measured``: placed by symmetry, a template, a bridge, ... -- see
    :mod:`towerskel.core.evidence`) goes on the inferred layer of its class,
    all in colour 30 (orange), so a CAD user can show, hide or select what the
    points do not back apart from the measured members.
``PATHS``
    with ``include_paths=True``, the followed polyline of each beam that is
    not straight (the centres of mass of its skeleton voxels) as a 3-D
    POLYLINE (colour 2, yellow).  A straight beam -- every member of a clean
    lattice -- is its LINE only, so a clean lattice has no ``PATHS`` layer.

Each entity carries XDATA under the application name ``TOWERSKEL``
(node id, points, kind; beam id and voxels, then the beam's attributes --
the evidence ``support`` (1040 real), ``support_points`` (1071 long),
``residual`` (1040), ``longest_gap`` (1040), ``origin`` (1000 string) -- as
pairs of a 1000 name and its value, a NaN left out; path's beam id) and the offset is
stored as the custom header property ``TOWERSKEL_OFFSET``, so
:func:`read_dxf` restores the lattice exactly.  CAD programs ignore both.
A generator's ground truth (``meta["generator"]``) names its generator in the
property ``TOWERSKEL_GENERATOR``, read back into ``meta["generator"]``, as
its text file's header does (``towerskel score`` refuses it as the lattice
to score).
:func:`add_lattice_entities` adds the same entities to any ezdxf layout.

:func:`read_dxf` also reads DXF files from elsewhere (or edited in CAD):
LINEs (on any layer but ``PATHS``) become beams, their endpoints merged into
nodes within ``tolerance`` (default 1e-6 m), POINTs become nodes too, and
the member class comes from a ``BEAMS_<CLASS>`` (or ``BEAMS_<CLASS>_INFERRED``)
layer name; the beams' attributes come from their XDATA, and in a file whose
beams carry them a LINE without TOWERSKEL XDATA (drawn in CAD) gets the
origin ``hand``; a file without
LINEs gives one beam per 3-D POLYLINE instead.  A file cut short, or one with
nothing a lattice is made of (no entities, only block references or only
faces), is refused with one line; what ezdxf had to repair or what was left
out (block references, 2-D polylines, faces beside the lines) is named in
``lattice.meta["warnings"]`` and logged (``logging``, shown on stderr by the
command line).

Speed: ezdxf's object model costs about 0.1 ms per entity each way, and a
raw skeleton graph of a noisy cloud has tens of thousands of entities, so
the model space's records are written and read as text by
:mod:`.dxf_fast` (checked against ezdxf's own entities); damaged and
unusable files are handled in :mod:`.dxf_damage`.
"""

from __future__ import annotations

import io
import logging
import os
from collections import Counter
from pathlib import Path

import numpy as np

from ..atomic_write import atomic_output
from ..cloud import choose_offset
from ..components import component_labels
from ..errors import InputFileError
from ..lattice import MEMBER_CLASSES, NODE_KIND_NAMES, Lattice
from ..palette import CLASS_SWATCHES, INFERRED

APPID = "TOWERSKEL"
OFFSET_PROPERTY = "TOWERSKEL_OFFSET"
SOURCE_PROPERTY = "TOWERSKEL_SOURCE"
#: a ground truth's generator (its ``meta["generator"]``, e.g. ``towerskel.synthetic``): read back into the
#: lattice's meta, so ``towerskel score`` tells a generator's truth in a DXF from a lattice to score
GENERATOR_PROPERTY = "TOWERSKEL_GENERATOR"
INSUNITS_METRES = 6

NODE_LAYER = "NODES"
BEAM_LAYER = "BEAMS"
PATH_LAYER = "PATHS"
CLASS_LAYER_PREFIX = "BEAMS_"

#: AutoCAD colour index per layer; the beams' are the palette's (:mod:`towerskel.core.palette`: the hues of
#: Blender, the IFC and the pictures -- leg red, diagonal blue, horizontal green, plan magenta, other cyan,
#: unclassified grey)
LAYER_COLOURS = {
    NODE_LAYER: 7,
    BEAM_LAYER: CLASS_SWATCHES[""].aci,
    PATH_LAYER: 2,
    **{"BEAMS_" + cls.upper(): s.aci for cls, s in CLASS_SWATCHES.items() if cls},
}
#: a class outside the palette: other's colour, as the pictures and Blender draw it
OTHER_CLASS_COLOUR = CLASS_SWATCHES["other"].aci
#: the layer of an inferred member is its class's with this suffix, all in this colour (orange)
INFERRED_SUFFIX = "_INFERRED"
INFERRED_COLOUR = INFERRED.aci
#: XDATA group codes of the beam attributes' values, by numpy kind
_ATTR_CODES = {"f": 1040, "i": 1071, "u": 1071, "b": 1071, "O": 1000, "U": 1000, "S": 1000}

def class_layer(cls: str) -> str:
    """Layer name for the beams of member class ``cls`` (``""`` -> ``BEAMS``)."""
    if not cls:
        return BEAM_LAYER
    name = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in cls.upper())
    return CLASS_LAYER_PREFIX + name


def layer_class(layer: str) -> str:
    """Member class of a beam layer (inverse of :func:`class_layer`; an inferred layer's too)."""
    up = layer.upper()
    if up.endswith(INFERRED_SUFFIX):
        up = up[: -len(INFERRED_SUFFIX)]
    if up.startswith(CLASS_LAYER_PREFIX) and len(up) > len(CLASS_LAYER_PREFIX):
        return up[len(CLASS_LAYER_PREFIX):].lower()
    return ""


# ---------------------------------------------------------------- writing
class _Layout:
    """What goes where: global coordinates, each beam's layer, the beams with a path, the layers."""

    def __init__(self, lat: Lattice, include_paths: bool, by_class: bool):
        lat.validate()
        self.lat = lat
        self.offset = np.asarray(lat.offset, dtype=np.float64)
        self.gnodes = lat.nodes + self.offset  # float64: millimetres survive at 10^6 m
        self.paths = _curved_paths(lat) if include_paths else []
        classified = by_class and any(lat.edge_class)
        self.beam_layers = [class_layer(c) if classified else BEAM_LAYER for c in lat.edge_class]
        if "origin" in lat.edge_attrs:
            from ..evidence import inferred_mask

            self.beam_layers = [name + INFERRED_SUFFIX if inf else name
                                for name, inf in zip(self.beam_layers, inferred_mask(lat).tolist())]
        wanted = [NODE_LAYER, BEAM_LAYER] + [class_layer(c) for c in MEMBER_CLASSES if classified]
        wanted += sorted(set(self.beam_layers) - set(wanted))
        if self.paths:
            wanted.append(PATH_LAYER)
        self.layers = [(name, INFERRED_COLOUR if name.endswith(INFERRED_SUFFIX)
                        else LAYER_COLOURS.get(name, OTHER_CLASS_COLOUR)) for name in wanted]
        self.attr_cols = _attr_columns(lat)

    def n_handles(self) -> int:
        return self.lat.n_nodes + self.lat.n_edges + sum(len(self.lat.edge_paths[k]) + 2 for k in self.paths)


def _curved_paths(lat: Lattice) -> list[int]:
    """Beams whose path is more than the straight segment between their nodes."""
    out = []
    for k, (a, b) in enumerate(lat.edges):
        p = lat.edge_paths[k]
        if not (len(p) == 2 and np.array_equal(p[0], lat.nodes[a]) and np.array_equal(p[1], lat.nodes[b])):
            out.append(k)
    return out


def _node_xdata(lat: Lattice, i: int) -> list:
    return [(1000, "node"), (1071, i), (1071, int(lat.node_points[i])), (1071, int(lat.node_kind[i]))]


def _attr_columns(lat: Lattice) -> list:
    """(name, XDATA group code, values as Python objects) of each beam attribute."""
    cols = []
    for name, col in lat.edge_attrs.items():
        code = _ATTR_CODES.get(col.dtype.kind)
        if code is None:
            continue
        conv = float if code == 1040 else int if code == 1071 else str
        cols.append((str(name), code, [conv(v) for v in col.tolist()]))
    return cols


def _beam_xdata(lat: Lattice, k: int, attr_cols=()) -> list:
    out = [(1000, "beam"), (1071, k), (1071, int(lat.edge_voxels[k]))]
    for name, code, values in attr_cols:
        v = values[k]
        if code == 1040 and v != v:  # NaN: left out (read back as NaN)
            continue
        if code == 1000 and not v:  # an empty string: left out (read back as "")
            continue
        out += [(1000, name), (code, v)]
    return out


def _path_xdata(k: int) -> list:
    return [(1000, "path"), (1071, k)]


def offset_text(offset) -> str:
    """The ``TOWERSKEL_OFFSET`` property's value: the three offsets, full float64 precision."""
    return " ".join(repr(float(v)) for v in offset)


def source_text(source) -> str:
    """The ``TOWERSKEL_SOURCE`` property's value: one line of at most 250 characters."""
    return " ".join(str(source).splitlines())[:250]


def new_document(layers=(), offset=None, source: str = "", extents=None, generator: str = ""):
    """An ezdxf R2010 drawing in metres with the TOWERSKEL appid, ``layers`` (name, colour), the offset property
    (and a ground truth's ``generator``)."""
    return _new_document(layers, None if offset is None else offset_text(offset),
                         source_text(source) if source else None, extents,
                         source_text(generator) if generator else None)


def _new_document(layers, offset_value: str | None, source_value: str | None, extents,
                  generator_value: str | None = None):
    """:func:`new_document` with the custom properties' values as written (None: no property)."""
    import ezdxf

    doc = ezdxf.new("R2010", setup=False)
    doc.units = INSUNITS_METRES
    doc.header["$MEASUREMENT"] = 1  # metric
    doc.header["$LUNITS"] = 2  # decimal
    doc.appids.add(APPID)
    if offset_value is not None:
        doc.header.custom_vars.append(OFFSET_PROPERTY, offset_value)
    if source_value is not None:
        doc.header.custom_vars.append(SOURCE_PROPERTY, source_value)
    if generator_value is not None:
        doc.header.custom_vars.append(GENERATOR_PROPERTY, generator_value)
    for name, colour in layers:
        doc.layers.add(name, color=colour)
    if extents is not None:  # lets CAD programs "zoom extents" straight away ($EXTMIN / $EXTMAX)
        msp = doc.modelspace()
        msp.dxf.extmin, msp.dxf.extmax = extents
    return doc


def ezdxf_document_text(layers, offset_value: str | None, source_value: str | None, extents,
                        n_handles: int, generator_value: str | None = None) -> tuple[str, int, str]:
    """The document ezdxf writes for :func:`write_dxf` with an empty model space whose entities will
    take ``n_handles`` handles: ``(text, first entity handle, model space block record handle)``.

    The entities take the handles from the first free one on; ezdxf's own
    records written on save come after them.
    """
    doc = _new_document(layers, offset_value, source_value, extents, generator_value)
    handles = doc.entitydb.handles
    first = int(str(handles), 16)
    handles.reset(f"{first + n_handles:X}")
    buf = io.StringIO()
    doc.write(buf)
    return buf.getvalue(), first, doc.modelspace().block_record_handle


def add_lattice_entities(layout, lattice: Lattice, include_paths: bool = True, by_class: bool = True) -> None:
    """Add the lattice's POINTs, LINEs and PATHS polylines (with XDATA) to an ezdxf ``layout``.

    The layers must exist in the layout's document (see :func:`new_document`);
    :func:`write_dxf` writes exactly these entities, faster.
    """
    plan = _Layout(lattice, include_paths, by_class)
    lat, g = plan.lat, plan.gnodes.tolist()
    for i in range(lat.n_nodes):
        layout.add_point(g[i], dxfattribs={"layer": NODE_LAYER}).set_xdata(APPID, _node_xdata(lat, i))
    for k, (a, b) in enumerate(lat.edges.tolist()):
        layout.add_line(g[a], g[b], dxfattribs={"layer": plan.beam_layers[k]}).set_xdata(
            APPID, _beam_xdata(lat, k, plan.attr_cols))
    for k in plan.paths:
        pts = (lat.edge_paths[k] + plan.offset).tolist()
        layout.add_polyline3d(pts, dxfattribs={"layer": PATH_LAYER}).set_xdata(APPID, _path_xdata(k))


def write_dxf(lattice: Lattice, path, include_paths: bool = True, by_class: bool = True, coords=None) -> Path:
    """Write ``lattice`` as a 3-D DXF (metres, real-world coordinates). Returns the path.  ``coords``: the
    lattice's coordinates as text when made already for its text file too (:class:`~.coord_text.CoordinateText`).

    The file is written to ``<name>.part`` and renamed, so a failure never
    leaves half a file (nor clobbers an existing one).
    """
    from . import dxf_fast, dxf_template

    path = Path(path)
    plan = _Layout(lattice, include_paths, by_class)
    lat = plan.lat
    extents = (tuple(plan.gnodes.min(axis=0).tolist()), tuple(plan.gnodes.max(axis=0).tolist())) \
        if lat.n_nodes else None
    source = lat.meta.get("source") or ""
    args = (plan.layers, offset_text(plan.offset), source_text(source) if source else None, extents, plan.n_handles())
    generator = lat.meta.get("generator") or ""
    # the same text without importing ezdxf, where it can (the stored text has no generator property)
    made = None if generator else dxf_template.document_text(*args)
    text, first, owner = made if made is not None else ezdxf_document_text(*args, source_text(generator) or None)
    at = text.find(dxf_fast.ENTITIES_HEAD)
    if at < 0:
        raise RuntimeError("ezdxf wrote no ENTITIES section")
    at += len(dxf_fast.ENTITIES_HEAD)
    with atomic_output(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text[:at])
        fh.write(dxf_fast.entity_tags(plan, first, owner, coords=coords))
        fh.write(text[at:])
    return path


# ---------------------------------------------------------------- reading
class _Entities:
    """What :func:`read_dxf` takes from a file's model space (global coordinates)."""

    def __init__(self):
        self.offset = None
        self.ours = False  # the file has TowerSkel's offset property
        self.generator = ""  # a ground truth's generator (the GENERATOR_PROPERTY), else ""
        self.point_xyz = np.zeros((0, 3))
        self.point_info = None  # (n, 3) node id, points, kind when every POINT has node XDATA
        self.line_ends = np.zeros((0, 2, 3))
        self.line_layers: list[str] = []
        self.line_info = np.zeros((0, 2), dtype=np.int64)  # (m, 2) beam id, voxels (-1 without beam XDATA)
        self.line_attrs: list = []  # per line: {name: (group code, value)} of its beam attributes, or None
        self.polys: list[np.ndarray] = []
        self.poly_layers: list[str] = []
        self.poly_keys: list[int | None] = []
        self.ignored: Counter = Counter()  # model-space entities of other types
        self.warnings: list[str] = []
        self.insunits = 0  # the header's $INSUNITS (see dxf_rules)
        self.zero_length = 0  # LINEs dropped for joining a node to itself (see dxf_rules)

    def set_offset(self, text) -> None:
        self.ours = True
        try:
            off = np.array([float(v) for v in str(text).split()], dtype=np.float64)
        except ValueError:
            return
        if off.shape == (3,) and np.all(np.isfinite(off)):
            self.offset = off

    def set_points(self, xyz, xdata: "_XData") -> None:
        self.point_xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        if len(xdata.label) and np.all(xdata.label == "node") and np.all(xdata.ints[:, :3] >= 0):
            self.point_info = xdata.ints[:, :3]

    def set_lines(self, ends, layers, xdata: "_XData", attrs=None) -> None:
        """``attrs``: per line, the TOWERSKEL XDATA tags after a beam's id and voxels ([(code, value)] or None)."""
        keep = np.array([layer.upper() != PATH_LAYER for layer in layers], dtype=bool)
        self.line_ends = np.asarray(ends, dtype=np.float64).reshape(-1, 2, 3)[keep]
        self.line_layers = [layer for layer, k in zip(layers, keep) if k]
        attrs = attrs if attrs is not None else [None] * len(layers)
        self.line_attrs = [_attr_pairs(a) if a and lab == "beam" else None
                           for a, lab, k in zip(attrs, xdata.label.tolist(), keep.tolist()) if k]
        beam = (xdata.label[keep] == "beam")[:, None] & (xdata.ints[keep, :2] >= 0)
        self.line_info = np.where(beam.all(axis=1)[:, None], xdata.ints[keep, :2], -1).reshape(-1, 2)

    def add_polyline(self, pts, layer: str, key: int | None) -> None:
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
        if len(pts) < 2:
            self.ignored["POLYLINE of one vertex"] += 1
            return
        self.polys.append(pts)
        self.poly_layers.append(layer)
        self.poly_keys.append(key)

    def is_empty(self) -> bool:
        return not (len(self.point_xyz) or len(self.line_ends) or self.polys)


class _XData:
    """The TOWERSKEL XDATA of some entities: the label (``node``, ``beam``, ``path`` or ``""``) and up to
    three integers (-1 where absent)."""

    def __init__(self, label, ints):
        self.label = np.asarray(label, dtype=object).reshape(-1)
        self.ints = np.asarray(ints, dtype=np.int64).reshape(-1, 3)

    @classmethod
    def of(cls, lists) -> "_XData":
        """From one list of values (or None) per entity, as ezdxf gives them."""
        label = [v[0] if v and isinstance(v[0], str) else "" for v in lists]
        ints = [[(x if isinstance(x, int) else -1) for x in (list(v[1:4]) if v else [])] + [-1] * (3 - len(v[1:4] if v else []))
                for v in lists]
        return cls(label, ints)

    def __getitem__(self, idx) -> "_XData":
        return _XData(self.label[idx], self.ints[idx])

    def path_key(self, i: int) -> int | None:
        return int(self.ints[i, 0]) if self.label[i] == "path" and self.ints[i, 0] >= 0 else None


def read_dxf(path, tolerance: float = 1e-6) -> Lattice:
    """Rebuild a lattice from a DXF file (see the module notes for the rules)."""
    from ..io.common import check_file
    from . import dxf_damage as damage, dxf_fast, dxf_rules as rules

    path = Path(path)
    check_file(path, "a DXF file", missing="no such file", empty_ok=True)  # never open a pipe or a device
    if path.is_dir():
        raise InputFileError("is a folder, expected a DXF file", path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputFileError(f"cannot read: {exc.strerror or exc}", path) from None
    damage.check_complete(data, path)
    ents = dxf_fast.read_fast(data, path)
    if ents is None:
        doc, auditor, logged = damage.recover_document(data, path)
        ents = _from_document(doc)
        ents.warnings += damage.repairs(auditor, logged)
    damage.check_usable(ents, path)
    ents.warnings += damage.left_out(ents)
    ents.warnings += rules.to_metres(ents, ents.insunits)
    rules.check_coordinates(ents, path)
    lat = _build_lattice(ents, path, tolerance)
    if ents.zero_length and not len(ents.point_xyz) and lat.n_edges:
        lat = lat.select_edges(np.ones(lat.n_edges, dtype=bool))  # no node a zero-length line left alone
    if ents.warnings:
        lat.meta["warnings"] = ents.warnings
        for w in ents.warnings:  # on stderr when the program set up no logging (the command line)
            logging.getLogger(__name__).warning("warning: %s: %s", path, w)
    return lat


def _polyline_name(flags: int) -> str:
    """How a POLYLINE that is not a 3-D polyline is named in the warnings."""
    return "polyface mesh" if flags & 64 else "polygon mesh" if flags & 16 else "2-D POLYLINE"


def _xdata(entity) -> list | None:
    if not entity.has_xdata(APPID):
        return None
    return [t.value for t in entity.get_xdata(APPID)] or None


def _xdata_tail(entity) -> list | None:
    """The entity's TOWERSKEL XDATA tags after the label and two integers, as (code, value)."""
    if not entity.has_xdata(APPID):
        return None
    tags = [(t.code, t.value) for t in entity.get_xdata(APPID)]
    return tags[3:] or None


def _attr_pairs(tags) -> dict:
    """``{name: (code, value)}`` from XDATA tags that alternate a 1000 name and its value; values as text
    (the fast reader) are converted by their group code."""
    out = {}
    for (c1, name), (code, value) in zip(tags[0::2], tags[1::2]):
        if c1 != 1000 or code not in (1000, 1040, 1070, 1071):
            continue
        try:
            value = float(value) if code == 1040 else int(value) if code in (1070, 1071) else str(value).strip()
        except ValueError:
            continue
        out[str(name).strip()] = (1071 if code == 1070 else code, value)
    return out


def _attr_arrays(ents: "_Entities", keep: np.ndarray, tagged: np.ndarray) -> dict:
    """The beams' attributes (``edge_attrs``) from their lines' XDATA, in the order ``keep``; a line without
    TowerSkel's beam XDATA (drawn in CAD) in a file whose beams carry attributes gets origin ``hand``."""
    found = [ents.line_attrs[j] if j < len(ents.line_attrs) else None for j in keep.tolist()]
    names: dict = {}
    for a in found:
        for name, (code, _) in (a or {}).items():
            names.setdefault(name, code)
    if not names:
        return {}
    out = {}
    for name, code in names.items():
        empty = float("nan") if code == 1040 else 0 if code == 1071 else ""
        col = [a[name][1] if a and name in a and a[name][0] == code else empty for a in found]
        if name == "origin" and code == 1000:
            col = [v if t else "hand" for v, t in zip(col, tagged[keep].tolist())]
        arr = np.empty(len(col), dtype=np.float64 if code == 1040 else np.int64 if code == 1071 else object)
        arr[:] = col
        out[name] = arr
    return out


def generator_of(doc) -> str:
    """The ground truth's generator a document names (its ``TOWERSKEL_GENERATOR`` property), or ``""``."""
    cv = doc.header.custom_vars
    return str(cv.get(GENERATOR_PROPERTY) or "").strip() if cv.has_tag(GENERATOR_PROPERTY) else ""


def _from_document(doc) -> _Entities:
    """The model space of an ezdxf document as :class:`_Entities`."""
    from .dxf_rules import insunits_code

    ents = _Entities()
    ents.insunits = insunits_code(doc.header)
    if doc.header.custom_vars.has_tag(OFFSET_PROPERTY):
        ents.set_offset(doc.header.custom_vars.get(OFFSET_PROPERTY))
    ents.generator = generator_of(doc)
    points, pinfo, ends, layers, linfo, lattrs = [], [], [], [], [], []
    for e in doc.modelspace():
        kind = e.dxftype()
        if kind == "POINT":
            points.append(tuple(e.dxf.location))
            pinfo.append(_xdata(e))
        elif kind == "LINE":
            ends.append((tuple(e.dxf.start), tuple(e.dxf.end)))
            layers.append(e.dxf.layer)
            linfo.append(_xdata(e))
            lattrs.append(_xdata_tail(e))
        elif kind == "POLYLINE" and e.is_3d_polyline:
            key = _XData.of([_xdata(e)]).path_key(0)
            ents.add_polyline([tuple(v.dxf.location) for v in e.vertices], e.dxf.layer, key)
        else:
            if not e.dxf.layer.upper().startswith("APPLIANCE_"):  # the appliances' faces (.dxf_appliances)
                ents.ignored[_polyline_name(e.dxf.flags) if kind == "POLYLINE" else kind] += 1
    ents.set_points(points, _XData.of(pinfo))
    ents.set_lines(ends, layers, _XData.of(linfo), lattrs)
    return ents


# ---------------------------------------------------------------- the lattice from the entities
def _merge(points: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Cluster points closer than ``tol`` (transitively). Returns (labels, representative index)."""
    from scipy.spatial import cKDTree

    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    labels = component_labels(n, cKDTree(points).query_pairs(tol, output_type="ndarray"))
    # labels are in order of first appearance; representative = first member
    first = np.full(labels.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(n))
    return labels, first


def _build_lattice(ents: _Entities, path: Path, tolerance: float) -> Lattice:
    from . import dxf_rules as rules

    line_ends, line_info = ents.line_ends, ents.line_info
    line_cls = [layer_class(layer) for layer in ents.line_layers]
    poly_for_line = None
    if not len(line_ends) and ents.polys:  # a file of polylines only: each one is a beam
        line_ends = np.array([(p[0], p[-1]) for p in ents.polys]).reshape(-1, 2, 3)
        line_cls = [layer_class(layer) for layer in ents.poly_layers]
        line_info = np.full((len(line_ends), 2), -1, dtype=np.int64)
        poly_for_line = ents.polys

    n_points = len(ents.point_xyz)
    pts_global = np.vstack([ents.point_xyz, line_ends.reshape(-1, 3)])
    if not np.all(np.isfinite(pts_global)):
        raise InputFileError("a POINT or LINE has a non-finite coordinate", path)
    offset = ents.offset if ents.offset is not None else choose_offset(pts_global)
    local = pts_global - offset
    labels, rep = _merge(local, tolerance)
    n_nodes = len(rep)
    nodes = local[rep] if n_nodes else np.zeros((0, 3))
    node_points = np.zeros(n_nodes, dtype=np.int64)
    node_kind = np.zeros(n_nodes, dtype=np.int8)
    node_key = np.arange(n_nodes, dtype=np.int64)
    if n_points and ents.point_info is not None:
        info = ents.point_info
        lab = labels[:n_points]
        key = np.full(n_nodes, -1, dtype=np.int64)
        key[lab] = info[:, 0]
        node_points[lab] = info[:, 1]
        node_kind[lab] = np.where(np.isin(info[:, 2], list(NODE_KIND_NAMES)), info[:, 2], 0)
        if np.all(key >= 0) and len(np.unique(key)) == n_nodes:
            node_key = key
    order = np.argsort(node_key, kind="stable")
    renum = np.empty(n_nodes, dtype=np.int64)
    renum[order] = np.arange(n_nodes)
    nodes, node_points, node_kind = nodes[order], node_points[order], node_kind[order]

    edge_nodes = renum[labels[n_points:]].reshape(-1, 2)
    tagged = line_info[:, 0] >= 0
    beam_key = np.arange(len(edge_nodes), dtype=np.int64)
    if np.all(tagged) and len(np.unique(line_info[:, 0])) == len(line_info):
        beam_key = line_info[:, 0]
    paths_by_key = {}
    if poly_for_line is None:
        for p, key in zip(ents.polys, ents.poly_keys):
            if key is not None:
                paths_by_key.setdefault(key, p)
    keep = np.argsort(beam_key, kind="stable")
    keep = rules.beam_lines(ents, keep, edge_nodes, tagged, tolerance,  # zero-length and repeated lines dropped
                            lambda j: poly_for_line[j] if poly_for_line is not None else
                            paths_by_key.get(int(line_info[j, 0])) if tagged[j] else None)
    edges = edge_nodes[keep]
    paths = []
    for j, (a, b) in zip(keep.tolist(), edges.tolist()):
        if poly_for_line is not None:
            p = poly_for_line[j]
        else:
            p = paths_by_key.get(int(line_info[j, 0])) if tagged[j] else None
        paths.append(nodes[[a, b]] if p is None else p - offset)
    return Lattice(
        nodes=nodes,
        edges=edges.reshape(-1, 2).astype(np.int64),
        offset=offset,
        node_points=node_points,
        node_kind=node_kind,
        edge_paths=paths,
        edge_voxels=np.where(tagged[keep], line_info[keep, 1], 0),
        edge_class=[line_cls[j] for j in keep.tolist()],
        meta={"source": os.fspath(path), **({"generator": ents.generator} if ents.generator else {})},
        edge_attrs=_attr_arrays(ents, keep, tagged) if poly_for_line is None else {},
    )
