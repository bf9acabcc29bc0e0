"""Blender scenarios of the evidence per member (tests/blender/test_blender_evidence.py), one process each.

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/evidence_scenarios.py NAME WORKDIR

Real ``bpy`` (no mocks): the evidence the job measured written on the clean
lattice's mesh edges, the colours by evidence, the inferred members hidden
and selected, and a modeller's edit exported with the untouched members'
evidence and the hand-drawn member's origin.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from blender_helpers import run_scenario_main
from scanned_members import box_tower_frame
from scenarios import UTM, import_and_run, register, small_cloud


def _edge_attr(me, name, dtype):
    a = me.attributes[name]
    out = np.empty(len(a.data), dtype=dtype)
    a.data.foreach_get("value", out)
    return out


def _evidence_lattice():
    """A 2 x 2 x 6 m tower at UTM coordinates with its evidence measured: a leg placed by symmetry and a top
    horizontal without points (inferred), the rest backed by the points."""
    from towerskel.core.evidence import attach_evidence
    from towerskel.core.lattice import Lattice

    nodes, edges, cls = box_tower_frame()
    lat = Lattice(nodes, edges, offset=UTM, edge_class=cls)
    origin = np.array(["measured"] * lat.n_edges, dtype=object)
    origin[7] = "symmetry"
    lat.edge_attrs["origin"] = origin
    rng = np.random.default_rng(0)
    pts = []
    for k, (a, b) in enumerate(lat.edges):
        if k in (7, 16):
            continue
        t = rng.random(300)[:, None]
        pts.append(lat.nodes[a] + t * (lat.nodes[b] - lat.nodes[a]) + rng.normal(0, 0.01, (300, 3)))
    attach_evidence(lat, np.vstack(pts), 0.1)
    return lat


def _materials(obj):
    import bpy

    ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    return [ev.materials[p.material_index].name for p in ev.polygons]


def scenario_run_writes_the_evidence(workdir: Path):
    """Run on a small tower: the clean lattice's mesh edges carry the job's evidence of their member."""
    import bpy
    from towerskel.core.evidence import ORIGINS
    from towerskel.core.io import read_cloud
    from towerskel.core.job import JobSpec, run_job
    from towerskel.core.pipeline import PipelineParams
    from towerskel.towerskel_addon.lattice_object import lattice_from_object

    register()
    path = small_cloud(workdir, name="tower_ev")
    cloud_obj, obj = import_and_run(path, 0.08, 1, output_raw=False, output_clean=True)
    job = run_job(JobSpec(cloud=read_cloud(path), params=PipelineParams(resolution=0.08, threshold=1), clean=True))
    me = obj.data
    beam = _edge_attr(me, "beam_id", np.int32) - 1
    assert beam.min() >= 0 and len(np.unique(beam)) == job.clean.n_edges
    support = _edge_attr(me, "support", np.float32)
    assert np.allclose(support, job.clean.edge_attrs["support"][beam], atol=1e-6)
    pts = _edge_attr(me, "support_points", np.int32)
    assert np.array_equal(pts, job.clean.edge_attrs["support_points"][beam])
    origin = _edge_attr(me, "member_origin", np.int32)
    names = obj["towerskel_origins"].split(",")
    assert names == list(ORIGINS)
    assert [names[c - 1] for c in origin] == job.clean.edge_attrs["origin"][beam].tolist()
    back = lattice_from_object(obj)
    order = np.array(back.meta["beam_ids"]) - 1  # the built beam of each beam read back
    assert sorted(order.tolist()) == list(range(job.clean.n_edges))
    assert back.edge_attrs["origin"].tolist() == job.clean.edge_attrs["origin"][order].tolist()
    assert np.allclose(back.edge_attrs["support"], job.clean.edge_attrs["support"][order], atol=1e-6)
    assert np.array_equal(back.edge_attrs["support_points"], job.clean.edge_attrs["support_points"][order])
    report = obj.get("towerskel_report", "")
    assert '"evidence"' in report and '"median_support"' in report
    return {"members": int(job.clean.n_edges), "median_support": job.report["evidence"]["median_support"]}


def scenario_inferred_display_select_and_edit(workdir: Path):
    """A lattice with inferred members: their attributes, colour by evidence, hidden with Show Inferred off,
    selected by the operator; an edit (a member deleted, one drawn by hand) exported to DXF and text keeps
    the untouched members' evidence, the hand-drawn one is origin hand, the inferred ones on their layers."""
    import bpy
    import bmesh
    import ezdxf
    from towerskel.core.evidence import inferred_mask
    from towerskel.core.export.dxf import read_dxf
    from towerskel.core.export.text_format import read_lattice_text
    from towerskel.towerskel_addon import lattice_object as lo

    register()
    lat = _evidence_lattice()
    inf = inferred_mask(lat)
    assert inf.sum() == 2
    s = bpy.context.scene.towerskel
    obj = lo.create_lattice_object(bpy.context, lat, "evidence lattice", include_paths=False)
    bpy.context.view_layer.objects.active = obj
    me = obj.data
    beam = _edge_attr(me, "beam_id", np.int32) - 1
    assert np.array_equal(_edge_attr(me, "inferred", bool), inf[beam])
    colour = _edge_attr(me, "evidence_colour", np.int32)
    assert set(colour[inf[beam]].tolist()) == {6} and set(colour[~inf[beam]].tolist()) == {5}  # all >= 90 %
    # class colours by default; colour by evidence: green ramp end and the inferred orange for the inferred
    assert "TowerSkel inferred" not in _materials(obj)
    s.color_by_evidence = True
    used = set(_materials(obj))
    assert used == {"TowerSkel support 90-100 %", "TowerSkel inferred"}, used
    n_all = len(_materials(obj))
    s.show_inferred = False
    shown = _materials(obj)
    assert "TowerSkel inferred" not in shown and len(shown) < n_all
    s.show_inferred, s.color_by_evidence = True, False
    assert "TowerSkel leg" in set(_materials(obj))
    # select the inferred members (from Object Mode: Edit Mode with exactly their edges selected)
    assert bpy.ops.towerskel.select_inferred() == {"FINISHED"}
    assert obj.mode == "EDIT"
    bm = bmesh.from_edit_mesh(me)
    sel = np.array([e.select for e in bm.edges])
    assert np.array_equal(sel, inf[beam]), (sel.sum(), inf.sum())
    # the edit: delete the diagonal of face 0 (a measured member), draw a new edge by hand
    bm.edges.ensure_lookup_table()
    bm.verts.ensure_lookup_table()
    k_del = 20
    e_del = next(e for e, b in zip(bm.edges, beam) if b == k_del)
    bmesh.ops.delete(bm, geom=[e_del], context="EDGES")
    bm.verts.ensure_lookup_table()
    bm.edges.new((bm.verts[1], bm.verts[4]))
    bmesh.update_edit_mesh(me)
    bpy.ops.object.mode_set(mode="OBJECT")
    dxf_path = workdir / "edited.dxf"
    bpy.ops.towerskel.export_dxf(filepath=str(dxf_path), also_text=True)
    for back in (read_dxf(dxf_path), read_lattice_text(workdir / "edited.txt")):
        assert back.n_edges == lat.n_edges
        o = back.edge_attrs["origin"]
        assert o.tolist().count("hand") == 1 and np.isnan(back.edge_attrs["support"][o == "hand"]).all()
        kept = [k for k in range(lat.n_edges) if k != k_del]
        g = back.nodes + back.offset
        gl = lat.nodes + lat.offset
        # match each original member to the exported one by its end points
        for k in kept:
            a, b = gl[lat.edges[k]]
            near = lambda u, v: np.abs(u - v).max() < 1e-5  # noqa: E731 (metres, at UTM coordinates)
            j = next(j for j, (p, q) in enumerate(back.edges)
                     if (near(g[p], a) and near(g[q], b)) or (near(g[p], b) and near(g[q], a)))
            assert o[j] == lat.edge_attrs["origin"][k]
            assert abs(back.edge_attrs["support"][j] - lat.edge_attrs["support"][k]) < 1e-6
            assert back.edge_attrs["support_points"][j] == lat.edge_attrs["support_points"][k]
    layers = {e.dxf.layer for e in ezdxf.readfile(dxf_path).modelspace().query("LINE")}
    assert {"BEAMS_LEG_INFERRED", "BEAMS_HORIZONTAL_INFERRED", "BEAMS_INFERRED"} <= layers, layers
    return {"inferred": int(inf.sum()), "layers": sorted(layers)}


def scenario_moved_joint_drawn_and_exported_as_placed_by_hand(workdir: Path):
    """A joint the modeller moves: its members were measured where they no longer are, so they are drawn,
    selected and exported as placed by hand (origin hand, no evidence); the other members keep theirs."""
    import bpy
    import bmesh
    from towerskel.core.export.text_format import read_lattice_text
    from towerskel.towerskel_addon import display
    from towerskel.towerskel_addon import lattice_object as lo

    register()
    lat = _evidence_lattice()
    obj = lo.create_lattice_object(bpy.context, lat, "moved joint", include_paths=False)
    bpy.context.view_layer.objects.active = obj
    me = obj.data
    ends = np.array([tuple(e.vertices) for e in me.edges])
    at0 = np.flatnonzero((ends == 0).any(axis=1))  # the mesh edges at vertex 0: the bottom corner (a node)
    assert len(at0) == 4
    inferred_class = display.INFERRED_CLASS_MATERIAL
    before = _materials(obj).count(inferred_class)
    assert bpy.ops.towerskel.select_inferred() == {"FINISHED"}
    bm = bmesh.from_edit_mesh(me)
    selected_before = sum(e.select for e in bm.edges)
    bm.verts.ensure_lookup_table()
    bm.verts[0].co.x += 0.25  # the joint moved a quarter metre
    bmesh.update_edit_mesh(me)
    bpy.ops.object.mode_set(mode="OBJECT")
    after = _materials(obj).count(inferred_class)
    assert after > before, (before, after)
    assert bpy.ops.towerskel.select_inferred() == {"FINISHED"}
    bm = bmesh.from_edit_mesh(me)
    sel = np.array([e.select for e in bm.edges])
    assert sel.sum() == selected_before + 4 and sel[at0].all()
    bpy.ops.object.mode_set(mode="OBJECT")
    txt = workdir / "moved.txt"
    bpy.ops.towerskel.export_dxf(filepath=str(workdir / "moved.dxf"), also_text=True)
    back = read_lattice_text(txt)
    o = back.edge_attrs["origin"]
    g = back.nodes + back.offset
    corner = lat.nodes[0] + lat.offset + np.array([0.25, 0.0, 0.0])
    k0 = int(np.argmin(np.abs(g - corner).max(axis=1)))
    at_corner = (back.edges == k0).any(axis=1)
    assert at_corner.sum() == 4 and (o[at_corner] == "hand").all()
    assert np.isnan(back.edge_attrs["support"][at_corner]).all()
    assert (o[~at_corner] != "hand").all() and np.isfinite(back.edge_attrs["support"][~at_corner]).all()
    return {"hand": int((o == "hand").sum()), "drawn_inferred": [before, after]}


if __name__ == "__main__":
    run_scenario_main(globals())
