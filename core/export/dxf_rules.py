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
  has them: two branches between the same junctions) are two beams and are kept, and so are two
  LINEs that both carry TowerSkel beam ids (the lattice that was written had both).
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


def beam_lines(ents, order: np.ndarray, edge_nodes: np.ndarray, tagged: np.ndarray, tolerance: float,
               path_of) -> np.ndarray:
    """The lines of ``order`` (indices into ``edge_nodes``, the node pair of each LINE) that are beams: not
    zero-length, and not repeating an earlier line of the same two nodes and the same path (``path_of(j)``:
    line ``j``'s polyline, or None when straight).  Two lines that both carry TowerSkel beam ids
    (``tagged``) are two beams of the lattice that was written, never dropped.  Notes the counts in
    ``ents.warnings`` and ``ents.zero_length``."""
    order = np.asarray(order, dtype=np.int64)
    longer = edge_nodes[order, 0] != edge_nodes[order, 1]
    zero = int((~longer).sum())
    order = order[longer]
    ents.zero_length = zero
    if zero:
        ents.warnings.append(f"{zero} zero-length LINE{'s' if zero != 1 else ''} (both ends within {tolerance:g} m) "
                             "dropped: not beams")
    if len(order) < 2:
        return order
    pair = np.sort(edge_nodes[order], axis=1)
    _, first, inverse = np.unique(pair, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    repeats = np.flatnonzero(first[inverse] != np.arange(len(order)))
    if not len(repeats):
        return order
    keep = np.ones(len(order), dtype=bool)
    kept: dict[int, list[int]] = {}
    for k in np.sort(np.concatenate([first[np.unique(inverse[repeats])], repeats])).tolist():
        group = kept.setdefault(int(inverse[k]), [])
        j = int(order[k])
        if any(not (tagged[j] and tagged[int(order[i])]) and _same_path(path_of(j), path_of(int(order[i])))
               for i in group):
            keep[k] = False
        else:
            group.append(k)
    dropped = int((~keep).sum())
    if dropped:
        ents.warnings.append(f"{dropped} LINE{'s' if dropped != 1 else ''} repeating another (the same two nodes "
                             "and path) dropped: one beam each")
    return order[keep]


def _same_path(pa, pb) -> bool:
    """Two lines' followed paths are the same: both straight (None), or equal polylines either way round."""
    if pa is None or pb is None:
        return pa is None and pb is None
    pa, pb = np.asarray(pa), np.asarray(pb)
    return pa.shape == pb.shape and bool(np.array_equal(pa, pb) or np.array_equal(pa, pb[::-1]))
