"""View3D > Sidebar > TowerSkel: import, pipeline (with presets), display, statistics, export, sweep.

The Statistics panel shows the report of the lattice you select (each
lattice keeps its run's report), of the newest lattice of a selected cloud,
or else the scene's last run (:func:`shown_report`).
"""

from __future__ import annotations

import json

import bpy

from ..core.errors import TowerSkelError
from . import cloud_object as co
from . import lattice_object as lo

SPACE, REGION, CATEGORY = "VIEW_3D", "UI", "TowerSkel"


def _load(text: str):
    try:
        return json.loads(text) if text else None
    except ValueError:
        return None


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:,.0f}"
    if isinstance(v, int):
        return f"{v:,}"
    return str(v)


def _table(layout, header: list[str], rows: list[list]):
    box = layout.box()
    col = box.column(align=True)
    flow = col.grid_flow(row_major=True, columns=len(header), even_columns=True, align=True)
    for h in header:
        flow.label(text=h)
    for r in rows:
        for v in r:
            flow.label(text=_fmt(v))


class TOWERSKEL_PT_main(bpy.types.Panel):
    bl_space_type, bl_region_type, bl_category = SPACE, REGION, CATEGORY
    bl_label = "TowerSkel"
    bl_idname = "TOWERSKEL_PT_main"

    def draw(self, context):
        s = context.scene.towerskel
        layout = self.layout
        obj = context.active_object
        col = layout.column(align=True)
        col.operator("towerskel.import_cloud", text="Import Point Cloud", icon="IMPORT")
        row = col.row(align=True)
        row.prop(s, "import_classes")
        row.prop(s, "import_units", text="")
        row.prop(s, "display_max_points", text="Show")
        if co.is_cloud(obj):
            box = layout.box()
            box.label(text=f"Cloud: {obj.name}  ({obj.get('towerskel_points_total', 0):,} points)", icon="POINTCLOUD_DATA")
            try:
                off = co.get_offset(obj)
                box.label(text=f"Offset: {off[0]:.3f}, {off[1]:.3f}, {off[2]:.3f}")
            except TowerSkelError:
                box.label(text="Offset missing or damaged: real-world position unknown", icon="ERROR")
        elif lo.is_lattice(obj):
            box = layout.box()
            box.label(text=f"Lattice: {obj.name}  ({lattice_state(obj)})", icon="MESH_DATA")
            box.label(text=f"{len(obj.data.vertices)} vertices, {len(obj.data.edges)} edges")
            helpers = lo.helper_count(obj) if obj.mode != "EDIT" else 0  # (no mesh copy at every redraw)
            if helpers:
                box.label(text=f"{helpers} doubled beams drawn through a helper vertex (red seams)", icon="INFO")
            src = co.linked(obj, "towerskel_cloud")
            if src is not None:
                box.label(text=f"From cloud: {src.name}", icon="LINKED")
            newer = co.linked(obj, "towerskel_superseded_by")
            if newer is not None and newer != obj:
                box.label(text=f"Kept from an earlier run; the newer run is '{newer.name}'", icon="INFO")
            box.operator_menu_enum("towerskel.set_member_class", "member_class",
                                   text="Set Class of Selected Edges", icon="COLOR")


class TOWERSKEL_PT_params(bpy.types.Panel):
    bl_space_type, bl_region_type, bl_category = SPACE, REGION, CATEGORY
    bl_label = "Pipeline"
    bl_parent_id = "TOWERSKEL_PT_main"

    def draw(self, context):
        s = context.scene.towerskel
        layout = self.layout
        row = layout.row(align=True)
        row.menu("TOWERSKEL_MT_pipeline_presets", text=bpy.types.TOWERSKEL_MT_pipeline_presets.bl_label)
        row.operator("towerskel.pipeline_preset_add", text="", icon="ADD")
        row.operator("towerskel.pipeline_preset_add", text="", icon="REMOVE").remove_active = True
        col = layout.column()
        col.prop(s, "resolution")
        col.prop(s, "threshold")
        col.prop(s, "min_part")
        col.prop(s, "min_branch_length")
        col.operator("towerskel.auto_params", icon="AUTO")
        if s.params_chosen:  # Run lets the job choose them as the command line's run does
            col.label(text="Chosen from the cloud: Run chooses as the command line does", icon="INFO")
        else:  # typed or a preset: the method's skeleton at these values, as 'run -r R -t T'
            col.label(text="As typed: Run uses these values (Choose Parameters: as the command line)",
                      icon="INFO")
        col.prop(s, "points_source")
        col.separator()
        col.label(text="Outputs")
        row = col.row(align=True)
        row.prop(s, "output_raw", toggle=True)
        row.prop(s, "output_clean", toggle=True)
        col.prop(s, "include_paths")
        col.prop(s, "replace")
        col.separator()
        col.operator("towerskel.run", icon="PLAY")
        if s.status:
            col.label(text=s.status, icon="INFO")


def lattice_state(obj) -> str:
    """"editing", "edited by hand" or "as built by its run": which lattice is which."""
    if obj.mode == "EDIT":
        return "editing"
    return "edited by hand" if lo.is_edited(obj, sync=False) else "as built by its run"


_COUNTS: dict = {}  # object session id -> ((vertices, edges, fingerprint), (nodes, beams))


def current_counts(obj) -> tuple[int, int] | None:
    """Nodes and beams of the lattice as it is now (edits included; None in Edit Mode), read back as the
    export reads it and cached until the mesh changes."""
    if obj.mode == "EDIT":
        return None
    key = (len(obj.data.vertices), len(obj.data.edges), lo.mesh_fingerprint(obj, sync=False))
    hit = _COUNTS.get(obj.session_uid)
    if hit is None or hit[0] != key:
        lat = lo.lattice_from_object(obj)
        hit = _COUNTS[obj.session_uid] = (key, (int(lat.n_nodes), int(lat.n_edges)))
    return hit[1]


def shown_report(context) -> tuple[str, dict | None]:
    """``(what it is about, report)`` for the Statistics panel: the selected lattice's own run, the newest
    lattice of a selected cloud, else the scene's last run."""
    obj = context.active_object
    lattice = obj if lo.is_lattice(obj) else None
    if lattice is None and co.is_cloud(obj):
        lattice = co.linked(obj, "towerskel_clean") or co.linked(obj, "towerskel_lattice")
    if lattice is not None:
        rep = _load(lattice.get(lo.REPORT_KEY, ""))
        if rep:
            return f"Lattice {lattice.name} ({lattice_state(lattice)})", rep
    return "Last run", _load(context.scene.towerskel.last_report)


def shown_lattice(context):
    """The lattice whose report the Statistics panel shows (as :func:`shown_report` picks it), or None."""
    obj = context.active_object
    if lo.is_lattice(obj):
        return obj
    if co.is_cloud(obj):
        found = co.linked(obj, "towerskel_clean") or co.linked(obj, "towerskel_lattice")
        return found if lo.is_lattice(found) else None
    return None


class TOWERSKEL_PT_display(bpy.types.Panel):
    bl_space_type, bl_region_type, bl_category = SPACE, REGION, CATEGORY
    bl_label = "Display"
    bl_parent_id = "TOWERSKEL_PT_main"

    def draw(self, context):
        from . import display

        s = context.scene.towerskel
        col = self.layout.column()
        col.prop(s, "auto_display")
        col.prop(s, "tube_radius")
        col.prop(s, "node_radius")
        col.prop(s, "point_radius")
        col.prop(s, "color_by_class")
        col.prop(s, "color_by_evidence")
        row = col.row(align=True)
        row.prop(s, "show_inferred")
        row.operator("towerskel.select_inferred", text="", icon="RESTRICT_SELECT_OFF")
        col.prop(s, "light_background")
        why = display.standard_view_problem(context.scene) if s.light_background else None
        if why:
            col.label(text=why, icon="ERROR")
        col.operator("towerskel.frame_camera", icon="CAMERA_DATA")


class TOWERSKEL_PT_stats(bpy.types.Panel):
    bl_space_type, bl_region_type, bl_category = SPACE, REGION, CATEGORY
    bl_label = "Statistics"
    bl_parent_id = "TOWERSKEL_PT_main"

    def draw(self, context):
        about, rep = shown_report(context)
        layout = self.layout
        if not rep:
            layout.label(text="Run the pipeline to see statistics")
            return
        layout.label(text=about, icon="OBJECT_DATA" if about != "Last run" else "TIME")
        lattice = shown_lattice(context) if about != "Last run" else None
        if lattice is not None:
            built = (lattice.get("towerskel_nodes"), lattice.get("towerskel_beams"))
            now = current_counts(lattice)
            if now is None:
                layout.label(text=f"As built: {built[0]} nodes, {built[1]} beams (editing: counted in Object Mode)")
            elif tuple(now) != built:
                layout.label(text=f"Now: {now[0]} nodes, {now[1]} beams (as built: {built[0]}, {built[1]})",
                             icon="GREASEPENCIL")
            else:
                layout.label(text=f"Now: {now[0]} nodes, {now[1]} beams (as built)")
            layout.label(text="The tables below are its run's, as built:")
        v, f, g = rep.get("voxels", {}), rep.get("filter", {}), rep.get("graph", {})
        layout.label(text="Voxels")
        _table(layout, ["r (m)", "grid", "active", "mean/voxel", "max/voxel"],
               [[v.get("resolution", ""), v.get("dims_text", ""), v.get("active_voxels", ""),
                 v.get("mean_points_per_voxel", ""), v.get("max_points_per_voxel", "")]])
        layout.label(text="Threshold")
        _table(layout, ["threshold", "accepted", "rejected", "nodes", "beams"],
               [[f.get("threshold", ""), f.get("accepted_points", ""), f.get("rejected_points", ""),
                 g.get("nodes", ""), g.get("beams", "")]])
        if rep.get("clean"):
            layout.label(text=clean_line(rep))
        quality = quality_lines(rep)
        if quality:
            col = layout.box().column(align=True)
            first = "INFO" if rep["quality"]["verdict"] == "ok" else "ERROR"
            for i, line in enumerate(quality):
                col.label(text=line, icon=first if i == 0 else "NONE")
        t = rep.get("timings", {})
        if t:
            layout.label(text="Seconds: " + ", ".join(f"{k} {x:.1f}" for k, x in t.items()))
        for w in rep.get("warnings", []):
            layout.label(text=w, icon="ERROR")


def clean_line(rep: dict) -> str:
    """The Statistics panel's line of the clean lattice: its joints and members, and how many of those the
    points do not back (the report's evidence), as the DXF's _INFERRED layers and the summary count them."""
    text = f"Clean lattice: {rep['clean']['nodes']} joints, {rep['clean']['beams']} members"
    inferred = (rep.get("evidence") or {}).get("inferred") or {}
    if inferred.get("count"):
        text += f", {inferred['count']} of them inferred (the points do not back them)"
    return text


#: characters per line of the quality sentence in the Statistics panel (a label does not wrap)
QUALITY_WIDTH = 60


def quality_lines(rep: dict, width: int = QUALITY_WIDTH) -> list[str]:
    """The run's quality sentence (the report's ``quality.verdict_text``, which the command line prints after a
    run: on a sparse scan which lattice was chosen and why, how many members the points do not back) as the
    Statistics panel's lines, none when the run assessed none."""
    import textwrap

    q = rep.get("quality") or {}
    if q.get("verdict") in (None, "not assessed") or not q.get("verdict_text"):
        return []
    return textwrap.wrap(f"Quality: {q['verdict_text']}", width)


class TOWERSKEL_PT_export(bpy.types.Panel):
    bl_space_type, bl_region_type, bl_category = SPACE, REGION, CATEGORY
    bl_label = "Export"
    bl_parent_id = "TOWERSKEL_PT_main"

    def draw(self, context):
        s = context.scene.towerskel
        col = self.layout.column()
        col.prop(s, "export_text")
        col.operator("towerskel.export_dxf", text="Export Lattice DXF", icon="EXPORT")


class TOWERSKEL_PT_sweep(bpy.types.Panel):
    bl_space_type, bl_region_type, bl_category = SPACE, REGION, CATEGORY
    bl_label = "Sweep"
    bl_parent_id = "TOWERSKEL_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        s = context.scene.towerskel
        layout = self.layout
        col = layout.column()
        col.prop(s, "sweep_resolutions")
        col.prop(s, "sweep_thresholds")
        col.prop(s, "sweep_csv")
        col.operator("towerskel.sweep", icon="SORTSIZE")
        rep = _load(s.sweep_report)
        if not rep:
            return
        vox = rep.get("voxels", [])
        if vox:
            cols = [c for c in ("resolution", "dims", "active_voxels", "mean_points_per_voxel",
                                "max_points_per_voxel") if c in vox[0]]
            _table(layout, cols, [[r.get(c, "") for c in cols] for r in vox])
        counts = rep.get("counts", [])
        if counts:
            cols = [c for c in ("resolution", "threshold", "accepted_points", "rejected_points", "nodes", "beams")
                    if c in counts[0]] or list(counts[0])[:6]
            _table(layout, cols, [[r.get(c, "") for c in cols] for r in counts])


classes = (TOWERSKEL_PT_main, TOWERSKEL_PT_params, TOWERSKEL_PT_display, TOWERSKEL_PT_stats, TOWERSKEL_PT_export,
           TOWERSKEL_PT_sweep)
