"""Appliances in IFC: one ``IfcCommunicationsAppliance`` per item, placed and sized, and read back.

Each record becomes an ``IfcCommunicationsAppliance`` contained in the tower's
facility: ``PredefinedType`` ``ANTENNA`` (panel, dish, omni) or
``USERDEFINED`` (a radio unit, another item), ``ObjectType`` the type's words
(``panel antenna``, ``remote radio unit``, ``microwave dish``, ``omni
antenna``, ``appliance``), ``Name`` its id, ``Tag`` its id; placed at its
centre with its axes (z along its length -- a dish's boresight --, x along
its width); a ``Body`` of an ``IfcExtrudedAreaSolid``: a rectangle (width x
depth) extruded over its length for a box, a circle of its diameter extruded
over its length (omni) or over its depth behind its front face (dish),
coloured by type and layered ``APPLIANCE_<TYPE>`` as in the DXF; and a
property set :data:`PSET` with its operator, mount, RAD height, azimuth,
tilt, the north they are read from, its confidence and points.

:func:`read_ifc_appliances` reads them back (placement composed, the map
conversion applied) as records: type and the rest from the property set,
centre and size from the placement and the solid.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputFileError

PSET = "TowerSkel_Appliance"
OBJECT_TYPE = {"panel": "panel antenna", "rru": "remote radio unit", "dish": "microwave dish",
               "omni": "omni antenna", "other": "appliance"}
TYPE_OF_OBJECT = {v: k for k, v in OBJECT_TYPE.items()}
PREDEFINED = {"panel": "ANTENNA", "dish": "ANTENNA", "omni": "ANTENNA", "rru": "USERDEFINED", "other": "USERDEFINED"}
COLOURS = {"panel": (0.84, 0.15, 0.16), "rru": (0.12, 0.47, 0.71), "dish": (0.17, 0.63, 0.17),
           "omni": (0.58, 0.4, 0.74), "other": (0.5, 0.5, 0.5)}


def _frame(r) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(origin (global), z axis, x axis, extrusion depth) of a record's solid."""
    ax = r.axes()  # length, width, depth
    c = np.asarray(r.centre, dtype=np.float64)
    if r.type == "dish":  # a disc extruded from its back to its front face along the boresight
        return c - ax[2] * r.depth_m, ax[2], ax[0], r.depth_m
    if ax[0][2] < 0:  # a length axis found pointing down: the same box with its z up (its boresight kept)
        ax = np.stack([-ax[0], -ax[1], ax[2]])
    return c - ax[0] * 0.5 * r.length_m, ax[0], ax[1], r.length_m


def add_appliances(w, records: list, facility, fac_pl, body_ctx, offset) -> list:
    """Write ``records`` (global coordinates) into the IFC of writer ``w`` (see :mod:`.ifc`), contained in
    ``facility`` (placement ``fac_pl``, local frame ``global - offset``); returns the entities."""
    if not records:
        return []
    styles = {}
    for kind, rgb in COLOURS.items():
        colour = w.e("IfcColourRgb", Name=None, Red=rgb[0], Green=rgb[1], Blue=rgb[2])
        styles[kind] = w.e("IfcSurfaceStyle", Name=f"TowerSkel {OBJECT_TYPE[kind]}", Side="BOTH",
                           Styles=[w.e("IfcSurfaceStyleShading", SurfaceColour=colour, Transparency=0.0)])
    z_dir = w.direction((0.0, 0.0, 1.0))
    out, layers = [], {}
    for r in records:
        origin, z, x, depth = _frame(r)
        local = origin - np.asarray(offset, dtype=np.float64)
        x = x - (x @ z) * z
        x /= np.linalg.norm(x)
        pl = w.placement(fac_pl, tuple(local), tuple(z), tuple(x))
        pos2d = w.e("IfcAxis2Placement2D", Location=w.e("IfcCartesianPoint", Coordinates=(0.0, 0.0)))
        if r.type in ("omni", "dish"):
            prof = w.e("IfcCircleProfileDef", ProfileType="AREA", ProfileName=f"{r.type} {r.id}", Position=pos2d,
                       Radius=max(0.5 * (r.width_m if r.type == "omni" else r.length_m), 1e-3))
        else:
            prof = w.e("IfcRectangleProfileDef", ProfileType="AREA", ProfileName=f"{r.type} {r.id}", Position=pos2d,
                       XDim=max(r.width_m, 1e-3), YDim=max(r.depth_m, 1e-3))
        solid = w.e("IfcExtrudedAreaSolid", SweptArea=prof, ExtrudedDirection=z_dir, Depth=max(depth, 1e-3))
        w.e("IfcStyledItem", Item=solid, Styles=[styles[r.type]])
        body = w.e("IfcShapeRepresentation", ContextOfItems=body_ctx, RepresentationIdentifier="Body",
                   RepresentationType="SweptSolid", Items=[solid])
        layers.setdefault(r.type, []).append(body)
        key = f"appliance/{r.type}/{r.id}/{np.round(r.centre, 2).tolist()}"
        attrs = dict(GlobalId=w.guid(key), Name=r.id or r.type, ObjectType=OBJECT_TYPE[r.type], ObjectPlacement=pl,
                     Representation=w.e("IfcProductDefinitionShape", Representations=[body]), Tag=r.id,
                     PredefinedType=PREDEFINED[r.type])
        e = w.e("IfcCommunicationsAppliance", **attrs)
        props = [w.prop("Type", "IfcLabel", r.type), w.prop("Id", "IfcIdentifier", r.id or ""),
                 w.prop("Operator", "IfcLabel", r.operator or ""), w.prop("Mount", "IfcLabel", r.mount),
                 w.prop("MountedOn", "IfcText", r.mount_ref or ""),
                 w.prop("Length", "IfcPositiveLengthMeasure", max(r.length_m, 1e-3)),
                 w.prop("Width", "IfcPositiveLengthMeasure", max(r.width_m, 1e-3)),
                 w.prop("Depth", "IfcPositiveLengthMeasure", max(r.depth_m, 1e-3)),
                 w.prop("North", "IfcText", r.north), w.prop("NorthOffset", "IfcReal", float(r.north_offset_deg)),
                 w.prop("Confidence", "IfcReal", float(r.confidence)), w.prop("Points", "IfcInteger", int(r.points)),
                 w.prop("Source", "IfcLabel", r.source)]
        if r.rad_height_m is not None:
            props.append(w.prop("RadCentreHeight", "IfcLengthMeasure", float(r.rad_height_m)))
        if r.azimuth_deg is not None:
            props.append(w.prop("Azimuth", "IfcReal", float(r.azimuth_deg)))
            props.append(w.prop("MechanicalTilt", "IfcReal", float(r.tilt_deg)))
        w.pset(key, PSET, props, [e])
        out.append(e)
    w.e("IfcRelContainedInSpatialStructure", GlobalId=w.guid("contained/appliances"), RelatingStructure=facility,
        RelatedElements=out)
    for kind, reps in layers.items():
        w.e("IfcPresentationLayerAssignment", Name=f"APPLIANCE_{kind.upper()}", AssignedItems=reps)
    return out


def read_ifc_appliances(path) -> list:
    """The ``IfcCommunicationsAppliance`` items of an IFC (see the module doc) as records (global coordinates)."""
    from ..inventory.record import ApplianceRecord
    from .ifc import _map_conversion, import_ifcopenshell

    ios = import_ifcopenshell()
    import ifcopenshell.util.placement
    import ifcopenshell.util.unit

    try:
        f = ios.open(str(path))
    except Exception as exc:  # noqa: BLE001 - IfcOpenShell raises its own kinds
        raise InputFileError(f"not a readable IFC ({exc})", path) from None
    unit = ifcopenshell.util.unit.calculate_unit_scale(f)
    mc = _map_conversion(f, unit)

    def world(p, vec=False):
        p = np.asarray(p, dtype=np.float64) * (1.0 if vec else unit)
        if mc is None:
            return p
        offset, rot, scale, _ = mc
        q = np.r_[rot @ p[:2], p[2] * scale] / (scale if vec else 1.0)
        return q if vec else q + offset

    out = []
    for e in f.by_type("IfcCommunicationsAppliance"):
        props = {}
        for rel in getattr(e, "IsDefinedBy", []) or []:
            pset = rel.RelatingPropertyDefinition
            if pset.is_a("IfcPropertySet") and pset.Name == PSET:
                props = {p.Name: p.NominalValue.wrappedValue for p in pset.HasProperties}
        kind = props.get("Type") or TYPE_OF_OBJECT.get(e.ObjectType or "", "other")
        m = ifcopenshell.util.placement.get_local_placement(e.ObjectPlacement)
        solid = next(it for rep in e.Representation.Representations for it in rep.Items
                     if it.is_a("IfcExtrudedAreaSolid"))
        depth = float(solid.Depth) * unit
        prof = solid.SweptArea
        z, x = world(m[:3, 2], vec=True), world(m[:3, 0], vec=True)
        z, x = z / np.linalg.norm(z), x / np.linalg.norm(x)
        origin = world(m[:3, 3])
        if kind == "dish":
            D = 2 * float(prof.Radius) * unit
            centre = origin + z * depth
            up = x
            rec = dict(length_m=D, width_m=D, depth_m=depth, up=tuple(up), boresight=tuple(z))
        elif kind == "omni":
            d = 2 * float(prof.Radius) * unit
            centre = origin + z * depth / 2
            rec = dict(length_m=depth, width_m=d, depth_m=d, up=tuple(z), boresight=None)
        else:
            centre = origin + z * depth / 2
            rec = dict(length_m=depth, width_m=float(prof.XDim) * unit, depth_m=float(prof.YDim) * unit, up=tuple(z),
                       boresight=tuple(np.cross(z, x)))
        rec_obj = ApplianceRecord(type=kind, centre=tuple(centre), id=props.get("Id", e.Tag or ""),
                                  operator=props.get("Operator", ""), mount=props.get("Mount", "unknown"),
                                  mount_ref=props.get("MountedOn", ""), confidence=props.get("Confidence", 1.0),
                                  points=props.get("Points", 0), north=props.get("North", ""),
                                  north_offset_deg=props.get("NorthOffset", 0.0),
                                  rad_height_m=props.get("RadCentreHeight"), source=props.get("Source", "measured"),
                                  **rec)
        out.append(rec_obj)
    return out


def add_to_ifc_file(path, records: list) -> None:
    """Add ``records`` to an IFC file TowerSkel wrote (:func:`.ifc.write_ifc`): into its facility, in its
    frame (the map conversion's or the site's offset); rewritten atomically."""
    from ..atomic_write import atomic_output
    from .ifc import _Writer, import_ifcopenshell

    ios = import_ifcopenshell()
    f = ios.open(str(path))
    fac = (f.by_type("IfcFacility") if f.schema != "IFC4" else []) or f.by_type("IfcBuilding")
    if not fac:
        raise InputFileError("has no facility (IfcFacility / IfcBuilding) to hold the appliances", path)
    facility = fac[0]
    body_ctx = next((c for c in f.by_type("IfcGeometricRepresentationSubContext") if c.ContextIdentifier == "Body"),
                    None)
    if body_ctx is None:
        raise InputFileError("has no Body representation context", path)
    mcs = f.by_type("IfcMapConversion") if f.schema != "IFC2X3" else []
    if mcs:
        offset = np.array([mcs[0].Eastings or 0.0, mcs[0].Northings or 0.0, mcs[0].OrthogonalHeight or 0.0])
    else:
        site = f.by_type("IfcSite")[0]
        offset = np.array(site.ObjectPlacement.RelativePlacement.Location.Coordinates, dtype=np.float64)
    w = _Writer(ios, f.schema, f"{offset[0]:.0f},{offset[1]:.0f}")
    w.f = f
    add_appliances(w, list(records), facility, facility.ObjectPlacement, body_ctx, offset)
    with atomic_output(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(f.to_string())
