"""Which way is north: true north for a georeferenced cloud, from its CRS's meridian convergence.

A projected CRS's grid north (its +y axis) leans from true north by the
*meridian convergence*, which grows with the distance from the projection's
central meridian (about 1.2 degrees at 1.5 degrees of longitude from it in
UTM at 52 N; up to 3 degrees near a UTM zone's edge).  :func:`north_of`
gives the north azimuths are read from:

* the cloud's CRS known and pyproj installed: **true north**; its azimuth
  clockwise from grid north at the tower (``offset_deg``) is measured
  directly: the tower's base is taken to longitude and latitude, a point
  a little north of it back into the CRS, and the direction between the two
  projected points is true north in the grid; this equals the meridian
  convergence PROJ reports (``pyproj.Proj(crs).get_factors(lon, lat)
  .meridian_convergence``, with the opposite sign: PROJ counts the angle
  from true north to grid north);
* the CRS known but pyproj missing (a Blender without it), or the CRS not
  projected: **grid north of the CRS**, said so;
* no CRS: **the cloud's +y axis**, said plainly.

A CRS that does not fit the coordinates (a file labelled RD New holding UTM
coordinates) puts the tower far outside the CRS's area of use, where the
"convergence" is anything (148 degrees at 500000, 5400000 in RD New): beyond
:data:`AREA_MARGIN_DEG` of its area of use the azimuths are from **grid north
of the CRS**, and the note says the CRS does not fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


#: a tower this far (degrees of longitude or latitude) outside its CRS's area of use is taken to be in another CRS
AREA_MARGIN_DEG = 5.0


def _outside_area(crs, lon: float, lat: float) -> str:
    """How the position lies outside ``crs``'s area of use by more than :data:`AREA_MARGIN_DEG` ('' when inside or
    when the CRS states none)."""
    area = getattr(crs, "area_of_use", None)
    if area is None:
        return ""
    w, s_, e, n = area.west, area.south, area.east, area.north
    m = AREA_MARGIN_DEG
    in_lat = s_ - m <= lat <= n + m
    lon_n = (lon - w + m) % 360.0  # degrees east of the area's west edge less the margin, 0-360
    in_lon = lon_n <= ((e - w) % 360.0 or 360.0) + 2 * m or (e - w) >= 359.0
    if in_lat and in_lon:
        return ""
    return (f"the tower (lon {lon:.3f}, lat {lat:.3f} in it) lies outside the CRS's area of use ({area.name}: lon "
            f"{w:g} to {e:g}, lat {s_:g} to {n:g}): the CRS does not fit the cloud's coordinates; grid north used")


@dataclass
class North:
    name: str  # "true north", "grid north of EPSG:...", "the cloud's +y axis (...)"
    offset_deg: float  # its azimuth clockwise from the cloud's +y axis
    note: str = ""
    convergence_deg: float | None = None  # PROJ's meridian convergence there (true north -> grid north)


def north_of(crs: str | None, x: float = 0.0, y: float = 0.0) -> North:
    """The north for a cloud in ``crs`` at its global position ``(x, y)`` (see the module doc)."""
    if not crs:
        from ..crs import GEOREF_M

        if max(abs(x), abs(y)) > GEOREF_M:  # map-grid coordinates whose file names no CRS (a PLY in UTM)
            return North("the cloud's +y axis: its file names no CRS; for true north name one with --crs (run, "
                         "inventory, batch) or in Blender's Appliances panel", 0.0)
        return North("the cloud's +y axis (the cloud is not georeferenced)", 0.0)
    try:
        import pyproj
    except ImportError:
        return North(f"grid north of {crs}", 0.0, "pyproj is not installed: the meridian convergence to true "
                                                "north is not applied (pip install pyproj)")
    try:
        src = pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError as exc:
        return North(f"grid north of {crs}", 0.0, f"the CRS is not known to PROJ ({exc}); grid north used")
    if not src.is_projected:
        return North(f"grid north of {crs}", 0.0, "the CRS is not projected: its +y axis taken as north")
    to_geo = pyproj.Transformer.from_crs(src, src.geodetic_crs, always_xy=True)
    to_grid = pyproj.Transformer.from_crs(src.geodetic_crs, src, always_xy=True)
    lon, lat = to_geo.transform(x, y)
    if not (math.isfinite(lon) and math.isfinite(lat)):
        return North(f"grid north of {crs}", 0.0, "the tower's position is outside the CRS's area: grid north used")
    outside = _outside_area(src, lon, lat)
    if outside:
        return North(f"grid north of {crs} (the tower lies outside its area of use)", 0.0, outside)
    d = 1e-4  # degrees of latitude (about 11 m)
    x1, y1 = to_grid.transform(lon, lat + d)
    offset = math.degrees(math.atan2(x1 - x, y1 - y))
    try:
        conv = float(pyproj.Proj(src).get_factors(lon, lat).meridian_convergence)
    except Exception:  # noqa: BLE001 - the factors are a cross-check only
        conv = None
    # the note gives the turn in the words a user checks it with: true north's own azimuth from grid north,
    # and the convergence PROJ reports (grid north from true north: the opposite sign); it said
    # "meridian convergence +1.7428 deg" where PROJ's meridian_convergence is -1.7428
    shown = round(offset, 4) + 0.0  # no '-0.0000' on a central meridian
    proj = f"; PROJ's meridian convergence {round(conv, 4) + 0.0:+.4f} deg" if conv is not None else ""
    turn = ("along grid north" if shown == 0 else
            f"{abs(shown):.4f} deg {'clockwise' if shown > 0 else 'anticlockwise'} of grid north")
    return North("true north", offset, f"true north lies {turn}{proj}, at lon {lon:.5f}, lat {lat:.5f} ({crs}); "
                                       f"azimuths are the grid's less {shown:+.4f} deg", conv)
