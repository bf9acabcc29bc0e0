"""Set the member class of the selected edges of a lattice (a beam drawn by hand has none).

``towerskel.set_member_class`` writes the edge attribute ``member_class``
(0 unclassified, k+1 for ``MEMBER_CLASSES[k]``) of the selected edges of the
active lattice -- in Edit Mode the edges selected there, in Object Mode the
mesh's selected edges -- so the tubes draw them in the class colour and the
DXF / text / IFC exports carry the class (``BEAMS_<CLASS>`` layers).  A class
set by hand is an edit: the lattice then counts as edited (its fingerprint
hashes the classes), so a re-run never replaces it.

Where: the panel's lattice box (*Set class of selected edges*), Edit Mode's
Edge menu and the edge context menu (*Member Class (TowerSkel)*).
"""

from __future__ import annotations

import bpy
import numpy as np
from bpy.props import EnumProperty

from ..core.errors import TowerSkelError
from ..core.lattice import MEMBER_CLASSES
from .jobs import error_text

UNCLASSIFIED = "unclassified"
CLASS_ITEMS = [(c, c.capitalize(), f"Mark the selected edges as {c} members") for c in MEMBER_CLASSES] + [
    (UNCLASSIFIED, "Unclassified", "Clear the class of the selected edges (drawn charcoal, exported on BEAMS)")]


def class_code(name: str) -> int:
    return MEMBER_CLASSES.index(name) + 1 if name in MEMBER_CLASSES else 0


def set_selected_class(obj, name: str) -> int:
    """Give the selected edges of lattice ``obj`` the class ``name``; returns how many edges were set."""
    code = class_code(name)
    me = obj.data
    if obj.mode == "EDIT":
        import bmesh

        bm = bmesh.from_edit_mesh(me)
        layer = bm.edges.layers.int.get("member_class") or bm.edges.layers.int.new("member_class")
        chosen = [e for e in bm.edges if e.select]
        for e in chosen:
            e[layer] = code
        bmesh.update_edit_mesh(me, loop_triangles=False, destructive=False)
        return len(chosen)
    sel = np.zeros(len(me.edges), dtype=bool)
    me.edges.foreach_get("select", sel)
    if not sel.any():
        return 0
    attr = me.attributes.get("member_class")
    if attr is None or attr.domain != "EDGE" or attr.data_type != "INT":
        if attr is not None:
            me.attributes.remove(attr)
        attr = me.attributes.new("member_class", "INT", "EDGE")
    codes = np.zeros(len(me.edges), dtype=np.int32)
    attr.data.foreach_get("value", codes)
    codes[sel] = code
    attr.data.foreach_set("value", codes)
    me.update()
    return int(sel.sum())


class TOWERSKEL_OT_set_member_class(bpy.types.Operator):
    """Set the member class of the selected edges of the lattice (drawn in its colour, exported with it)"""

    bl_idname = "towerskel.set_member_class"
    bl_label = "Set Member Class"
    bl_options = {"REGISTER", "UNDO"}

    member_class: EnumProperty(name="Class", items=CLASS_ITEMS, default="other")

    def execute(self, context):
        from .ops_export import active_lattice

        try:
            obj = active_lattice(context)
            n = set_selected_class(obj, self.member_class)
            if n == 0:
                raise TowerSkelError(f"no edge of '{obj.name}' is selected: select the beams to classify (Edit "
                                     "Mode, edge select) first")
        except Exception as ex:  # noqa: BLE001 - one line for the user
            self.report({"ERROR"}, error_text(ex))
            return {"CANCELLED"}
        obj.update_tag()
        self.report({"INFO"}, f"{n} edge{'s' if n != 1 else ''} of '{obj.name}' set to {self.member_class}")
        return {"FINISHED"}


def menu_edges(self, context):
    obj = context.active_object
    if obj is not None and obj.get("towerskel_kind") == "lattice":
        self.layout.separator()
        self.layout.operator_menu_enum(TOWERSKEL_OT_set_member_class.bl_idname, "member_class",
                                       text="Member Class (TowerSkel)")


classes = (TOWERSKEL_OT_set_member_class,)
_MENUS = ("VIEW3D_MT_edit_mesh_edges", "VIEW3D_MT_edit_mesh_context_menu")


def register():
    for name in _MENUS:
        menu = getattr(bpy.types, name, None)
        if menu is not None:
            menu.append(menu_edges)


def unregister():
    for name in _MENUS:
        menu = getattr(bpy.types, name, None)
        if menu is not None:
            menu.remove(menu_edges)
