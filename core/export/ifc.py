"""IFC files of a lattice (IfcOpenShell): members with profiles, joints, georeference, the structural view.

Schema: **IFC4X3_ADD2** by default (ISO 16739-1:2024, the edition for
infrastructure: a tower is a facility, not a building), **IFC4** (ADD2 TC1)
for tools that read no IFC4.3 yet; the two files differ only in the
facility's entity (``IfcFacility`` / ``IfcBuilding``).

What a file holds
-----------------
* ``IfcProject`` (SI units: m, m², m³, rad, kg, N, Pa) → ``IfcSite`` →
  ``IfcFacility`` (IFC4: ``IfcBuilding``) "Tower", which contains the members;
* the **georeference**: ``IfcMapConversion`` from the model's context to an
  ``IfcProjectedCRS`` named by the cloud's code (``EPSG:28992``), with the
  lattice's offset as Eastings, Northings and OrthogonalHeight (no rotation,
  scale 1), so ``real-world = local + offset`` holds exactly: every
  coordinate in the file is a local float64 (written in full precision).
  Without a known CRS there is no map conversion; the site's placement then
  carries the offset (coordinates are still real-world);
* one ``IfcMember`` per beam of non-zero length: ``PredefinedType`` by class
  (:data:`PREDEFINED_TYPE`), ``ObjectType`` the class, ``Tag`` the beam's
  index; placement at its first node with the z axis along the member; an
  ``Axis`` representation (the polyline node to node) and a ``Body``
  (``IfcExtrudedAreaSolid`` of the estimated section, its centroid on the
  axis: ``IfcLShapeProfileDef`` equal angles with the heel outwards,
  ``IfcCircleHollowProfileDef`` tubes), coloured and layered by class
  (``BEAMS_LEG``, ... as in the DXF);
* the material: an ``IfcMaterialProfileSetUsage`` (cardinal point 10, the
  centroid) of the steel (:mod:`..structural.steel`, with its mechanical
  properties) and the profile;
* per member the property set :data:`PSET` (class, length, the width the
  section came from, its uncertainty, measured or class default, supporting
  points, fit residual, axis offset, assumed wall thickness, beam and node
  ids), ``Pset_MemberCommon`` (Reference = section, LoadBearing, IsExternal)
  and ``Qto_MemberBaseQuantities`` (length, area, volume, weight);
* per member, when the lattice carries the evidence of its members
  (:mod:`towerskel.core.evidence`), the property set :data:`EVIDENCE_PSET`
  (``TowerSkel_Evidence``; the ``Pset_`` prefix is buildingSMART's own):
  ``Support`` (the share of the member's length with points near it),
  ``SupportPoints``, ``Residual`` (m, when it has points), ``LongestGap`` (m),
  ``Origin`` (``measured``, or why it is inferred) and ``Inferred``;
  inferred members get their own style (amber, half transparent) and
  presentation layer (``BEAMS_<CLASS>_INFERRED``, as in the DXF);
* **joints**: at every node where members meet, ``IfcRelConnectsElements``
  from the first member to each other one, named ``joint <node>``, with the
  point on both members (``IfcConnectionPointGeometry``);
* the **structural analysis view** (``structural=True``): an
  ``IfcStructuralAnalysisModel`` of ``IfcStructuralCurveMember`` (rigid or
  pin joined, as the frame model's elements) between
  ``IfcStructuralPointConnection`` joints sharing their vertices, supports as
  ``IfcBoundaryNodeCondition`` at the leg feet, each curve member assigned to
  its physical member.

GlobalIds are derived from the tower's place (its centre, to the metre) and
each member's class and end points (to the millimetre): exporting an edited
lattice again keeps the ids of the members that did not change.

:func:`read_ifc_members` / :func:`read_ifc` read such a file back (any IFC
whose members have an Axis polyline: the placements are composed and the map
conversion applied); :func:`validate_ifc` runs ``ifcopenshell.validate``.
"""

from __future__ import annotations

import math
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..atomic_write import atomic_output
from ..errors import InputFileError, TowerSkelError
from ..lattice import Lattice
from ..palette import CLASS_SWATCHES, INFERRED

SCHEMAS = ("IFC4X3_ADD2", "IFC4")
DEFAULT_SCHEMA = "IFC4X3_ADD2"
#: what to install, said in every message about a missing IfcOpenShell
IFC_PIN = "ifcopenshell==0.9.0.post1"
#: IfcMemberTypeEnum by member class
PREDEFINED_TYPE = {"leg": "CHORD", "diagonal": "BRACE", "horizontal": "STRUT", "plan": "BRACE", "other": "MEMBER",
                   "arm": "USERDEFINED", "": "NOTDEFINED"}  # USERDEFINED: the ObjectType (the class) says "arm"
#: the class a member without our property set gets from its predefined type
CLASS_OF_TYPE = {"CHORD": "leg", "BRACE": "diagonal", "STRUT": "horizontal", "MEMBER": "other"}
#: the TowerSkel property set of every member
PSET = "TowerSkel_Member"
#: the evidence property set of every member (when the lattice has the evidence), and its properties:
#: name -> (edge attribute, IFC value type)
EVIDENCE_PSET = "TowerSkel_Evidence"
EVIDENCE_PROPS = {"Support": ("support", "IfcNormalisedRatioMeasure"), "SupportPoints": ("support_points", "IfcInteger"),
                  "Residual": ("residual", "IfcLengthMeasure"), "LongestGap": ("longest_gap", "IfcLengthMeasure"),
                  "Origin": ("origin", "IfcLabel")}
#: the surface colour (sRGB 0..1) and transparency of inferred members: the palette's inferred orange
INFERRED_COLOUR, INFERRED_TRANSPARENCY = INFERRED.rgb(), 0.5
#: surface colours (sRGB 0..1) by class: the palette's (:mod:`towerskel.core.palette`), as in Blender, the DXF
#: and the pictures
COLOURS = {cls: s.rgb() for cls, s in CLASS_SWATCHES.items()}
#: GlobalIds are UUID5s in this namespace
_NAMESPACE = uuid.UUID("6f1c2a52-3f0e-5c4e-9d8a-7a0b2e4c1d10")


def import_ifcopenshell():
    """The ``ifcopenshell`` module, or a one-line :class:`TowerSkelError` saying what to install."""
    try:
        import ifcopenshell
        import ifcopenshell.guid  # noqa: F401
    except ImportError:
        raise TowerSkelError(f"IFC needs IfcOpenShell, which is not installed: pip install {IFC_PIN}") from None
    return ifcopenshell


def check_schema(schema: str) -> str:
    s = str(schema).upper()
    if s == "IFC4X3":
        s = DEFAULT_SCHEMA
    if s not in SCHEMAS:
        raise TowerSkelError(f"IFC schema must be one of {', '.join(SCHEMAS)}, not {schema!r}")
    return s


def _class_word(cls: str) -> str:
    return cls or "unclassified"


def member_frames(lattice: Lattice, centre_xy: np.ndarray | None = None) -> np.ndarray:
    """(K, 3) each member's section x axis (``RefDirection``): angles face the tower's axis.

    ``r`` is the horizontal direction from the tower's vertical axis (through ``centre_xy``: the mean of
    the leg nodes, else of all nodes) to the member, made perpendicular to it, and ``a = -r`` points
    inwards.  A leg's angle has its heel outwards and its legs along the two faces (``x = (a - u x a) /
    sqrt 2``); any other member's angle lies with one leg flat in its face and the other pointing inwards
    (``x = a x u``).  Members through the axis use the global z (or x) axis instead of ``r``.
    """
    k = lattice.n_edges
    if k == 0:
        return np.zeros((0, 3))
    a = lattice.nodes[lattice.edges[:, 0]]
    b = lattice.nodes[lattice.edges[:, 1]]
    u = b - a
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    if centre_xy is None:
        legs = [e for e, c in enumerate(lattice.edge_class) if c == "leg"]
        pts = lattice.nodes[lattice.edges[legs].ravel()] if legs else lattice.nodes
        centre_xy = pts[:, :2].mean(axis=0)
    r = 0.5 * (a + b)
    r = np.column_stack([r[:, 0] - centre_xy[0], r[:, 1] - centre_xy[1], np.zeros(k)])
    r -= (r * u).sum(axis=1, keepdims=True) * u
    n = np.linalg.norm(r, axis=1)
    fallback = np.where((np.abs(u[:, 2]) < 0.9)[:, None], np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    fallback = fallback - (fallback * u).sum(axis=1, keepdims=True) * u
    r = np.where((n > 1e-6)[:, None], r, fallback)
    inward = -r / np.linalg.norm(r, axis=1, keepdims=True)
    is_leg = np.array([c == "leg" for c in lattice.edge_class], dtype=bool)[:, None]
    x_leg = (inward - np.cross(u, inward)) / math.sqrt(2.0)
    x_brace = np.cross(inward, u)
    x = np.where(is_leg, x_leg, x_brace)
    return x / np.linalg.norm(x, axis=1, keepdims=True)


class _Writer:
    """Builds one IFC file (entity helpers, shared instances, stable GlobalIds)."""

    def __init__(self, ifcopenshell, schema: str, place: str):
        self.ios = ifcopenshell
        self.f = ifcopenshell.file(schema=schema)
        self.schema = schema
        self.place = place
        self._guids: set[str] = set()
        self._points: dict[tuple, object] = {}
        self._dirs: dict[tuple, object] = {}
        self._props: dict[tuple, object] = {}

    def guid(self, key: str) -> str:
        n = 0
        while True:
            g = self.ios.guid.compress(uuid.uuid5(_NAMESPACE, f"{self.place}/{key}/{n}").hex)
            if g not in self._guids:
                self._guids.add(g)
                return g
            n += 1

    def e(self, cls: str, **attrs):
        return self.f.create_entity(cls, **attrs)

    def point(self, xyz) -> object:
        key = tuple(float(v) for v in xyz)
        p = self._points.get(key)
        if p is None:
            p = self._points[key] = self.e("IfcCartesianPoint", Coordinates=key)
        return p

    def direction(self, xyz) -> object:
        key = tuple(float(v) for v in xyz)
        d = self._dirs.get(key)
        if d is None:
            d = self._dirs[key] = self.e("IfcDirection", DirectionRatios=key)
        return d

    def placement(self, relative_to, location=(0.0, 0.0, 0.0), axis=None, ref=None):
        a2p = self.e("IfcAxis2Placement3D", Location=self.point(location),
                     Axis=self.direction(axis) if axis is not None else None,
                     RefDirection=self.direction(ref) if ref is not None else None)
        return self.e("IfcLocalPlacement", PlacementRelTo=relative_to, RelativePlacement=a2p)

    def value(self, kind: str, v):
        return self.f.create_entity(kind, v)

    def prop(self, name: str, kind: str, v):
        """A single-value property; equal ones are one instance (a property may be in many sets)."""
        key = (name, kind, v)
        p = self._props.get(key)
        if p is None:
            p = self._props[key] = self.e("IfcPropertySingleValue", Name=name, NominalValue=self.value(kind, v))
        return p

    def pset(self, key: str, name: str, props: list, objects: list):
        ps = self.e("IfcPropertySet", GlobalId=self.guid(f"pset/{key}"), Name=name, HasProperties=props)
        self.e("IfcRelDefinesByProperties", GlobalId=self.guid(f"defines/{key}"), RelatedObjects=objects,
               RelatingPropertyDefinition=ps)
        return ps


def _units(w: _Writer):
    si = lambda t, n, p=None: w.e("IfcSIUnit", UnitType=t, Prefix=p, Name=n)  # noqa: E731
    metre = si("LENGTHUNIT", "METRE")
    kg = si("MASSUNIT", "GRAM", "KILO")
    newton = si("FORCEUNIT", "NEWTON")
    units = [metre, si("AREAUNIT", "SQUARE_METRE"), si("VOLUMEUNIT", "CUBIC_METRE"), si("PLANEANGLEUNIT", "RADIAN"),
             kg, newton, si("PRESSUREUNIT", "PASCAL")]
    per = lambda unit, exp: w.e("IfcDerivedUnitElement", Unit=unit, Exponent=exp)  # noqa: E731
    density = w.e("IfcDerivedUnit", UnitType="MASSDENSITYUNIT", Elements=[per(kg, 1), per(metre, -3)])
    modulus = w.e("IfcDerivedUnit", UnitType="MODULUSOFELASTICITYUNIT", Elements=[per(newton, 1), per(metre, -2)])
    return w.e("IfcUnitAssignment", Units=units + [density, modulus]), metre


def _profile(w: _Writer, section):
    """The IFC profile of an estimated section, its centroid at the profile's origin."""
    from ..structural.sections import ANGLE

    b, t = section.width, section.thickness
    if section.kind == ANGLE:
        # IFC puts the bounding box's centre at the position; the centroid is e from the heel
        s = b / 2.0 - section.centroid
        pos = w.e("IfcAxis2Placement2D", Location=w.e("IfcCartesianPoint", Coordinates=(s, s)))
        return w.e("IfcLShapeProfileDef", ProfileType="AREA", ProfileName=section.name, Position=pos, Depth=b,
                   Width=b, Thickness=t)
    return w.e("IfcCircleHollowProfileDef", ProfileType="AREA", ProfileName=section.name, Radius=b / 2.0,
               WallThickness=t)


def _material(w: _Writer, steel):
    mat = w.e("IfcMaterial", Name=steel.name, Description="structural steel (assumed, not measured)", Category="steel")
    w.e("IfcMaterialProperties", Name="Pset_MaterialMechanical", Material=mat, Properties=[
        w.prop("YoungModulus", "IfcModulusOfElasticityMeasure", steel.E),
        w.prop("ShearModulus", "IfcModulusOfElasticityMeasure", steel.G),
        w.prop("PoissonRatio", "IfcPositiveRatioMeasure", steel.nu),
        w.prop("ThermalExpansionCoefficient", "IfcThermalExpansionCoefficientMeasure", steel.alpha)])
    w.e("IfcMaterialProperties", Name="Pset_MaterialCommon", Material=mat,
        Properties=[w.prop("MassDensity", "IfcMassDensityMeasure", steel.density)])
    w.e("IfcMaterialProperties", Name="Pset_MaterialSteel", Material=mat, Properties=[
        w.prop("YieldStress", "IfcPressureMeasure", steel.fy), w.prop("UltimateStress", "IfcPressureMeasure", steel.fu)])
    return mat


def _member_key(cls: str, a, b) -> str:
    return f"member/{cls}/" + ",".join(f"{v:.3f}" for v in (*a, *b))


def write_ifc(lattice: Lattice, path, measures=None, model=None, crs: str | None = None,
              schema: str = DEFAULT_SCHEMA, name: str = "", structural: bool = True,
              crs_source: str = "from the point cloud", appliances=None) -> Path:
    """Write ``lattice`` as an IFC file (see the module doc); returns the path.

    ``measures``: :class:`~towerskel.core.structural.measure.MemberMeasures` (None: class defaults);
    ``model``: the :class:`~towerskel.core.structural.model.FrameModel` of the structural view and its
    supports (None: built with the defaults); ``crs``: e.g. ``"EPSG:28992"`` (None: ``lattice.meta["crs"]``);
    ``crs_source``: where it came from (``IfcProjectedCRS.Description``); ``appliances``:
    :class:`~towerskel.core.inventory.record.ApplianceRecord` items written as ``IfcCommunicationsAppliance``
    (:mod:`.ifc_appliances`).
    """
    from ..structural.measure import MemberMeasures
    from ..structural.model import build_frame_model

    ios = import_ifcopenshell()
    schema = check_schema(schema)
    path = Path(path)
    lattice.validate()
    if measures is None:
        measures = MemberMeasures.defaults(lattice.edge_class)
    if len(measures) != lattice.n_edges:
        raise TowerSkelError(f"member measures are for {len(measures)} members, the lattice has {lattice.n_edges}")
    if model is None:
        model = build_frame_model(lattice, measures)
    crs = crs if crs is not None else lattice.meta.get("crs")
    crs = str(crs) if crs else None
    title = name or path.stem
    gnodes = lattice.global_nodes()
    place = gnodes.mean(axis=0) if lattice.n_nodes else lattice.offset
    w = _Writer(ios, schema, f"{place[0]:.0f},{place[1]:.0f}")  # ids follow the place, not the file's name
    f = w.f
    f.header.file_name.name = path.name
    from .. import __version__

    f.header.file_name.originating_system = f"towerskel {__version__}"
    units, metre = _units(w)
    origin = w.point((0.0, 0.0, 0.0))
    ctx = w.e("IfcGeometricRepresentationContext", ContextType="Model", CoordinateSpaceDimension=3, Precision=1e-6,
              WorldCoordinateSystem=w.e("IfcAxis2Placement3D", Location=origin),
              TrueNorth=w.e("IfcDirection", DirectionRatios=(0.0, 1.0)))
    sub = lambda ident, view: w.e("IfcGeometricRepresentationSubContext", ContextIdentifier=ident,  # noqa: E731
                                  ContextType="Model", ParentContext=ctx, TargetView=view)
    body_ctx, axis_ctx, ref_ctx = sub("Body", "MODEL_VIEW"), sub("Axis", "GRAPH_VIEW"), sub("Reference", "GRAPH_VIEW")
    project = w.e("IfcProject", GlobalId=w.guid("project"), Name=title,
                  Description="lattice tower from a point cloud (towerskel)", RepresentationContexts=[ctx],
                  UnitsInContext=units)
    off = lattice.offset
    site_pl = w.placement(None, (0.0, 0.0, 0.0) if crs else tuple(off))
    site = w.e("IfcSite", GlobalId=w.guid("site"), Name="Site", ObjectPlacement=site_pl, CompositionType="ELEMENT")
    fac_pl = w.placement(site_pl)
    facility = w.e("IfcFacility" if schema != "IFC4" else "IfcBuilding", GlobalId=w.guid("facility"), Name="Tower",
                   ObjectType="lattice tower", ObjectPlacement=fac_pl, CompositionType="ELEMENT")
    w.e("IfcRelAggregates", GlobalId=w.guid("aggregates/project"), RelatingObject=project, RelatedObjects=[site])
    w.e("IfcRelAggregates", GlobalId=w.guid("aggregates/site"), RelatingObject=site, RelatedObjects=[facility])
    if crs:
        target = w.e("IfcProjectedCRS", Name=crs, Description=crs_source or None, MapUnit=metre)
        w.e("IfcMapConversion", SourceCRS=ctx, TargetCRS=target, Eastings=float(off[0]), Northings=float(off[1]),
            OrthogonalHeight=float(off[2]), XAxisAbscissa=1.0, XAxisOrdinate=0.0, Scale=1.0)

    steel = _material(w, model.steel)
    sections, sec_of = measures.sections()
    usages, profile_sets, profiles = [], [], []
    for s in sections:
        prof = _profile(w, s)
        mp = w.e("IfcMaterialProfile", Name=s.name, Material=steel, Profile=prof)
        mps = w.e("IfcMaterialProfileSet", Name=s.name, MaterialProfiles=[mp])
        usages.append(w.e("IfcMaterialProfileSetUsage", ForProfileSet=mps, CardinalPoint=10))
        profile_sets.append(mps)
        profiles.append(prof)
    styles = {}
    for cls, rgb in COLOURS.items():
        colour = w.e("IfcColourRgb", Name=None, Red=rgb[0], Green=rgb[1], Blue=rgb[2])
        styles[cls] = w.e("IfcSurfaceStyle", Name=f"TowerSkel {_class_word(cls)}", Side="BOTH",
                          Styles=[w.e("IfcSurfaceStyleShading", SurfaceColour=colour, Transparency=0.0)])
    evidence = _evidence_columns(lattice)
    if evidence is not None:
        colour = w.e("IfcColourRgb", Name=None, Red=INFERRED_COLOUR[0], Green=INFERRED_COLOUR[1],
                     Blue=INFERRED_COLOUR[2])
        styles["inferred"] = w.e("IfcSurfaceStyle", Name="TowerSkel inferred", Side="BOTH", Styles=[
            w.e("IfcSurfaceStyleShading", SurfaceColour=colour, Transparency=INFERRED_TRANSPARENCY)])

    z_dir = w.direction((0.0, 0.0, 1.0))
    frames = member_frames(lattice)
    lengths = lattice.edge_lengths()
    members: dict[int, object] = {}
    by_section: dict[int, list] = {}
    layers: dict[str, list] = {}
    for k, (ia, ib) in enumerate(lattice.edges):
        L = float(lengths[k])
        if L < 1e-9:
            continue
        cls = lattice.edge_class[k] if lattice.edge_class[k] in PREDEFINED_TYPE else ""
        a = lattice.nodes[ia]
        u = (lattice.nodes[ib] - a) / L
        key = _member_key(cls, gnodes[ia], gnodes[ib])
        pl = w.placement(fac_pl, tuple(a), tuple(u), tuple(frames[k]))
        axis = w.e("IfcShapeRepresentation", ContextOfItems=axis_ctx, RepresentationIdentifier="Axis",
                   RepresentationType="Curve3D",
                   Items=[w.e("IfcPolyline", Points=[origin, w.point((0.0, 0.0, L))])])
        solid = w.e("IfcExtrudedAreaSolid", SweptArea=profiles[sec_of[k]], ExtrudedDirection=z_dir, Depth=L)
        inferred = evidence is not None and bool(evidence["Inferred"][k])
        w.e("IfcStyledItem", Item=solid, Styles=[styles["inferred"] if inferred else styles.get(cls, styles["other"])])
        body = w.e("IfcShapeRepresentation", ContextOfItems=body_ctx, RepresentationIdentifier="Body",
                   RepresentationType="SweptSolid", Items=[solid])
        layers.setdefault((cls, inferred), []).append(body)
        m = w.e("IfcMember", GlobalId=w.guid(key), Name=f"{_class_word(cls)} {k}", ObjectType=_class_word(cls),
                ObjectPlacement=pl, Representation=w.e("IfcProductDefinitionShape", Representations=[axis, body]),
                Tag=str(k), PredefinedType=PREDEFINED_TYPE[cls])
        members[k] = m
        by_section.setdefault(int(sec_of[k]), []).append(m)
        s = sections[sec_of[k]]
        props = [w.prop("Class", "IfcLabel", _class_word(cls)), w.prop("Beam", "IfcInteger", k),
                 w.prop("StartNode", "IfcInteger", int(ia)), w.prop("EndNode", "IfcInteger", int(ib)),
                 w.prop("Length", "IfcPositiveLengthMeasure", L), w.prop("Profile", "IfcLabel", s.name),
                 w.prop("ProfileShape", "IfcLabel", s.kind),
                 w.prop("Width", "IfcPositiveLengthMeasure", float(measures.width[k])),
                 w.prop("WallThicknessAssumed", "IfcPositiveLengthMeasure", s.thickness),
                 w.prop("Measured", "IfcBoolean", bool(measures.measured[k])),
                 w.prop("SizeSource", "IfcLabel", measures.source if measures.measured[k] else "class default"),
                 w.prop("SupportingPoints", "IfcInteger", int(measures.points[k]))]
        for pname, arr in (("WidthUncertainty", measures.width_sigma), ("FitResidual", measures.residual),
                           ("AxisOffset", measures.axis_offset)):
            if np.isfinite(arr[k]):
                props.append(w.prop(pname, "IfcLengthMeasure", float(arr[k])))
        w.pset(key, PSET, props, [m])
        if evidence is not None:
            w.pset(f"evidence/{key}", EVIDENCE_PSET, _evidence_props(w, evidence, k), [m])
        area = s.area
        qto = w.e("IfcElementQuantity", GlobalId=w.guid(f"qto/{key}"), Name="Qto_MemberBaseQuantities", Quantities=[
            w.e("IfcQuantityLength", Name="Length", LengthValue=L),
            w.e("IfcQuantityArea", Name="CrossSectionArea", AreaValue=area),
            w.e("IfcQuantityVolume", Name="GrossVolume", VolumeValue=area * L),
            w.e("IfcQuantityWeight", Name="GrossWeight", WeightValue=area * L * model.steel.density)])
        w.e("IfcRelDefinesByProperties", GlobalId=w.guid(f"defines-qto/{key}"), RelatedObjects=[m],
            RelatingPropertyDefinition=qto)
    if members:
        w.e("IfcRelContainedInSpatialStructure", GlobalId=w.guid("contained"), RelatingStructure=facility,
            RelatedElements=list(members.values()))
    for i, objs in by_section.items():
        w.e("IfcRelAssociatesMaterial", GlobalId=w.guid(f"material/{sections[i].name}"), RelatedObjects=objs,
            RelatingMaterial=usages[i])
        w.pset(f"common/{sections[i].name}", "Pset_MemberCommon", [
            w.prop("Reference", "IfcIdentifier", sections[i].name), w.prop("LoadBearing", "IfcBoolean", True),
            w.prop("IsExternal", "IfcBoolean", True)], objs)
    for (cls, inferred), reps in layers.items():
        w.e("IfcPresentationLayerAssignment", Name=f"BEAMS_{_class_word(cls).upper()}" + ("_INFERRED" if inferred else ""),
            AssignedItems=reps)
    if appliances:  # IfcCommunicationsAppliance per item (.ifc_appliances)
        from .ifc_appliances import add_appliances

        add_appliances(w, list(appliances), facility, fac_pl, body_ctx, lattice.offset)
    _joints(w, lattice, members, lengths)
    if structural and model.n_elements:
        _structural(w, model, members, fac_pl, ref_ctx, facility, profile_sets, sections, sec_of)
    with atomic_output(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(f.to_string())
    return path


def _evidence_columns(lattice: Lattice) -> dict | None:
    """The evidence of each member by property name (and ``Inferred``), or None without it."""
    attrs = lattice.edge_attrs
    if not any(attr in attrs for attr, _ in EVIDENCE_PROPS.values()):
        return None
    from ..evidence import inferred_mask

    cols = {name: attrs[attr].tolist() for name, (attr, _) in EVIDENCE_PROPS.items() if attr in attrs}
    cols["Inferred"] = inferred_mask(lattice).tolist()
    return cols


def _evidence_props(w: _Writer, cols: dict, k: int) -> list:
    props = []
    for name, (_, kind) in EVIDENCE_PROPS.items():
        if name not in cols:
            continue
        v = cols[name][k]
        if kind == "IfcInteger":
            v = int(v)
        elif kind == "IfcLabel":
            v = str(v)
            if not v:
                continue
        else:
            v = float(v)
            if not math.isfinite(v):  # no points: no residual
                continue
            if kind == "IfcNormalisedRatioMeasure":
                v = min(max(v, 0.0), 1.0)
        props.append(w.prop(name, kind, v))
    props.append(w.prop("Inferred", "IfcBoolean", bool(cols["Inferred"][k])))
    return props


def _joints(w: _Writer, lattice: Lattice, members: dict, lengths: np.ndarray) -> None:
    """IfcRelConnectsElements from the first member at each node to every other one."""
    ends: dict[int, list[tuple[int, float]]] = {}
    for k, (a, b) in enumerate(lattice.edges):
        if k in members:
            ends.setdefault(int(a), []).append((k, 0.0))
            ends.setdefault(int(b), []).append((k, float(lengths[k])))
    for node, lst in ends.items():
        if len(lst) < 2:
            continue
        (k0, z0), rest = lst[0], lst[1:]
        for k, z in rest:
            if k == k0:
                continue
            geom = w.e("IfcConnectionPointGeometry", PointOnRelatingElement=w.point((0.0, 0.0, z0)),
                       PointOnRelatedElement=w.point((0.0, 0.0, z)))
            w.e("IfcRelConnectsElements", GlobalId=w.guid(f"joint/{node}/{k0}/{k}"), Name=f"joint {node}",
                ConnectionGeometry=geom, RelatingElement=members[k0], RelatedElement=members[k])


def _structural(w: _Writer, model, members: dict, placement, ref_ctx, facility, profile_sets, sections,
                sec_of) -> None:
    """The IfcStructuralAnalysisModel of the frame model (the part its supports hold, as the FE files)."""
    from ..structural.mechanisms import analysed_part
    from ..structural.model import FRAME

    model, _ = analysed_part(model)
    if model.n_elements == 0:
        return
    true_ = w.value("IfcBoolean", True)
    false_ = w.value("IfcBoolean", False)
    fixed = model.support == "fixed"
    support = w.e("IfcBoundaryNodeCondition", Name=model.support, TranslationalStiffnessX=true_,
                  TranslationalStiffnessY=true_, TranslationalStiffnessZ=true_,
                  RotationalStiffnessX=true_ if fixed else false_, RotationalStiffnessY=true_ if fixed else false_,
                  RotationalStiffnessZ=true_ if fixed else false_)
    is_support = np.zeros(model.n_nodes, dtype=bool)
    is_support[model.support_nodes] = True
    vertices, joints, items = [], [], []
    for i, xyz in enumerate(model.nodes):
        v = w.e("IfcVertexPoint", VertexGeometry=w.point(xyz))
        rep = w.e("IfcTopologyRepresentation", ContextOfItems=ref_ctx, RepresentationIdentifier="Reference",
                  RepresentationType="Vertex", Items=[v])
        j = w.e("IfcStructuralPointConnection", GlobalId=w.guid(f"structural-joint/{int(model.node_of[i])}"),
                Name=f"joint {int(model.node_of[i])}", ObjectPlacement=placement,
                Representation=w.e("IfcProductDefinitionShape", Representations=[rep]),
                AppliedCondition=support if is_support[i] else None)
        vertices.append(v)
        joints.append(j)
    items += joints
    vecxz = model.vecxz()
    inferred = model.inferred()  # the analysis view says which members the points do not back, as the members do
    by_set: dict[int, list] = {}
    for k, (a, b) in enumerate(model.elements):
        edge = int(model.edge_of[k])
        rep = w.e("IfcTopologyRepresentation", ContextOfItems=ref_ctx, RepresentationIdentifier="Reference",
                  RepresentationType="Edge", Items=[w.e("IfcEdge", EdgeStart=vertices[a], EdgeEnd=vertices[b])])
        cm = w.e("IfcStructuralCurveMember", GlobalId=w.guid(f"structural-member/{edge}"),
                 Name=members[edge].Name if edge in members else f"member {edge}", ObjectPlacement=placement,
                 Description=f"inferred ({model.origin[k]}): the points do not back it" if inferred[k] else None,
                 Representation=w.e("IfcProductDefinitionShape", Representations=[rep]),
                 PredefinedType="RIGID_JOINED_MEMBER" if model.element_type[k] == FRAME else "PIN_JOINED_MEMBER",
                 Axis=w.direction(vecxz[k]))
        for end, joint in (("a", joints[a]), ("b", joints[b])):
            w.e("IfcRelConnectsStructuralMember", GlobalId=w.guid(f"structural-connects/{edge}/{end}"),
                RelatingStructuralMember=cm, RelatedStructuralConnection=joint)
        if edge in members:
            w.e("IfcRelAssignsToProduct", GlobalId=w.guid(f"structural-assigns/{edge}"), RelatedObjects=[cm],
                RelatingProduct=members[edge])
        by_set.setdefault(int(sec_of[edge]), []).append(cm)
        items.append(cm)
    for i, objs in by_set.items():
        w.e("IfcRelAssociatesMaterial", GlobalId=w.guid(f"structural-material/{sections[i].name}"),
            RelatedObjects=objs, RelatingMaterial=profile_sets[i])
    sam = w.e("IfcStructuralAnalysisModel", GlobalId=w.guid("analysis-model"), Name="TowerSkel frame model",
              Description=f"{model.bracing} bracing, {model.support} supports at the leg feet, steel {model.steel.name}",
              PredefinedType="LOADING_3D", SharedPlacement=placement)
    w.e("IfcRelAssignsToGroup", GlobalId=w.guid("analysis-group"), RelatedObjects=items, RelatingGroup=sam)
    w.e("IfcRelServicesBuildings", GlobalId=w.guid("analysis-services"), RelatingSystem=sam,
        RelatedBuildings=[facility])


# ------------------------------------------------------------------ reading back
@dataclass
class IfcMembers:
    """The members of an IFC file: real-world end points, classes, profiles (one row per IfcMember with an axis)."""

    start: np.ndarray  # (K, 3) real-world
    end: np.ndarray  # (K, 3)
    local_start: np.ndarray  # (K, 3) model coordinates (before the map conversion)
    local_end: np.ndarray
    offset: np.ndarray  # (3,) the map conversion's Eastings, Northings, OrthogonalHeight (zeros without one)
    classes: list
    profile_kind: list  # "angle" | "tube" | "" (another profile)
    profile_width: np.ndarray  # (K,) m
    profile_thickness: np.ndarray  # (K,) m
    profile_name: list
    names: list
    guids: list
    beams: list  # the pset's Beam (lattice edge), or None
    psets: list  # the TowerSkel property set of each member ({} when absent)
    evidence: list  # the evidence property set of each member ({} when absent)
    crs: str | None
    schema: str
    plain_offset: bool = True  # the map conversion only shifts (no rotation, scale 1) or there is none

    def __len__(self) -> int:
        return len(self.start)


def _map_conversion(f, unit: float):
    """(offset in metres, 2x2 rotation x scale, z scale, CRS name) of the file's first map conversion, or None,
    for coordinates already in metres (``unit``: metres per project length unit).

    As IfcOpenShell's ``util.geolocation`` reads it: map = Scale x R x local (project units) + (Eastings,
    Northings, OrthogonalHeight), in the map unit (the target CRS's MapUnit, else the project's length unit).
    A missing Scale where the two units differ is taken to be their ratio (what the schema says Scale is
    for; Revit leaves it out).  IFC2X3 has no IfcMapConversion: its ``ePSet_MapConversion`` on the project
    (buildingSMART's georeferencing guide) is read instead."""
    import ifcopenshell.util.unit

    mc = _conversion_values(f)
    if mc is None:
        return None
    map_unit = unit
    if mc.get("MapUnit") is not None:
        try:
            map_unit = float(ifcopenshell.util.unit.get_named_unit_scale(mc["MapUnit"]))
        except Exception:  # a unit IfcOpenShell cannot scale: the project's
            map_unit = unit
    scale = mc.get("Scale")
    scale = float(scale) if scale is not None else unit / map_unit
    ax = mc.get("XAxisAbscissa")
    ay = mc.get("XAxisOrdinate")
    ax, ay = (1.0 if ax is None else float(ax)), (0.0 if ay is None else float(ay))
    n = math.hypot(ax, ay) or 1.0
    c, s = ax / n, ay / n
    metric = scale * map_unit / unit  # metres of the map per metre of the model
    if abs(metric - 1.0) < 1e-12:
        metric = 1.0  # a unit conversion that cancels: the model's metres are the map's
    offset = np.array([mc.get("Eastings") or 0.0, mc.get("Northings") or 0.0, mc.get("OrthogonalHeight") or 0.0],
                      dtype=np.float64) * map_unit
    return offset, metric * np.array([[c, -s], [s, c]]), metric, mc.get("CRS")


def _conversion_values(f) -> dict | None:
    """The map conversion's attributes (and the target CRS's name and MapUnit) as a dict, or None."""
    if f.schema == "IFC2X3":
        import ifcopenshell.util.element

        projects = f.by_type("IfcProject")
        conv = ifcopenshell.util.element.get_pset(projects[0], "ePSet_MapConversion") if projects else None
        if not conv:
            return None
        crs = ifcopenshell.util.element.get_pset(projects[0], "ePSet_ProjectedCRS") or {}
        return {**conv, "CRS": crs.get("Name"), "MapUnit": None}
    mcs = f.by_type("IfcMapConversion")
    if not mcs:
        return None
    mc = mcs[0]
    target = mc.TargetCRS
    return {"Eastings": mc.Eastings, "Northings": mc.Northings, "OrthogonalHeight": mc.OrthogonalHeight,
            "XAxisAbscissa": mc.XAxisAbscissa, "XAxisOrdinate": mc.XAxisOrdinate, "Scale": mc.Scale,
            "CRS": target.Name if target is not None else None,
            "MapUnit": getattr(target, "MapUnit", None) if target is not None else None}


def check_ifc_complete(path) -> None:
    """Refuse a STEP file that does not end with ``END-ISO-10303-21;``: it was cut short, and IfcOpenShell
    would read the members it holds as if they were all."""
    with open(path, "rb") as fh:
        head = fh.read(64)
        fh.seek(0, 2)
        size = fh.tell()
        fh.seek(max(size - 256, 0))
        tail = fh.read()
    if not head.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"ISO-10303-21;"):
        raise InputFileError("not an IFC file (a STEP file starts with ISO-10303-21;)", path)
    if not tail.rstrip(b" \t\r\n\x00\x1a").endswith(b"END-ISO-10303-21;"):
        raise InputFileError("the file is cut short: it does not end with END-ISO-10303-21; refusing to read an "
                             "incomplete lattice (copy or export the file again)", path)


def _profile_of(member):
    """(kind, width, thickness, name) of a member's swept body profile."""
    for rep in (member.Representation.Representations if member.Representation else ()):
        for item in rep.Items:
            if item.is_a("IfcExtrudedAreaSolid"):
                p = item.SweptArea
                if p.is_a("IfcLShapeProfileDef"):
                    return "angle", float(p.Width or p.Depth), float(p.Thickness), p.ProfileName or ""
                if p.is_a("IfcCircleHollowProfileDef"):
                    return "tube", 2.0 * float(p.Radius), float(p.WallThickness), p.ProfileName or ""
                return "", float("nan"), float("nan"), getattr(p, "ProfileName", "") or ""
    return "", float("nan"), float("nan"), ""


def read_ifc_members(path) -> IfcMembers:
    """Every ``IfcMember`` with an ``Axis`` polyline: its end points (placements composed, the map
    conversion applied), class (our property set, else ObjectType, else the predefined type) and profile."""
    ios = import_ifcopenshell()
    import ifcopenshell.util.element
    import ifcopenshell.util.placement
    import ifcopenshell.util.unit

    from ..io.common import check_file

    path = Path(path)
    check_file(path, "an IFC file", folder_ok=False, missing="no such file")  # never open a pipe or a device
    check_ifc_complete(path)
    try:
        f = ios.open(str(path))
    except Exception as exc:  # IfcOpenShell raises its own errors for unreadable files
        raise InputFileError(f"cannot read as IFC: {' '.join(str(exc).split())[:200] or type(exc).__name__}", path) from None
    unit = ifcopenshell.util.unit.calculate_unit_scale(f)
    mc = _map_conversion(f, unit)
    rows = []
    for m in f.by_type("IfcMember"):
        try:
            ends = _axis_ends(m, unit)
        except (AttributeError, TypeError, ValueError, IndexError, RuntimeError) as exc:  # a damaged entity
            raise InputFileError(f"IfcMember #{m.id()} ({m.Name or 'no name'}): its axis or placement cannot be read "
                                 f"({' '.join(str(exc).split())[:120] or type(exc).__name__}): a damaged file",
                                 path) from None
        if ends is None:
            continue
        psets = ifcopenshell.util.element.get_psets(m)
        ours = psets.get(PSET, {})
        cls = ours.get("Class") or m.ObjectType or CLASS_OF_TYPE.get(getattr(m, "PredefinedType", None) or "", "")
        cls = "" if cls == "unclassified" else cls
        rows.append((ends, cls, _profile_of(m), m.Name or "", m.GlobalId, ours.get("Beam"), ours,
                     psets.get(EVIDENCE_PSET, {})))
    k = len(rows)
    local_a = np.array([r[0][0] for r in rows], dtype=np.float64).reshape(k, 3)
    local_b = np.array([r[0][1] for r in rows], dtype=np.float64).reshape(k, 3)
    plain = True
    if mc is not None:
        offset, rot, scale, crs = mc
        plain = bool(np.array_equal(rot, np.eye(2)) and scale == 1.0)

        def to_world(p):
            return np.column_stack([p[:, :2] @ rot.T, p[:, 2] * scale]) + offset
        start, end = to_world(local_a), to_world(local_b)
    else:
        offset, crs = np.zeros(3), None
        start, end = local_a.copy(), local_b.copy()
    return IfcMembers(start=start, end=end, local_start=local_a, local_end=local_b, offset=offset,
                      classes=[r[1] for r in rows], profile_kind=[r[2][0] for r in rows],
                      profile_width=np.array([r[2][1] for r in rows], dtype=np.float64),
                      profile_thickness=np.array([r[2][2] for r in rows], dtype=np.float64),
                      profile_name=[r[2][3] for r in rows], names=[r[3] for r in rows], guids=[r[4] for r in rows],
                      beams=[r[5] for r in rows], psets=[r[6] for r in rows], evidence=[r[7] for r in rows],
                      crs=crs, schema=f.schema,
                      plain_offset=plain and mc is not None)


def read_ifc(path, tol: float = 1e-6) -> Lattice:
    """The lattice of an IFC file's members: end points within ``tol`` metres are one node, the classes
    kept; with a map conversion that only shifts, its offset is the lattice's offset and the local
    coordinates are the file's own (else the offset is chosen from the real-world coordinates).  ``meta`` holds the CRS, the schema and each member's
    profile (``member_profiles``)."""
    from ..components import component_labels
    from scipy.spatial import cKDTree

    im = read_ifc_members(path)
    if len(im) == 0:
        raise InputFileError("no IfcMember with an Axis representation: nothing to read as a lattice", path)
    if im.plain_offset:
        local = np.vstack([im.local_start, im.local_end])
        offset = im.offset
    else:
        from ..cloud import choose_offset

        world = np.vstack([im.start, im.end])
        offset = choose_offset(world)
        local = world - offset
    from ..lattice import MAX_COORDINATE

    world = local + offset
    bad = ~(np.abs(world) <= MAX_COORDINATE).all(axis=1)  # NaN fails the comparison too
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputFileError(f"a member end lies at {world[i].tolist()}: not a finite coordinate within "
                             f"±{MAX_COORDINATE:.0e} m ({int(bad.sum())} such; a damaged file or wrong units)", path)
    pairs = cKDTree(local).query_pairs(tol, output_type="ndarray")
    label = component_labels(len(local), pairs)
    uniq, first = np.unique(label, return_index=True)
    nodes = local[first]
    remap = np.searchsorted(uniq, label)
    k = len(im)
    edges = np.column_stack([remap[:k], remap[k:]])
    ids = lattice_node_ids(im.psets, edges, len(nodes))
    extra = {}
    if ids is not None:  # numbered as the lattice the file was written from (its text file, Blender, analyse)
        order = np.argsort(ids, kind="stable")
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        nodes, edges, ids = nodes[order], rank[edges], ids[order]
        if not np.array_equal(ids, np.arange(len(ids))):  # nodes of no member left gaps: name them by id
            extra["node_ids"] = ids.tolist()
    meta = {"source": str(path), "crs": im.crs, "ifc_schema": im.schema, **extra,
            "member_profiles": [{"kind": kd, "width": float(wd), "thickness": float(th), "name": nm}
                                for kd, wd, th, nm in zip(im.profile_kind, im.profile_width, im.profile_thickness,
                                                          im.profile_name)]}
    lat = Lattice(nodes=nodes, edges=edges, offset=offset, edge_class=list(im.classes), meta=meta,
                  edge_attrs=_evidence_attrs(im.evidence))
    loops = lat.edges[:, 0] == lat.edges[:, 1]
    if loops.any():
        raise InputFileError(f"{int(loops.sum())} member(s) shorter than {tol:g} m: their ends are one node", path)
    return lat


def _axis_ends(m, unit: float):
    """The two ends (m, in the file's world frame) of member ``m``'s Axis polyline, placements composed; None
    when it has no Axis polyline.  A damaged entity (a list or a point left empty) raises what it raises."""
    import ifcopenshell.util.placement

    reps = m.Representation.Representations if m.Representation else ()
    axis = next((r for r in (reps or ()) if r.RepresentationIdentifier == "Axis"), None)
    if axis is None or not axis.Items or not axis.Items[0].is_a("IfcPolyline"):
        return None
    pts = [p.Coordinates for p in axis.Items[0].Points]
    matrix = ifcopenshell.util.placement.get_local_placement(m.ObjectPlacement)
    ends = []
    for p in (pts[0], pts[-1]):
        q = np.array([*p, *([0.0] * (3 - len(p))), 1.0], dtype=np.float64)
        ends.append((matrix @ q)[:3] * unit)
    return ends


def lattice_node_ids(psets: list, edges: np.ndarray, n_nodes: int):
    """(n_nodes,) the lattice node id of each node, from the members' ``StartNode`` / ``EndNode``, or None when
    a member lacks them (added in a BIM tool) or they disagree with the end points (two ids at one node, one
    id at two nodes: the file was edited)."""
    ids = np.full(n_nodes, -1, dtype=np.int64)
    for (a, b), p in zip(edges.tolist(), psets):
        for node, key in ((a, "StartNode"), (b, "EndNode")):
            v = p.get(key)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0 or ids[node] not in (-1, v):
                return None
            ids[node] = v
    if (ids < 0).any() or len(np.unique(ids)) != n_nodes:
        return None
    return ids


def _evidence_attrs(evidence: list) -> dict:
    """The members' evidence (``edge_attrs``) from their evidence property sets; {} when none has one. A
    member without the set (added in a BIM tool) gets the empty values and origin ``hand``."""
    if not any(evidence):
        return {}
    empty = {"IfcNormalisedRatioMeasure": float("nan"), "IfcInteger": 0, "IfcLengthMeasure": float("nan"),
             "IfcLabel": ""}
    dtypes = {"IfcNormalisedRatioMeasure": np.float64, "IfcInteger": np.int64, "IfcLengthMeasure": np.float64,
              "IfcLabel": object}
    out = {}
    for name, (attr, kind) in EVIDENCE_PROPS.items():
        col = np.empty(len(evidence), dtype=dtypes[kind])
        col[:] = [e.get(name, empty[kind]) if e else ("hand" if attr == "origin" else empty[kind])
                  for e in evidence]
        out[attr] = col
    return out


def measures_from_ifc(lattice: Lattice):
    """The :class:`~towerskel.core.structural.measure.MemberMeasures` of a lattice read by :func:`read_ifc`:
    each member's profile (width, shape) as the file gives it; members with another profile get their class
    default."""
    from ..structural.measure import MemberMeasures

    out = MemberMeasures.defaults(lattice.edge_class)
    out.source = "ifc"
    for k, p in enumerate(lattice.meta.get("member_profiles") or []):
        if k < len(out) and p.get("kind") in ("angle", "tube") and np.isfinite(p.get("width", np.nan)):
            out.width[k], out.kind[k] = p["width"], p["kind"]
            out.measured[k] = True
    return out


def validate_ifc(path, express_rules: bool = False) -> list[str]:
    """The errors ``ifcopenshell.validate`` finds in ``path`` (schema types and cardinalities; with
    ``express_rules`` also the schema's WHERE rules), one line each; empty when valid."""
    import_ifcopenshell()
    import ifcopenshell.validate

    log = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(str(path), log, express_rules=express_rules)
    out = []
    for s in log.statements:
        if s.get("level", "error") == "error":
            out.append(" ".join(str(s.get("message", s)).split())[:300])
    return out
