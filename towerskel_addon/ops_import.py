"""File > Import > Point Cloud (TowerSkel), and the panel's import button."""

from __future__ import annotations

import os
import time

import bpy
import numpy as np
from bpy.props import EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..core.errors import TowerSkelError
from . import cloud_object as co
from .props import UNIT_ITEMS
from .jobs import error_text


def _glob() -> str:
    try:
        from ..core.io import SUPPORTED_EXTENSIONS
        exts = list(SUPPORTED_EXTENSIONS)
    except ImportError:
        exts = [".ply", ".las", ".laz", ".xyz", ".txt", ".csv", ".pts", ".npy"]
    return ";".join(f"*{e}" for e in exts) + ";points3D.bin;points3D.txt"


def import_cloud(context, path: str, *, classes_text: str = "", display_max_points: int = 0,
                 point_radius: float | None = None, units: str | None = None):
    """Read ``path`` with the core's reader and make the cloud object (active and selected).

    The cloud is placed at the scene's shared origin (:func:`.cloud_object.scene_origin`); with *Sizes
    from the tower* the display sizes are chosen from it (``display_sizes``), and the scene's display
    settings (light background, sizes) are applied.  ``point_radius`` (None: the chosen or the panel's
    size) is the new cloud's own.  Returns ``(object, cloud, read seconds, mesh seconds, notes)``: the
    notes are the reader's warnings and what the import has to say (the height implausible for the
    unit, a cloud too far for the shared origin)."""
    from ..core.units import cloud_size_warning
    from . import display, props
    from .display_sizes import display_sizes, measured_spacing, tower_height
    from .ops_run import cached_read

    classes = co.parse_classes(classes_text)
    path = os.path.abspath(bpy.path.abspath(path))
    t0 = time.perf_counter()
    cloud = cached_read(path, classes, units)
    t_read = time.perf_counter() - t0
    origin, far_note = co.scene_origin(context.scene, cloud)
    if not np.array_equal(origin, cloud.offset):
        cloud = cloud.rebased(origin)
    name = os.path.basename(path.rstrip("/\\")) or "cloud"
    stem = os.path.splitext(name)[0] if not os.path.isdir(path) else name
    s = context.scene.towerskel
    height = tower_height(cloud.xyz)
    spacing = measured_spacing(cloud.xyz) if s.auto_display else None
    if s.auto_display:
        sizes = display_sizes(height, spacing)
        if point_radius is not None:
            sizes.pop("point_radius")
        props.set_sizes(s, sizes)
    obj = co.create_cloud_object(context, cloud, stem, display_max_points=display_max_points,
                                 point_radius=s.point_radius if point_radius is None else point_radius,
                                 source=path, classes=classes, units=units)
    obj["towerskel_height"] = float(height)
    if spacing:
        obj["towerskel_spacing"] = float(spacing)
    obj["towerskel_imported"] = time.time()
    for o in context.view_layer.objects:
        o.select_set(False)
    obj.select_set(True)
    context.view_layer.objects.active = obj
    display.apply_display(context.scene, except_points=[obj] if point_radius is not None else ())
    notes = list(cloud.warnings)
    size = cloud_size_warning(cloud)
    if size:
        notes.append(size)
    if far_note:
        notes.append(f"'{obj.name}' is {far_note}")
    return obj, cloud, t_read, time.perf_counter() - t0 - t_read, notes


class TOWERSKEL_OT_import_cloud(bpy.types.Operator, ImportHelper):
    """Import a point cloud (PLY, LAS/LAZ, text, NumPy, COLMAP) as a TowerSkel cloud object"""

    bl_idname = "towerskel.import_cloud"
    bl_label = "Import Point Cloud (TowerSkel)"
    bl_options = {"REGISTER", "UNDO", "PRESET"}

    filename_ext = ""
    filter_glob: StringProperty(default=_glob(), options={"HIDDEN"})
    classes: StringProperty(
        name="Classes",
        description="Keep only these classification codes (LAS/LAZ), comma separated; empty keeps all",
        default="")
    display_max_points: IntProperty(
        name="Display points",
        description="Thin the displayed cloud to at most this many points (0 keeps all); the pipeline "
                    "re-reads every point from the file",
        default=0, min=0)
    point_radius: FloatProperty(name="Point size", description="Point radius in the viewport and renders",
                                default=0.01, min=0.0001, unit="LENGTH", precision=4)
    units: EnumProperty(name="Units", description="The file's length unit, scaled to metres as it is read",
                        items=UNIT_ITEMS, default="FILE")

    def invoke(self, context, event):
        s = context.scene.towerskel
        self.classes, self.display_max_points = s.import_classes, s.display_max_points
        if not s.auto_display:  # with Sizes from the tower the point size is chosen from the cloud
            self.point_radius = s.point_radius
        self.units = s.import_units
        return ImportHelper.invoke(self, context, event)

    def execute(self, context):
        if not self.filepath:
            self.report({"ERROR"}, "no file chosen")
            return {"CANCELLED"}
        # unset (a script, or the file browser with Sizes from the tower): the chosen or the panel's size
        radius = self.point_radius if self.properties.is_property_set("point_radius") else None
        units = self.units if self.properties.is_property_set("units") else context.scene.towerskel.import_units
        try:
            obj, cloud, t_read, t_mesh, notes = import_cloud(
                context, self.filepath, classes_text=self.classes,
                display_max_points=self.display_max_points, point_radius=radius,
                units=None if units == "FILE" else units)
        except TowerSkelError as ex:
            self.report({"ERROR"}, str(ex))
            return {"CANCELLED"}
        except Exception as ex:
            self.report({"ERROR"}, error_text(ex))
            return {"CANCELLED"}
        shown = obj["towerskel_points_shown"]
        extra = f" (showing {shown:,})" if shown != len(cloud) else ""
        off = cloud.offset
        self.report({"INFO"}, f"{len(cloud):,} points{extra} from {os.path.basename(self.filepath)} in "
                              f"{t_read + t_mesh:.1f} s; offset ({off[0]:.3f}, {off[1]:.3f}, {off[2]:.3f})")
        for note in notes:  # the reader's warnings (a unit scaled, float32 rounding...), the size, the origin
            self.report({"WARNING"}, note)
        if cloud.dropped_nonfinite:
            n = cloud.dropped_nonfinite  # named as the command line names it: the file, then what was dropped
            self.report({"WARNING"}, f"{os.path.basename(self.filepath)}: {n:,} point{'s' if n != 1 else ''} with "
                                     "NaN or infinite coordinates dropped")
        return {"FINISHED"}


def menu_import(self, context):
    self.layout.operator(TOWERSKEL_OT_import_cloud.bl_idname, text="Point Cloud (TowerSkel)")


classes = (TOWERSKEL_OT_import_cloud,)


def register():
    bpy.types.TOPBAR_MT_file_import.append(menu_import)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
