"""``inspect_tower``: every measure of the inspection from one classified lattice (and its cloud).

The result is one JSON-ready dict (the report's numbers; the HTML report
draws it):

``frame``        the vertical, the north, the base, the legs and levels found;
``plumb``        plumb and twist per level (:mod:`.plumb`), or why not;
``straightness`` bow per leg and panel (:mod:`.straightness`), or why not;
``members``      the member table and totals per class (:mod:`.members`);
``antennas``     the appliances found, as the antenna table (:mod:`.antennas`), or why not;
``appliances``   the appliance inventory (:mod:`towerskel.core.inventory`): records, north, counts, and the
                 contract check when a contract is given;
``limits``       the standard's tolerances used, with their sources;
``seconds``      time per step.
"""

from __future__ import annotations

import time

import numpy as np

from ..lattice import Lattice
from .antennas import find_antennas
from .legs import find_legs
from .limits import Limits
from .members import member_table
from .panels import fit_leg_panels
from .plumb import measure_levels
from .straightness import measure_straightness
from .support import measure_support


def _plumb_from_north(plumb: dict, lattice: Lattice, crs, appliances: dict) -> str:
    """Turn the plumb offsets' and the lean's azimuths to the north the appliances' are read from (true north
    with a CRS: the grid azimuth less the north's own azimuth), so one report has one north; returns its name."""
    if appliances.get("measured") and appliances.get("north_offset_deg") is not None:
        name, offset = appliances.get("north", ""), float(appliances["north_offset_deg"])
    else:
        from ..inventory.north import north_of

        c = lattice.nodes.mean(axis=0) + lattice.offset if lattice.n_nodes else np.zeros(3)
        north = north_of(crs, float(c[0]), float(c[1]))
        name, offset = north.name, north.offset_deg
    if not offset:
        return name
    for part in (plumb, plumb.get("model") or {}):
        for row in list(part.get("levels") or ()) + ([part["top"]] if part.get("top") else []):
            if row.get("offset_azimuth_deg") is not None:
                row["offset_azimuth_deg"] = (row["offset_azimuth_deg"] - offset) % 360.0
        lean = part.get("lean") or {}
        if lean.get("towards_azimuth_deg") is not None:
            lean["towards_azimuth_deg"] = (lean["towards_azimuth_deg"] - offset) % 360.0
    return name


def _cloud_xyz(cloud, lattice: Lattice):
    if cloud is None or len(cloud) == 0:
        return None
    return cloud.xyz_at(lattice.offset)


def inspect_tower(lattice: Lattice, cloud=None, limits: Limits | None = None, crs: str | None = None,
                  contract=None, inventory: bool = True) -> dict:
    """Measure ``lattice`` (a classified lattice, e.g. the clean one) with ``cloud`` (a PointCloud, or None).

    ``crs``: the coordinate system the azimuths are read in (default: the cloud's, else the lattice's meta);
    ``contract``: a contract CSV (or its declarations) the appliances are checked against; ``inventory``
    False leaves the appliances out.
    """
    limits = limits or Limits()
    seconds = {}
    t0 = time.perf_counter()

    def tick(name):
        nonlocal t0
        seconds[name] = round(time.perf_counter() - t0, 3)
        t0 = time.perf_counter()

    xyz = _cloud_xyz(cloud, lattice)
    crs = crs or (getattr(cloud, "crs", None) if cloud is not None else None) or (lattice.meta or {}).get("crs")
    legs = find_legs(lattice)
    fits = fit_leg_panels(lattice, legs, xyz) if legs.ok else None
    tick("legs_and_panels")
    plumb = measure_levels(lattice, legs, fits, limits)
    straight = measure_straightness(lattice, legs, fits)
    tick("plumb_twist_bow")
    support = measure_support(lattice, xyz) if xyz is not None else None
    members = member_table(lattice, support)
    tick("members")
    if legs.ok:
        centres = legs.level_points.mean(axis=1)
        # unmeasured, the lowest level found may stand far above the legs' feet (the AHN pylon: levels at 23.1 and
        # 26.6 m only, its legs down to 6.07 m): the base the heights are from is then the feet of the leg members,
        # as the job's inventory takes it, not a cross-arm nor a level a few centimetres above the feet
        base_z = float(plumb["levels"][0]["z_m"] - lattice.offset[2]) if plumb.get("measured") else float(centres[0, 2])
        foot = _leg_foot(lattice, legs)
        if not plumb.get("measured"):
            base_z = foot

        def axis_xy(z):
            return np.array([np.interp(z, centres[:, 2], centres[:, 0]), np.interp(z, centres[:, 2], centres[:, 1])])
    else:  # legs found but no level they share (a pylon's leg the lattice broke): their foot all the same
        lowest = float(lattice.nodes[:, 2].min()) if lattice.n_nodes else 0.0
        base_z = _leg_foot(lattice, legs) if legs.n_legs else lowest
        mid = lattice.nodes[:, :2].mean(axis=0) if lattice.n_nodes else np.zeros(2)

        def axis_xy(z):
            return mid
    appliances, antennas = find_antennas(lattice, xyz, base_z, crs, contract, inventory)
    tick("appliances")
    north = _plumb_from_north(plumb, lattice, crs, appliances)
    frame = {"vertical": "+z of the cloud", "north": antennas["azimuth_from"] or north, "crs": crs,
             "base_z_m": base_z + float(lattice.offset[2]), "legs": legs.n_legs,
             "levels": int(len(legs.levels)) if legs.ok else 0, "legs_note": legs.reason,
             "leg_tracks_joined": legs.joined, "leg_tracks_left_out": legs.left_out,
             "cloud_points": int(len(xyz)) if xyz is not None else 0, "offset": lattice.offset.tolist()}
    return {"frame": frame, "plumb": plumb, "straightness": straight, "members": members, "antennas": antennas,
            "appliances": appliances, "limits": limits.as_dict(), "seconds": seconds}


def _leg_foot(lattice, legs) -> float:
    """The lowest point of the lattice's leg members (local z), as the inventory's tower body takes its base
    (``inventory.body.TowerBody.z0``), so both reports measure heights from one base; the legs found here
    when no beam is classed a leg."""
    cls = np.array([c or "" for c in lattice.edge_class], dtype=object)
    leg = np.flatnonzero(cls == "leg")
    if len(leg):
        return float(lattice.nodes[lattice.edges[leg].ravel(), 2].min())
    return float(legs.span(lattice.nodes)[0])

