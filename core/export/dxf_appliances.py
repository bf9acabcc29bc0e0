"""Appliances in DXF: one layer per type, each item as 3DFACEs (a box's six faces, a cylinder or a dish's
disc in facets), its record in XDATA, read back from the file.

Layers ``APPLIANCE_PANEL`` (colour 1), ``APPLIANCE_RRU`` (5), ``APPLIANCE_DISH``
(3), ``APPLIANCE_OMNI`` (6), ``APPLIANCE_OTHER`` (8).  A panel, a radio unit or
another item is its outer box; an omni antenna a 16-sided prism of its
diameter; a dish a 16-sided disc at its front face and the prism of its depth
behind it.  Every face carries the application ``TOWERSKEL`` XDATA
``("appliance", index)``; the first face of each item carries its record as
JSON strings too, so :func:`read_appliances_dxf` restores type, id, operator,
mount and the rest, with the centre and size from the faces themselves (moved
in CAD, the item is read where it now is).  Coordinates are real-world
(global), metres, like the lattice's.

:func:`write_appliances_dxf` writes a file of appliances alone;
:func:`add_appliance_entities` adds them to any ezdxf layout (the lattice's
DXF written with appliances, see :func:`add_to_lattice_dxf`).  The lattice
reader (:func:`.dxf.read_dxf`) leaves the ``APPLIANCE_`` layers out quietly.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..atomic_write import atomic_output
from ..errors import InputFileError

APPID = "TOWERSKEL"
LAYER_PREFIX = "APPLIANCE_"
LAYER_COLOURS = {"panel": 1, "rru": 5, "dish": 3, "omni": 6, "other": 8}
FACETS = 16
_CHUNK = 240


def layer_of(kind: str) -> str:
    return LAYER_PREFIX + kind.upper()


def _box_faces(c, ax, h):
    s = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=np.float64)
    q = c + (s * h) @ ax
    quads = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [[q[i] for i in f] for f in quads]


def _prism_faces(base, axis, u, v, radius, length, caps=(True, True)):
    ang = np.linspace(0, 2 * math.pi, FACETS + 1)[:-1]
    ring = np.array([math.cos(a) * u + math.sin(a) * v for a in ang]) * radius
    lo, hi = base + ring, base + axis * length + ring
    faces = [[lo[k], lo[(k + 1) % FACETS], hi[(k + 1) % FACETS], hi[k]] for k in range(FACETS)]
    for cap, pts, centre in zip(caps, (lo, hi), (base, base + axis * length)):
        if cap:
            faces += [[centre, pts[k], pts[(k + 1) % FACETS], pts[(k + 1) % FACETS]] for k in range(FACETS)]
    return faces


def appliance_faces(r) -> list[list[np.ndarray]]:
    """The 3DFACE corners (global) of one record (see the module doc)."""
    ax = r.axes()
    c = np.asarray(r.centre, dtype=np.float64)
    h = 0.5 * np.array(r.size)
    if r.type == "omni":
        return _prism_faces(c - ax[0] * h[0], ax[0], ax[1], ax[2], h[1], r.length_m)
    if r.type == "dish":
        return _prism_faces(c - ax[2] * r.depth_m, ax[2], ax[0], ax[1], h[0], r.depth_m)
    return _box_faces(c, ax, h)


def _record_tags(r) -> list:
    text = json.dumps(r.to_dict(), separators=(",", ":"))
    return [(1000, "record")] + [(1000, text[i:i + _CHUNK]) for i in range(0, len(text), _CHUNK)]


def add_appliance_entities(layout, records: list) -> None:
    """Add the 3DFACEs of ``records`` (global coordinates) to an ezdxf ``layout``, creating their layers."""
    doc = layout.doc
    if APPID not in doc.appids:
        doc.appids.add(APPID)
    for kind, colour in LAYER_COLOURS.items():
        if any(r.type == kind for r in records) and layer_of(kind) not in doc.layers:
            doc.layers.add(layer_of(kind), color=colour)
    for k, r in enumerate(records):
        for n, f in enumerate(appliance_faces(r)):
            e = layout.add_3dface([tuple(map(float, p)) for p in f], dxfattribs={"layer": layer_of(r.type)})
            tags = [(1000, "appliance"), (1071, k)] + (_record_tags(r) if n == 0 else [])
            e.set_xdata(APPID, tags)


def write_appliances_dxf(records: list, path, source: str = "") -> Path:
    """A DXF of the appliances alone (metres, real-world coordinates), written atomically."""
    import io

    from .dxf import INSUNITS_METRES

    import ezdxf

    doc = ezdxf.new("R2010", setup=False)
    doc.units = INSUNITS_METRES
    doc.header["$MEASUREMENT"] = 1
    if source:
        doc.header.custom_vars.append("TOWERSKEL_SOURCE", " ".join(str(source).splitlines())[:250])
    add_appliance_entities(doc.modelspace(), records)
    buf = io.StringIO()
    doc.write(buf)
    with atomic_output(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(buf.getvalue())
    return Path(path)


def add_to_lattice_dxf(path, records: list) -> Path:
    """Add the appliances' layers to a lattice DXF already written at ``path`` (rewritten atomically)."""
    import io

    import ezdxf

    doc = ezdxf.readfile(str(path))
    add_appliance_entities(doc.modelspace(), records)
    buf = io.StringIO()
    doc.write(buf)
    with atomic_output(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(buf.getvalue())
    return Path(path)


def read_appliances_dxf(path) -> list:
    """The appliances of a DXF (this module's layers): each item's record from its XDATA, its centre and size
    from its faces."""
    from ezdxf import recover
    from ezdxf.lldxf.const import DXFStructureError

    from ..inventory.record import ApplianceRecord

    p = Path(path)
    if not p.is_file():
        raise InputFileError("no such DXF file", p)
    try:
        doc, _ = recover.readfile(str(p))
    except (OSError, DXFStructureError) as exc:
        raise InputFileError(f"not a readable DXF ({exc})", p) from None
    faces: dict[int, list] = {}
    text: dict[int, str] = {}
    kinds: dict[int, str] = {}
    for e in doc.modelspace().query("3DFACE"):
        if not e.dxf.layer.upper().startswith(LAYER_PREFIX) or not e.has_xdata(APPID):
            continue
        tags = [t.value for t in e.get_xdata(APPID)]
        if len(tags) < 2 or tags[0] != "appliance":
            continue
        k = int(tags[1])
        faces.setdefault(k, []).extend(np.array(v.xyz if hasattr(v, "xyz") else v) for v in e.wcs_vertices())
        kinds[k] = e.dxf.layer.upper()[len(LAYER_PREFIX):].lower()
        if len(tags) > 2 and tags[2] == "record":
            text[k] = "".join(tags[3:])
    out = []
    for k in sorted(faces):
        v = np.unique(np.round(np.array(faces[k]), 9), axis=0)
        base = ApplianceRecord.from_dict(json.loads(text[k])) if k in text else None
        if base is None:
            c = v.mean(axis=0)
            ext = np.ptp(v, axis=0)
            out.append(ApplianceRecord(kinds[k], tuple(c), *sorted(ext, reverse=True), source="hand"))
            continue
        ax = base.axes()
        q = v @ ax.T
        lo, hi = q.min(axis=0), q.max(axis=0)
        mid = 0.5 * (lo + hi) @ ax
        size = hi - lo
        if base.type == "dish":  # the record's centre is the front face's
            mid = mid + ax[2] * 0.5 * size[2]
            size = np.array([size[0], size[1], size[2]])
        out.append(base.with_(centre=tuple(mid), length_m=float(size[0]), width_m=float(size[1]),
                              depth_m=float(size[2])))
    return out
