"""The appliance inventory of a tower: every appliance found in its cloud, as records, with the north used.

:func:`take_inventory` runs the search (:mod:`.detect`) on the cloud's points
in the lattice's frame and turns each item into an
:class:`~.record.ApplianceRecord`: global RAD centre, size, boresight
(oriented away from the tower), azimuth from true north when the cloud's
CRS is known (:mod:`.north`), else from grid north of its CRS or the cloud's
+y axis (said in ``north``), mechanical tilt, mount (:mod:`.mounts`) and a
confidence from its points.
"""

from __future__ import annotations

import math

import numpy as np

from .record import ApplianceRecord, assign_ids

#: confidence: points an item needs for full confidence, per square metre of its outer surface
CONFIDENT_POINTS_PER_M2 = 400.0


def _confidence(f) -> float:
    L, W, D = f.size
    area = 2 * (L * W + L * D + W * D) if f.kind != "omni" else math.pi * W * L
    if f.kind == "dish":
        area = math.pi * (L / 2) ** 2 * 1.2
    density = min(1.0, f.points / max(area * CONFIDENT_POINTS_PER_M2, 1.0))
    fill = min(1.0, max(f.fill, 0.0))
    faces = 0.6 + 0.4 * min(f.faces, 3) / 3 if f.kind in ("panel", "rru") else 1.0
    return float(round(density * (0.5 + 0.5 * fill) * faces, 3))


def take_inventory(lattice, xyz_local: np.ndarray, crs: str | None = None, widths=None, noise: float | None = None,
                   north=None, base_z: float | None = None) -> dict:
    """The inventory of ``lattice``'s tower from its cloud ``xyz_local`` (the lattice's local frame).

    ``crs``: the cloud's coordinate system (azimuths from true north when pyproj can take it there);
    ``north``: a :class:`~.north.North` to use instead (None: :func:`~.north.north_of` the CRS at the tower);
    ``base_z``: the tower's base (local z) the RAD heights are measured from (None: the foot of its legs).

    Returns ``dict(records=[ApplianceRecord], north=..., north_note=..., north_offset_deg=..., base_z=...,
    noise_m=..., seconds=..., candidates=...)``.
    """
    from .detect import detect
    from .mounts import assign_mounts
    from .north import north_of

    res = detect(xyz_local, lattice, widths=widths, noise=noise)
    if base_z is None:
        base_z = float(res.get("base_z", lattice.nodes[:, 2].min() if lattice.n_nodes else 0.0))
    if north is None:
        c = res["body"].centre_at(base_z)
        c = (np.zeros(2) if c is None else c) + lattice.offset[:2]
        north = north_of(crs, float(c[0]), float(c[1]))
    records = []
    for f in res["items"]:
        bs = None if f.kind == "omni" else f.axes[2]
        up = np.asarray(f.axes[0], dtype=np.float64)
        if up[2] < 0:  # a fitted box's long axis has no sign of its own: an appliance's up points skywards
            up = -up
        centre = np.asarray(f.centre) + lattice.offset
        extra = {"fill": round(float(f.fill), 3), "faces_measured": int(f.faces)}
        if f.radome is not None:
            extra["radome"] = bool(f.radome)
        if np.isfinite(f.residual):
            extra["face_residual_m"] = round(float(f.residual), 4)
        records.append(ApplianceRecord(type=f.kind, centre=tuple(centre), length_m=float(f.size[0]),
                                       width_m=float(f.size[1]), depth_m=float(f.size[2]), up=tuple(up),
                                       boresight=None if bs is None else tuple(bs),
                                       rad_height_m=float(f.centre[2] - base_z), confidence=_confidence(f),
                                       points=int(f.points), north=north.name, north_offset_deg=north.offset_deg,
                                       source="measured", extra=extra))
    assign_mounts(records, lattice, res["body"])
    records = assign_ids(records)
    return {"records": records, "north": north.name, "north_note": north.note, "north_offset_deg": north.offset_deg,
            "base_z": base_z + float(lattice.offset[2]), "noise_m": res["noise"], "candidates": res["candidates"],
            "seconds": {k: round(v, 3) for k, v in res["seconds"].items()}}
