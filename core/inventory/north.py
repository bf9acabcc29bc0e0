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
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class North:
    name: str  # "true north", "grid north of EPSG:...", "the cloud's +y axis (...)"
    offset_deg: float  # its azimuth clockwise from the cloud's +y axis
    note: str = ""
    convergence_deg: float | None = None  # PROJ's meridian convergence there (true north -> grid north)


def north_of(crs: str | None, x: float = 0.0, y: float = 0.0) -> North:
    """The north for a cloud in ``crs`` at its global position ``(x, y)`` (see the module doc)."""
    if not crs:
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
    d = 1e-4  # degrees of latitude (about 11 m)
    x1, y1 = to_grid.transform(lon, lat + d)
    offset = math.degrees(math.atan2(x1 - x, y1 - y))
    try:
        conv = float(pyproj.Proj(src).get_factors(lon, lat).meridian_convergence)
    except Exception:  # noqa: BLE001 - the factors are a cross-check only
        conv = None
    return North("true north", offset, f"meridian convergence {offset:+.4f} deg at lon {lon:.5f}, lat {lat:.5f} "
                                       f"({crs})", conv)
