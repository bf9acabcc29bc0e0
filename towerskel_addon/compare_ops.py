"""View3D > Sidebar > TowerSkel > Compare Surveys: what changed since an earlier survey, coloured on the lattice.

``Compare`` takes the active lattice (with your edits) and its linked cloud as
the *later* survey and compares it with the *earlier* one named in the panel
(a cloud, a clean lattice with its cloud, or an earlier comparison's folder)
with :func:`towerskel.core.compare.compare_surveys` -- the code
``towerskel compare`` runs.  The changes are drawn in the collection
``TowerSkel changes`` over the later survey, one tube object per kind in its
colour: members missing (red, where they were), added (green), displaced
(violet), bent (orange), the unchanged members thin grey; the appliances'
changes as boxes (added green, removed red, moved violet, re-aimed pink,
re-tilted teal, replaced olive: the later item).  The panel lists the changes; ``Write Report`` writes the
same files as ``towerskel compare`` (JSON, CSV, change lattice, lattices
with ids, HTML).
"""

from __future__ import annotations

import json

import bpy
import numpy as np
from bpy.props import BoolProperty, FloatProperty, PointerProperty, StringProperty

from .jobs import error_text

SPACE, REGION, CATEGORY = "VIEW_3D", "UI", "TowerSkel"
COLLECTION = "TowerSkel changes"
#: tube colour (linear RGBA) and radius factor per member change ("" = unchanged)
MEMBER_STYLE = {"missing": ((0.85, 0.03, 0.03, 1.0), 2.5), "added": ((0.05, 0.7, 0.1, 1.0), 2.5),
                "displaced": ((0.45, 0.1, 0.85, 1.0), 2.5), "bent": ((1.0, 0.45, 0.0, 1.0), 2.5),
                "": ((0.35, 0.35, 0.35, 1.0), 0.6)}
APPLIANCE_STYLE = {"added": (0.05, 0.7, 0.1, 1.0), "removed": (0.85, 0.03, 0.03, 1.0),
                   "moved": (0.45, 0.1, 0.85, 1.0), "re-aimed": (0.9, 0.3, 0.6, 1.0),
                   "re-tilted": (0.1, 0.7, 0.75, 1.0), "replaced": (0.6, 0.6, 0.05, 1.0)}
BASE_RADIUS = 0.02

#: the last comparison per scene
_last: dict = {}


class TowerSkelCompareProps(bpy.types.PropertyGroup):
    earlier_path: StringProperty(name="Earlier survey", subtype="FILE_PATH",
                                 description="the earlier survey: a cloud, a clean lattice (.txt/.dxf) or an earlier "
                                             "comparison's folder")
    earlier_cloud: StringProperty(name="Its cloud", subtype="FILE_PATH",
                                  description="the earlier lattice's cloud (when the lattice does not name it)")
    georef_accuracy: FloatProperty(name="Georef accuracy", default=0.1, min=0.001, max=100.0, unit="LENGTH",
                                   description="the surveys' stated georeference accuracy (the joints are first "
                                               "paired within 3x it)")
    appliances: BoolProperty(name="Appliances", default=True, description="also compare the appliances")
    report_dir: StringProperty(name="Report folder", subtype="DIR_PATH", default="//compare",
                               description="where Write Report puts the comparison's files")
    summary: StringProperty(default="")


def _later_survey(context):
    from ..core.compare.survey import Survey, _ids
    from . import cloud_object as co
    from . import lattice_object as lo
    from .ops_export import active_lattice
    from ..core.errors import TowerSkelError

    obj = active_lattice(context)
    lattice = lo.lattice_from_object(obj)
    cloud_obj = co.linked(obj, "towerskel_cloud")
    if cloud_obj is None:
        raise TowerSkelError(f"'{obj.name}' has no linked cloud: the comparison measures both surveys' points "
                             "(run TowerSkel on the cloud, or link it in the main panel)")
    cloud = co.cloud_from_object(cloud_obj)
    try:
        res = json.loads(obj.get("towerskel_params", "{}")).get("resolution")
    except ValueError:
        res = None
    return Survey(name=obj.name, source=obj.name, lattice=lattice, cloud=cloud, cloud_source=cloud.source,
                  ids=_ids(lattice), resolution=float(res) if res else None), obj


def _to_later_scene(cmp, global_pts: np.ndarray, scene_offset: np.ndarray) -> np.ndarray:
    """Points of the comparison's (earlier) frame, global, to the later survey's scene frame."""
    al = cmp.alignment
    y = np.asarray(global_pts, dtype=np.float64).reshape(-1, 3) - cmp.offset
    x = ((y - al.dst_centre) / al.scale) @ al.rotation + al.src_centre  # the alignment undone
    return x + cmp.offset - scene_offset


def _material(name: str, colour) -> bpy.types.Material:
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    mat.diffuse_color = colour
    return mat


def _curve_object(name: str, segments: list, radius: float, colour, coll):
    """One curve object of poly splines (each an (n, 3) array), beveled into tubes, in ``colour``."""
    old = bpy.data.objects.get(name)
    if old is not None:
        bpy.data.objects.remove(old, do_unlink=True)
    cu = bpy.data.curves.new(name, "CURVE")
    cu.dimensions = "3D"
    cu.bevel_depth = radius
    cu.bevel_resolution = 1
    for seg in segments:
        sp = cu.splines.new("POLY")
        sp.points.add(len(seg) - 1)
        co = np.c_[np.asarray(seg, dtype=np.float64), np.ones(len(seg))].astype(np.float32).ravel()
        sp.points.foreach_set("co", co)
    obj = bpy.data.objects.new(name, cu)
    obj.data.materials.append(_material(f"TowerSkel change {name.split(': ')[-1]}", colour))
    coll.objects.link(obj)
    return obj


def _box(rec) -> list:
    ax = rec.axes()
    h = 0.5 * np.array(rec.size)
    c = np.asarray(rec.centre)
    corner = lambda i, j, k: c + i * h[0] * ax[0] + j * h[1] * ax[1] + k * h[2] * ax[2]  # noqa: E731
    loops = [[corner(-1, -1, s), corner(1, -1, s), corner(1, 1, s), corner(-1, 1, s), corner(-1, -1, s)]
             for s in (-1, 1)]
    posts = [[corner(i, j, -1), corner(i, j, 1)] for i in (-1, 1) for j in (-1, 1)]
    return loops + posts


def draw_changes(context, cmp, scene_offset) -> dict:
    """The collection of change objects over the later survey (see the module doc); kind -> object count."""
    coll = bpy.data.collections.get(COLLECTION)
    if coll is None:
        coll = bpy.data.collections.new(COLLECTION)
        context.scene.collection.children.link(coll)
    for o in list(coll.objects):
        bpy.data.objects.remove(o, do_unlink=True)
    counts = {}
    by_kind: dict = {}
    for r in cmp.members.rows:
        if r["state"] == "merged":
            continue
        by_kind.setdefault(r["change"], []).append(_to_later_scene(cmp, np.array([r["from"], r["to"]]), scene_offset))
    for kind, segs in by_kind.items():
        colour, f = MEMBER_STYLE[kind]
        _curve_object(f"Changes: {kind or 'unchanged'}", segs, BASE_RADIUS * f, colour, coll)
        counts[kind or "unchanged"] = len(segs)
    boxes: dict = {}
    recs = {k: {r.id: r for r in v} for k, v in cmp.appliance_records.items()}
    for r in cmp.appliances.get("rows", []):
        if not r["change"]:
            continue
        kind = r["change"].split(", ")[0]
        if kind in ("added", "replaced"):  # what is there now: the later item
            rec = recs.get("later", {}).get(r["id"])  # in the later survey's own frame
            pts = [np.asarray(s) - scene_offset for s in _box(rec)] if rec is not None else []
        else:
            rec = recs.get("earlier", {}).get(r["earlier_id"])
            pts = [_to_later_scene(cmp, np.asarray(s), scene_offset) for s in _box(rec)] if rec is not None else []
        boxes.setdefault(kind, []).extend(pts)
    for kind, segs in boxes.items():
        _curve_object(f"Changes: appliance {kind}", segs, 0.5 * BASE_RADIUS, APPLIANCE_STYLE[kind], coll)
        counts[f"appliance {kind}"] = len(segs) // 6
    return counts


def _summary_lines(cmp) -> list[str]:
    rep = cmp.report
    al = rep["alignment"]
    lines = [rep["summary"]["verdict"],
             f"Aligned on {al['joint_pairs']} joints: RMS {100 * al['residual_rms_m']:.2f} cm"]
    for c in rep["changes"][:12]:
        val = "" if c["value"] is None else (f" {100 * c['value']:.1f} cm" if c["unit"] == "m" else f" {c['value']:+.1f}°")
        lines.append(f"{c['kind']}: {c['what']} {c['id']} ({c['class']}){val}")
    if len(rep["changes"]) > 12:
        lines.append(f"... and {len(rep['changes']) - 12} more (Write Report)")
    return lines


class TOWERSKEL_OT_compare(bpy.types.Operator):
    """Compare the active lattice and its cloud (the later survey) with the earlier survey named in the panel"""

    bl_idname = "towerskel.compare"
    bl_label = "Compare"
    bl_options = {"REGISTER"}

    def execute(self, context):
        from ..core.compare import CompareParams, compare_surveys

        s = context.scene.towerskel_compare
        try:
            if not s.earlier_path:
                from ..core.errors import TowerSkelError

                raise TowerSkelError("name the earlier survey first (a cloud, a clean lattice or a comparison folder)")
            later, obj = _later_survey(context)
            cloud_a = bpy.path.abspath(s.earlier_cloud) if s.earlier_cloud else None
            from ..core.cli.cmd_compare import survey_crs
            from ..core.compare.survey import refuse_other_crs

            refuse_other_crs(*survey_crs(bpy.path.abspath(s.earlier_path), cloud_a), later.cloud_source,
                             later.cloud.crs)  # before any work
            cmp = compare_surveys(bpy.path.abspath(s.earlier_path), later,
                                  CompareParams(georef_accuracy=s.georef_accuracy, appliances=s.appliances),
                                  cloud_a=cloud_a)
            counts = draw_changes(context, cmp, later.lattice.offset)
        except Exception as ex:  # noqa: BLE001 - one line for the user
            self.report({"ERROR"}, error_text(ex))
            return {"CANCELLED"}
        _last[context.scene.name] = cmp
        s.summary = "\n".join(_summary_lines(cmp))
        context.scene["towerskel_compare_counts"] = json.dumps(counts)
        self.report({"INFO"}, cmp.report["summary"]["verdict"])
        return {"FINISHED"}


class TOWERSKEL_OT_compare_report(bpy.types.Operator):
    """Write the comparison's files (JSON, CSV, change lattice, lattices with ids, HTML report)"""

    bl_idname = "towerskel.compare_report"
    bl_label = "Write Report"
    bl_options = {"REGISTER"}

    def execute(self, context):
        from ..core.compare import output_paths, write_outputs
        from ..core.errors import TowerSkelError
        from ..core.export.outputs import OutputSet

        try:
            cmp = _last.get(context.scene.name)
            if cmp is None:
                raise TowerSkelError("compare first")
            folder = bpy.path.abspath(context.scene.towerskel_compare.report_dir)
            na, nb = cmp.earlier.name, cmp.later.name
            if na == nb:
                na, nb = f"{na}_earlier", f"{nb}_later"
            paths = output_paths(folder, "compare", na, nb)
            outs = OutputSet(paths.values(), overwrite_hint="choose another report folder, or delete the file")
            outs.prepare()
            try:
                write_outputs(cmp, paths)
            finally:
                outs.record()
        except Exception as ex:  # noqa: BLE001
            self.report({"ERROR"}, error_text(ex))
            return {"CANCELLED"}
        self.report({"INFO"}, f"wrote {paths['html']}")
        return {"FINISHED"}


class TOWERSKEL_PT_compare(bpy.types.Panel):
    bl_space_type, bl_region_type, bl_category = SPACE, REGION, CATEGORY
    bl_label = "Compare Surveys"
    bl_idname = "TOWERSKEL_PT_compare"
    bl_parent_id = "TOWERSKEL_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        s = context.scene.towerskel_compare
        layout = self.layout
        col = layout.column(align=True)
        col.prop(s, "earlier_path", text="Earlier")
        col.prop(s, "earlier_cloud", text="Its cloud")
        row = layout.row(align=True)
        row.prop(s, "georef_accuracy")
        row.prop(s, "appliances")
        layout.operator("towerskel.compare", icon="MOD_SIMPLIFY")
        box = layout.box()
        for line in (s.summary.splitlines() or ["select the later survey's lattice and press Compare"]):
            box.label(text=line)
        col = layout.column(align=True)
        col.prop(s, "report_dir", text="")
        col.operator("towerskel.compare_report", icon="FILE_TICK")


classes = (TowerSkelCompareProps, TOWERSKEL_OT_compare, TOWERSKEL_OT_compare_report, TOWERSKEL_PT_compare)


def register():
    bpy.types.Scene.towerskel_compare = PointerProperty(type=TowerSkelCompareProps)


def unregister():
    del bpy.types.Scene.towerskel_compare
    _last.clear()
