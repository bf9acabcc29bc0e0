"""How :func:`~.dxf.read_dxf` reads a drawing made elsewhere: its length unit, coordinates no tower has,
and lines that are not beams.

* **Units**: a DXF says its drawing unit in the header variable ``$INSUNITS`` (4 millimetres, 2 feet,
  ...).  The coordinates are scaled to metres with a warning naming the unit; 0 (unitless) or a file
  without the variable is read as metres, as TowerSkel writes (``$INSUNITS = 6``); a code no unit has
  is read as metres with a warning.
* **Coordinates**: a POINT, LINE end or polyline vertex beyond :data:`~towerskel.core.lattice.MAX_COORDINATE`
  (or not finite) is refused in one line before any node is merged (a coordinate of 1e300 overflowed
  the neighbour search).
* **Lines that are not beams**: a LINE whose two ends are one node (zero length, or shorter than the
  merge tolerance) is dropped; a LINE that repeats another -- the same two nodes, the same followed
  path (both straight, or equal polylines) -- is dropped, keeping the first.  Both are said in one
  warning each.  Two beams between the same nodes along *different* paths (the raw skeleton graph
  has them: two branches between the same junctions) are two beams and are kept.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputFileError

#: metres per drawing unit of each ``$INSUNITS`` code (AutoCAD's table; 0 = unitless, read as metres)
INSUNITS = {
    0: (1.0, "unitless"), 1: (0.0254, "inches"), 2: (0.3048, "feet"), 3: (1609.344, "miles"),
    4: (0.001, "millimetres"), 5: (0.01, "centimetres"), 6: (1.0, "metres"), 7: (1000.0, "kilometres"),
    8: (2.54e-8, "microinches"), 9: (2.54e-5, "mils"), 10: (0.9144, "yards"), 11: (1e-10, "angstroms"),
    12: (1e-9, "nanometres"), 13: (1e-6, "microns"), 14: (0.1, "decimetres"), 15: (10.0, "decametres"),
    16: (100.0, "hectometres"), 17: (1e9, "gigametres"), 18: (1.495978707e11, "astronomical units"),
    19: (9.4607304725808e15, "light years"), 20: (3.0856775814913673e16, "parsecs"),
    21: (1200.0 / 3937.0, "US survey feet"), 22: (100.0 / 3937.0, "US survey inches"),
    23: (3600.0 / 3937.0, "US survey yards"), 24: (6336000.0 / 3937.0, "US survey miles"),
}


def insunits_code(header) -> int:
    """The ``$INSUNITS`` code of an ezdxf document header (0 when absent or not a number)."""
    try:
        return int(header.get("$INSUNITS", 0) or 0)
    except (TypeError, ValueError):
        return 0


def to_metres(ents, code: int) -> list[str]:
    """Scale the entities' coordinates from the drawing unit ``code`` to metres, in place; the warnings."""
    factor, name = INSUNITS.get(code, (None, None))
    if factor is None:
        return [f"$INSUNITS is {code}, which is no unit: the coordinates are read as metres"]
    if factor == 1.0:
        return []
    ents.point_xyz = ents.point_xyz * factor
    ents.line_ends = ents.line_ends * factor
    ents.polys = [p * factor for p in ents.polys]
    ents.offset = None  # a stored offset is in metres already: chosen again from the scaled coordinates
    return [f"the drawing is in {name} ($INSUNITS = {code}): coordinates scaled to metres (x {factor:.10g})"]


def check_coordinates(ents, path) -> None:
    """Refuse coordinates no tower has (not finite, or beyond ``MAX_COORDINATE``) before nodes are merged."""
    from ..lattice import MAX_COORDINATE

    for what, xyz in (("POINT", ents.point_xyz), ("LINE end", ents.line_ends.reshape(-1, 3)),
                      ("polyline vertex", np.vstack(ents.polys) if ents.polys else np.zeros((0, 3)))):
        if not len(xyz):
            continue
        bad = ~(np.abs(xyz) <= MAX_COORDINATE).all(axis=1)  # NaN fails the comparison too
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputFileError(f"a {what} lies at {xyz[i].tolist()}: not a finite coordinate within "
                                 f"±{MAX_COORDINATE:.0e} m ({int(bad.sum())} such; a damaged file or wrong units)",
                                 path)


def drop_repeated(lat, n_lines: int, tolerance: float, has_points: bool):
    """(the lattice without repeated beams, the warnings): ``n_lines`` LINEs were read, the lattice holds
    those that are not zero-length; of beams with the same two nodes and the same path, the first is kept.
    Without POINT entities (``has_points``), a node only a zero-length LINE made is dropped with it."""
    notes = []
    zero = n_lines - lat.n_edges
    if zero > 0:
        notes.append(f"{zero} zero-length LINE{'s' if zero != 1 else ''} (both ends within {tolerance:g} m) "
                     "dropped: not beams")
        if not has_points and lat.n_edges:
            lat = lat.select_edges(np.ones(lat.n_edges, dtype=bool))
    if lat.n_edges < 2:
        return lat, notes
    pair = np.sort(lat.edges, axis=1)
    _, first, inverse = np.unique(pair, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    repeat = np.flatnonzero(first[inverse] != np.arange(lat.n_edges))
    if not len(repeat):
        return lat, notes
    keep = np.ones(lat.n_edges, dtype=bool)
    kept_of_pair: dict[int, list[int]] = {}
    for k in np.sort(np.concatenate([first[np.unique(inverse[repeat])], repeat])).tolist():
        group = kept_of_pair.setdefault(int(inverse[k]), [])
        if any(_same_path(lat, k, j) for j in group):
            keep[k] = False
        else:
            group.append(k)
    dropped = int((~keep).sum())
    if not dropped:
        return lat, notes
    notes.append(f"{dropped} LINE{'s' if dropped != 1 else ''} repeating another (the same two nodes and path) "
                 "dropped: one beam each")
    out = lat.select_edges(keep, drop_unused_nodes=False)
    return out, notes


def _same_path(lat, a: int, b: int) -> bool:
    pa, pb = np.asarray(lat.edge_paths[a]), np.asarray(lat.edge_paths[b])
    if len(pa) != len(pb):
        return False
    return bool(np.array_equal(pa, pb) or np.array_equal(pa, pb[::-1]))
