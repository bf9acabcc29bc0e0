"""File > Export > Lattice IFC / FE model (TowerSkel): the edited lattice as BIM and finite-element files.

Both operators take the active lattice as the user left it (the same
:func:`.lattice_object.lattice_from_object` as the DXF export: edits,
transform and offset applied), size its members in the cloud it was made
from when that object is still in the scene (re-read from its file, as a
run does; else the displayed points), and call the core's
:func:`towerskel.core.export.bim.write_bim_outputs`:

* **Lattice IFC**: ``<name>.ifc`` (IFC4X3 or IFC4, members with profiles,
  joints, georeference, the structural analysis view) — needs IfcOpenShell,
  which Blender does not ship but the extension's archive does (its wheels,
  for every platform and Blender range).  Where it cannot load (this checkout
  used without the wheels, a Linux older than glibc 2.31) the panel shows the
  button disabled with the reason, the menu entry says it, and the operator
  stops with that one line before any work;
* **Lattice FE model**: ``<name>.std`` (STAAD.Pro input) and
  ``<name>_opensees.py`` (a runnable OpenSees script) beside it — plain text,
  no library needed in Blender (running the script needs openseespy).
"""

from __future__ import annotations

import os

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..core.errors import TowerSkelError
from ..core.export.bim import MAX_LATERAL_KN
from . import cloud_object as co
from . import lattice_object as lo
from .jobs import error_text
from .ops_export import active_lattice

_SUPPORTS = [("pinned", "Pinned", "Translations held at the leg feet"),
             ("fixed", "Fixed", "All six degrees of freedom held at the leg feet")]
_BRACING = [("frame", "Frame", "Every member a 3-D frame element (rigid joints)"),
            ("truss", "Truss bracing", "Diagonals, horizontals and plan braces as pin-ended truss elements")]
_SCHEMAS = [("IFC4X3_ADD2", "IFC4X3", "IFC 4.3 (ISO 16739-1:2024): the tower as an IfcFacility"),
            ("IFC4", "IFC4", "IFC 4 for tools without IFC 4.3: the tower as an IfcBuilding")]


def panel_crs(context) -> str | None:
    """The CRS the Appliances panel gives the cloud when its file names none (the command line's --crs), checked:
    a CRS that is none is refused in one line."""
    from ..core.crs import check_crs

    props = getattr(context.scene, "towerskel_appliances", None)
    return check_crs(getattr(props, "crs", "") or "", "CRS (Appliances panel)")


def crs_source(obj) -> str:
    """Where the CRS of ``obj``'s IFC comes from (its ``IfcProjectedCRS.Description``): the cloud's file, else
    the Appliances panel (it said 'from the point cloud' of a PLY that names none)."""
    cloud_obj = co.linked(obj, "towerskel_cloud")
    if cloud_obj is not None and cloud_obj.get("towerskel_crs"):
        return "from the point cloud's file"
    return "given in Blender's Appliances panel (the point cloud's file names none)"


def _cloud_and_crs(context, obj, measure: bool):
    cloud_obj = co.linked(obj, "towerskel_cloud")
    if cloud_obj is None or not co.is_cloud(cloud_obj):
        return None, None, "no cloud in the scene: members sized by class defaults"
    crs = cloud_obj.get("towerskel_crs") or panel_crs(context)
    if not measure:
        return None, crs, "members sized by class defaults"
    source = context.scene.towerskel.points_source
    try:
        cloud = co.cloud_from_object(cloud_obj, source)
    except TowerSkelError:
        cloud = co.cloud_from_object(cloud_obj, "MESH")  # the file moved: the displayed points
    return cloud, crs, f"members sized in '{cloud_obj.name}'"


def ifc_problem(imported: bool = False) -> str | None:
    """Why the IFC export cannot run in this Blender (one line, with what to do), or None.

    ``imported``: import IfcOpenShell to be sure (the export itself); else the quick check panels use."""
    from . import dependencies

    why = dependencies.problem(dependencies.IFC) if imported else dependencies.quick_problem(dependencies.IFC)
    if why is None:
        return None
    text = (f"IFC export needs IfcOpenShell: {why}; it ships in the archive's wheels. Or export the text format "
            "and run 'towerskel convert lattice.txt tower.ifc'")
    if imported:
        dependencies.note_failure(dependencies.IFC, why)
    return text


def _folder_ok(path: str) -> str:
    path = os.path.abspath(bpy.path.abspath(path))
    if os.path.isdir(path):
        raise TowerSkelError("is a folder: give a file name to export to", path)
    if not os.path.isdir(os.path.dirname(path)):
        raise TowerSkelError("the folder does not exist", os.path.dirname(path))
    return path


#: the FE export's option that replaces an OpenSees script beside the STAAD file edited by hand (named in the refusal)
OVERWRITE_BESIDE_NAME = "Overwrite edited OpenSees script"


def export_bim(context, obj, outputs: dict, options, measure: bool = True, chosen: str | None = None,
               overwrite_beside: bool = False):
    """Write ``outputs`` (kind -> path) of ``obj``'s lattice; returns (lattice, written paths, note).

    ``chosen``: the kind whose file the user named in the file browser (replaced when it exists, as the
    DXF export replaces its DXF); every other file is written beside it, and, as the DXF export's text
    file, never put over a file edited by hand (or not written by TowerSkel) unless ``overwrite_beside``:
    the export is then refused before any work, nothing written.  The files are recorded as TowerSkel's.
    Warnings of the core (an IFC at map-grid coordinates without a CRS) end the note."""
    from ..core.export.bim import write_bim_outputs
    from ..core.export.outputs import OutputSet

    if "ifc" in outputs:
        reason = ifc_problem(imported=True)
        if reason:
            raise TowerSkelError(reason)
    lat = lo.lattice_from_object(obj)
    if lat.n_edges == 0:
        raise TowerSkelError(f"lattice '{obj.name}' has no edges: nothing to export")
    outputs = {k: _folder_ok(p) for k, p in outputs.items()}
    panel_crs(context)  # a CRS that is none: refused before any work
    source = bpy.path.abspath(obj.get("towerskel_source", "") or "")
    protect = [source] if source else []
    beside = [p for k, p in outputs.items() if k != chosen]
    if beside:  # before any work: a refused export costs nothing and changes nothing
        OutputSet(beside, force=overwrite_beside, protect=protect,
                  overwrite_hint=f"tick '{OVERWRITE_BESIDE_NAME}' in the export options, or export to another "
                                 "file name").check()
    files = OutputSet(list(outputs.values()), force=True, protect=protect)
    files.prepare()
    written = {}
    try:
        cloud, crs, note = _cloud_and_crs(context, obj, measure)
        written, summary = write_bim_outputs(lat, outputs, cloud=cloud, crs=crs, options=options, title=obj.name,
                                             crs_source=crs_source(obj) if crs else "")
        if "ifc" in written:
            from .appliances import add_to_ifc_export

            add_to_ifc_export(obj, written["ifc"])  # the Appliances collection's items
    except OSError as ex:
        raise TowerSkelError(f"cannot write: {ex.strerror or ex}", ex.filename or next(iter(outputs.values()))) from None
    finally:
        files.record(list(written.values()))
    m = summary["members"]
    if cloud is not None and m["measured"] < m["members"]:  # as the command line says it: not all were sized there
        name = note[len("members sized in "):]
        note = (f"no member has enough points in {name} to be measured: all {m['members']} sized by class defaults"
                if not m["measured"] else
                f"{m['measured']} of {m['members']} members sized in {name}, the others by class defaults")
    mech = sum(summary["mechanisms"].values())
    if mech:
        note += f"; {mech} mechanism(s) in the frame model (towerskel analyse lists them)"
    left = int(summary["model"].get("left_out") or 0)
    if left and summary.get("analysis_outputs"):  # as the command line says it: the models lack these members
        note += (f"; {left} of the {summary['model']['elements']} members no support holds are left out of the "
                 "analysis model" + ("s" if len(summary["analysis_outputs"]) > 1 else ""))
    for warning in summary.get("warnings") or []:  # as the command line warns: in Blender the CRS is the panel's
        note += "; warning: " + warning.replace("give --crs", "give the cloud's CRS in the Appliances panel")
    return lat, [str(p) for p in written.values()], note


class _BimExport(ExportHelper):
    """Shared by the two operators: the active lattice, a file name from its name, one report line."""

    measure: BoolProperty(name="Size members from the cloud", default=True,
                          description="Measure each member's width and shape in the cloud the lattice came from "
                                      "(else class defaults)")
    supports: EnumProperty(name="Supports", items=_SUPPORTS, default="pinned")
    bracing: EnumProperty(name="Bracing", items=_BRACING, default="frame")
    chosen_kind = ""  # the kind of file the file browser names (the others are written beside it)

    def invoke(self, context, event):
        try:
            obj = active_lattice(context)
        except TowerSkelError as ex:
            self.report({"ERROR"}, str(ex))
            return {"CANCELLED"}
        if not self.filepath:
            base = bpy.path.abspath("//") or os.getcwd()
            self.filepath = os.path.join(base, bpy.path.clean_name(obj.name) + self.filename_ext)
        return ExportHelper.invoke(self, context, event)

    def output_files(self) -> dict:
        raise NotImplementedError

    def overwrite_beside(self) -> bool:
        """Replace the files written beside the one named in the file browser even when edited by hand."""
        return False

    def bim_options(self):
        from ..core.export.bim import BimOptions

        return BimOptions(support=self.supports, bracing=self.bracing)

    def execute(self, context):
        try:
            obj = active_lattice(context)
            lat, paths, note = export_bim(context, obj, self.output_files(), self.bim_options(), self.measure,
                                          chosen=self.chosen_kind, overwrite_beside=self.overwrite_beside())
        except TowerSkelError as ex:
            self.report({"ERROR"}, str(ex))
            return {"CANCELLED"}
        except Exception as ex:
            self.report({"ERROR"}, error_text(ex))
            return {"CANCELLED"}
        self.report({"INFO"}, f"{lat.n_edges} members -> " + ", ".join(paths) + f" ({note})")
        return {"FINISHED"}


class TOWERSKEL_OT_export_ifc(bpy.types.Operator, _BimExport):
    """Export the active lattice, with your edits, as IFC: members with profiles, joints, georeference"""

    bl_idname = "towerskel.export_ifc"
    bl_label = "Export Lattice IFC (TowerSkel)"
    bl_options = {"REGISTER"}

    filename_ext = ".ifc"
    chosen_kind = "ifc"
    filter_glob: StringProperty(default="*.ifc", options={"HIDDEN"})
    schema: EnumProperty(name="Schema", items=_SCHEMAS, default="IFC4X3_ADD2")
    structural_view: BoolProperty(name="Structural analysis view", default=True,
                                  description="Also write the IfcStructuralAnalysisModel (curve members, joints, "
                                              "supports at the leg feet)")

    def invoke(self, context, event):
        why = ifc_problem(imported=True)  # say so before the file browser opens
        if why:
            self.report({"ERROR"}, why)
            return {"CANCELLED"}
        return super().invoke(context, event)

    def output_files(self) -> dict:
        return {"ifc": self.filepath}

    def bim_options(self):
        opts = super().bim_options()
        opts.schema, opts.structural_view = self.schema, self.structural_view
        return opts


class TOWERSKEL_OT_export_fe(bpy.types.Operator, _BimExport):
    """Export the active lattice, with your edits, as a STAAD.Pro file and a runnable OpenSees script"""

    bl_idname = "towerskel.export_fe"
    bl_label = "Export Lattice FE Model (TowerSkel)"
    bl_options = {"REGISTER"}

    filename_ext = ".std"
    chosen_kind = "std"
    filter_glob: StringProperty(default="*.std", options={"HIDDEN"})
    opensees: BoolProperty(name="Also OpenSees script", default=True,
                           description="Write <name>_opensees.py beside the STAAD file")
    overwrite_opensees: BoolProperty(name=OVERWRITE_BESIDE_NAME, default=False,
                                     description="Replace the <name>_opensees.py beside the STAAD file even if it was "
                                                 "edited by hand or not written by TowerSkel (otherwise the export "
                                                 "is refused and nothing is written)")
    lateral_kn: FloatProperty(name="Lateral load (kN)", default=10.0, min=0.0, max=MAX_LATERAL_KN,
                              description="The lateral load case: kN at the top of the legs")

    def output_files(self) -> dict:
        out = {"std": self.filepath}
        if self.opensees:
            out["opensees"] = os.path.splitext(self.filepath)[0] + "_opensees.py"
        return out

    def overwrite_beside(self) -> bool:
        return self.overwrite_opensees

    def bim_options(self):
        opts = super().bim_options()
        opts.lateral_kn = self.lateral_kn
        return opts


class TOWERSKEL_PT_bim(bpy.types.Panel):
    bl_space_type, bl_region_type, bl_category = "VIEW_3D", "UI", "TowerSkel"
    bl_label = "BIM and FE"
    bl_parent_id = "TOWERSKEL_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        col = self.layout.column()
        why = ifc_problem()
        row = col.row()
        row.enabled = why is None
        row.operator(TOWERSKEL_OT_export_ifc.bl_idname, text="Export Lattice IFC", icon="EXPORT")
        if why is not None:
            box = col.box().column(align=True)
            box.label(text="IFC export is not available here:", icon="ERROR")
            for line in wrap(why, 60):
                box.label(text=line)
        col.operator(TOWERSKEL_OT_export_fe.bl_idname, text="Export FE Model (STAAD, OpenSees)", icon="EXPORT")


def wrap(text: str, width: int) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width) or [text]


def menu_export(self, context):
    row = self.layout.row()
    row.enabled = ifc_problem() is None
    row.operator(TOWERSKEL_OT_export_ifc.bl_idname,
                 text="Lattice IFC (TowerSkel)" if row.enabled else "Lattice IFC (TowerSkel): needs IfcOpenShell")
    self.layout.operator(TOWERSKEL_OT_export_fe.bl_idname, text="Lattice FE Model (TowerSkel)")


classes = (TOWERSKEL_OT_export_ifc, TOWERSKEL_OT_export_fe, TOWERSKEL_PT_bim)


def register():
    bpy.types.TOPBAR_MT_file_export.append(menu_export)


def unregister():
    bpy.types.TOPBAR_MT_file_export.remove(menu_export)
