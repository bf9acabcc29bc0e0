"""Blender scenarios for tests/blender/test_blender_*.py, each run in its own process.

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/scenarios.py NAME WORKDIR [ARGS]

Blender's state is global, so every scenario starts a fresh interpreter with
the real ``bpy`` module (no mocks), registers the add-on with
``scripts/find_addon.py`` -- the package ``towerskel`` of this checkout, or,
for ``installed_extension``, the extension installed into the user folder
named by BLENDER_USER_RESOURCES -- and asserts what it checks; a failed
assert exits non-zero with the traceback.  A scenario that passes returns a
dict of figures, written as the JSON result the test reads
(``blender_helpers.run_scenario``).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np

from blender_helpers import find_towerskel, run_scenario_main

UTM = np.array([512_345.0, 5_801_234.0, 87.0])  # a UTM-sized shift


def fresh_scene():
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)


def register():
    """The checkout's package ``towerskel``, its add-on registered."""
    pkg, _ = find_towerskel("package")
    return pkg


def small_cloud(workdir: Path, shift=None, name="tower") -> Path:
    """A small synthetic tower (the core's generator), optionally shifted, as binary PLY."""
    from towerskel.core.io import write_ply
    from towerskel.core.synthetic import get_preset, build_tower, sample_cloud

    truth = build_tower(get_preset("default"))
    cloud = sample_cloud(truth, 60_000, seed=3)
    g = cloud.global_xyz()
    if shift is not None:
        g = g + shift
    path = workdir / f"{name}.ply"
    write_ply(path, g)
    return path


def objects_state():
    import bpy

    return sorted(o.name for o in bpy.data.objects), sorted(m.name for m in bpy.data.meshes)


def core_result(path: Path, r: float, t: int):
    from towerskel.core.io import read_cloud
    from towerskel.core.pipeline import PipelineParams, run_pipeline

    return run_pipeline(read_cloud(path), PipelineParams(resolution=r, threshold=t))


def import_and_run(path: Path, r=0.08, t=1, **settings):
    """Import and run with the raw skeleton only and a new object per run, unless ``settings`` say otherwise
    (the panel's defaults, clean lattice and replace on, are scenario ``defaults_and_replace``'s)."""
    import bpy

    s = bpy.context.scene.towerskel
    s.resolution, s.threshold = r, t
    s.output_clean, s.replace = False, False
    for k, v in settings.items():
        setattr(s, k, v)
    bpy.ops.towerskel.import_cloud(filepath=str(path))
    cloud = bpy.context.active_object
    bpy.ops.towerskel.run()
    return cloud, bpy.context.active_object


# ---------------------------------------------------------------- scenarios
def scenario_register(workdir: Path):
    import bpy

    tk = register()
    tk.register()  # twice: still fine
    assert hasattr(bpy.types.Scene, "towerskel")
    assert "towerskel.import_cloud" in [f"{c.bl_idname}" for c in bpy.types.Operator.__subclasses__()
                                        if hasattr(c, "bl_idname")]
    names = [f.__name__ for f in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()]
    assert names.count("menu_import") == 1, names
    tk.unregister()
    assert not hasattr(bpy.types.Scene, "towerskel")
    assert not hasattr(bpy.types, "TOWERSKEL_OT_run")
    names = [f.__name__ for f in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()]
    assert "menu_import" not in names
    names = [f.__name__ for f in bpy.types.TOPBAR_MT_file_export._dyn_ui_initialize()]
    assert "menu_export" not in names
    tk.register()
    assert hasattr(bpy.types, "TOWERSKEL_OT_run") and hasattr(bpy.types.Scene, "towerskel")


def _check_counts_and_coords(path: Path, r=0.08, t=1):
    from towerskel.towerskel_addon.lattice_object import lattice_from_object
    from towerskel.towerskel_addon.cloud_object import get_offset

    res = core_result(path, r, t)
    cloud_obj, lat_obj = import_and_run(path, r, t)
    core_lat = res.lattice
    assert core_lat.n_nodes > 20, core_lat.n_nodes
    assert lat_obj["towerskel_nodes"] == core_lat.n_nodes and lat_obj["towerskel_beams"] == core_lat.n_edges
    back = lattice_from_object(lat_obj)
    assert back.n_nodes == core_lat.n_nodes, (back.n_nodes, core_lat.n_nodes)
    assert back.n_edges == core_lat.n_edges, (back.n_edges, core_lat.n_edges)
    np.testing.assert_array_equal(get_offset(cloud_obj), core_lat.offset)
    err = np.abs(back.global_nodes() - core_lat.global_nodes()).max()
    assert err < 1e-6, err
    ours = sorted(tuple(sorted(map(int, e))) for e in back.edges)
    theirs = sorted(tuple(sorted(map(int, e))) for e in core_lat.edges)
    assert ours == theirs
    # attributes as documented
    me = lat_obj.data
    deg = np.empty(len(me.vertices), dtype=np.int32)
    me.attributes["degree"].data.foreach_get("value", deg)
    np.testing.assert_array_equal(deg[:core_lat.n_nodes], core_lat.degree())
    pts = np.empty(len(me.vertices), dtype=np.int32)
    me.attributes["node_points"].data.foreach_get("value", pts)
    np.testing.assert_array_equal(pts[:core_lat.n_nodes], core_lat.node_points)
    bid = np.empty(len(me.edges), dtype=np.int32)
    me.attributes["beam_id"].data.foreach_get("value", bid)
    assert set(bid.tolist()) == set(range(1, core_lat.n_edges + 1))
    # the report shown in the panel
    import bpy
    rep = json.loads(bpy.context.scene.towerskel.last_report)
    assert rep["graph"]["nodes"] == core_lat.n_nodes and rep["voxels"]["active_voxels"] == res.voxel_stats.active_voxels
    return cloud_obj, lat_obj, core_lat, err


def scenario_counts(workdir: Path):
    register()
    path = small_cloud(workdir)
    _, lat_obj, core_lat, err = _check_counts_and_coords(path)
    return {"nodes": core_lat.n_nodes, "beams": core_lat.n_edges, "max_err": float(err)}


def scenario_counts_utm(workdir: Path):
    import bpy

    register()
    path = small_cloud(workdir, shift=UTM, name="tower_utm")
    cloud_obj, lat_obj, core_lat, err = _check_counts_and_coords(path)
    off = np.array(cloud_obj["towerskel_offset"], dtype=np.float64)
    assert np.all(np.abs(off - UTM) < 100), off  # a local origin near the data, stored in float64
    me = cloud_obj.data
    pos = np.empty(len(me.vertices) * 3, dtype=np.float32)
    me.attributes["position"].data.foreach_get("vector", pos)
    assert np.abs(pos).max() < 100, "cloud must sit at a local origin"
    # with the followed paths as intermediate vertices the counts still match
    s = bpy.context.scene.towerskel
    s.include_paths = True
    bpy.context.view_layer.objects.active = cloud_obj
    bpy.ops.towerskel.run()
    from towerskel.towerskel_addon.lattice_object import lattice_from_object

    with_paths = bpy.context.active_object
    assert with_paths != lat_obj and len(with_paths.data.vertices) > core_lat.n_nodes
    back = lattice_from_object(with_paths)
    assert (back.n_nodes, back.n_edges) == (core_lat.n_nodes, core_lat.n_edges)
    assert np.abs(back.global_nodes() - core_lat.global_nodes()).max() < 1e-6
    # the object's transform is applied on export (rotate 90 degrees about z, then move)
    import math
    lat_obj.rotation_euler = (0.0, 0.0, math.pi / 2)
    lat_obj.location = (10.0, -4.0, 2.5)
    bpy.context.view_layer.update()
    moved = lattice_from_object(lat_obj)
    loc = core_lat.nodes
    want = np.column_stack([-loc[:, 1] + 10.0, loc[:, 0] - 4.0, loc[:, 2] + 2.5]) + core_lat.offset
    assert np.abs(moved.global_nodes() - want).max() < 1e-4, np.abs(moved.global_nodes() - want).max()
    return {"nodes": core_lat.n_nodes, "max_err": float(err), "offset": off.tolist()}


def scenario_units(workdir: Path):
    """A cloud in feet: imported with Units 'Feet' it sits in metres, the run re-reads the file in feet
    and gives the lattice of the same cloud in metres; 'From the file' reads the numbers as metres."""
    import bpy

    from towerskel.core.io import read_cloud, write_ply
    from towerskel.core.pipeline import PipelineParams, run_pipeline

    register()
    metres = small_cloud(workdir, shift=UTM, name="metres")
    feet = workdir / "feet.ply"
    write_ply(feet, read_cloud(metres).global_xyz() / 0.3048)
    s = bpy.context.scene.towerskel
    s.import_units = "ft"
    cloud_obj, lat_obj = import_and_run(feet, 0.08, 1)
    assert cloud_obj["towerskel_units"] == "ft"
    core = run_pipeline(read_cloud(feet, units="ft"), PipelineParams(resolution=0.08, threshold=1)).lattice
    assert lat_obj["towerskel_nodes"] == core.n_nodes and lat_obj["towerskel_beams"] == core.n_edges
    off = np.array(cloud_obj["towerskel_offset"], dtype=np.float64)
    assert np.all(np.abs(off - UTM) < 100), off  # metres, not feet
    height = float(np.ptp(np.array([v.co.z for v in cloud_obj.data.vertices])))
    s.import_units = "FILE"
    bpy.ops.towerskel.import_cloud(filepath=str(feet))
    as_metres = bpy.context.active_object
    assert as_metres["towerskel_units"] == ""
    height_as_m = float(np.ptp(np.array([v.co.z for v in as_metres.data.vertices])))
    assert abs(height_as_m / height - 1 / 0.3048) < 1e-3, (height, height_as_m)
    return {"nodes": core.n_nodes, "height": height}


def scenario_edit_roundtrip(workdir: Path):
    """Delete an edge, add a vertex and an edge, move a vertex; the DXF shows exactly that."""
    import bpy
    import bmesh
    import ezdxf

    register()
    path = small_cloud(workdir, shift=UTM, name="tower_edit")
    res = core_result(path, 0.08, 1)
    core = res.lattice
    off = core.offset
    cloud_obj, lat = import_and_run(path, 0.08, 1)
    g = core.global_nodes()
    m = core.n_nodes
    bpy.context.view_layer.objects.active = lat
    bpy.ops.object.mode_set(mode="EDIT")
    bm = bmesh.from_edit_mesh(lat.data)
    bm.verts.ensure_lookup_table()
    bm.edges.ensure_lookup_table()
    # the edge to delete: between two nodes, unique pair
    pairs = [tuple(sorted(map(int, e))) for e in core.edges]
    k_del = next(k for k, p in enumerate(pairs) if pairs.count(p) == 1)
    a_del, b_del = pairs[k_del]
    e_del = next(e for e in bm.edges if sorted(v.index for v in e.verts) == [a_del, b_del])
    bmesh.ops.delete(bm, geom=[e_del], context="EDGES")
    bm.verts.ensure_lookup_table()
    # add a vertex 1.5 m beside node c, and an edge from it to c
    c = int(core.edges[(k_del + 7) % core.n_edges][0])
    new_local = core.nodes[c] + np.array([1.5, 0.0, 0.25])
    v_c = bm.verts[c]
    v_new = bm.verts.new(new_local.tolist())
    bm.edges.new((v_new, v_c))
    bm.verts.ensure_lookup_table()
    # move node d by 0.3 m along y
    d = next(i for i in range(m) if i not in (a_del, b_del, c) and core.degree()[i] >= 2)
    bm.verts[d].co.y += 0.3
    bmesh.update_edit_mesh(lat.data)
    # exported while still in Edit Mode: the edits count
    bpy.ops.towerskel.export_dxf(filepath=str(workdir / "in_editmode.dxf"), also_text=False)
    bpy.ops.object.mode_set(mode="OBJECT")
    dxf = workdir / "edited.dxf"
    bpy.ops.towerskel.export_dxf(filepath=str(dxf), also_text=True)
    n_edit = len(ezdxf.readfile(workdir / "in_editmode.dxf").modelspace().query("LINE"))
    assert n_edit == core.n_edges, (n_edit, core.n_edges)  # one deleted, one added
    assert (workdir / "edited.txt").is_file()
    # the same export again replaces its own files; a hand-edited text file beside the DXF is kept
    bpy.ops.towerskel.export_dxf(filepath=str(dxf), also_text=True)
    (workdir / "edited.txt").write_text((workdir / "edited.txt").read_text() + "# my note\n")
    dxf_before = dxf.read_bytes()
    try:
        bpy.ops.towerskel.export_dxf(filepath=str(dxf), also_text=True)
    except RuntimeError as ex:
        assert "refusing to overwrite" in str(ex), ex
    else:
        raise AssertionError("a hand-edited text file was overwritten by the DXF export")
    assert (workdir / "edited.txt").read_text().endswith("# my note\n") and dxf.read_bytes() == dxf_before
    bpy.ops.towerskel.export_dxf(filepath=str(dxf), also_text=True, overwrite_text=True)  # asked: replaced
    assert not (workdir / "edited.txt").read_text().endswith("# my note\n")

    # expected segments in real-world coordinates
    moved = g.copy()
    moved[d, 1] += 0.3
    exp = []
    for k, (a, b) in enumerate(core.edges):
        if k != k_del:
            exp.append((moved[a], moved[b]))
    exp.append((new_local + off, moved[c]))
    doc = ezdxf.readfile(dxf)
    lines = [(np.array(e.dxf.start), np.array(e.dxf.end)) for e in doc.modelspace().query("LINE")]
    points = [np.array(e.dxf.location) for e in doc.modelspace().query("POINT")]
    assert len(lines) == len(exp), (len(lines), len(exp))
    assert len(points) == m + 1, (len(points), m + 1)

    def match(got, want, tol=1e-5):
        """One-to-one matching of segments (either direction) within ``tol`` metres."""
        G = np.array([np.concatenate(x) for x in got])
        left = list(range(len(G)))
        for p, q in want:
            w1, w2 = np.concatenate([p, q]), np.concatenate([q, p])
            if not left:
                return False
            cand = np.array(left, dtype=np.int64)
            d = np.minimum(np.abs(G[cand] - w1).max(axis=1), np.abs(G[cand] - w2).max(axis=1))
            j = int(np.argmin(d))
            if d[j] > tol:
                return False
            left.remove(int(cand[j]))
        return not left
    assert match(lines, exp)
    # the deleted edge is gone, and the unedited file would have had it
    assert not match(lines, exp + [(g[a_del], g[b_del])])
    # untouched nodes keep float64 coordinates; the moved and the new one are float32-local precise
    pts = np.array(points)
    for want, tol in ((g[(d + 1) % m], 1e-6), (moved[d], 1e-5), (new_local + off, 1e-5)):
        assert np.abs(pts - want).max(axis=1).min() < tol, want
    assert np.abs(pts - g[d]).max(axis=1).min() > 1e-4  # the old position of the moved node is gone
    # the offset in the DXF header
    assert "TOWERSKEL_OFFSET" in [k for k, _ in doc.header.custom_vars]


def scenario_rerun_keeps_edits(workdir: Path):
    """Replace previous refills an unedited lattice and never an edited one: that one is kept, the run makes a
    new object and warns; explicitly overwriting (overwrite_edited) refills it. Also for a lattice edited while
    the run works, and with the objects renamed in between (the links are pointers, not names)."""
    import bpy
    import bmesh
    from towerskel.towerskel_addon import lattice_object as lo
    from towerskel.towerskel_addon.cloud_object import linked, set_link

    register()
    path = small_cloud(workdir)
    cloud_obj, lat = import_and_run(path, 0.08, 1)
    s = bpy.context.scene.towerskel
    # unedited + replace: same object refilled, nothing new -- also after renaming both objects
    s.replace = True
    cloud_obj.name, lat.name = "renamed cloud", "renamed lattice"
    before = objects_state()
    bpy.context.view_layer.objects.active = cloud_obj
    s.threshold = 2
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    assert bpy.context.active_object == lat and objects_state() == before
    assert linked(lat, "towerskel_cloud") == cloud_obj and linked(cloud_obj, "towerskel_lattice") == lat
    assert not lo.is_edited(lat)
    # from the selected (renamed) lattice too: its cloud is found through the link
    bpy.context.view_layer.objects.active = lat
    assert bpy.ops.towerskel.run() == {"FINISHED"} and objects_state() == before
    # edit it (move one vertex)
    bm = bmesh.new()
    bm.from_mesh(lat.data)
    bm.verts.ensure_lookup_table()
    bm.verts[0].co.x += 0.5
    bm.to_mesh(lat.data)
    bm.free()
    assert lo.is_edited(lat)
    snap = lo.mesh_fingerprint(lat)
    # replace requested: the edited lattice is kept, a new object made, the link moves to it
    bpy.context.view_layer.objects.active = cloud_obj
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    new = bpy.context.active_object
    assert new != lat and lo.is_lattice(new) and lo.mesh_fingerprint(lat) == snap
    assert len(bpy.data.objects) == len(before[0]) + 1 and linked(cloud_obj, "towerskel_lattice") == new
    assert "done in" in s.status
    # edited while a (UI, threaded) run works: finish() checks and keeps the edits. The edit is made from
    # inside the pipeline call, i.e. during the work, as a user would during a long run
    import towerskel.core.job as pipeline  # the job module calls run_pipeline
    assert not lo.is_edited(new)
    real = pipeline.run_pipeline

    def run_and_user_edits(*a, **k):
        out = real(*a, **k)
        new.data.vertices[1].co.z += 0.2  # the user's edit, in the middle of the run
        return out
    pipeline.run_pipeline = run_and_user_edits
    try:
        bpy.context.view_layer.objects.active = cloud_obj
        n_obj = len(bpy.data.objects)
        assert bpy.ops.towerskel.run() == {"FINISHED"}
    finally:
        pipeline.run_pipeline = real
    assert lo.is_edited(new) and len(bpy.data.objects) == n_obj + 1 and bpy.context.active_object != new
    assert abs(new.data.vertices[1].co.z - new.data.attributes["position_built"].data[1].vector.z - 0.2) < 1e-5
    # replace with explicit overwrite: allowed
    bpy.context.view_layer.objects.active = cloud_obj
    set_link(cloud_obj, "towerskel_lattice", lat)
    bpy.ops.towerskel.run(overwrite_edited=True)
    assert bpy.context.active_object == lat and not lo.is_edited(lat)


def scenario_bad_input(workdir: Path):
    import bpy

    register()
    path = small_cloud(workdir)
    cloud_obj, lat = import_and_run(path, 0.08, 1)
    before = objects_state()
    snap = lat.data.vertices[0].co.copy(), len(lat.data.edges)

    def expect_error(fn, words):
        try:
            fn()
        except RuntimeError as ex:
            msg = str(ex)
            assert any(w in msg for w in words), msg
            assert "Traceback" not in msg, msg
            return msg
        raise AssertionError(f"no error for {fn}")

    msgs = [expect_error(lambda: bpy.ops.towerskel.import_cloud(filepath=str(workdir / "missing.ply")),
                         ["not found", "missing.ply"])]
    empty = workdir / "empty.xyz"
    empty.write_text("")
    msgs.append(expect_error(lambda: bpy.ops.towerskel.import_cloud(filepath=str(empty)), ["empty.xyz"]))
    garbage = workdir / "garbage.ply"
    garbage.write_bytes(b"ply\nformat nonsense\n\x00\x01")
    msgs.append(expect_error(lambda: bpy.ops.towerskel.import_cloud(filepath=str(garbage)), ["garbage.ply"]))
    s = bpy.context.scene.towerskel
    s.threshold = 1_000_000
    bpy.context.view_layer.objects.active = cloud_obj
    msgs.append(expect_error(lambda: bpy.ops.towerskel.run(), ["no lattice"]))
    s.threshold = 1
    # a blob whose skeleton is one node and no beam: no lattice either (no object of lone vertices)
    from towerskel.core.io import write_ply
    write_ply(workdir / "blob.ply", np.random.default_rng(0).normal(0.0, 0.3, (5000, 3)))
    bpy.ops.towerskel.import_cloud(filepath=str(workdir / "blob.ply"))
    blob = bpy.context.active_object
    before_blob = objects_state()
    s.resolution = 1.0
    msgs.append(expect_error(lambda: bpy.ops.towerskel.run(), ["no lattice"]))
    assert objects_state() == before_blob
    blob_mesh = blob.data
    bpy.data.objects.remove(blob)
    bpy.data.meshes.remove(blob_mesh)
    s.resolution = 0.08
    bpy.context.view_layer.objects.active = cloud_obj
    # source file gone: the run says so (nothing created)
    os.replace(path, workdir / "moved.ply")
    msgs.append(expect_error(lambda: bpy.ops.towerskel.run(), ["not found"]))
    # nothing created, nothing lost
    assert objects_state() == before
    assert (lat.data.vertices[0].co.copy(), len(lat.data.edges)) == snap
    # the export refuses a non-lattice with a report saying why (scenario export_refusals has more)
    bpy.context.view_layer.objects.active = cloud_obj
    msgs.append(expect_error(lambda: bpy.ops.towerskel.export_dxf(filepath=str(workdir / "cloud.dxf")),
                             ["is a TowerSkel point cloud, not a TowerSkel lattice"]))
    assert not (workdir / "cloud.dxf").exists()
    return {"messages": msgs}


def _expect_report(fn, words):
    """``fn`` (an operator call) must fail with a one-line Blender error report containing ``words``."""
    try:
        fn()
    except RuntimeError as ex:
        msg = str(ex).strip()
        assert words in msg, msg
        assert "Traceback" not in msg and "internal error" not in msg and "poll()" not in msg, msg
        return msg
    raise AssertionError(f"no error report (expected {words!r})")


def scenario_export_refusals(workdir: Path):
    """Export with nothing / a cube / a cloud active, a lattice or cloud without its offset, a folder as
    the file name: each a clear error report, no file written, nothing changed. A cube joined into the
    lattice is drawn and exported as beams."""
    import bpy
    import ezdxf
    from towerskel.towerskel_addon.lattice_object import is_edited

    register()
    path = small_cloud(workdir, shift=UTM, name="tower_refuse")
    cloud_obj, lat = import_and_run(path, 0.1, 1)
    off = np.array(lat["towerskel_offset"], dtype=np.float64)
    out = workdir / "x.dxf"
    msgs = []
    bpy.context.view_layer.objects.active = None
    msgs.append(_expect_report(lambda: bpy.ops.towerskel.export_dxf(filepath=str(out)), "no active object"))
    bpy.ops.mesh.primitive_cube_add(size=2.0, location=(0.0, 0.0, 0.0))
    cube = bpy.context.active_object
    before = objects_state()
    msgs.append(_expect_report(lambda: bpy.ops.towerskel.export_dxf(filepath=str(out)),
                               f"'{cube.name}' is a mesh object, not a TowerSkel lattice"))
    # the UI route (invoke) says so before any file browser opens
    msgs.append(_expect_report(lambda: bpy.ops.towerskel.export_dxf("INVOKE_DEFAULT"), "not a TowerSkel lattice"))
    bpy.context.view_layer.objects.active = cloud_obj
    msgs.append(_expect_report(lambda: bpy.ops.towerskel.export_dxf(filepath=str(out)), "point cloud"))
    # a lattice whose offset property was deleted / damaged: refused, never exported at local coordinates
    bpy.context.view_layer.objects.active = lat
    saved = list(lat["towerskel_offset"])
    del lat["towerskel_offset"]
    msgs.append(_expect_report(lambda: bpy.ops.towerskel.export_dxf(filepath=str(out)), "has lost its 'towerskel_offset'"))
    lat["towerskel_offset"] = "oops"
    msgs.append(_expect_report(lambda: bpy.ops.towerskel.export_dxf(filepath=str(out)), "has lost its 'towerskel_offset'"))
    lat["towerskel_offset"] = saved
    # the same for the cloud: the run is refused (a lattice at 5.8e6 m in float32 would lose centimetres)
    csaved = list(cloud_obj["towerskel_offset"])
    del cloud_obj["towerskel_offset"]
    bpy.context.view_layer.objects.active = cloud_obj
    msgs.append(_expect_report(lambda: bpy.ops.towerskel.run(), f"cloud '{cloud_obj.name}' has lost its"))
    cloud_obj["towerskel_offset"] = csaved
    # a folder given as the file name
    bpy.context.view_layer.objects.active = lat
    (workdir / "folder.dxf").mkdir()
    msgs.append(_expect_report(lambda: bpy.ops.towerskel.export_dxf(filepath=str(workdir / "folder.dxf")),
                               "is a folder"))
    assert not out.exists() and objects_state() == before and not is_edited(lat)
    # a cube joined into the lattice (Ctrl+J): drawn without crashing Blender (the tubes drop faces
    # before Split Edges; with the faces' UV corners Blender 5.0.1 corrupted memory here) and its
    # 12 edges exported as beams in the lattice's frame + offset
    n_beams = lat["towerskel_beams"]
    cube.location = (3.0, 4.0, 5.0)
    bpy.ops.object.select_all(action="DESELECT")
    cube.select_set(True)
    lat.select_set(True)
    bpy.context.view_layer.objects.active = lat
    bpy.ops.object.join()
    for _ in range(4):
        lat.data.update()
        bpy.context.view_layer.update()
        assert len(lat.evaluated_get(bpy.context.evaluated_depsgraph_get()).data.vertices) > 0
    assert bpy.ops.towerskel.export_dxf(filepath=str(out), also_text=False) == {"FINISHED"}
    doc = ezdxf.readfile(out)
    assert len(doc.modelspace().query("LINE")) == n_beams + 12
    pts = np.array([list(e.dxf.location) for e in doc.modelspace().query("POINT")])
    for c in np.array([[x, y, z] for x in (2, 4) for y in (3, 5) for z in (4, 6)], dtype=float) + off:
        assert np.abs(pts - c).max(axis=1).min() < 1e-5, c
    return {"messages": msgs}


def scenario_merge_edit_clean(workdir: Path):
    """Merge two vertices of the clean lattice (plus delete/add/move): the DXF holds exactly the edited mesh
    in real-world coordinates, each beam on its class layer; a rerun keeps the edited lattice and says so."""
    import bpy
    import bmesh
    import ezdxf
    from towerskel.core.lattice import MEMBER_CLASSES
    from towerskel.towerskel_addon import lattice_object as lo

    register()
    path = small_cloud(workdir, shift=UTM, name="tower_merge")
    s = bpy.context.scene.towerskel
    cloud_obj, lat = import_and_run(path, 0.08, 1, output_raw=False, output_clean=True)
    off = np.array(lat["towerskel_offset"], dtype=np.float64)
    n0, e0 = len(lat.data.vertices), len(lat.data.edges)
    bpy.context.view_layer.objects.active = lat
    bpy.ops.object.mode_set(mode="EDIT")
    bm = bmesh.from_edit_mesh(lat.data)
    bm.verts.ensure_lookup_table()
    bm.edges.ensure_lookup_table()
    # merge the two ends of one edge into the first end (Merge > At First)
    e = bm.edges[3]
    va, vb = e.verts
    keep = va.co.copy()
    gone = vb.co.copy()
    bmesh.ops.pointmerge(bm, verts=[va, vb], merge_co=keep)
    bm.verts.ensure_lookup_table()
    bm.edges.ensure_lookup_table()
    bmesh.ops.delete(bm, geom=[bm.edges[0]], context="EDGES")
    bm.verts.ensure_lookup_table()
    v_new = bm.verts.new((0.5, -2.0, 1.0))
    bm.verts.ensure_lookup_table()
    bm.edges.new((v_new, bm.verts[10]))
    bm.verts.index_update()
    new_i = v_new.index
    bm.verts[12].co.z += 0.25
    bmesh.update_edit_mesh(lat.data)
    bpy.ops.object.mode_set(mode="OBJECT")
    assert lo.is_edited(lat)
    me = lat.data
    nv, ne = len(me.vertices), len(me.edges)
    assert nv == n0 and ne < e0, (nv, n0, ne, e0)  # one merged away, one added; edges: merged, deleted, doubles
    pos = np.empty(nv * 3, np.float32)
    me.attributes["position"].data.foreach_get("vector", pos)
    pos = pos.reshape(-1, 3).astype(np.float64)
    ed = np.empty(ne * 2, np.int32)
    me.edges.foreach_get("vertices", ed)
    ed = ed.reshape(-1, 2)
    codes = np.empty(ne, np.int32)
    me.attributes["member_class"].data.foreach_get("value", codes)
    # inferred members (the points do not back them), edges drawn by hand and members with a vertex moved
    # (origin hand) go on the class's _INFERRED layer (towerskel.core.evidence)
    inferred, beam_id = np.zeros(ne, bool), np.zeros(ne, np.int32)
    me.attributes["inferred"].data.foreach_get("value", inferred)
    me.attributes["beam_id"].data.foreach_get("value", beam_id)
    inferred |= beam_id == 0
    built = np.empty(nv * 3, np.float32)
    me.attributes["position_built"].data.foreach_get("vector", built)
    moved = np.any(built.reshape(-1, 3) != pos.astype(np.float32), axis=1)
    assert moved[12] and set(np.flatnonzero(moved).tolist()) <= {12, new_i}, (np.flatnonzero(moved), pos[moved], new_i, nv)
    inferred |= moved[ed].any(axis=1)
    dxf = workdir / "merged.dxf"
    assert bpy.ops.towerskel.export_dxf(filepath=str(dxf), also_text=False) == {"FINISHED"}
    doc = ezdxf.readfile(dxf)
    got = [(np.array(l.dxf.start), np.array(l.dxf.end), l.dxf.layer) for l in doc.modelspace().query("LINE")]
    assert len(got) == ne, (len(got), ne)
    G = np.array([np.concatenate([p, q]) for p, q, _ in got])
    layers = [lay for *_, lay in got]
    left = set(range(len(G)))
    for (a, b), c, inf in zip(ed, codes, inferred):
        # untouched vertices carry float64 residuals: compare at 1e-5 m against the float32 mesh + offset
        w1 = np.concatenate([pos[a], pos[b]]) + np.tile(off, 2)
        w2 = np.concatenate([pos[b], pos[a]]) + np.tile(off, 2)
        cand = np.array(sorted(left))
        d = np.minimum(np.abs(G[cand] - w1).max(1), np.abs(G[cand] - w2).max(1))
        j = int(cand[np.argmin(d)])
        assert d.min() < 1e-5, d.min()
        want = (f"BEAMS_{MEMBER_CLASSES[c - 1].upper()}" if c > 0 else "BEAMS") + ("_INFERRED" if inf else "")
        assert layers[j] == want, (layers[j], want)
        left.remove(j)
    assert not left
    pts = np.array([list(p.dxf.location) for p in doc.modelspace().query("POINT")])
    assert len(pts) == nv
    g_keep, g_gone = np.array(keep[:]) + off, np.array(gone[:]) + off
    assert np.abs(pts - g_keep).max(axis=1).min() < 1e-5
    assert np.abs(pts - g_gone).max(axis=1).min() > 1e-3  # the merged-away vertex is gone
    assert np.abs(pts - (np.array([0.5, -2.0, 1.0]) + off)).max(axis=1).min() < 1e-5
    # rerun with Replace previous: the edited clean lattice is kept and a new one made (with a warning)
    snap = lo.mesh_fingerprint(lat)
    s.replace = True
    bpy.context.view_layer.objects.active = cloud_obj
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    new = bpy.context.active_object
    assert new != lat and lo.is_lattice(new) and lo.mesh_fingerprint(lat) == snap
    from towerskel.towerskel_addon.cloud_object import linked

    assert linked(cloud_obj, "towerskel_clean") == new


def scenario_sweep_and_jobs(workdir: Path):
    import bpy
    from towerskel.core.errors import Cancelled
    from towerskel.towerskel_addon.jobs import _Job

    register()
    # the threaded job: progress seen, Esc (cancel) raises Cancelled inside the work
    seen = []

    def work(progress):
        for i in range(1000):
            progress("loop", i / 1000)
            seen.append(i)
            import time
            time.sleep(0.001)
        return "done"
    job = _Job(work)
    job.thread.start()
    while not seen:
        pass
    job.cancel.set()
    job.thread.join(5)
    assert isinstance(job.error, Cancelled) and job.result is None and len(seen) < 1000
    # the pipeline itself stops on Cancelled from its progress callback
    path = small_cloud(workdir)
    from towerskel.core.io import read_cloud
    from towerskel.core.pipeline import PipelineParams, run_pipeline

    def cancel_at_skeleton(stage, frac):
        if stage == "skeletonize":
            raise Cancelled()
    try:
        run_pipeline(read_cloud(path), PipelineParams(resolution=0.08), progress=cancel_at_skeleton)
    except Cancelled:
        pass
    else:
        raise AssertionError("pipeline ignored Cancelled")
    bpy.ops.towerskel.import_cloud(filepath=str(path))
    s = bpy.context.scene.towerskel
    s.sweep_resolutions, s.sweep_thresholds = "0.08, 0.12", "1, 3"
    s.sweep_csv = str(workdir / "sweep.csv")
    bpy.ops.towerskel.sweep()
    rep = json.loads(s.sweep_report)
    assert len(rep["counts"]) == 4 and len(rep["voxels"]) == 2, rep
    assert (workdir / "sweep_counts.csv").is_file() and (workdir / "sweep_voxels.csv").is_file()
    return {"cancelled_after": len(seen), "sweep_runs": len(rep["counts"])}


def scenario_colors_and_thinning(workdir: Path):
    """File colours reach the cloud's Col attribute; a thinned display keeps every point for the run."""
    import bpy
    from towerskel.core.io import write_ply
    from towerskel.core.synthetic import build_tower, get_preset, sample_cloud

    register()
    truth = build_tower(get_preset("default"))
    cloud = sample_cloud(truth, 30_000, seed=2, colors=True)
    path = workdir / "coloured.ply"
    write_ply(path, cloud.global_xyz(), colors=cloud.colors)
    bpy.ops.towerskel.import_cloud(filepath=str(path), display_max_points=5000)
    obj = bpy.context.active_object
    assert len(obj.data.vertices) == 5000 and obj["towerskel_points_total"] == 30_000
    col = obj.data.color_attributes["Col"]
    rgba = np.empty(len(col.data) * 4, dtype=np.float32)
    col.data.foreach_get("color_srgb", rgba)
    assert 0.05 < rgba.reshape(-1, 4)[:, :3].mean() < 0.95 and np.ptp(rgba.reshape(-1, 4)[:, 0]) > 0.05
    s = bpy.context.scene.towerskel
    s.resolution = 0.1
    bpy.ops.towerskel.run()
    rep = json.loads(s.last_report)
    assert rep["points"] == 30_000, rep["points"]  # the file's points, not the 5000 shown
    s.points_source = "MESH"
    bpy.context.view_layer.objects.active = obj
    bpy.ops.towerskel.run()
    assert json.loads(s.last_report)["points"] == 5000


def scenario_clean_classes(workdir: Path):
    """The clean lattice's edges carry the member class, are drawn in the class colours and export per class."""
    import bpy
    import ezdxf
    from towerskel.core.lattice import MEMBER_CLASSES
    from towerskel.towerskel_addon.lattice_object import lattice_from_object

    register()
    path = small_cloud(workdir)
    s = bpy.context.scene.towerskel
    s.resolution, s.threshold, s.output_raw, s.output_clean = 0.08, 1, False, True
    bpy.ops.towerskel.import_cloud(filepath=str(path))
    bpy.ops.towerskel.run()
    obj = bpy.context.active_object
    assert obj.name.endswith("clean") and len(bpy.context.selected_objects) == 1
    me = obj.data
    codes = np.empty(len(me.edges), dtype=np.int32)
    me.attributes["member_class"].data.foreach_get("value", codes)
    back = lattice_from_object(obj)
    classes = set(back.edge_class)
    assert {"leg", "diagonal", "horizontal"} <= classes, classes
    assert set(codes.tolist()) == {MEMBER_CLASSES.index(c) + 1 for c in classes}
    ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    used = {ev.materials[p.material_index].name for p in ev.polygons}
    assert used == {f"TowerSkel {c}" for c in classes}, used
    cols = {bpy.data.materials[f"TowerSkel {c}"].diffuse_color[:] for c in classes}
    assert len(cols) == len(classes)  # one colour per class
    bpy.ops.towerskel.export_dxf(filepath=str(workdir / "clean.dxf"))
    layers = {e.dxf.layer for e in ezdxf.readfile(workdir / "clean.dxf").modelspace().query("LINE")}
    assert {f"BEAMS_{c.upper()}" for c in classes} == layers, layers


def scenario_menus_presets_precision(workdir: Path):
    """Defaults; every operator in View3D > Object > TowerSkel (what F3 searches); pipeline presets (user and
    built-in) with exact values; the typed resolution reaches the core exactly; a refused run clears the status."""
    import bpy
    from towerskel.core.pipeline import PipelineParams
    from towerskel.towerskel_addon import menus, presets

    tk = register()
    s = bpy.context.scene.towerskel
    assert s.output_raw and s.output_clean and s.replace, "defaults: raw + clean lattice, replace the unedited"
    threshold = s.bl_rna.properties["threshold"]
    assert "points" in threshold.name and "per voxel" in threshold.description.lower(), threshold.name
    # menus: the TowerSkel menu in View3D > Object, holding every operator of the workflow
    assert "menu_object" in [f.__name__ for f in bpy.types.VIEW3D_MT_object._dyn_ui_initialize()]
    assert hasattr(bpy.types, "TOWERSKEL_MT_main") and hasattr(bpy.types, "TOWERSKEL_MT_pipeline_presets")
    ops = [idname for idname, _, _ in menus.MENU_ITEMS]
    assert {"towerskel.import_cloud", "towerskel.auto_params", "towerskel.run", "towerskel.export_dxf"} <= set(ops)
    for idname in ops:
        group, name = idname.split(".")
        assert getattr(getattr(bpy.ops, group), name).get_rna_type().identifier, idname
    # presets: save the current parameters, change them, apply the preset: back, exactly as typed
    s.resolution, s.threshold, s.min_branch_length, s.output_raw = 0.05, 4, 2, False
    assert bpy.ops.towerskel.pipeline_preset_add(name="Test tower") == {"FINISHED"}
    user_presets = Path(bpy.utils.user_resource("SCRIPTS", path="presets/" + presets.SUBDIR))
    saved = user_presets / "Test_tower.py"
    assert saved.is_file() and Path(os.environ["BLENDER_USER_RESOURCES"]) in saved.parents, saved
    text = saved.read_text()
    assert "scene.towerskel.resolution = 0.05\n" in text and "threshold = 4" in text, text
    s.resolution, s.threshold, s.min_branch_length, s.output_raw = 0.2, 1, 0, True
    bpy.ops.script.execute_preset(filepath=str(saved), menu_idname=presets.TOWERSKEL_MT_pipeline_presets.bl_idname)
    assert (s.threshold, s.min_branch_length, s.output_raw) == (4, 2, False)
    from towerskel.towerskel_addon.props import typed_value

    assert typed_value(s.resolution) == 0.05 and s.resolution != 0.05  # float32 in Blender, 0.05 to the core
    builtin = sorted(Path(presets.BUILTIN).glob("*.py"))
    assert len(builtin) >= 2 and presets.BUILTIN in presets.preset_paths()
    quick = next(p for p in builtin if "10_cm" in p.name)
    bpy.ops.script.execute_preset(filepath=str(quick), menu_idname=presets.TOWERSKEL_MT_pipeline_presets.bl_idname)
    assert typed_value(s.resolution) == 0.1 and s.output_raw and s.output_clean
    # the typed 0.05 reaches the core as 0.05: parameters, report and lattice equal the core's at 0.05
    path = small_cloud(workdir)
    bpy.ops.towerskel.import_cloud(filepath=str(path))
    cloud_obj = bpy.context.active_object
    s.resolution, s.threshold, s.min_branch_length = 0.05, 2, 0
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    rep = json.loads(s.last_report)
    assert rep["params"]["resolution"] == 0.05 and rep["voxels"]["resolution"] == 0.05, rep["params"]
    from towerskel.core.io import read_cloud
    from towerskel.core.job import JobSpec, run_job
    from towerskel.towerskel_addon.cloud_object import linked
    from towerskel.towerskel_addon.lattice_object import lattice_from_object

    core = run_job(JobSpec(cloud=read_cloud(path), params=PipelineParams(resolution=0.05, threshold=2), clean=True))
    raw = linked(cloud_obj, "towerskel_lattice")
    assert json.loads(raw["towerskel_params"])["resolution"] == 0.05
    err = np.abs(lattice_from_object(raw).global_nodes() - core.raw.global_nodes()).max()
    assert raw["towerskel_nodes"] == core.raw.n_nodes and err < 1e-9, err
    # a refused run: the status says so, not the previous run's "done"
    assert "done in" in s.status
    s.output_raw = s.output_clean = False
    msg = _expect_report(lambda: bpy.ops.towerskel.run(), "choose at least one output")
    assert s.status.startswith("TowerSkel run: not run: choose at least one output") and "done" not in s.status
    s.output_raw = s.output_clean = True
    tk.unregister()
    assert "menu_object" not in [f.__name__ for f in bpy.types.VIEW3D_MT_object._dyn_ui_initialize()]
    assert not hasattr(bpy.types, "TOWERSKEL_MT_main")
    return {"refused": msg, "max_err": float(err)}


def scenario_display_and_statistics(workdir: Path):
    """Display settings reach every TowerSkel object; colour by class off draws one colour; the light background
    is a white world and goes back; the Statistics box follows the selected lattice."""
    import bpy
    from towerskel.towerskel_addon import display
    from towerskel.towerskel_addon.cloud_object import linked
    from towerskel.towerskel_addon.panel import shown_report

    register()
    path = small_cloud(workdir)
    cloud_obj, first = import_and_run(path, 0.08, 1, output_clean=True)
    first_raw = linked(cloud_obj, "towerskel_lattice")
    s = bpy.context.scene.towerskel
    s.threshold = 3
    bpy.context.view_layer.objects.active = cloud_obj
    assert bpy.ops.towerskel.run() == {"FINISHED"}  # replace off: a second pair of lattices
    second = bpy.context.active_object
    lattices = [o for o in bpy.data.objects if o.get("towerskel_kind") == "lattice"]
    assert len(lattices) == 4 and second != first
    # statistics: the selected lattice's own run, the cloud's newest, the scene's last
    bpy.context.view_layer.objects.active = first_raw
    about, rep = shown_report(bpy.context)
    assert about == f"Lattice {first_raw.name} (as built by its run)" and rep["params"]["threshold"] == 1, (
        about, rep["params"])
    bpy.context.view_layer.objects.active = second
    assert shown_report(bpy.context)[1]["params"]["threshold"] == 3
    bpy.context.view_layer.objects.active = cloud_obj
    about, rep = shown_report(bpy.context)
    assert about.startswith(f"Lattice {second.name} (") and rep["params"]["threshold"] == 3
    bpy.context.view_layer.objects.active = None
    assert shown_report(bpy.context)[0] == "Last run"
    # display: tube, node and point sizes on every TowerSkel object at once
    s.tube_radius, s.node_radius, s.point_radius = 0.06, 0.12, 0.02
    for lat in lattices:  # a raw skeleton beside its cloud's clean lattice at half the sizes
        k = display.lattice_scale(lat)
        assert k == (0.5 if " lattice" in lat.name else 1.0), (lat.name, k)
        assert abs(display.modifier_value(lat, display.TUBES_GROUP, "Tube Radius") - 0.06 * k) < 1e-7
        assert abs(display.modifier_value(lat, display.TUBES_GROUP, "Node Radius") - 0.12 * k) < 1e-7
    assert abs(display.modifier_value(cloud_obj, display.POINTS_GROUP, "Radius") - 0.02) < 1e-7
    dg = bpy.context.evaluated_depsgraph_get()

    def used_materials(obj):
        ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
        return {ev.materials[p.material_index].name for p in ev.polygons}
    by_class = used_materials(second)
    assert {"TowerSkel leg", "TowerSkel diagonal"} <= by_class, by_class
    s.color_by_class = False
    assert used_materials(second) == {"TowerSkel unclassified"}, used_materials(second)
    s.color_by_class = True
    assert used_materials(second) == by_class
    # a lattice made now gets the current sizes
    bpy.context.view_layer.objects.active = cloud_obj
    s.replace = True
    bpy.ops.towerskel.run()
    assert abs(display.modifier_value(bpy.context.active_object, display.TUBES_GROUP, "Tube Radius") - 0.06) < 1e-7
    # light background (on by default: the import made the world white): off puts the colour back; a
    # world colour and view transform chosen then come back after a white world with the Standard view
    scene = bpy.context.scene
    assert s.light_background and tuple(scene.world.color) == (1.0, 1.0, 1.0)
    assert scene.view_settings.view_transform == "Standard"
    s.light_background = False
    world = scene.world
    world.color = (0.05, 0.05, 0.05)
    scene.view_settings.view_transform = "AgX"
    s.light_background = True
    assert tuple(world.color) == (1.0, 1.0, 1.0) and scene.view_settings.view_transform == "Standard"
    s.light_background = False
    assert abs(world.color[0] - 0.05) < 1e-6 and scene.view_settings.view_transform == "AgX"
    del dg
    return {"classes": sorted(by_class)}


def scenario_doubled_beams_and_undo(workdir: Path):
    """A second beam between two nodes is drawn through a helper vertex that is no node (flag, vertex group,
    seams, no sphere) and exports as one beam again; one undo removes a run's objects; Edit Mode undoes."""
    import bpy
    import bmesh
    from towerskel.core.lattice import Lattice
    from towerskel.towerskel_addon import lattice_object as lo

    register()
    nodes = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0]])
    lat = Lattice(nodes=nodes, edges=np.array([[0, 1], [0, 1], [1, 2], [1, 2], [2, 0]]),
                  edge_class=["leg", "diagonal", "", "", "horizontal"])
    obj = lo.create_lattice_object(bpy.context, lat, "doubled", include_paths=False)
    me = obj.data
    helper = np.empty(len(me.vertices), bool)
    me.attributes["beam_helper"].data.foreach_get("value", helper)
    assert len(me.vertices) == 5 and helper.tolist() == [False, False, False, True, True]
    assert lo.helper_count(obj) == 2
    group = obj.vertex_groups[lo.HELPER_GROUP]
    in_group = [v.index for v in me.vertices if any(g.group == group.index for g in v.groups)]
    assert in_group == [3, 4], in_group
    seams = [e.use_seam for e in me.edges]
    assert seams == [False, True, True, False, True, True, False], seams  # the helpers' two edges each
    # drawn: node spheres (the points of the evaluated geometry) only at the three nodes, none at the helpers
    dg = bpy.context.evaluated_depsgraph_get()
    spheres = [len(i.object.data.points) for i in dg.object_instances
               if i.object.original == obj and i.object.type == "POINTCLOUD"]
    assert spheres == [3], spheres
    back = lo.lattice_from_object(obj)
    assert back.n_nodes == 3 and back.n_edges == 5
    assert sorted(back.edge_class) == sorted(lat.edge_class)
    # undo: one step removes what a run made (objects and meshes), the cloud stays
    path = small_cloud(workdir)
    bpy.ops.towerskel.import_cloud(filepath=str(path))
    s = bpy.context.scene.towerskel
    s.resolution, s.threshold = 0.08, 1
    bpy.ops.ed.undo_push(message="before run")
    before = objects_state()
    assert bpy.ops.towerskel.run("EXEC_DEFAULT", True) == {"FINISHED"}  # as from the UI: with its undo push
    after = objects_state()
    made = sorted(set(after[0]) - set(before[0]))
    # the raw and the clean lattice, and the clean lattice's missed candidates when its evidence found any
    candidates = [n for n in made if n.endswith(" missed candidates")]
    assert len(made) == 2 + len(candidates) and len(candidates) <= 1, (before, after)
    bpy.ops.ed.undo()
    assert objects_state() == before, objects_state()
    bpy.ops.ed.redo()
    assert objects_state() == after
    # Edit Mode on the lattice undoes like any mesh: move a vertex, Ctrl+Z, it is as built again
    clean = next(o for o in bpy.data.objects if o.name.endswith(" clean"))
    bpy.context.view_layer.objects.active = clean
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.ed.undo_push(message="edit mode")
    bm = bmesh.from_edit_mesh(clean.data)
    bm.verts.ensure_lookup_table()
    bm.verts[0].co.x += 0.5
    bmesh.update_edit_mesh(clean.data)
    bpy.ops.ed.undo_push(message="move")
    assert lo.is_edited(clean)
    bpy.ops.ed.undo()
    clean = bpy.context.active_object
    assert clean.mode == "EDIT" and not lo.is_edited(clean)
    bpy.ops.object.mode_set(mode="OBJECT")
    return {"objects_per_run": len(made) - len(candidates), "candidate_objects": len(candidates)}


def scenario_installed_extension(workdir: Path):
    """Run inside BLENDER_USER_RESOURCES=<user dir> after Blender's installer put the extension there."""
    import bpy
    import addon_utils

    name = "bl_ext.user_default.towerskel"
    mod, where = find_towerskel("extension")
    assert mod.__name__ == name, where
    enabled = {a.module for a in bpy.context.preferences.addons}
    assert name in enabled, enabled
    assert Path(mod.__file__).resolve().is_relative_to(Path(os.environ["BLENDER_USER_RESOURCES"]).resolve()), mod.__file__
    assert hasattr(bpy.types, "TOWERSKEL_OT_run") and hasattr(bpy.types.Scene, "towerskel")
    path = Path(sys.argv[3])
    bpy.ops.wm.read_homefile(use_empty=True)
    s = bpy.context.scene.towerskel
    s.resolution, s.threshold = 0.08, 1
    bpy.ops.towerskel.import_cloud(filepath=str(path))
    bpy.ops.towerskel.run()
    lat = bpy.context.active_object
    assert lat.get("towerskel_kind") == "lattice" and len(lat.data.edges) > 10
    n_beams = len(lat.data.edges)
    bpy.ops.towerskel.export_dxf(filepath=str(workdir / "installed.dxf"))
    assert (workdir / "installed.dxf").stat().st_size > 1000
    # IFC with the archive's IfcOpenShell (Blender does not ship it)
    assert bpy.ops.towerskel.export_ifc(filepath=str(workdir / "installed.ifc"), measure=False) == {"FINISHED"}
    ifc_mod = sys.modules[name + ".core.export.ifc"]
    ifc_members = len(ifc_mod.read_ifc_members(workdir / "installed.ifc"))
    ifc_from_user = Path(sys.modules["ifcopenshell"].__file__).resolve().is_relative_to(
        Path(os.environ["BLENDER_USER_RESOURCES"]).resolve())
    # the add-on's core is the installed copy, not the repository
    core = sys.modules[name + ".core.pipeline"]
    assert Path(core.__file__).resolve().is_relative_to(Path(os.environ["BLENDER_USER_RESOURCES"]).resolve())
    addon_utils.disable(name, default_set=True)
    assert not hasattr(bpy.types, "TOWERSKEL_OT_run")
    return {"module": mod.__name__, "where": where, "beams": n_beams, "ifc_members": ifc_members,
            "ifcopenshell_from_user_folder": ifc_from_user}


if __name__ == "__main__":
    run_scenario_main(globals())
