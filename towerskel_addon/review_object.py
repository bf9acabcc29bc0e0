"""The evidence's two lists in Blender (:mod:`towerskel.core.evidence_review`): the missed candidates as an
object of their own, the unbacked members selectable on the lattice.

* **Missed candidates** -- straight runs of points no member explains -- are the edges of a mesh object
  ``<lattice> missed candidates`` beside the lattice (same collection, same offset, drawn in front), one
  edge per candidate along its fitted line, with the edge attributes ``candidate_points`` (INT: the points
  of the run examined), ``candidate_length`` (FLOAT, m) and ``candidate_rank`` (INT, 1 the longest).  The
  modeller deletes the candidates that are no member, and joins the object into the lattice (select it,
  then the lattice, Ctrl J) to keep the rest: their edges become members drawn by hand (``beam_id`` 0,
  origin ``hand`` on export); merge each end onto its joint (the report's ``nearest_nodes``).  The
  lattice points at it (``towerskel_candidates``); a new run refills it, or removes it when the points
  show no candidate.
* **Unbacked members** -- points along under half their length -- carry the lattice's edge attribute
  ``unbacked`` (BOOLEAN, :data:`towerskel_addon.lattice_object.EVIDENCE_ATTRS`): Select > By Attribute
  in Edit Mode selects exactly them.
"""

from __future__ import annotations

import bpy
import numpy as np

from .cloud_object import KIND_KEY, linked, set_link, set_offset

#: the object kind (``towerskel_kind``) of a missed candidates' object
CANDIDATES_KIND = "missed_candidates"
#: the lattice's link to its missed candidates' object
CANDIDATES_LINK = "towerskel_candidates"
#: the candidates' colour in the viewport (the preview's chartreuse)
CANDIDATES_COLOUR = (0.6, 0.8, 0.0, 1.0)


def candidate_arrays(lat) -> dict:
    """The missed candidates of ``lat``'s evidence as mesh arrays in its local frame: ``verts`` (2n, 3),
    ``edges`` (n, 2), ``points`` and ``length`` (n,); None when the evidence has no list of them."""
    missed = (lat.meta.get("evidence") or {}).get("missed")
    if missed is None:
        return None
    cands = missed.get("candidates") or []
    off = np.asarray(lat.offset, dtype=np.float64)
    ends = np.array([[c["a"], c["b"]] for c in cands], dtype=np.float64).reshape(-1, 3) - off
    n = len(cands)
    return {"verts": ends, "edges": np.arange(2 * n, dtype=np.int64).reshape(-1, 2),
            "points": np.array([int(c["points"]) for c in cands], dtype=np.int64),
            "length": np.array([float(c["length_m"]) for c in cands], dtype=np.float64)}


def _fill(me, arr: dict) -> None:
    me.clear_geometry()
    me.vertices.add(len(arr["verts"]))
    me.edges.add(len(arr["edges"]))
    me.attributes["position"].data.foreach_set("vector", np.ascontiguousarray(arr["verts"], np.float32).ravel())
    me.edges.foreach_set("vertices", np.ascontiguousarray(arr["edges"], np.int32).ravel())
    for name, kind, values in (("candidate_points", "INT", arr["points"]),
                               ("candidate_length", "FLOAT", arr["length"]),
                               ("candidate_rank", "INT", np.arange(1, len(arr["points"]) + 1))):
        a = me.attributes.get(name) or me.attributes.new(name, kind, "EDGE")
        a.data.foreach_set("value", np.ascontiguousarray(values, np.int32 if kind == "INT" else np.float32))
    me.update()


def sync_candidates(context, lattice_obj, lat):
    """Make, refill or remove the missed candidates' object of ``lattice_obj`` (built from ``lat``); returns
    it, or None without candidates."""
    arr = candidate_arrays(lat)
    old = linked(lattice_obj, CANDIDATES_LINK)
    if old is not None and old.get(KIND_KEY) != CANDIDATES_KIND:
        old = None
    if arr is None or not len(arr["edges"]):
        if old is not None:
            bpy.data.objects.remove(old)
        set_link(lattice_obj, CANDIDATES_LINK, None)
        return None
    if old is not None:
        obj = old
        _fill(obj.data, arr)
    else:
        me = bpy.data.meshes.new(f"{lattice_obj.name} missed candidates")
        _fill(me, arr)
        obj = bpy.data.objects.new(me.name, me)
        colls = lattice_obj.users_collection or (context.collection,)
        colls[0].objects.link(obj)
    obj[KIND_KEY] = CANDIDATES_KIND
    set_offset(obj, lat.offset)
    obj.matrix_world = lattice_obj.matrix_world.copy()
    obj.show_in_front = True
    obj.color = CANDIDATES_COLOUR
    obj["towerskel_candidates_of"] = lattice_obj.name
    set_link(lattice_obj, CANDIDATES_LINK, obj)
    return obj
