"""The fast path of DXF files: the model space's entities as text, both ways.

ezdxf's object model costs about 0.1 ms per entity to build and to write,
and as much to read; a raw skeleton graph of a noisy cloud has tens of
thousands of entities and of polyline vertices (``scripts/benchmark_dxf.py``:
20 s to write and 28 s to read with ezdxf alone, 1.3 s and 2.8 s here).  So

* :func:`entity_tags` formats the POINT, LINE and 3-D POLYLINE records
  exactly as ezdxf writes :func:`~.dxf.add_lattice_entities`' entities, for
  :func:`~.dxf.write_dxf` to put into the ENTITIES section of the document
  ezdxf wrote;
* :func:`read_fast` lets ezdxf's recover loader read an ASCII file without
  its ENTITIES section and parses that section with numpy
  (:func:`parse_entities`); anything it does not follow (binary DXF, tags
  that are not plain pairs) is left to ezdxf, whole.

``tests/test_dxf_ezdxf.py`` checks both against ezdxf doing all the work.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import dxf
from .dxf_damage import BINARY, ENDSEC, SECTION_HEAD, recover_document, repairs
from .dxf_rules import insunits_code

ENTITIES_HEAD = "  0\nSECTION\n  2\nENTITIES\n"


def entity_tags(plan, first_handle: int, owner: str, coords=None) -> str:
    """The tags ezdxf writes for :func:`add_lattice_entities`'s entities, handles from ``first_handle`` on.
    ``coords``: the lattice's coordinates as text, made once for this file and the lattice text file
    (:class:`~.coord_text.CoordinateText`; the same texts as ``repr`` here)."""
    from .coord_text import CoordinateText

    lat, r = plan.lat, repr
    out: list[str] = []
    h = first_handle
    coords = CoordinateText.of(lat, coords)
    if coords is not None and not np.array_equal(plan.offset, lat.offset):
        coords = None
    if coords is not None:
        r = str  # the texts are repr's already
        t = coords.nodes
        g = [(t[3 * i], t[3 * i + 1], t[3 * i + 2]) for i in range(lat.n_nodes)]
    else:
        g = plan.gnodes.tolist()

    def xdata(items) -> str:
        return f"1001\n{dxf.APPID}\n" + "".join(f"{code}\n{value}\n" for code, value in items)

    for i, (x, y, z) in enumerate(g):
        out.append(f"  0\nPOINT\n  5\n{h:X}\n330\n{owner}\n100\nAcDbEntity\n  8\n{dxf.NODE_LAYER}\n100\nAcDbPoint\n"
                   f" 10\n{r(x)}\n 20\n{r(y)}\n 30\n{r(z)}\n" + xdata(dxf._node_xdata(lat, i)))
        h += 1
    for k, (a, b) in enumerate(lat.edges.tolist()):
        (x1, y1, z1), (x2, y2, z2) = g[a], g[b]
        out.append(f"  0\nLINE\n  5\n{h:X}\n330\n{owner}\n100\nAcDbEntity\n  8\n{plan.beam_layers[k]}\n100\nAcDbLine\n"
                   f" 10\n{r(x1)}\n 20\n{r(y1)}\n 30\n{r(z1)}\n 11\n{r(x2)}\n 21\n{r(y2)}\n 31\n{r(z2)}\n"
                   + xdata(dxf._beam_xdata(lat, k, plan.attr_cols)))
        h += 1
    vertex = (f"  0\nVERTEX\n  5\n%X\n330\n{owner}\n100\nAcDbEntity\n  8\n{dxf.PATH_LAYER}\n100\nAcDbVertex\n"
              "100\nAcDb3dPolylineVertex\n 10\n%r\n 20\n%r\n 30\n%r\n 70\n32\n")
    vertex_text = vertex.replace("%r", "%s")
    for k in plan.paths:
        ph = h
        out.append(f"  0\nPOLYLINE\n  5\n{ph:X}\n330\n{owner}\n100\nAcDbEntity\n  8\n{dxf.PATH_LAYER}\n"
                   "100\nAcDb3dPolyline\n 66\n1\n 10\n0.0\n 20\n0.0\n 30\n0.0\n 70\n8\n" + xdata(dxf._path_xdata(k)))
        if coords is not None:  # the texts made once: %s of them is %r of their numbers
            t = coords.path(k)
            n = len(t) // 3
            out.append("".join(vertex_text % (h + 1 + j, t[3 * j], t[3 * j + 1], t[3 * j + 2]) for j in range(n)))
        else:
            pts = (lat.edge_paths[k] + plan.offset).tolist()
            n = len(pts)
            out.append("".join(vertex % (h + 1 + j, x, y, z) for j, (x, y, z) in enumerate(pts)))
        h += 1 + n
        out.append(f"  0\nSEQEND\n  5\n{h:X}\n330\n{ph:X}\n100\nAcDbEntity\n  8\n{dxf.PATH_LAYER}\n")
        h += 1
    return "".join(out)


def read_fast(data: bytes, path: Path):
    """An ASCII file: ezdxf reads it without its ENTITIES section, numpy parses that section.

    None when the file is binary or its ENTITIES section is not plain tag
    pairs (the caller then reads the whole file with ezdxf).
    """
    if data.startswith(BINARY):
        return None
    head = next((m for m in SECTION_HEAD.finditer(data) if m.group(1) == b"ENTITIES"), None)
    if head is None:
        return None
    end = ENDSEC.search(data, head.end() - 1)
    if end is None:
        return None
    body_end = end.start() + 1
    doc, auditor, logged = recover_document(data[:head.end()] + data[body_end:], path)
    try:
        body = data[head.end():body_end].decode(doc.encoding, errors="replace")
    except LookupError:
        body = data[head.end():body_end].decode("utf-8", errors="replace")
    ents = parse_entities(body)
    if ents is None:
        return None
    if doc.header.custom_vars.has_tag(dxf.OFFSET_PROPERTY):
        ents.set_offset(doc.header.custom_vars.get(dxf.OFFSET_PROPERTY))
    ents.generator = dxf.generator_of(doc)
    ents.insunits = insunits_code(doc.header)
    ents.warnings += repairs(auditor, logged)
    return ents


_KINDS = {"POINT": 1, "LINE": 2, "POLYLINE": 3, "VERTEX": 4, "SEQEND": 5, "ATTRIB": 6}


def parse_entities(body: str):
    """The POINTs, LINEs and 3-D POLYLINEs of an ENTITIES section's text (None if it is not plain tag pairs)."""
    lines = (body.replace("\r\n", "\n") if "\r" in body else body).split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    if len(lines) % 2:
        return None
    values = lines[1::2]
    try:
        codes = np.fromiter(map(int, lines[0::2]), dtype=np.int64, count=len(values))
    except ValueError:
        return None
    ents = dxf._Entities()
    if not len(codes):
        return ents
    starts = np.flatnonzero(codes == 0)
    if not len(starts) or starts[0] != 0:
        return None
    names = [values[i].strip() for i in starts]
    kind = np.array([_KINDS.get(n, 0) for n in names], dtype=np.int8)
    ent = np.cumsum(codes == 0) - 1  # the entity of each tag

    def last(code: int, conv, default, dtype):
        """Per entity: the value of its (last) tag ``code`` outside XDATA."""
        out = np.full(len(starts), default, dtype=dtype)
        at = np.flatnonzero(codes == code)
        if len(at):
            out[ent[at]] = list(map(conv, (values[i] for i in at)))
        return out

    try:
        wanted = np.isin(codes, (10, 20, 30, 11, 21, 31)) & (kind[ent] > 0)
        xyz = np.zeros((len(starts), 6))
        at = np.flatnonzero(wanted)
        col = np.searchsorted([10, 11, 20, 21, 30, 31], codes[at])
        xyz[ent[at], np.array([0, 3, 1, 4, 2, 5])[col]] = list(map(float, (values[i] for i in at)))
        flags = last(70, int, 0, np.int64)
        paper = last(67, int, 0, np.int64) == 1
    except ValueError:
        return None
    layer = np.full(len(starts), "0", dtype=object)
    at = np.flatnonzero(codes == 8)
    layer[ent[at]] = [values[i].strip() for i in at]
    try:
        info = _xdata_of(codes, values, ent, starts)
    except ValueError:
        return None
    tails = _xdata_tails(codes, values, ent, starts)

    # vertices belong to the POLYLINE before them (until its SEQEND)
    idx = np.arange(len(starts))
    seq = np.maximum.accumulate(np.where((kind == 3) | (kind == 5), idx, -1))
    owner = np.where(kind == 4, seq, -1)
    owner[owner >= 0] = np.where(kind[owner[owner >= 0]] == 3, owner[owner >= 0], -1)

    model = ~paper
    is3d = (kind == 3) & ((flags & 8) != 0)
    pts = np.flatnonzero((kind == 1) & model)
    ents.set_points(xyz[pts, :3], info[pts])
    lns = np.flatnonzero((kind == 2) & model)
    ents.set_lines(xyz[lns].reshape(-1, 2, 3), layer[lns].tolist(), info[lns],
                   [tails.get(int(i)) for i in lns] if tails else None)
    verts = np.flatnonzero(owner >= 0)
    by_owner = np.split(verts, np.flatnonzero(np.diff(owner[verts])) + 1) if len(verts) else []
    vertices = {int(owner[v[0]]): xyz[v, :3] for v in by_owner}
    for p in np.flatnonzero(is3d & model):
        ents.add_polyline(vertices.get(int(p), np.zeros((0, 3))), layer[p], info.path_key(p))
    other = model & ~np.isin(kind, (1, 2, 4, 5, 6)) & ~is3d  # vertices and attributes go with their owner
    other &= ~np.char.startswith(layer.astype(str), "APPLIANCE_")  # the appliances' faces (.dxf_appliances)
    ents.ignored.update(dxf._polyline_name(int(flags[i])) if kind[i] == 3 else names[i] for i in np.flatnonzero(other))
    return ents


def _xdata_of(codes: np.ndarray, values: list[str], ent: np.ndarray, starts: np.ndarray) -> "dxf._XData":
    """Every entity's TOWERSKEL XDATA: its first string (1000) and the integers (1070/1071) after it."""
    n = len(starts)
    label, ints = np.full(n, "", dtype=object), np.full((n, 3), -1, dtype=np.int64)
    apps = np.flatnonzero(codes == 1001)
    if not len(apps):
        return dxf._XData(label, ints)
    ours = np.zeros(len(codes), dtype=bool)
    ours[apps] = [values[i].strip() == dxf.APPID for i in apps]
    app_of = np.maximum.accumulate(np.where(codes == 1001, np.arange(len(codes)), -1))
    tags = np.flatnonzero(np.isin(codes, (1000, 1070, 1071)) & (app_of >= 0))
    tags = tags[ours[app_of[tags]] & (app_of[tags] >= starts[ent[tags]])]
    first_of = np.full(n, -1)
    first_of[ent[tags][::-1]] = tags[::-1]  # each entity's first tag of ours
    head = tags[(tags == first_of[ent[tags]]) & (codes[tags] == 1000)]
    label[ent[head]] = [values[i].strip() for i in head]
    rank = tags - first_of[ent[tags]]  # 0 for the label, 1.. for what follows it
    num = tags[(rank >= 1) & (rank <= 3) & (codes[tags] != 1000) & (label[ent[tags]] != "")]
    ints[ent[num], rank[np.searchsorted(tags, num)] - 1] = list(map(int, (values[i] for i in num)))
    return dxf._XData(label, ints)


def _xdata_tails(codes: np.ndarray, values: list[str], ent: np.ndarray, starts: np.ndarray) -> dict:
    """Entity -> its TOWERSKEL XDATA tags after the label and two integers, [(code, text)] (a beam's
    attributes, :func:`~.dxf._attr_pairs`); only the entities that have such tags."""
    apps = np.flatnonzero(codes == 1001)
    if not len(apps):
        return {}
    ours = np.zeros(len(codes), dtype=bool)
    ours[apps] = [values[i].strip() == dxf.APPID for i in apps]
    app_of = np.maximum.accumulate(np.where(codes == 1001, np.arange(len(codes)), -1))
    tags = np.flatnonzero(np.isin(codes, (1000, 1040, 1070, 1071)) & (app_of >= 0))
    tags = tags[ours[app_of[tags]] & (app_of[tags] >= starts[ent[tags]])]
    if not len(tags):
        return {}
    e = ent[tags]
    pos = np.arange(len(tags))
    first = np.maximum.accumulate(np.where(np.r_[True, e[1:] != e[:-1]], pos, 0))
    out: dict = {}
    for i in tags[pos - first >= 3].tolist():
        out.setdefault(int(ent[i]), []).append((int(codes[i]), values[i]))
    return out
