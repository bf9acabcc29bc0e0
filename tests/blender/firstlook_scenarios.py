"""A modeller's first look: the add-on's defaults in real headless Blender, one process each.

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/firstlook_scenarios.py NAME WORKDIR

Renders are Workbench (what the viewport draws; EEVEE compiles its shaders
for about a minute on a machine without a GPU), read back as PNG and judged
by colour statistics: the background, the cloud's grey-blue and the members'
saturated class colours must be told apart.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from blender_helpers import run_scenario_main
from scenarios import UTM, register, small_cloud

#: sRGB of the class colours (display.CLASS_COLORS is linear), for the pixel statistics
CLASSES = ("leg", "diagonal", "horizontal")


def _srgb(linear) -> np.ndarray:
    c = np.asarray(linear[:3], dtype=np.float64)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def _render(path: Path, size=(1280, 720)) -> np.ndarray:
    """F12 with the scene as it is (Workbench), the PNG read back as an (h, w, 3) float array."""
    import bpy
    from PIL import Image

    s = bpy.context.scene
    s.render.engine = "BLENDER_WORKBENCH"
    s.render.resolution_x, s.render.resolution_y = size
    s.render.resolution_percentage = 100
    s.render.image_settings.file_format = "PNG"
    s.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.float64) / 255.0


def pixel_stats(img: np.ndarray) -> dict:
    """Background, cloud-like and member-like pixels of a render.

    Background: the most common colour.  Members: saturated pixels (max - min channel >= 0.25, the class
    colours) and dark neutral ones (max - min <= 0.01, every channel under 0.3: the unclassified charcoal of
    the raw skeleton's tubes, and the nodes; the cloud's grey-blue keeps a tint, 0.03-0.06, even shaded dark);
    cloud: the rest of the non-background greys.  Per class: the saturated pixels nearest the class colour's
    hue direction."""
    from towerskel.towerskel_addon.display import CLASS_COLORS

    flat = img.reshape(-1, 3)
    q = np.round(flat * 31).astype(np.int64)
    keys = q[:, 0] * 1024 + q[:, 1] * 32 + q[:, 2]
    bg_key = np.bincount(keys).argmax()
    bg = flat[keys == bg_key].mean(axis=0)
    not_bg = np.abs(flat - bg).max(axis=1) > 0.08
    sat = flat.max(axis=1) - flat.min(axis=1)
    coloured = not_bg & (sat >= 0.25)
    neutral = not_bg & (sat <= 0.01) & (flat.max(axis=1) < 0.3)
    member = coloured | neutral
    cloud = not_bg & (sat < 0.12) & ~neutral
    names = [c for c in CLASS_COLORS if c]
    refs = np.array([_srgb(CLASS_COLORS[c]) for c in names])
    unit = lambda a: a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1e-9)  # noqa: E731
    m = flat[coloured]
    nearest = np.argmax(unit(m - m.mean(axis=1, keepdims=True)) @ unit(refs - refs.mean(axis=1, keepdims=True)).T,
                        axis=1) if len(m) else np.zeros(0, int)
    per_class = {c: int((nearest == k).sum()) for k, c in enumerate(names)}
    cloud_mean = flat[cloud].mean(axis=0).tolist() if cloud.any() else None
    member_mean = m.mean(axis=0).tolist() if len(m) else None
    return {"background": bg.tolist(), "pixels": int(len(flat)), "not_background": int(not_bg.sum()),
            "member": int(member.sum()), "neutral": int(neutral.sum()), "cloud": int(cloud.sum()),
            "per_class": per_class,
            "cloud_mean": cloud_mean, "member_mean": member_mean,
            "member_saturation": float(sat[coloured].mean()) if coloured.any() else 0.0,
            "cloud_saturation": float(sat[cloud].mean()) if cloud.any() else 0.0}


def dense_cloud(workdir: Path, n: int = 300_000, preset: str = "default") -> Path:
    """The generator's tower with ``n`` points (denser than scenarios.small_cloud: close up, points crowd
    the members as in a real drone cloud), as binary PLY."""
    from towerskel.core.io import write_ply
    from towerskel.core.synthetic import build_tower, get_preset, sample_cloud

    cloud = sample_cloud(build_tower(get_preset(preset)), n, seed=5)
    path = workdir / f"{preset}_{n}.ply"
    write_ply(path, cloud.global_xyz())
    return path


def _import_and_run(path: Path, r=0.08):
    """The panel's defaults (raw + clean, display sizes from the tower, light background), r given."""
    import bpy

    s = bpy.context.scene.towerskel
    assert bpy.ops.towerskel.import_cloud(filepath=str(path)) == {"FINISHED"}
    cloud = bpy.context.active_object
    s.resolution, s.threshold = r, 1
    assert bpy.ops.towerskel.run() == {"FINISHED"}, s.status
    return cloud


def scenario_first_render(workdir: Path):
    """Import, Run, Frame Camera, F12 with every default: the whole tower and a close-up of a joint show the
    members in their class colours over the cloud on a white background."""
    import bpy
    from towerskel.towerskel_addon import display
    from towerskel.towerskel_addon.cloud_object import linked
    from towerskel.towerskel_addon.display_sizes import display_sizes

    register()
    bpy.ops.wm.read_homefile(use_empty=True)
    s = bpy.context.scene.towerskel
    assert s.auto_display and s.light_background, "defaults: sizes from the tower, light background"
    preset = sys.argv[3] if len(sys.argv) > 3 else "default"
    cloud = _import_and_run(dense_cloud(workdir, preset=preset), r=0.1)
    height, spacing = cloud["towerskel_height"], cloud["towerskel_spacing"]
    want = display_sizes(height, spacing)
    for key, value in want.items():
        assert abs(getattr(s, key) - value) < 1e-6, (key, getattr(s, key), value)
    assert abs(s.tube_radius - height / 700) < 1e-6 and abs(s.node_radius / s.tube_radius - 1.8) < 1e-5
    clean, raw = linked(cloud, "towerskel_clean"), linked(cloud, "towerskel_lattice")
    assert clean.show_in_front and raw.show_in_front  # members over the points at any zoom
    assert abs(display.modifier_value(raw, display.TUBES_GROUP, "Tube Radius") - 0.5 * s.tube_radius) < 1e-6
    assert abs(display.modifier_value(clean, display.TUBES_GROUP, "Tube Radius") - s.tube_radius) < 1e-6
    scene = bpy.context.scene
    assert scene.view_settings.view_transform == "Standard" and tuple(scene.world.color) == (1.0, 1.0, 1.0)
    assert bpy.ops.towerskel.frame_camera() == {"FINISHED"}
    cam = scene.camera
    assert cam is not None and cam.data.type == "ORTHO"
    whole = pixel_stats(_render(workdir / "whole.png"))
    # a close-up: 2.5 m across, on a joint of the clean lattice a third of the way up
    nodes = np.array([v.co[:] for v in clean.data.vertices])
    z0 = nodes[:, 2].min() + 0.3 * np.ptp(nodes[:, 2])
    joint = nodes[np.argmin(np.abs(nodes[:, 2] - z0))]
    from mathutils import Vector
    direction = Vector((1.0, -1.35, 0.45)).normalized()
    cam.location = Vector(joint.tolist()) + direction * 30.0
    cam.data.ortho_scale = 2.5
    close = pixel_stats(_render(workdir / "close.png"))
    # the old defaults (1.5 cm tubes, 1 cm points, not in front): the close-up is the cloud's
    s.auto_display = False
    s.tube_radius, s.node_radius, s.point_radius = 0.015, 0.03, 0.01
    for o in (clean, raw):
        o.show_in_front = False
    old_close = pixel_stats(_render(workdir / "close_old.png"))
    return {"whole": whole, "close": close, "old_close": old_close, "height": height, "spacing": spacing,
            "sizes": want}


def scenario_light_background_every_view(workdir: Path):
    """Light background renders white whatever view transform was chosen before (AgX, Filmic, ...), and off
    puts that view transform back."""
    import bpy
    from towerskel.towerskel_addon import display

    register()
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    s = scene.towerskel
    cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    scene.collection.objects.link(cam)
    scene.camera = cam  # nothing in view: the world alone
    transforms = []  # the view transforms of this Blender's colour management (its RNA lists them as NONE)
    for vt in ("Standard", "AgX", "Filmic", "Filmic Log", "ACES 1.3", "ACES 2.0", "Khronos PBR Neutral",
               "False Color", "Raw"):
        try:
            scene.view_settings.view_transform = vt
        except TypeError:
            continue
        transforms.append(vt)
    out = {}
    s.light_background = False
    for vt in transforms:
        scene.view_settings.view_transform = vt
        s.light_background = True
        img = _render(workdir / f"bg_{vt.replace(' ', '_')}.png", size=(32, 32))
        problem = display.standard_view_problem(scene)
        s.light_background = False
        out[vt] = {"min": float(img.min()), "restored": scene.view_settings.view_transform, "problem": problem}
    # changed behind its back: the panel says why white is no longer white
    s.light_background = True
    scene.view_settings.view_transform = "AgX"
    agx_note = display.standard_view_problem(scene)
    return {"transforms": out, "agx_note": agx_note}


def scenario_two_towers(workdir: Path):
    """Two georeferenced towers 60 m apart in one scene: one shared origin (the first cloud's), the second
    60 m from the first in the scene, each lattice exported at its own real coordinates; a cloud of another
    site 50 km away keeps its own origin and the import says so."""
    import bpy
    import ezdxf
    from towerskel.core.io import read_cloud
    from towerskel.core.pipeline import PipelineParams, run_pipeline
    from towerskel.towerskel_addon.cloud_object import get_offset, linked
    from towerskel.towerskel_addon.ops_import import import_cloud

    register()
    bpy.ops.wm.read_homefile(use_empty=True)
    a = small_cloud(workdir, shift=UTM, name="tower_a")
    b = small_cloud(workdir, shift=UTM + np.array([60.0, 0.0, 0.0]), name="tower_b")
    far = small_cloud(workdir, shift=UTM + np.array([50_000.0, 0.0, 0.0]), name="tower_far")
    s = bpy.context.scene.towerskel
    s.output_clean = False
    clouds = [_import_and_run(p, r=0.1) for p in (a, b)]
    offsets = [get_offset(c) for c in clouds]
    np.testing.assert_array_equal(offsets[0], offsets[1])
    centres = [np.array([v.co[:] for v in c.data.vertices]).mean(axis=0) for c in clouds]
    separation = float(np.linalg.norm(centres[1] - centres[0]))
    errs = []
    for c, path in zip(clouds, (a, b)):
        lat = linked(c, "towerskel_lattice")
        np.testing.assert_array_equal(get_offset(lat), offsets[0])
        for o in bpy.context.view_layer.objects:
            o.select_set(False)
        bpy.context.view_layer.objects.active = lat
        dxf = workdir / f"{path.stem}.dxf"
        assert bpy.ops.towerskel.export_dxf(filepath=str(dxf), also_text=False) == {"FINISHED"}
        core = run_pipeline(read_cloud(path), PipelineParams(resolution=0.1, threshold=1)).lattice
        got = np.array([list(e.dxf.location) for e in ezdxf.readfile(dxf).modelspace().query("POINT")])
        want = core.global_nodes()
        assert len(got) == len(want), (len(got), len(want))
        d = np.abs(got[:, None, :] - want[None, :, :]).max(axis=2).min(axis=1)
        errs.append(float(d.max()))
    obj, _, _, _, notes = import_cloud(bpy.context, str(far))
    far_kept = not np.array_equal(get_offset(obj), offsets[0])
    return {"separation": separation, "max_err": max(errs), "far_kept_own_origin": far_kept, "far_notes": notes,
            "offset": offsets[0].tolist()}


def _class_layers(dxf: Path) -> list[str]:
    """The class layer of every LINE (an inferred member's ``BEAMS_<CLASS>_INFERRED`` counted as its class's)."""
    import ezdxf

    return sorted(x.dxf.layer.removesuffix("_INFERRED") for x in ezdxf.readfile(dxf).modelspace().query("LINE"))


def scenario_member_class(workdir: Path):
    """A beam drawn by hand has no class (drawn charcoal, BEAMS layer); Set Member Class on the selected edges
    (Edit Mode and Object Mode) classes it: drawn in the class colour, exported on BEAMS_<CLASS>, and the
    lattice counts as edited (a re-run keeps it)."""
    import bpy
    import bmesh
    import ezdxf
    from towerskel.towerskel_addon import lattice_object as lo

    register()
    bpy.ops.wm.read_homefile(use_empty=True)
    s = bpy.context.scene.towerskel
    s.output_raw = False
    cloud = _import_and_run(small_cloud(workdir))
    lat = bpy.context.active_object
    assert lo.is_lattice(lat) and not lo.is_edited(lat)
    n_before = len(lat.data.edges)
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="DESELECT")
    bm = bmesh.from_edit_mesh(lat.data)
    bm.verts.ensure_lookup_table()
    # a new beam between the two lowest nodes that no edge joins yet
    order = np.argsort([v.co.z for v in bm.verts])
    joined = {frozenset((e.verts[0].index, e.verts[1].index)) for e in bm.edges}
    pair = next((int(i), int(j)) for i in order[:12] for j in order[:12] if i < j and frozenset((int(i), int(j))) not in joined)
    e = bm.edges.new((bm.verts[pair[0]], bm.verts[pair[1]]))
    e.select = True
    bmesh.update_edit_mesh(lat.data)
    layer = bm.edges.layers.int.get("member_class")
    assert e[layer] == 0  # drawn by hand: unclassified
    bpy.ops.object.mode_set(mode="OBJECT")
    dxf = workdir / "hand.dxf"
    assert bpy.ops.towerskel.export_dxf(filepath=str(dxf), also_text=False) == {"FINISHED"}
    layers_before = _class_layers(dxf)
    assert "BEAMS" in layers_before, layers_before
    edited_by_move = lo.is_edited(lat)
    # Edit Mode: the selected (new) edge -> leg
    bpy.ops.object.mode_set(mode="EDIT")
    assert bpy.ops.towerskel.set_member_class(member_class="leg") == {"FINISHED"}
    bpy.ops.object.mode_set(mode="OBJECT")
    codes = np.empty(len(lat.data.edges), np.int32)
    lat.data.attributes["member_class"].data.foreach_get("value", codes)
    sel = np.empty(len(lat.data.edges), bool)
    lat.data.edges.foreach_get("select", sel)
    assert sel.sum() == 1 and codes[sel][0] == 1, (sel.sum(), codes[sel])
    assert bpy.ops.towerskel.export_dxf(filepath=str(dxf), also_text=True) == {"FINISHED"}
    layers = _class_layers(dxf)
    txt = (workdir / "hand.txt").read_text()
    ev = lat.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    drawn = {ev.materials[p.material_index].name for p in ev.polygons}
    # Object Mode: the same edge -> other; nothing selected -> one-line error
    assert bpy.ops.towerskel.set_member_class(member_class="other") == {"FINISHED"}
    lat.data.attributes["member_class"].data.foreach_get("value", codes)
    other = int(codes[sel][0])
    lat.data.edges.foreach_set("select", np.zeros(len(lat.data.edges), bool))
    try:
        bpy.ops.towerskel.set_member_class(member_class="leg")
    except RuntimeError as ex:
        nothing = str(ex).strip()
    else:
        raise AssertionError("no error with nothing selected")
    # a class set by hand is an edit: a re-run with Replace keeps this lattice
    s.replace = True
    bpy.context.view_layer.objects.active = cloud
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    kept = bpy.context.active_object != lat and len(lat.data.edges) == n_before + 1
    return {"layers_before": layers_before.count("BEAMS"), "legs_before": layers_before.count("BEAMS_LEG"),
            "legs_after": layers.count("BEAMS_LEG"), "plain_after": layers.count("BEAMS"),
            "text_has_leg": " leg" in txt, "drawn": sorted(drawn), "other_code": other, "nothing": nothing,
            "edited_by_new_edge": edited_by_move, "kept_on_rerun": kept}


def scenario_class_edit_counts_as_edit(workdir: Path):
    """Only a class changed (no vertex moved): the lattice counts as edited; a lattice of an older file (a
    fingerprint without classes) still counts as unedited."""
    import bpy
    from towerskel.towerskel_addon import lattice_object as lo

    register()
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.context.scene.towerskel.output_raw = False
    _import_and_run(small_cloud(workdir))
    lat = bpy.context.active_object
    assert lat["towerskel_fingerprint"].startswith(lo.FINGERPRINT_V2)
    with lo._MeshData(lat) as me:
        old_style = lo._fingerprint(me, lat)
    lat.data.edges.foreach_set("select", np.eye(1, len(lat.data.edges), 0, dtype=bool).ravel())
    codes = np.empty(len(lat.data.edges), np.int32)
    lat.data.attributes["member_class"].data.foreach_get("value", codes)
    new_class = "plan" if codes[0] != 4 else "leg"
    bpy.ops.towerskel.set_member_class(member_class=new_class)
    edited = lo.is_edited(lat)
    lat["towerskel_fingerprint"] = old_style  # as a file of an earlier version stored it
    old_file_unedited = not lo.is_edited(lat)
    return {"edited": edited, "old_file_unedited": old_file_unedited}


def scenario_rerun_sets_edited_aside(workdir: Path):
    """Re-run after editing: the edited lattice is renamed '... (edited)' and hidden, the new one takes the
    run's name and is shown, the cloud links to the new one; each lattice's statistics are its own: the edited
    one says so and counts its nodes and beams as they are now."""
    import bpy
    import bmesh
    from towerskel.towerskel_addon import lattice_object as lo
    from towerskel.towerskel_addon.cloud_object import linked
    from towerskel.towerskel_addon.panel import current_counts, shown_report

    register()
    bpy.ops.wm.read_homefile(use_empty=True)
    s = bpy.context.scene.towerskel
    cloud = _import_and_run(small_cloud(workdir))
    clean = linked(cloud, "towerskel_clean")
    name = clean.name
    built = (clean["towerskel_nodes"], clean["towerskel_beams"])
    bm = bmesh.new()
    bm.from_mesh(clean.data)
    bm.edges.ensure_lookup_table()
    bmesh.ops.delete(bm, geom=[bm.edges[0], bm.edges[1]], context="EDGES")
    bm.to_mesh(clean.data)
    bm.free()
    assert lo.is_edited(clean)
    bpy.context.view_layer.objects.active = cloud
    s.threshold = 2
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    new = linked(cloud, "towerskel_clean")
    bpy.context.view_layer.objects.active = clean
    about_old, rep_old = shown_report(bpy.context)
    bpy.context.view_layer.objects.active = new
    about_new, rep_new = shown_report(bpy.context)
    return {"old_name": clean.name, "new_name": new.name, "run_name": name, "old_hidden": clean.hide_get(),
            "old_hidden_render": clean.hide_render, "new_hidden": new.hide_get(), "about_old": about_old,
            "about_new": about_new, "old_now": list(current_counts(clean)), "old_built": list(built),
            "new_now": list(current_counts(new)), "new_built": [new["towerskel_nodes"], new["towerskel_beams"]],
            "superseded_by": linked(clean, "towerskel_superseded_by").name,
            "threshold_old": rep_old["params"]["threshold"], "threshold_new": rep_new["params"]["threshold"]}


def scenario_units_and_sizes(workdir: Path):
    """A cloud in feet imported as metres: the import warns with the core's rule and names feet; in feet: no
    warning. Sizes follow the tower until a size is typed; switched back on they follow it again."""
    import bpy
    from towerskel.core.io import read_cloud, write_ply
    from towerskel.core.units import cloud_size_warning
    from towerskel.towerskel_addon.ops_import import import_cloud

    register()
    bpy.ops.wm.read_homefile(use_empty=True)
    metres = small_cloud(workdir, shift=UTM, name="metres")
    feet = workdir / "feet.ply"
    write_ply(feet, read_cloud(metres).global_xyz() / 0.3048)
    s = bpy.context.scene.towerskel
    _, cloud_m, _, _, notes_m = import_cloud(bpy.context, str(feet))
    tube_as_metres = s.tube_radius
    _, cloud_ft, _, _, notes_ft = import_cloud(bpy.context, str(feet), units="ft")
    tube_in_feet = s.tube_radius
    # Choose Parameters on the cloud read as metres says it too (the same rule, the same words)
    bpy.context.view_layer.objects.active = bpy.data.objects["feet"]
    size_note = cloud_size_warning(cloud_m)
    assert bpy.ops.towerskel.auto_params() == {"FINISHED"}
    auto_status = s.status
    # typed by hand: kept, Sizes from the tower goes off; back on: the active cloud's sizes again
    s.tube_radius = 0.2
    typed_off = not s.auto_display
    bpy.ops.towerskel.import_cloud(filepath=str(metres))
    kept_typed = abs(s.tube_radius - 0.2) < 1e-6
    s.auto_display = True
    back = s.tube_radius
    return {"notes_as_metres": notes_m, "notes_in_feet": notes_ft, "size_note": size_note,
            "tube_as_metres": tube_as_metres, "tube_in_feet": tube_in_feet, "typed_off": typed_off,
            "kept_typed": kept_typed, "back": back, "height_m": bpy.data.objects["metres"]["towerskel_height"],
            "auto_status": auto_status}


if __name__ == "__main__":
    run_scenario_main(globals())
