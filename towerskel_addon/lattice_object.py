"""The lattice object: one mesh, vertices = nodes, edges = beams.

Mesh attributes (all written in bulk):

* point ``node_points`` (INT): cloud points in the node's voxels
* point ``degree`` (INT): beams meeting at the node (as built)
* point ``node_kind`` (INT): 1 end, 2 junction, 3 joint, 0 other
* point ``position_built`` / ``position_residual`` (FLOAT_VECTOR): the float32
  position as built and what float32 rounding took off it; an export adds
  the residual back to every vertex still at its built position, so
  untouched nodes leave Blender with their float64 coordinates (moved or
  added vertices have float32 local precision, about a micrometre)
* point ``path_vertex`` (BOOLEAN): an intermediate vertex of a followed path,
  not a node (vertices you add are nodes: the default is False)
* point ``beam_helper`` (BOOLEAN): the vertex a second beam between the same
  two nodes is drawn through (a mesh holds one edge per vertex pair); it is
  a path vertex, not a node: no node sphere, its two edges are marked as
  seams (drawn red in Edit Mode), and it is in the vertex group
  :data:`HELPER_GROUP`, so Select by vertex group finds them all
* edge ``beam_id`` (INT): 1 + the beam's index in the built lattice (0: an
  edge you drew)
* edge ``beam_length`` (FLOAT): the beam's length along its path, metres
* edge ``member_class`` (INT): 0 unclassified or drawn by hand, k+1 for
  ``MEMBER_CLASSES[k]``; the names are on the object as ``towerskel_classes``
* the evidence of each member, when the lattice has it (:mod:`towerskel.core.evidence`):
  edge ``support`` (FLOAT, the share of its length with points near it),
  ``support_points`` (INT), ``residual`` and ``longest_gap`` (FLOAT, m),
  ``member_origin`` (INT: 0 none, k+1 for ``evidence.ORIGINS[k]`` --
  measured, symmetry, template, bridge, extrapolated, unsupported, hand;
  the names are on the object as ``towerskel_origins``), ``inferred``
  (BOOLEAN: Select by Attribute finds them), ``evidence_colour`` (INT,
  what Colour by Evidence draws, :func:`display.evidence_codes`) and ``unbacked``
  (BOOLEAN: points along under half its length; the missed candidates are an
  object of their own, :mod:`.review_object`).  An export
  keeps the evidence of every member that came from the run and stays where
  the run put it; an edge drawn by hand, and a member with a vertex moved, is
  a member of origin ``hand`` (its evidence was measured where it no longer is)

Object ID properties: ``towerskel_kind = "lattice"``, ``towerskel_offset``
(3 doubles, global = world + offset), ``towerskel_fingerprint`` of the mesh as
built (to detect hand edits), ``towerskel_cloud`` (the source cloud object: a
pointer, so renaming either object keeps the link), ``towerskel_params`` and
``towerskel_report`` (JSON: the run's parameters and its report, which the
Statistics panel shows for the selected lattice).

:func:`lattice_from_object` reads the mesh back as the user left it.
"""

from __future__ import annotations

import hashlib
import json

import bpy
import numpy as np

from ..core.lattice import MEMBER_CLASSES, Lattice
from . import display
from .cloud_object import KIND_KEY, MeshData as _MeshData, get_offset, matrix_world64, set_link, set_offset

FINGERPRINT_KEY = "towerskel_fingerprint"
REPORT_KEY = "towerskel_report"
HELPER_GROUP = "TowerSkel doubled-beam helpers"


def _class_code(cls: str) -> int:
    return MEMBER_CLASSES.index(cls) + 1 if cls in MEMBER_CLASSES else 0


def lattice_mesh_arrays(lat: Lattice, include_paths: bool):
    """Vertices, edges and attribute arrays of the mesh for ``lat``."""
    m = lat.n_nodes
    verts = [lat.nodes]
    path_flag = [np.zeros(m, dtype=bool)]
    helper_flag = [np.zeros(m, dtype=bool)]
    edges: list[tuple[int, int]] = []
    beam_of_edge: list[int] = []
    nxt = m
    seen_pairs: set[tuple[int, int]] = set()
    for k, (a, b) in enumerate(lat.edges):
        a, b = int(a), int(b)
        inner = lat.edge_paths[k][1:-1] if include_paths else np.zeros((0, 3))
        pair = (min(a, b), max(a, b))
        helper = len(inner) == 0 and pair in seen_pairs
        if helper:
            # a parallel beam: a mesh can hold one edge per vertex pair, so route it
            # through its path's middle point (or the chord's midpoint)
            p = lat.edge_paths[k]
            inner = p[len(p) // 2][None] if len(p) > 2 else (0.5 * (lat.nodes[a] + lat.nodes[b]))[None]
        if len(inner) == 0:
            seen_pairs.add(pair)
        chain = [a] + list(range(nxt, nxt + len(inner))) + [b]
        if len(inner):
            verts.append(inner)
            path_flag.append(np.ones(len(inner), dtype=bool))
            helper_flag.append(np.full(len(inner), helper, dtype=bool))
            nxt += len(inner)
        edges.extend(zip(chain[:-1], chain[1:]))
        beam_of_edge.extend([k] * (len(chain) - 1))
    verts = np.concatenate(verts) if verts else np.zeros((0, 3))
    edges_a = np.array(edges, dtype=np.int64).reshape(-1, 2)
    beam_of_edge = np.array(beam_of_edge, dtype=np.int64)
    degree = np.zeros(len(verts), dtype=np.int64)
    degree[:m] = lat.degree()
    node_points = np.zeros(len(verts), dtype=np.int64)
    node_points[:m] = lat.node_points
    node_kind = np.zeros(len(verts), dtype=np.int64)
    node_kind[:m] = lat.node_kind
    lengths = lat.path_lengths() if lat.n_edges else np.zeros(0)
    codes = np.array([_class_code(c) for c in lat.edge_class], dtype=np.int64)
    evidence = {name: (kind, values[beam_of_edge] if len(beam_of_edge) else values[:0])
                for name, (kind, values) in _evidence_columns(lat).items()}
    return dict(
        evidence=evidence,
        verts=verts, edges=edges_a, path_vertex=np.concatenate(path_flag), beam_helper=np.concatenate(helper_flag),
        degree=degree, node_points=node_points, node_kind=node_kind,
        beam_id=beam_of_edge + 1,
        beam_length=lengths[beam_of_edge] if len(beam_of_edge) else np.zeros(0),
        member_class=codes[beam_of_edge] if len(beam_of_edge) else np.zeros(0, dtype=np.int64),
    )


#: the evidence's edge attributes on the mesh: name -> (the lattice's edge attribute, Blender type)
EVIDENCE_ATTRS = {"support": ("support", "FLOAT"), "support_points": ("support_points", "INT"),
                  "residual": ("residual", "FLOAT"), "longest_gap": ("longest_gap", "FLOAT"),
                  "member_origin": ("origin", "INT"), "inferred": (None, "BOOLEAN"),
                  "evidence_colour": (None, "INT"), "unbacked": (None, "BOOLEAN")}


def _origin_code(origin: str) -> int:
    from ..core.evidence import ORIGINS

    return ORIGINS.index(origin) + 1 if origin in ORIGINS else 0


def _evidence_columns(lat: Lattice) -> dict:
    """Per beam: mesh attribute name -> (Blender type, values); {} for a lattice without the evidence."""
    a = lat.edge_attrs
    if "origin" not in a and "support" not in a:
        return {}
    from ..core.evidence import inferred_mask

    k = lat.n_edges
    support = np.asarray(a["support"], dtype=np.float64) if "support" in a else np.full(k, np.nan)
    inferred = inferred_mask(lat)
    out = {}
    for name, (attr, kind) in EVIDENCE_ATTRS.items():
        if name == "member_origin":
            values = np.array([_origin_code(o) for o in a["origin"].tolist()], dtype=np.int64) if "origin" in a \
                else np.zeros(k, dtype=np.int64)
        elif name == "inferred":
            values = inferred
        elif name == "evidence_colour":
            values = display.evidence_codes(support, inferred)
        elif name == "unbacked":  # points along under half its length (towerskel.core.evidence_review)
            from ..core.evidence_review import UNBACKED_SHARE

            values = support < UNBACKED_SHARE
        elif attr in a:
            values = np.asarray(a[attr])
        else:
            values = np.full(k, np.nan) if kind == "FLOAT" else np.zeros(k, dtype=np.int64)
        out[name] = (kind, values)
    return out


def _set_attr(me, name, domain, kind, values):
    attr = me.attributes.get(name) or me.attributes.new(name, kind, domain)
    field = {"INT": "value", "FLOAT": "value", "BOOLEAN": "value", "FLOAT_VECTOR": "vector"}[kind]
    dtype = {"INT": np.int32, "FLOAT": np.float32, "BOOLEAN": bool, "FLOAT_VECTOR": np.float32}[kind]
    attr.data.foreach_set(field, np.ascontiguousarray(values, dtype=dtype).ravel())


def fill_mesh(me, lat: Lattice, include_paths: bool) -> None:
    arr = lattice_mesh_arrays(lat, include_paths)
    me.clear_geometry()
    me.vertices.add(len(arr["verts"]))
    me.edges.add(len(arr["edges"]))
    pos32 = np.ascontiguousarray(arr["verts"], dtype=np.float32)
    me.attributes["position"].data.foreach_set("vector", pos32.ravel())
    _set_attr(me, "position_built", "POINT", "FLOAT_VECTOR", pos32)
    _set_attr(me, "position_residual", "POINT", "FLOAT_VECTOR", arr["verts"] - pos32.astype(np.float64))
    me.edges.foreach_set("vertices", np.ascontiguousarray(arr["edges"], dtype=np.int32).ravel())
    for name in ("node_points", "degree", "node_kind"):
        _set_attr(me, name, "POINT", "INT", arr[name])
    _set_attr(me, "path_vertex", "POINT", "BOOLEAN", arr["path_vertex"])
    _set_attr(me, "beam_helper", "POINT", "BOOLEAN", arr["beam_helper"])
    helper = arr["beam_helper"]
    seams = (helper[arr["edges"][:, 0]] | helper[arr["edges"][:, 1]]) if len(arr["edges"]) else np.zeros(0, bool)
    me.edges.foreach_set("use_seam", np.ascontiguousarray(seams, dtype=bool))
    _set_attr(me, "beam_id", "EDGE", "INT", arr["beam_id"])
    _set_attr(me, "beam_length", "EDGE", "FLOAT", arr["beam_length"])
    _set_attr(me, "member_class", "EDGE", "INT", arr["member_class"])
    for name in EVIDENCE_ATTRS:  # a lattice without the evidence leaves none behind
        if name not in arr["evidence"] and me.attributes.get(name) is not None:
            me.attributes.remove(me.attributes[name])
    for name, (kind, values) in arr["evidence"].items():
        _set_attr(me, name, "EDGE", kind, values)
    me.update()


def _mark_helpers(obj) -> None:
    """The doubled-beam helper vertices in the vertex group :data:`HELPER_GROUP` (made when there are any)."""
    helper = _attr(obj.data, "beam_helper", len(obj.data.vertices), False, bool)
    group = obj.vertex_groups.get(HELPER_GROUP)
    if not helper.any():
        if group is not None:
            obj.vertex_groups.remove(group)
        return
    if group is None:
        group = obj.vertex_groups.new(name=HELPER_GROUP)
    group.add(np.flatnonzero(helper).tolist(), 1.0, "REPLACE")


def helper_count(obj) -> int:
    """How many doubled-beam helper vertices the lattice has now."""
    with _MeshData(obj, sync=False) as me:
        return int(_attr(me, "beam_helper", len(me.vertices), False, bool).sum())


#: fingerprints that also hash the edges' member classes (a class set by hand is an edit) start so
FINGERPRINT_V2 = "v2:"


def mesh_fingerprint(obj, sync: bool = True) -> str:
    """Hash of positions, edges, member classes and transform: changes with any hand edit."""
    with _MeshData(obj, sync) as me:
        return FINGERPRINT_V2 + _fingerprint(me, obj, classes=True)


def _fingerprint(me, obj, classes: bool = False) -> str:
    pos = np.empty(len(me.vertices) * 3, dtype=np.float32)
    me.attributes["position"].data.foreach_get("vector", pos)
    ed = np.empty(len(me.edges) * 2, dtype=np.int32)
    me.edges.foreach_get("vertices", ed)
    h = hashlib.sha256()
    h.update(np.int64([len(me.vertices), len(me.edges)]).tobytes())
    h.update(pos.tobytes())
    h.update(ed.tobytes())
    h.update(np.float32(matrix_world64(obj)).tobytes())
    if classes:
        h.update(_attr(me, "member_class", len(me.edges), 0, np.int32).tobytes())
    return h.hexdigest()


def is_lattice(obj) -> bool:
    return obj is not None and obj.type == "MESH" and obj.get(KIND_KEY) == "lattice"


def is_edited(obj, sync: bool = True) -> bool:
    """True when the mesh, its member classes or its transform differ from what was built (``sync``: include
    Edit Mode changes).  A lattice of a file made before the classes were hashed is compared without them."""
    stored = obj.get(FINGERPRINT_KEY)
    if isinstance(stored, str) and not stored.startswith(FINGERPRINT_V2):
        with _MeshData(obj, sync) as me:
            return stored != _fingerprint(me, obj)
    return stored != mesh_fingerprint(obj, sync)


def create_lattice_object(context, lat: Lattice, name: str, *, include_paths: bool, cloud_obj=None,
                          params: dict | None = None, replace_obj=None, report: dict | None = None):
    """New lattice object (or ``replace_obj`` refilled); the object sits where the cloud sits.

    Tube radius, node size and colouring come from the scene's display settings."""
    s = context.scene.towerskel
    if replace_obj is not None:
        obj = replace_obj
        fill_mesh(obj.data, lat, include_paths)
        display.set_tubes(obj, s.tube_radius, s.node_radius, s.color_by_class, *display.evidence_display(s))
    else:
        me = bpy.data.meshes.new(name)
        fill_mesh(me, lat, include_paths)
        obj = bpy.data.objects.new(name, me)
        display.add_tubes_modifier(obj, s.tube_radius, s.node_radius, s.color_by_class, *display.evidence_display(s))
        coll = cloud_obj.users_collection[0] if cloud_obj is not None and cloud_obj.users_collection else context.collection
        coll.objects.link(obj)
    _mark_helpers(obj)
    obj[KIND_KEY] = "lattice"
    set_offset(obj, lat.offset)
    obj["towerskel_classes"] = ",".join(MEMBER_CLASSES)
    from ..core.evidence import ORIGINS

    obj["towerskel_origins"] = ",".join(ORIGINS)
    set_link(obj, "towerskel_cloud", cloud_obj)
    obj["towerskel_params"] = json.dumps(params or {}, default=str)
    obj[REPORT_KEY] = json.dumps(report or {}, default=str)
    obj["towerskel_nodes"] = int(lat.n_nodes)
    obj["towerskel_beams"] = int(lat.n_edges)
    if replace_obj is not None:
        obj.matrix_world.identity()  # nodes are in the scene frame (the cloud's transform applied)
    obj[FINGERPRINT_KEY] = mesh_fingerprint(obj)
    from .review_object import sync_candidates

    sync_candidates(context, obj, lat)  # the points no member explains: edges to keep or delete
    return obj


def _attr(me, name, domain_len, default, dtype):
    a = me.attributes.get(name)
    if a is None or len(a.data) != domain_len:
        return np.full(domain_len, default, dtype=dtype)
    out = np.empty(domain_len, dtype=dtype if dtype is not bool else bool)
    a.data.foreach_get("value", out)
    return out


def moved_vertices(me) -> np.ndarray:
    """The vertices the modeller moved from where the run built them (``position`` not ``position_built``,
    both float32, compared exactly); none on a mesh without ``position_built``."""
    nv = len(me.vertices)
    built = me.attributes.get("position_built")
    if built is None or built.domain != "POINT" or len(built.data) != nv:
        return np.zeros(nv, dtype=bool)
    pos, b = np.empty(nv * 3, dtype=np.float32), np.empty(nv * 3, dtype=np.float32)
    me.attributes["position"].data.foreach_get("vector", pos)
    built.data.foreach_get("vector", b)
    return np.any(pos.reshape(-1, 3) != b.reshape(-1, 3), axis=1)


def lattice_from_object(obj) -> Lattice:
    """The lattice as the user left it, in the scene frame, offset kept (global = nodes + offset).

    Nodes are the vertices that are not intermediate path vertices, plus any
    path vertex whose degree is no longer 2; each chain of edges between two
    nodes is one beam (its polyline kept as ``edge_paths``).  Deleted,
    added and moved vertices and edges are taken as they are.
    """
    with _MeshData(obj) as me:
        return _lattice_from_mesh(me, obj)


def _lattice_from_mesh(me, obj) -> Lattice:
    nv, ne = len(me.vertices), len(me.edges)
    pos32 = np.empty(nv * 3, dtype=np.float32)
    me.attributes["position"].data.foreach_get("vector", pos32)
    pos32 = pos32.reshape(-1, 3)
    pos = pos32.astype(np.float64)
    moved = np.zeros(nv, dtype=bool)  # the vertices the modeller moved from where the run put them
    built, resid = me.attributes.get("position_built"), me.attributes.get("position_residual")
    if built is not None and resid is not None and len(built.data) == nv and len(resid.data) == nv:
        b = np.empty(nv * 3, dtype=np.float32)
        r = np.empty(nv * 3, dtype=np.float32)
        built.data.foreach_get("vector", b)
        resid.data.foreach_get("vector", r)
        same = np.all(b.reshape(-1, 3) == pos32, axis=1)
        pos[same] += r.reshape(-1, 3)[same].astype(np.float64)
        moved = ~same
    m = matrix_world64(obj)
    if not np.array_equal(m, np.eye(4)):
        pos = pos @ m[:3, :3].T + m[:3, 3]
    ed = np.empty(ne * 2, dtype=np.int32)
    me.edges.foreach_get("vertices", ed)
    ed = ed.reshape(-1, 2).astype(np.int64)
    path_v = _attr(me, "path_vertex", nv, False, bool)
    npts = _attr(me, "node_points", nv, 0, np.int32)
    kind = _attr(me, "node_kind", nv, 0, np.int32)
    cls_code = _attr(me, "member_class", ne, 0, np.int32)
    beam_id = _attr(me, "beam_id", ne, 0, np.int32)
    has_evidence = me.attributes.get("member_origin") is not None
    deg = np.bincount(ed.ravel(), minlength=nv)
    is_node = ~path_v | (deg != 2)
    adj: list[list[tuple[int, int]]] = [[] for _ in range(nv)]
    for e, (a, b) in enumerate(ed):
        adj[a].append((b, e))
        adj[b].append((a, e))
    used = np.zeros(ne, dtype=bool)
    chains: list[tuple[list[int], int]] = []  # (vertex chain, first edge)

    def walk(start: int, first_edge: int, nbr: int) -> list[int]:
        chain = [start]
        cur, e = nbr, first_edge
        used[e] = True
        while True:
            chain.append(cur)
            if is_node[cur]:
                return chain
            nxt = [(v, f) for v, f in adj[cur] if not used[f]]
            if not nxt:
                return chain
            cur, e = nxt[0]
            used[e] = True

    for v in np.flatnonzero(is_node):
        for nbr, e in adj[v]:
            if not used[e]:
                chains.append((walk(int(v), e, nbr), e))
    for e in np.flatnonzero(~used):  # a closed loop of path vertices only
        if used[e]:
            continue
        a, b = ed[e]
        is_node[a] = True
        chains.append((walk(int(a), int(e), int(b)), int(e)))
    split: list[tuple[list[int], int]] = []
    for chain, e in chains:
        if chain[0] == chain[-1] and len(chain) > 3:
            # a loop back to its own node: split at its middle vertex, which becomes a node
            h = len(chain) // 2
            is_node[chain[h]] = True
            split += [(chain[:h + 1], e), (chain[h:], e)]
        elif chain[0] != chain[-1]:
            split.append((chain, e))
    node_idx = np.flatnonzero(is_node)
    remap = -np.ones(nv, dtype=np.int64)
    remap[node_idx] = np.arange(len(node_idx))
    edges, paths, classes, ids = [], [], [], []
    for chain, e in split:
        a, b = remap[chain[0]], remap[chain[-1]]
        edges.append((a, b))
        paths.append(pos[chain])
        code = int(cls_code[e])
        classes.append(MEMBER_CLASSES[code - 1] if 1 <= code <= len(MEMBER_CLASSES) else "")
        ids.append(int(beam_id[e]))
    firsts = np.array([e for _, e in split], dtype=np.int64)
    placed = np.array([bool(moved[chain].any()) for chain, _ in split], dtype=bool)  # a vertex of it moved
    lat = Lattice(
        nodes=pos[node_idx], edges=np.array(edges, dtype=np.int64).reshape(-1, 2), offset=get_offset(obj),
        node_points=npts[node_idx], node_kind=kind[node_idx], edge_paths=paths, edge_class=classes,
        meta={"source": f"Blender object {obj.name}", "beam_ids": ids},
        edge_attrs=_evidence_from_mesh(me, obj, ne, firsts, beam_id, placed) if has_evidence else {},
    )
    return lat


def _evidence_from_mesh(me, obj, ne: int, firsts: np.ndarray, beam_id: np.ndarray, placed=None) -> dict:
    """Each beam's evidence (``edge_attrs``) from the mesh edge it starts with: as built for the members of
    the run left where the run put them (re-classed ones too); origin ``hand`` and no evidence for an edge
    drawn by hand and for a member with a vertex the modeller moved (``placed``: the points measured it where
    it no longer is)."""
    from ..core.evidence import ORIGINS

    names = str(obj.get("towerskel_origins", "") or ",".join(ORIGINS)).split(",")
    code = _attr(me, "member_origin", ne, 0, np.int32)[firsts]
    hand = beam_id[firsts] == 0
    if placed is not None:
        hand = hand | placed
    origin = np.empty(len(firsts), dtype=object)
    origin[:] = [names[c - 1] if 1 <= c <= len(names) else "" for c in code.tolist()]
    origin[hand] = "hand"
    out = {}
    for name, (attr, kind) in EVIDENCE_ATTRS.items():
        if attr is None or attr == "origin":
            continue
        if kind == "FLOAT":
            v = _attr(me, name, ne, np.nan, np.float32)[firsts].astype(np.float64)
            v[hand] = np.nan
        else:
            v = _attr(me, name, ne, 0, np.int32)[firsts].astype(np.int64)
            v[hand] = 0
        out[attr] = v
    out["origin"] = origin
    return out
