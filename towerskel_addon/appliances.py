"""View3D > Sidebar > TowerSkel > Appliances: the inventory as editable objects, exported with the lattice.

*Find Appliances* takes the inventory of the active lattice in its linked cloud
(:func:`towerskel.core.inventory.appliance_section`, the command line's
``inspect`` code) and puts every item in the collection **Appliances**: a box
(panel, radio unit, other), a cylinder (omni antenna) or a disc with its depth
behind its front face (dish), coloured by type, named ``<id> <type>``.  The
modeller corrects them as any object: move, rotate, scale (or edit the mesh);
*Add Appliance* adds one at the 3D cursor; each keeps its record (id,
operator, mount, ...) in the custom property ``towerskel_appliance``.  The
objects' frame: local x is the item's width, y its depth (the boresight), z
its length (a dish: its front face at y = 0, the disc behind it).

The lattice's exports take them along as they are now (:func:`records_of_lattice`):
File > Export > Lattice DXF adds a layer per type (``APPLIANCE_PANEL``, ...),
the IFC export an ``IfcCommunicationsAppliance`` per item.  *Check
Contract* checks the objects as edited against a contract CSV.
"""

from __future__ import annotations

import json
import math

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, PointerProperty, StringProperty

from ..core.errors import TowerSkelError
from .jobs import error_text

SPACE, REGION, CATEGORY = "VIEW_3D", "UI", "TowerSkel"
COLLECTION = "Appliances"
KIND = "appliance"
RECORD_KEY = "towerskel_appliance"
OFFSET_KEY = "towerskel_offset"
LINK_KEY = "towerskel_lattice"
#: the tower's base (global z) the item's RAD height is measured from: the height follows the object when moved
BASE_KEY = "towerskel_base_z"
TYPES = (("panel", "Panel antenna", ""), ("rru", "Radio unit", ""), ("dish", "Dish", ""), ("omni", "Omni antenna", ""),
         ("other", "Other", ""))
COLOURS = {"panel": (0.84, 0.15, 0.16, 1.0), "rru": (0.12, 0.47, 0.71, 1.0), "dish": (0.17, 0.63, 0.17, 1.0),
           "omni": (0.58, 0.4, 0.74, 1.0), "other": (0.5, 0.5, 0.5, 1.0)}
SIDES = 16


class TowerSkelApplianceProps(bpy.types.PropertyGroup):
    contract_path: StringProperty(name="Contract", subtype="FILE_PATH", default="",
                                  description="CSV of what each operator may have (docs/inspection.md)")
    crs: StringProperty(name="CRS", default="",
                        description="The cloud's coordinate reference system when its file names none (a PLY, XYZ "
                                    "or NPY in UTM), e.g. EPSG:32631: the azimuths are then from true north")
    summary: StringProperty(default="")
    add_type: EnumProperty(name="Type", items=TYPES, default="panel")
    replace_edited: BoolProperty(name="Replace edited",
                                 description="Find Appliances replaces the appliances you moved, resized, retyped "
                                             "or added too (off: it refuses while there are any, naming them)",
                                 default=False)


# ------------------------------------------------------------------ meshes and objects
def _box_mesh(name):
    v = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
    f = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    me = bpy.data.meshes.new(name)
    me.from_pydata(v, [], f)
    return me


def _cylinder_mesh(name, along: str):
    """A cylinder of diameter 1: along z from -0.5 to 0.5 (omni), or along y from -1 to 0 (a dish)."""
    ang = [2 * math.pi * k / SIDES for k in range(SIDES)]
    if along == "z":
        lo = [(0.5 * math.cos(a), 0.5 * math.sin(a), -0.5) for a in ang]
        hi = [(0.5 * math.cos(a), 0.5 * math.sin(a), 0.5) for a in ang]
    else:
        lo = [(0.5 * math.cos(a), -1.0, 0.5 * math.sin(a)) for a in ang]
        hi = [(0.5 * math.cos(a), 0.0, 0.5 * math.sin(a)) for a in ang]
    v = lo + hi
    f = [(k, (k + 1) % SIDES, SIDES + (k + 1) % SIDES, SIDES + k) for k in range(SIDES)]
    f += [tuple(range(SIDES))[::-1], tuple(range(SIDES, 2 * SIDES))]
    me = bpy.data.meshes.new(name)
    me.from_pydata(v, [], f)
    return me


def _material(kind: str):
    name = f"TowerSkel appliance {kind}"
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    mat.diffuse_color = COLOURS[kind]
    return mat


def _collection(context):
    col = bpy.data.collections.get(COLLECTION)
    if col is None:
        col = bpy.data.collections.new(COLLECTION)
    if col.name not in context.scene.collection.children:
        context.scene.collection.children.link(col)
    return col


def _matrix(record, offset) -> np.ndarray:
    """The object's matrix of ``record``: local x = width, y = depth, z = length, scaled to its size."""
    ax = record.axes()  # rows: length, width, depth
    c = np.asarray(record.centre, dtype=np.float64) - np.asarray(offset, dtype=np.float64)
    if record.type == "dish":
        scale = (record.length_m, record.depth_m, record.width_m)
    elif record.type == "omni":
        scale = (record.width_m, record.depth_m, record.length_m)
    else:
        scale = (record.width_m, record.depth_m, record.length_m)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = ax[1] * scale[0], ax[2] * scale[1], ax[0] * scale[2]
    m[:3, 3] = c
    return m


def _stored(record) -> dict:
    d = record.to_dict()
    for k in ("centre", "length_m", "width_m", "depth_m", "up", "boresight", "azimuth_deg", "tilt_deg"):
        d.pop(k, None)
    return d


def create_appliance_object(context, record, offset, lattice_obj=None):
    """One appliance object (see the module doc) in the collection :data:`COLLECTION`."""
    import mathutils

    from .cloud_object import set_link

    name = f"{record.id} {record.type}".strip()
    if record.type == "omni":
        me = _cylinder_mesh(name, "z")
    elif record.type == "dish":
        me = _cylinder_mesh(name, "y")
    else:
        me = _box_mesh(name)
    me.materials.append(_material(record.type))
    obj = bpy.data.objects.new(name, me)
    _collection(context).objects.link(obj)
    obj.matrix_world = mathutils.Matrix(_matrix(record, offset).tolist())
    obj.color = COLOURS[record.type]
    obj["towerskel_kind"] = KIND
    obj[OFFSET_KEY] = [float(x) for x in np.asarray(offset, dtype=np.float64)]
    obj[RECORD_KEY] = json.dumps(_stored(record))
    base = _base_z(record, lattice_obj)
    if base is not None:
        obj[BASE_KEY] = base
    obj["towerskel_placed"] = json.dumps(_geometry(obj, record.type))
    if lattice_obj is not None:
        set_link(obj, LINK_KEY, lattice_obj)
    return obj


def _base_z(record, lattice_obj):
    """The base (global z) of ``record``'s RAD height: from the record itself, else from the lattice's other
    appliances, else the lattice's lowest vertex (an item added by hand); None when none is known."""
    if record.rad_height_m is not None:
        return float(record.centre[2] - record.rad_height_m)
    if lattice_obj is None:
        return None
    for o in appliance_objects(lattice_obj):
        if o.get(BASE_KEY) is not None:
            return float(o[BASE_KEY])
    verts = getattr(lattice_obj.data, "vertices", ())
    if not len(verts):
        return None
    from .cloud_object import get_offset

    return float(min(v.co.z for v in verts) + get_offset(lattice_obj)[2])


def is_appliance(obj) -> bool:
    return obj is not None and obj.get("towerskel_kind") == KIND


def _geometry(obj, kind: str) -> list:
    m = np.array([list(r) for r in obj.matrix_world], dtype=np.float64)
    v = np.array([tuple(p.co) for p in obj.data.vertices], dtype=np.float64).reshape(-1, 3)
    return [round(float(x), 9) for x in m.ravel()] + [round(float(x), 9) for x in v.ravel()]


#: how far (metres, or a share of a unit) the object's matrix or mesh may differ from where Find Appliances put it
#: and still be as found: Blender keeps the matrix as location, rotation and scale in single precision, so the
#: matrix read back after the next update differs from the one set by ~1e-8 (a tilted panel), and a location
#: tens of metres from the origin is held to ~4e-6 m
PLACED_TOLERANCE = 1e-5


def moved_by_hand(obj, kind: str) -> bool:
    """Whether ``obj`` was moved, turned, scaled or its mesh edited since it was made (an object without the
    record of where it was put, or with another count of vertices, was)."""
    try:
        placed = np.asarray(json.loads(obj.get("towerskel_placed") or "[]"), dtype=np.float64)
    except (TypeError, ValueError):
        return True
    now = np.asarray(_geometry(obj, kind), dtype=np.float64)
    return placed.shape != now.shape or not np.allclose(now, placed, rtol=0.0, atol=PLACED_TOLERANCE)


def record_of_object(obj):
    """The appliance as the modeller left it (global coordinates): geometry from the object, the rest from its
    record; ``source`` "hand" once it was moved, turned, scaled or its mesh edited."""
    from ..core.inventory import ApplianceRecord

    stored = json.loads(obj.get(RECORD_KEY) or "{}")
    kind = stored.get("type", "other")
    try:
        offset = np.array([float(x) for x in obj[OFFSET_KEY]], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        raise TowerSkelError(f"appliance '{obj.name}' has lost its '{OFFSET_KEY}' property: its real-world position "
                             "is unknown (Undo, or find the appliances again)") from None
    m = np.array([list(r) for r in obj.matrix_world], dtype=np.float64)
    v = np.array([tuple(p.co) for p in obj.data.vertices], dtype=np.float64).reshape(-1, 3)
    lo, hi = v.min(axis=0), v.max(axis=0)
    cols = m[:3, :3]
    scale = np.linalg.norm(cols, axis=0)
    if np.any(scale < 1e-12):
        raise TowerSkelError(f"appliance '{obj.name}' is scaled to nothing along an axis")
    ext = (hi - lo) * scale
    x, y, z = (cols[:, k] / scale[k] for k in range(3))
    y = y - (y @ z) * z
    y /= np.linalg.norm(y)
    local = 0.5 * (lo + hi)
    if kind == "dish":
        local[1] = hi[1]  # the record's centre: the front face
        size = (float(ext[0]), float(ext[2]), float(ext[1]))
    else:
        size = (float(ext[2]), float(ext[0]), float(ext[1]))
    centre = m[:3, :3] @ local + m[:3, 3] + offset
    if kind == "dish":  # local z is the disc's in-plane up, y the boresight
        up, bs = z, y
    else:
        up, bs = z, y
    edited = moved_by_hand(obj, kind)
    fields = {k: v for k, v in stored.items() if k not in ("type",)}
    if edited:
        fields["source"] = "hand"
    if obj.get(BASE_KEY) is not None:  # the RAD height where the object is now, not where it was found
        fields["rad_height_m"] = float(centre[2] - float(obj[BASE_KEY]))
    rec = ApplianceRecord(type=kind, centre=tuple(centre), length_m=size[0], width_m=size[1], depth_m=size[2],
                          up=tuple(up), boresight=None if kind == "omni" else tuple(bs),
                          **{k: v for k, v in fields.items() if k in ApplianceRecord.__dataclass_fields__
                             and k not in ("centre", "up", "boresight")})
    return rec


def appliance_objects(lattice_obj=None) -> list:
    """The appliance objects (of ``lattice_obj`` when given: those linked to it, and unlinked ones)."""
    from .cloud_object import linked

    col = bpy.data.collections.get(COLLECTION)
    objs = [o for o in (col.all_objects if col else []) if is_appliance(o)]
    if lattice_obj is None:
        return objs
    return [o for o in objs if linked(o, LINK_KEY) in (None, lattice_obj)]


def linked_appliances(lattice_obj) -> list:
    """The appliance objects linked to ``lattice_obj`` itself (not the unlinked ones any lattice exports)."""
    from .cloud_object import linked

    return [o for o in appliance_objects() if linked(o, LINK_KEY) == lattice_obj]


def records_of_lattice(lattice_obj) -> list:
    """The records of the appliances exported with ``lattice_obj`` (see the module doc)."""
    return [record_of_object(o) for o in appliance_objects(lattice_obj)]


def edited_by_hand(obj) -> bool:
    """Whether the modeller changed ``obj``: moved, turned, resized or its mesh edited, retyped, or added by hand."""
    stored = json.loads(obj.get(RECORD_KEY) or "{}")
    return stored.get("source") == "hand" or moved_by_hand(obj, stored.get("type", "other"))


def retype(context, obj, kind: str):
    """``obj`` as an appliance of type ``kind`` where it is now, its size and record kept (the record's ``source``
    "hand"); a new object in its place when the shape changes (box, cylinder, disc).  Returns the object."""
    from dataclasses import replace

    from .cloud_object import linked

    rec = record_of_object(obj)
    if rec.type == kind:
        return obj
    m = np.array([list(r) for r in obj.matrix_world], dtype=np.float64)[:3, :3]
    bs = m[:, 1] / max(np.linalg.norm(m[:, 1]), 1e-12)  # the object's local y: the boresight of every shape
    rec = replace(rec, type=kind, source="hand", boresight=None if kind == "omni" else tuple(bs),
                  id=rec.id or f"{kind[0].upper()}H")
    offset = np.array([float(x) for x in obj[OFFSET_KEY]], dtype=np.float64)
    lattice_obj = linked(obj, LINK_KEY)
    base = obj.get(BASE_KEY)
    name = obj.name
    bpy.data.objects.remove(obj, do_unlink=True)
    new = create_appliance_object(context, rec, offset, lattice_obj)
    if base is not None:
        new[BASE_KEY] = base
    new.name = f"{rec.id} {kind}" if name.split()[:1] == [rec.id] else name
    return new


def add_to_dxf_export(lattice_obj, dxf_path) -> int:
    """Add the lattice's appliances to the DXF just exported (a layer per type); returns how many."""
    recs = records_of_lattice(lattice_obj)
    if recs:
        from ..core.export.dxf_appliances import add_to_lattice_dxf

        add_to_lattice_dxf(dxf_path, recs)
    return len(recs)


def add_to_ifc_export(lattice_obj, ifc_path) -> int:
    """Add the lattice's appliances to the IFC just exported (``IfcCommunicationsAppliance``); returns how many."""
    recs = records_of_lattice(lattice_obj)
    if recs:
        from ..core.export.ifc_appliances import add_to_ifc_file

        add_to_ifc_file(ifc_path, recs)
    return len(recs)


# ------------------------------------------------------------------ operators
def find_appliances(context, lattice_obj, contract: str = "", crs: str = "", replace_edited: bool = False):
    """Replace the lattice's appliance objects by the inventory of its cloud; returns the section.  ``crs``: the
    cloud's CRS as the panel gives it (the command line's --crs), else the one its file names.  Appliances the
    modeller changed (:func:`edited_by_hand`) are replaced only with ``replace_edited``: else refused before
    any work, naming them."""
    from ..core.crs import check_crs
    from ..core.inventory.report import appliance_section, records_of
    from . import cloud_object as co
    from . import lattice_object as lo

    lattice = lo.lattice_from_object(lattice_obj)
    cloud_obj = co.linked(lattice_obj, "towerskel_cloud")
    if cloud_obj is None:
        raise TowerSkelError(f"lattice '{lattice_obj.name}' has no linked cloud: the appliances are found in its "
                             "points (run TowerSkel on an imported cloud)")
    given = check_crs(crs, "CRS")  # a bad one is refused in one line before the search
    edited = [o.name for o in appliance_objects(lattice_obj) if edited_by_hand(o)]
    if edited and not replace_edited:
        shown = ", ".join(f"'{n}'" for n in edited[:4]) + (f" and {len(edited) - 4} more" if len(edited) > 4 else "")
        raise TowerSkelError(f"{len(edited)} appliance(s) of '{lattice_obj.name}' were edited or added by hand "
                             f"({shown}): Find Appliances would replace them; tick 'Replace edited' in the "
                             "Appliances panel to find them again anyway, or move the edited ones out of the "
                             f"'{COLLECTION}' collection to keep them")
    cloud = co.cloud_from_object(cloud_obj)
    path = bpy.path.abspath(contract) if contract else None
    section = appliance_section(lattice, cloud.xyz_at(lattice.offset), None, given or cloud.crs, None, path)
    for o in appliance_objects(lattice_obj):
        bpy.data.objects.remove(o, do_unlink=True)
    for rec in records_of(section):
        create_appliance_object(context, rec, lattice.offset, lattice_obj)
    return section


def _summary_lines(section) -> list[str]:
    if not section.get("measured"):
        return [section.get("reason", "")]
    from ..core.inventory.report import counts_text

    lines = [f"Appliances: {counts_text(section.get('counts'))}", f"Azimuths from {section['north']}"]
    c = section.get("contract")
    if c:
        lines.append(f"Contract: {c['issues']} finding(s)")
        for op, o in c["summary"].items():
            lines.append(f"{op}: {o['conforming']}/{o['declared']} ok, {o['undeclared']} extra, {o['not_found']} "
                         f"missing, {_out_items(c, op)} out")
        if c.get("undeclared"):  # counted among the findings: listed, so the lines add up to the count
            lines.append(f"Declared by no operator: {len(c['undeclared'])} "
                         f"({', '.join(str(u.get('id', '?')) for u in c['undeclared'])})")
    return lines


def _out_items(contract: dict, op: str) -> int:
    """The operator's items out of band, out of sector or over size, each once (one item can break two limits)."""
    o = contract.get("operators", {}).get(op, {})
    return len({(x.get("id"), tuple(x.get("centre") or ())) for k in ("out_of_band", "out_of_sector", "over_size")
                for x in o.get(k, ())})


class TOWERSKEL_OT_find_appliances(bpy.types.Operator):
    """Find the panels, radio units, dishes and omni antennas in the active lattice's cloud (collection
    Appliances: editable boxes, cylinders and discs); with a contract, check them"""

    bl_idname = "towerskel.find_appliances"
    bl_label = "Find Appliances"
    bl_options = {"REGISTER", "UNDO"}

    replace_edited: BoolProperty(name="Replace edited", default=False, options={"SKIP_SAVE"},
                                 description="Replace the appliances edited or added by hand too")

    def execute(self, context):
        from .ops_export import active_lattice

        try:
            obj = active_lattice(context)
            props = context.scene.towerskel_appliances
            section = find_appliances(context, obj, props.contract_path, props.crs,
                                      self.replace_edited or props.replace_edited)
        except Exception as ex:  # noqa: BLE001 - one line for the user
            self.report({"ERROR"}, error_text(ex))
            return {"CANCELLED"}
        lines = _summary_lines(section)
        context.scene.towerskel_appliances.summary = "\n".join(lines)
        self.report({"INFO"}, lines[0])
        return {"FINISHED"}


class TOWERSKEL_OT_add_appliance(bpy.types.Operator):
    """Add an appliance of the chosen type at the 3D cursor (its own box, cylinder or disc, exported with the
    active lattice)"""

    bl_idname = "towerskel.add_appliance"
    bl_label = "Add Appliance"
    bl_options = {"REGISTER", "UNDO"}

    kind: EnumProperty(name="Type", items=TYPES, default="panel")

    def execute(self, context):
        from ..core.inventory import ApplianceRecord
        from .cloud_object import get_offset
        from .ops_export import active_lattice

        try:
            obj = active_lattice(context)
            offset = get_offset(obj)
            size = {"panel": (1.4, 0.3, 0.12), "rru": (0.5, 0.3, 0.15), "dish": (0.6, 0.6, 0.25),
                    "omni": (2.0, 0.1, 0.1), "other": (0.4, 0.4, 0.4)}[self.kind]
            c = np.array(tuple(context.scene.cursor.location), dtype=np.float64) + offset
            n = len([o for o in appliance_objects() if json.loads(o.get(RECORD_KEY, "{}")).get("type") == self.kind])
            rec = ApplianceRecord(self.kind, tuple(c), *size, boresight=None if self.kind == "omni" else (0, 1, 0),
                                  id=f"{self.kind[0].upper()}H{n + 1:02d}", source="hand", confidence=0.0)
            new = create_appliance_object(context, rec, offset, obj)
        except Exception as ex:  # noqa: BLE001
            self.report({"ERROR"}, error_text(ex))
            return {"CANCELLED"}
        self.report({"INFO"}, f"added {new.name}")
        return {"FINISHED"}


class TOWERSKEL_OT_set_appliance_type(bpy.types.Operator):
    """Give the selected appliances the chosen type (where they are, their size kept): exported, checked and
    counted as that type, marked as changed by hand"""

    bl_idname = "towerskel.set_appliance_type"
    bl_label = "Set Type of Selected"
    bl_options = {"REGISTER", "UNDO"}

    kind: EnumProperty(name="Type", items=TYPES, default="panel")

    def execute(self, context):
        objs = [o for o in context.selected_objects if is_appliance(o)]
        if not objs and is_appliance(context.active_object):
            objs = [context.active_object]
        if not objs:
            self.report({"ERROR"}, f"select the appliances to retype first (objects of the '{COLLECTION}' "
                                   "collection)")
            return {"CANCELLED"}
        try:
            done = [retype(context, o, self.kind) for o in objs]
        except Exception as ex:  # noqa: BLE001
            self.report({"ERROR"}, error_text(ex))
            return {"CANCELLED"}
        for o in done:
            o.select_set(True)
        self.report({"INFO"}, f"{len(done)} appliance(s) now {self.kind}: {', '.join(o.name for o in done)}")
        return {"FINISHED"}


class TOWERSKEL_OT_check_contract(bpy.types.Operator):
    """Check the appliances as they are now (with your corrections) against the contract CSV"""

    bl_idname = "towerskel.check_contract"
    bl_label = "Check Contract"
    bl_options = {"REGISTER"}

    def execute(self, context):
        from ..core.inventory import check_contract, read_contract
        from .ops_export import active_lattice

        props = context.scene.towerskel_appliances
        try:
            if not props.contract_path:
                raise TowerSkelError("choose a contract CSV first")
            obj = active_lattice(context)
            path = bpy.path.abspath(props.contract_path)
            recs = records_of_lattice(obj)
            result = check_contract(recs, read_contract(path), source=path)
        except Exception as ex:  # noqa: BLE001
            self.report({"ERROR"}, error_text(ex))
            return {"CANCELLED"}
        section = {"measured": True, "north": recs[0].north if recs else "", "contract": result,
                   "counts": {t: sum(1 for r in recs if r.type == t) for t, _, _ in TYPES}}
        section["counts"] = {k: v for k, v in section["counts"].items() if v}
        lines = _summary_lines(section)
        props.summary = "\n".join(lines)
        self.report({"INFO"}, f"contract: {result['issues']} finding(s)")
        return {"FINISHED"}


class TOWERSKEL_PT_appliances(bpy.types.Panel):
    bl_space_type, bl_region_type, bl_category = SPACE, REGION, CATEGORY
    bl_label = "Appliances"
    bl_idname = "TOWERSKEL_PT_appliances"
    bl_parent_id = "TOWERSKEL_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        s = context.scene.towerskel_appliances
        layout = self.layout
        layout.prop(s, "crs")
        row = layout.row(align=True)
        row.operator("towerskel.find_appliances", icon="VIEWZOOM")
        row.prop(s, "replace_edited", toggle=True)
        row = layout.row(align=True)
        row.prop(s, "add_type", text="")
        row.operator("towerskel.add_appliance", icon="ADD").kind = s.add_type
        row.operator("towerskel.set_appliance_type", text="Set Type").kind = s.add_type
        col = layout.column(align=True)
        col.prop(s, "contract_path", text="")
        col.operator("towerskel.check_contract", icon="CHECKMARK")
        box = layout.box()
        for line in (s.summary.splitlines() or ["select a lattice and press Find Appliances"]):
            box.label(text=line)
        box.label(text=f"{len(appliance_objects())} appliance objects (collection {COLLECTION})")


classes = (TowerSkelApplianceProps, TOWERSKEL_OT_find_appliances, TOWERSKEL_OT_add_appliance,
           TOWERSKEL_OT_set_appliance_type,
           TOWERSKEL_OT_check_contract, TOWERSKEL_PT_appliances)


def register():
    bpy.types.Scene.towerskel_appliances = PointerProperty(type=TowerSkelApplianceProps)


def unregister():
    del bpy.types.Scene.towerskel_appliances
