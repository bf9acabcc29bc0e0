"""The BIM and finite-element outputs of one lattice: measure its members once, then write IFC, OpenSees, STAAD.

Every front end that writes these files (``towerskel run --clean``, the job,
``towerskel convert``, ``towerskel analyse``, the Blender export) calls
:func:`write_bim_outputs` with a ``kind -> path`` dict of :data:`BIM_KINDS`:

* ``ifc`` — :func:`.ifc.write_ifc` (members, profiles, joints, georeference, structural view);
* ``opensees`` — :func:`..structural.opensees.write_opensees_script`, a runnable openseespy script;
* ``std`` — :func:`..structural.staad.write_staad`, a STAAD.Pro input file.

The member sizes come from the cloud when one is given
(:func:`..structural.measure.measure_members`), from the profiles of a
lattice read from IFC, else from the class defaults; the frame model
(supports, bracing, steel) from :class:`BimOptions`.  A missing library
(IfcOpenShell for ``ifc``) stops the call before anything is measured or
written, with one line saying what to install.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import ParameterError
from .ifc import DEFAULT_SCHEMA

#: output kinds and the suffix each adds to a stem
BIM_KINDS = {"ifc": ".ifc", "opensees": "_opensees.py", "std": ".std"}


#: the largest lateral load taken (kN): far beyond any wind or antenna load on a lattice tower; more is a typo
MAX_LATERAL_KN = 1e6


@dataclass
class BimOptions:
    """How the frame model is made: supports at the leg feet, bracing elements, the lateral check, IFC."""

    support: str = "pinned"  # pinned | fixed
    bracing: str = "frame"  # frame | truss (diagonals, horizontals and plan braces as trusses)
    lateral_kn: float = 10.0  # the lateral load case: kN at the top, shared by the top nodes
    azimuth_deg: float = 0.0  # its direction, from +x towards +y
    schema: str = DEFAULT_SCHEMA  # IFC4X3_ADD2 | IFC4
    structural_view: bool = True  # the IfcStructuralAnalysisModel in the IFC file

    def validate(self) -> "BimOptions":
        from ..structural.model import BRACINGS, SUPPORTS
        from .ifc import check_schema

        if self.support not in SUPPORTS:
            raise ParameterError(f"--supports must be one of {', '.join(SUPPORTS)}, not {self.support!r}")
        if self.bracing not in BRACINGS:
            raise ParameterError(f"--bracing must be one of {', '.join(BRACINGS)}, not {self.bracing!r}")
        if not (0.0 <= float(self.lateral_kn) <= MAX_LATERAL_KN):
            raise ParameterError(f"--lateral must be a force in kN from 0 to {MAX_LATERAL_KN:g}, got "
                                 f"{self.lateral_kn!r}")
        if not (-1e6 < float(self.azimuth_deg) < 1e6):
            raise ParameterError(f"--azimuth must be an angle in degrees, got {self.azimuth_deg!r}")
        self.schema = check_schema(self.schema)
        return self


def member_measures(lattice, cloud=None):
    """The members' sizes: measured in ``cloud`` (a :class:`~towerskel.core.cloud.PointCloud`), else the
    profiles of a lattice read from IFC, else the class defaults."""
    from ..structural.measure import MemberMeasures, measure_members
    from .ifc import measures_from_ifc

    if cloud is not None and len(cloud):
        return measure_members(lattice, cloud.xyz_at(lattice.offset))
    if lattice.meta.get("member_profiles"):
        return measures_from_ifc(lattice)
    return MemberMeasures.defaults(lattice.edge_class)


def frame_model(lattice, measures, options: BimOptions, crs=None, title: str = ""):
    from ..structural.model import build_frame_model

    return build_frame_model(lattice, measures, support=options.support, bracing=options.bracing, crs=crs,
                             source=title)


def crs_misfit(crs: str, centre) -> str:
    """Why the lattice's global ``centre`` (x, y) cannot be a position in ``crs``: outside the CRS's area of use
    (a wrong --crs georeferences the IFC somewhere else without a word), '' when it fits or pyproj cannot tell."""
    import math

    try:
        import pyproj
    except ImportError:  # a stock Blender: the name alone was checked
        return ""
    from ..inventory.north import _outside_area

    try:
        src = pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError:
        return ""
    x, y = float(centre[0]), float(centre[1])
    if src.is_geographic:  # the command line refuses it as --crs; a LAS file's header may still name one
        return (f"the CRS {crs} is geographic (latitude and longitude in degrees) but the lattice's coordinates "
                f"({round(x)}, {round(y)}) are metres: the IFC's georeference is wrong; give the cloud's projected "
                "CRS (--crs, e.g. EPSG:32631)")
    if not src.is_projected:
        return ""
    lon, lat = pyproj.Transformer.from_crs(src, src.geodetic_crs, always_xy=True).transform(x, y)
    if not (math.isfinite(lon) and math.isfinite(lat)):
        where = "no position in it"
    elif _outside_area(src, lon, lat):
        a = src.area_of_use
        where = (f"at lon {lon:.2f}, lat {lat:.2f} in it, outside its area of use ({a.name.rstrip('. ')}: "
                 f"lon {a.west:g} to {a.east:g}, lat {a.south:g} to {a.north:g})")
    else:
        return ""
    return (f"the CRS {crs} does not fit the lattice's coordinates: ({round(x)}, {round(y)}) is {where}; the IFC's "
            "georeference puts the tower there: give the cloud's own CRS")


def write_bim_outputs(lattice, outputs: dict, cloud=None, crs: str | None = None, options: BimOptions | None = None,
                      title: str = "", measures=None, crs_source: str = "") -> tuple[dict, dict]:
    """Write the ``outputs`` (kind -> path, kinds of :data:`BIM_KINDS`) of ``lattice``.

    Returns ``(written kind -> path, summary)``: the summary holds how the members were sized, the
    model (nodes, elements, supports, weight, ``left_out``: the members no support holds, which the OpenSees
    script, the STAAD file and the IFC's analysis view leave out) and its mechanisms by kind, for the run report, and
    ``warnings`` (an IFC of a lattice at map-grid coordinates without a CRS has no IfcMapConversion).
    ``measures`` skips the measuring (e.g. the caller measured already); ``crs_source`` says where the CRS
    came from (the IFC's ``IfcProjectedCRS.Description``; default: the lattice's header when it is
    the lattice's, else the point cloud).
    """
    from ..structural.analysis import model_summary
    from ..structural.mechanisms import find_mechanisms
    from ..structural.opensees import write_opensees_script
    from ..structural.staad import write_staad

    unknown = set(outputs) - set(BIM_KINDS)
    if unknown:
        raise ParameterError(f"unknown BIM output kind(s): {', '.join(sorted(unknown))}")
    options = (options or BimOptions()).validate()
    if "ifc" in outputs:
        from .ifc import import_ifcopenshell

        import_ifcopenshell()  # before any work: a missing library costs nothing
    if crs is None and lattice.meta.get("crs"):
        crs, crs_source = lattice.meta.get("crs"), crs_source or "from the lattice file's header"
    crs_source = crs_source or "from the point cloud"
    warnings = []
    if "ifc" in outputs and not crs:
        from ..crs import looks_georeferenced

        g = lattice.global_nodes()
        if looks_georeferenced(g):
            c = g.mean(axis=0)
            warnings.append(f"the lattice lies at map-grid coordinates ({round(c[0])}, {round(c[1])}) but no CRS is "
                            "known (the cloud's file names none): the IFC has no IfcMapConversion, its site is placed "
                            "at those coordinates in an unnamed frame; give --crs, the EPSG code of the cloud's map grid "
                            "(e.g. EPSG:28992 RD New, EPSG:32631 UTM zone 31N), to georeference it")
    if "ifc" in outputs and crs and lattice.n_nodes:
        misfit = crs_misfit(crs, lattice.global_nodes().mean(axis=0))
        if misfit:
            warnings.append(misfit)
    if measures is None:
        measures = member_measures(lattice, cloud)
    model = frame_model(lattice, measures, options, crs=crs, title=title)
    written = {}
    force = options.lateral_kn * 1e3
    for kind, path in outputs.items():
        if kind == "ifc":
            from .ifc import write_ifc

            written[kind] = write_ifc(lattice, path, measures, model, crs=crs, schema=options.schema,
                                      name=title or Path(path).stem, structural=options.structural_view,
                                      crs_source=crs_source)
        elif kind == "opensees":
            written[kind] = write_opensees_script(model, path, force, options.azimuth_deg, title=title)
        else:
            written[kind] = write_staad(model, path, force, options.azimuth_deg, title=title)
    from ..structural.mechanisms import analysed_part

    left_out = len(analysed_part(model)[1])  # the members no support holds: not in the analysis models
    mechanisms = find_mechanisms(model)
    by_kind: dict[str, int] = {}
    for m in mechanisms:
        by_kind[m.kind] = by_kind.get(m.kind, 0) + 1
    ms = model_summary(model)
    summary = {"members": measures.summary(lattice.edge_class), "crs": crs, "crs_source": crs_source if crs else None,
               "warnings": warnings,
               "model": {k: ms[k] for k in ("nodes", "elements", "frames", "trusses", "supports", "support",
                                            "bracing", "weight_kN")} | {"left_out": left_out},
               "mechanisms": by_kind, "outputs": {k: os.fspath(p) for k, p in written.items()},
               # the outputs that hold the analysed part only (the IFC: with its analysis view)
               "analysis_outputs": [k for k in written if k != "ifc" or options.structural_view]}
    return written, summary
