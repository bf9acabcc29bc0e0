"""Blender scenarios of the evidence's two lists (tests/blender/test_blender_review.py), one process each.

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/review_scenarios.py NAME WORKDIR

Real ``bpy``: a lattice lacking a member its points show gets an object of missed candidates beside it,
whose edge joins into the lattice as a member drawn by hand; a member drawn without points is selectable
by the edge attribute ``unbacked``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from blender_helpers import run_scenario_main
from scanned_members import box_tower_frame
from scenarios import UTM, register


def _review_lattice():
    """A 2 x 2 x 6 m tower at UTM coordinates, its evidence measured on points along every member but the
    top face's first horizontal (drawn without points: unbacked), and along a diagonal of face 1 the lattice
    lacks (a missed candidate): (lattice, the diagonal's ends in real-world coordinates)."""
    from towerskel.core.evidence import attach_evidence
    from towerskel.core.lattice import Lattice

    nodes, edges, cls = box_tower_frame(diagonals=False)
    lat = Lattice(nodes, edges, offset=UTM, edge_class=cls)
    rng = np.random.default_rng(0)
    missing = (nodes[1], nodes[6])  # face 1's diagonal, bottom to middle level
    pts = []
    for k, (a, b) in enumerate(lat.edges):
        if k == 16:  # the top face's first horizontal: no points
            continue
        t = rng.random(300)[:, None]
        pts.append(nodes[a] + t * (nodes[b] - nodes[a]) + rng.normal(0, 0.01, (300, 3)))
    t = rng.random(400)[:, None]
    pts.append(missing[0] + t * (missing[1] - missing[0]) + rng.normal(0, 0.01, (400, 3)))
    attach_evidence(lat, np.vstack(pts), 0.1)
    return lat, (missing[0] + UTM, missing[1] + UTM)


def scenario_candidates_object_and_unbacked_members(workdir: Path):
    import bpy
    from towerskel.core.export.text_format import read_lattice_text
    from towerskel.towerskel_addon import lattice_object as lo
    from towerskel.towerskel_addon.cloud_object import get_offset
    from towerskel.towerskel_addon.review_object import CANDIDATES_KIND, CANDIDATES_LINK

    register()
    lat, (a, b) = _review_lattice()
    assert lat.meta["evidence"]["missed"]["count"] == 1 and lat.meta["evidence"]["unbacked"]["count"] == 1
    obj = lo.create_lattice_object(bpy.context, lat, "review lattice", include_paths=False)
    cand = obj.get(CANDIDATES_LINK)
    assert cand is not None and cand.get("towerskel_kind") == CANDIDATES_KIND
    assert len(cand.data.edges) == 1 and cand.users_collection[0] == obj.users_collection[0]
    ends = np.array([tuple(v.co) for v in cand.data.vertices], dtype=np.float64) + get_offset(cand)
    # the candidate lies along the missing diagonal (its fitted line, within a few centimetres of the ends)
    d = min(np.abs(ends - [a, b]).max(), np.abs(ends - [b, a]).max())
    assert d < 0.25, (ends, a, b)
    pts_attr = cand.data.attributes["candidate_points"]
    assert pts_attr.domain == "EDGE" and pts_attr.data[0].value >= 300
    # the unbacked member: exactly the edge of beam 16
    me = obj.data
    unb = np.empty(len(me.edges), dtype=bool)
    me.attributes["unbacked"].data.foreach_get("value", unb)
    beam = np.empty(len(me.edges), dtype=np.int32)
    me.attributes["beam_id"].data.foreach_get("value", beam)
    assert np.flatnonzero(unb).tolist() == np.flatnonzero(beam - 1 == 16).tolist()
    n_before = len(me.edges)
    # keep the candidate: join it into the lattice (the lattice active), export: one member more, by hand
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    cand.select_set(True)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    assert bpy.ops.object.join() == {"FINISHED"}
    assert obj.get("towerskel_kind") == "lattice" and len(obj.data.edges) == n_before + 1
    out = workdir / "kept.dxf"
    bpy.ops.towerskel.export_dxf(filepath=str(out), also_text=True)
    back = read_lattice_text(workdir / "kept.txt")
    assert back.n_edges == lat.n_edges + 1
    assert back.edge_attrs["origin"].tolist().count("hand") == 1
    # a run without candidates removes the object: here, the same lattice refilled with none listed
    lat2, _ = _review_lattice()
    lat2.meta["evidence"]["missed"] = {**lat2.meta["evidence"]["missed"], "count": 0, "candidates": []}
    obj2 = lo.create_lattice_object(bpy.context, lat, "second", include_paths=False)
    c2 = obj2.get(CANDIDATES_LINK)
    assert c2 is not None
    lo.create_lattice_object(bpy.context, lat2, "second", include_paths=False, replace_obj=obj2)
    assert obj2.get(CANDIDATES_LINK) is None and "second missed candidates" not in bpy.data.objects
    return {"candidates": 1, "unbacked": int(unb.sum()), "edges": n_before + 1}


if __name__ == "__main__":
    run_scenario_main(globals())
