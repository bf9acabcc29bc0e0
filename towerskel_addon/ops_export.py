"""File > Export > Lattice DXF (TowerSkel): the active lattice as the user left it."""

from __future__ import annotations

import os

import bpy
from bpy.props import BoolProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..core.errors import TowerSkelError
from . import dependencies
from . import lattice_object as lo
from .jobs import error_text


#: the export option that replaces a text file edited by hand (named in the refusal)
OVERWRITE_TEXT_NAME = "Overwrite edited text file"


def export_lattice(obj, dxf_path: str, *, text: bool = True, include_paths: bool = True, overwrite_text: bool = False):
    """Write ``obj``'s mesh (edits, transform and offset applied) as DXF (+ text). Returns the paths.

    The overwrite policy of the command line: the DXF named in the file browser is the user's choice,
    but the text file written beside it is never put over a file edited by hand (or not written by
    TowerSkel) unless ``overwrite_text``; both are recorded as TowerSkel's, written atomically.
    """
    from ..core.export.dxf import write_dxf
    from ..core.export.outputs import OutputSet
    from ..core.export.text_format import write_lattice_text

    dependencies.require(dependencies.EXPORT)
    lat = lo.lattice_from_object(obj)
    if lat.n_nodes == 0:
        raise TowerSkelError(f"lattice '{obj.name}' has no vertices: nothing to export")
    dxf_path = os.path.abspath(bpy.path.abspath(dxf_path))
    folder = os.path.dirname(dxf_path)
    if not os.path.isdir(folder):
        raise TowerSkelError("the folder does not exist", folder)
    txt_path = os.path.splitext(dxf_path)[0] + ".txt"
    for p in [dxf_path] + ([txt_path] if text else []):
        if os.path.isdir(p):
            raise TowerSkelError("is a folder: give a file name to export to", p)
    source = bpy.path.abspath(obj.get("towerskel_source", "") or "")
    protect = [source] if source else []
    if text:
        # before writing anything; the refusal names the export's own option, not the command line's --force
        OutputSet([txt_path], force=overwrite_text, protect=protect,
                  overwrite_hint=f"tick '{OVERWRITE_TEXT_NAME}' in the export options, or export to another "
                                 "file name").check()
    outputs = OutputSet([dxf_path] + ([txt_path] if text else []), force=True, protect=protect)
    outputs.prepare()
    written = []
    try:
        written.append(write_dxf(lat, dxf_path, include_paths=include_paths))
        from .appliances import add_to_dxf_export

        add_to_dxf_export(obj, dxf_path)  # the Appliances collection's items, a layer per type
        if text:
            header = {"blender_object": obj.name, "params": obj.get("towerskel_params", "")}
            written.append(write_lattice_text(lat, txt_path, header=header, include_paths=include_paths))
    except OSError as ex:  # permissions, full disk...: one line naming the file
        raise TowerSkelError(f"cannot write: {ex.strerror or ex}", ex.filename or dxf_path) from None
    finally:
        outputs.record(written)
    return lat, [str(p) for p in written]


def active_lattice(context):
    """The active object if it is a TowerSkel lattice, else a clear error.

    A mesh that is not a lattice (a default cube, the cloud, a mesh you modelled)
    is refused rather than exported: it has no georeferencing offset, so its
    "real-world" coordinates would silently be scene coordinates. Beams you
    model belong in the lattice's own Edit Mode (add vertices, F for an edge),
    or join your mesh into the lattice (Ctrl+J, lattice active): its edges
    become beams in the lattice's frame.
    """
    obj = context.active_object
    if obj is None:
        raise TowerSkelError("no active object: select a TowerSkel lattice object (made by Run TowerSkel)")
    if not lo.is_lattice(obj):
        what = "a TowerSkel point cloud" if obj.get("towerskel_kind") == "cloud" else f"a {obj.type.lower()} object"
        raise TowerSkelError(f"'{obj.name}' is {what}, not a TowerSkel lattice: select the lattice made by Run "
                             "TowerSkel (model missing beams in the lattice's Edit Mode, or join your mesh into it with Ctrl+J)")
    return obj


class TOWERSKEL_OT_export_dxf(bpy.types.Operator, ExportHelper):
    """Export the active lattice, with your edits, as DXF in real-world coordinates (and the text format)"""

    bl_idname = "towerskel.export_dxf"
    bl_label = "Export Lattice DXF (TowerSkel)"
    bl_options = {"REGISTER"}

    filename_ext = ".dxf"
    filter_glob: StringProperty(default="*.dxf", options={"HIDDEN"})
    also_text: BoolProperty(name="Also text format", default=True,
                            description="Write the TowerSkel text format (.txt) beside the DXF")
    include_paths: BoolProperty(name="Paths", default=True,
                                description="Write each beam's followed polyline on the PATHS layer")
    overwrite_text: BoolProperty(name=OVERWRITE_TEXT_NAME, default=False,
                                 description="Replace the .txt beside the DXF even if it was edited by hand or not "
                                             "written by TowerSkel (otherwise the export is refused and nothing "
                                             "is written)")

    # no poll(): a failing poll only says "context is incorrect"; execute/invoke report what is wrong

    def invoke(self, context, event):
        try:
            active_lattice(context)  # say what is wrong before opening the file browser
        except TowerSkelError as ex:
            self.report({"ERROR"}, str(ex))
            return {"CANCELLED"}
        self.also_text = context.scene.towerskel.export_text
        obj = context.active_object
        if obj is not None and not self.filepath:
            base = bpy.path.abspath("//") or os.getcwd()
            self.filepath = os.path.join(base, bpy.path.clean_name(obj.name) + ".dxf")
        return ExportHelper.invoke(self, context, event)

    def execute(self, context):
        try:
            obj = active_lattice(context)
            lat, paths = export_lattice(obj, self.filepath, text=self.also_text, include_paths=self.include_paths,
                                        overwrite_text=self.overwrite_text)
        except TowerSkelError as ex:
            self.report({"ERROR"}, str(ex))
            return {"CANCELLED"}
        except Exception as ex:
            self.report({"ERROR"}, error_text(ex))
            return {"CANCELLED"}
        self.report({"INFO"}, f"{lat.n_nodes} nodes, {lat.n_edges} beams -> " + ", ".join(paths))
        return {"FINISHED"}


def menu_export(self, context):
    self.layout.operator(TOWERSKEL_OT_export_dxf.bl_idname, text="Lattice DXF (TowerSkel)")


classes = (TOWERSKEL_OT_export_dxf,)


def register():
    bpy.types.TOPBAR_MT_file_export.append(menu_export)


def unregister():
    bpy.types.TOPBAR_MT_file_export.remove(menu_export)
