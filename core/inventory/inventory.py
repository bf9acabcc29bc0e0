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
                   north_rotation_deg: float = 0.0, north: str | None = None) -> dict:
    """The inventory of ``lattice``'s tower from its cloud ``xyz_local`` (the lattice's local frame).

    ``north_rotation_deg``: the angle (clockwise, degrees) from the cloud's +y axis to the north the azimuths
    are given from (the meridian convergence, see :mod:`.north`); ``north`` names that north.

    Returns ``dict(records=[ApplianceRecord], north=..., base_z=..., noise_m=..., seconds=..., candidates=...)``.
    """
    from .detect import detect
    from .mounts import assign_mounts

    res = detect(xyz_local, lattice, widths=widths, noise=noise)
    north = north or (f"grid north of {crs}" if crs else "the cloud's +y axis (not georeferenced)")
    base_z = float(res.get("base_z", lattice.nodes[:, 2].min() if lattice.n_nodes else 0.0))
    rot = _rz(north_rotation_deg)
    records = []
    for f in res["items"]:
        up = rot @ f.axes[0]
        bs = None if f.kind == "omni" else rot @ f.axes[2]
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
                                       points=int(f.points), north=north, source="measured", extra=extra))
    assign_mounts(records, lattice, res["body"])
    records = assign_ids(records)
    return {"records": records, "north": north, "base_z": base_z + float(lattice.offset[2]), "noise_m": res["noise"],
            "candidates": res["candidates"], "seconds": {k: round(v, 3) for k, v in res["seconds"].items()}}


def _rz(deg_clockwise: float) -> np.ndarray:
    """The rotation that turns a vector measured in the cloud's axes into one whose +y is the chosen north."""
    a = math.radians(deg_clockwise)
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
