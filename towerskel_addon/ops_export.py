"""File > Export > Lattice DXF (TowerSkel): the active lattice as the user left it."""

from __future__ import annotations

import os

import bpy
from bpy.props import BoolProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..core.errors import TowerSkelError
from . import lattice_object as lo
from .jobs import error_text


def export_lattice(obj, dxf_path: str, *, text: bool = True, include_paths: bool = True):
    """Write ``obj``'s mesh (edits, transform and offset applied) as DXF (+ text). Returns the paths."""
    from ..core.export.dxf import write_dxf
    from ..core.export.text_format import write_lattice_text

    lat = lo.lattice_from_object(obj)
    if lat.n_nodes == 0:
        raise TowerSkelError(f"lattice '{obj.name}' has no vertices: nothing to export")
    dxf_path = os.path.abspath(bpy.path.abspath(dxf_path))
    folder = os.path.dirname(dxf_path)
    if not os.path.isdir(folder):
        raise TowerSkelError("the folder does not exist", folder)
    written = [write_dxf(lat, dxf_path, include_paths=include_paths)]
    if text:
        header = {"blender_object": obj.name, "params": obj.get("towerskel_params", "")}
        written.append(write_lattice_text(lat, os.path.splitext(dxf_path)[0] + ".txt", header=header,
                                          include_paths=include_paths))
    return lat, [str(p) for p in written]


def active_lattice(context):
    obj = context.active_object
    if not lo.is_lattice(obj):
        raise TowerSkelError("select a TowerSkel lattice object (made by Run TowerSkel)")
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

    @classmethod
    def poll(cls, context):
        return lo.is_lattice(context.active_object)

    def invoke(self, context, event):
        self.also_text = context.scene.towerskel.export_text
        obj = context.active_object
        if obj is not None and not self.filepath:
            base = bpy.path.abspath("//") or os.getcwd()
            self.filepath = os.path.join(base, bpy.path.clean_name(obj.name) + ".dxf")
        return ExportHelper.invoke(self, context, event)

    def execute(self, context):
        try:
            obj = active_lattice(context)
            lat, paths = export_lattice(obj, self.filepath, text=self.also_text, include_paths=self.include_paths)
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
