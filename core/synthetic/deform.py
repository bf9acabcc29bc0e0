"""Known deformations of a synthetic tower, and the truth an inspection should find.

:func:`deform_tower` changes a truth lattice built by :func:`.tower.build_tower`
before its cloud is sampled, in the tower's own frame (base centre at the
origin, axis up; the spec's turn and tilt are undone first and applied again
after):

* **bow** -- the panel ``bow_level`` (0: the lowest, between level joints 0
  and 1) of leg ``bow_leg`` (the generator's leg order) is split into
  :data:`BOW_SEGMENTS` members whose joints follow a parabola rising to
  ``bow_m`` at mid-panel, perpendicular to the leg, outward (turned by
  ``bow_turn_deg`` about the leg, counter-clockwise seen from above);
* **antenna downtilt** -- each panel antenna turns about its horizontal
  width axis through its mount point so that its boresight (the outward
  radial) points ``antenna_downtilt_deg`` below the horizontal (one value
  for all, or one per antenna), its top leaning out;
* **twist** -- every node turns about the axis by ``twist_deg x height /
  tower height`` (counter-clockwise seen from above; items above the top
  turn with the top).

The tilt is the spec's own (``tilt_deg`` towards ``tilt_azimuth_deg``).
:func:`inspection_truth` measures the deformed truth the way the inspection
does (level centres, plumb offsets, twist of the faces) and records the
bow and every panel antenna's centre, azimuth from north (+y) and downtilt:
``meta["inspection_truth"]``, which the truth file's header carries.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..lattice import Lattice

#: members a bowed panel is split into
BOW_SEGMENTS = 10


def _rz(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])


def _deformation(spec) -> dict:
    d = {"twist_deg": float(getattr(spec, "twist_deg", 0.0)), "bow_m": float(getattr(spec, "bow_m", 0.0)),
         "bow_leg": int(getattr(spec, "bow_leg", 0)), "bow_level": int(getattr(spec, "bow_level", 1)),
         "bow_turn_deg": float(getattr(spec, "bow_turn_deg", 0.0))}
    tilt = getattr(spec, "antenna_downtilt_deg", 0.0)
    d["antenna_downtilt_deg"] = [float(v) for v in tilt] if isinstance(tilt, (tuple, list)) else float(tilt)
    return d


def _check(d: dict) -> None:
    tilts = d["antenna_downtilt_deg"] if isinstance(d["antenna_downtilt_deg"], list) else [d["antenna_downtilt_deg"]]
    if not abs(d["twist_deg"]) <= 45:
        raise ParameterError(f"twist_deg must lie within ±45 degrees, got {d['twist_deg']:g}")
    if not 0 <= d["bow_m"] <= 1:
        raise ParameterError(f"bow_m must lie in [0, 1] metres, got {d['bow_m']:g}")
    if not all(abs(t) <= 30 for t in tilts):
        raise ParameterError(f"antenna_downtilt_deg must lie within ±30 degrees, got {d['antenna_downtilt_deg']}")


def is_deformed(spec) -> bool:
    d = _deformation(spec)
    tilt = d["antenna_downtilt_deg"]
    return bool(d["twist_deg"] or d["bow_m"] or (any(tilt) if isinstance(tilt, list) else tilt))


def _corners(spec) -> np.ndarray:
    """(levels + 1, legs, 3) the undeformed leg joints at the level joints, tower frame."""
    from .tower import _section_corners

    zl = spec.level_z()
    out = []
    for j, z in enumerate(zl):
        f = min(j, spec.taper_levels) / spec.taper_levels if spec.taper_levels else 1.0
        size = tuple(spec.base[i] + (spec.top[i] - spec.base[i]) * f for i in range(2))
        c = _section_corners(spec, size)
        out.append(np.c_[c, np.full(len(c), z)])
    return np.array(out)


def _bow(nodes, edges, classes, spec, d):
    """Split the bowed panel into a parabola of members (tower frame); returns the new arrays."""
    corners = _corners(spec)
    j, leg = d["bow_level"], d["bow_leg"]
    if not (0 <= j < spec.n_levels) or not (0 <= leg < spec.n_legs):
        raise ParameterError(f"bow_level must lie in 0..{spec.n_levels - 1} and bow_leg in 0..{spec.n_legs - 1}, "
                             f"got {j} and {leg}")
    A, B = corners[j, leg], corners[j + 1, leg]
    u = (B - A) / np.linalg.norm(B - A)
    rel = nodes - A
    t = rel @ u / np.linalg.norm(B - A)
    on = (np.linalg.norm(rel - np.outer(rel @ u, u), axis=1) < 1e-6) & (t > -1e-9) & (t < 1 + 1e-9)
    out = np.r_[0.5 * (A + B)[:2], 0.0]
    out = _rz(d["bow_turn_deg"]) @ (out / np.linalg.norm(out))
    out = out - (out @ u) * u
    out /= np.linalg.norm(out)
    cls = np.asarray(classes, dtype=object)
    panel = np.flatnonzero((cls == "leg") & on[edges[:, 0]] & on[edges[:, 1]])
    nodes = list(nodes)
    new_edges, new_cls, src = [], [], []
    keep = np.ones(len(edges), dtype=bool)
    for k in panel:
        a, b = edges[k]
        keep[k] = False
        pa, pb = nodes[a], nodes[b]
        ids = [a]
        for s in range(1, BOW_SEGMENTS):
            nodes.append(pa + (pb - pa) * s / BOW_SEGMENTS)
            ids.append(len(nodes) - 1)
        ids.append(b)
        for x, y in zip(ids[:-1], ids[1:]):
            new_edges.append((x, y)); new_cls.append("leg"); src.append(k)
    nodes = np.array(nodes)
    rel = nodes - A
    t = rel @ u / np.linalg.norm(B - A)
    on = (np.linalg.norm(rel - np.outer(rel @ u, u), axis=1) < 1e-6) & (t > 1e-9) & (t < 1 - 1e-9)
    nodes[on] += d["bow_m"] * (4 * t[on] * (1 - t[on]))[:, None] * out
    src_all = np.r_[np.flatnonzero(keep), np.array(src, dtype=np.int64)]
    edges = np.vstack([edges[keep], np.array(new_edges, dtype=np.int64).reshape(-1, 2)])
    classes = [classes[k] for k in np.flatnonzero(keep)] + new_cls
    return nodes, edges, classes, src_all, (A, B, out)


def _downtilt(nodes, edges, items, spec, d):
    """Turn every panel antenna about its width axis (tower frame); returns (nodes, antenna records)."""
    ant = [k for k, it in enumerate(items) if it == "antenna"]
    mounts = {}
    deg = np.bincount(edges.ravel(), minlength=len(nodes))
    for k in ant:
        a, b = edges[k]
        mount, end = (a, b) if deg[a] > 1 else (b, a)
        mounts.setdefault(int(mount), []).append(int(end))
    order = sorted(mounts, key=lambda m: math.atan2(nodes[m][1], nodes[m][0]) % (2 * math.pi))
    tilts = d["antenna_downtilt_deg"]
    if isinstance(tilts, list) and len(tilts) != len(order):
        raise ParameterError(f"antenna_downtilt_deg needs one value or {len(order)} (one per antenna), got {len(tilts)}")
    records = []
    ah = spec.antenna_size[0]
    for i, m in enumerate(order):
        th = math.radians(tilts[i] if isinstance(tilts, list) else tilts)
        c = nodes[m]
        r = np.r_[c[:2] / max(np.linalg.norm(c[:2]), 1e-12), 0.0]
        up = math.sin(th) * r + math.cos(th) * np.array([0.0, 0.0, 1.0])
        for e in mounts[m]:
            nodes[e] = c + (ah / 2) * up * (1 if nodes[e][2] > c[2] else -1)
        records.append({"mount": m, "boresight": math.cos(th) * r - math.sin(th) * np.array([0.0, 0.0, 1.0])})
    return nodes, records


def deform_tower(truth: Lattice, spec) -> Lattice:
    """The truth lattice with the spec's bow, antenna downtilt and twist (see the module doc), and its
    ``meta["inspection_truth"]``; ``truth`` itself (with the truth recorded) when the spec asks for none."""
    from .tower import MEMBER_META_KEYS, _rotation

    d = _deformation(spec)
    _check(d)
    R = _rotation(spec)
    if getattr(spec, "cut_height", None) is not None:  # a partial tower: its levels are not all there
        if is_deformed(spec):
            raise ParameterError("twist, bow and antenna downtilt are not made on a tower cut short (cut_height)")
        return truth
    if not is_deformed(spec):  # the truth as built (not a digit changed), with what an inspection should find
        _, antennas = _downtilt(truth.nodes @ R, truth.edges, truth.meta["member_item"], spec, d)
        for rec in antennas:
            rec["boresight"] = R @ rec["boresight"]
        truth.meta["inspection_truth"] = inspection_truth(truth, spec, antennas, None)
        return truth
    meta = dict(truth.meta)
    nodes = truth.nodes @ R  # back to the tower frame
    edges = truth.edges.copy()
    classes = list(truth.edge_class)
    uh = np.asarray(meta["member_uhint"], dtype=np.float64).reshape(-1, 3) @ R
    bow_info = None
    if d["bow_m"]:
        nodes, edges, classes, src, bow_info = _bow(nodes, edges, classes, spec, d)
        for key in MEMBER_META_KEYS:
            vals = meta[key] if key != "member_uhint" else list(uh)
            meta[key] = [vals[k] for k in src]
        uh = np.asarray(meta["member_uhint"], dtype=np.float64).reshape(-1, 3)
    nodes, antennas = _downtilt(nodes, edges, meta["member_item"], spec, d)
    if d["twist_deg"]:
        H = spec.height
        frac = np.clip(nodes[:, 2] / H, 0.0, 1.0)
        ang = np.radians(d["twist_deg"]) * frac
        c, s = np.cos(ang), np.sin(ang)
        x, y = nodes[:, 0].copy(), nodes[:, 1].copy()
        nodes[:, 0], nodes[:, 1] = c * x - s * y, s * x + c * y
        mid = np.clip(0.5 * (nodes[edges[:, 0], 2] + nodes[edges[:, 1], 2]) / H, 0, 1) * np.radians(d["twist_deg"])
        ux, uy = uh[:, 0].copy(), uh[:, 1].copy()
        uh[:, 0], uh[:, 1] = np.cos(mid) * ux - np.sin(mid) * uy, np.sin(mid) * ux + np.cos(mid) * uy
        top = _rz(d["twist_deg"])
        for rec in antennas:
            rec["boresight"] = top @ rec["boresight"]
        if bow_info is not None:
            A, B, out = bow_info
            f = lambda p: _rz(d["twist_deg"] * min(max(p[2] / H, 0.0), 1.0)) @ p  # noqa: E731
            bow_info = (f(A), f(B), _rz(d["twist_deg"] * min(max(0.5 * (A[2] + B[2]) / H, 0), 1)) @ out)
    meta["member_uhint"] = (uh @ R.T).tolist()
    g_nodes = nodes @ R.T
    if bow_info is not None:
        bow_info = tuple(v @ R.T for v in bow_info)
    for rec in antennas:
        rec["boresight"] = R @ rec["boresight"]
    meta["axis"] = (R @ np.array([0.0, 0.0, 1.0])).tolist()
    meta["deformation"] = d
    from ..lattice import NODE_END, NODE_JOINT, NODE_OTHER
    from .tower import STRUCTURAL_CLASSES

    structural = np.isin(np.array(classes, dtype=object), STRUCTURAL_CLASSES)
    sdeg = np.bincount(edges[structural].ravel(), minlength=len(g_nodes))
    deg = np.bincount(edges.ravel(), minlength=len(g_nodes))
    kind = np.where(sdeg >= 3, NODE_JOINT, np.where(deg == 1, NODE_END, NODE_OTHER)).astype(np.int8)
    out = Lattice(nodes=g_nodes, edges=edges, offset=truth.offset.copy(), node_kind=kind, edge_class=classes, meta=meta)
    out.meta["inspection_truth"] = inspection_truth(out, spec, antennas, bow_info)
    out.validate()
    return out


def _level_nodes(lat: Lattice, spec) -> np.ndarray:
    """(levels + 1, legs) node ids of the leg joints at the level joints (found where the undeformed ones were,
    turned by the twist: the nearest node of the tower frame's corner at each level)."""
    from scipy.spatial import cKDTree

    from .tower import _rotation

    corners = _corners(spec)
    d = _deformation(spec)
    frac = np.clip(corners[..., 2] / spec.height, 0, 1)
    ang = np.radians(d["twist_deg"]) * frac
    x, y = corners[..., 0].copy(), corners[..., 1].copy()
    corners[..., 0], corners[..., 1] = np.cos(ang) * x - np.sin(ang) * y, np.sin(ang) * x + np.cos(ang) * y
    g = corners.reshape(-1, 3) @ _rotation(spec).T
    dist, idx = cKDTree(lat.nodes).query(g)
    return idx.reshape(corners.shape[:2])


def inspection_truth(lat: Lattice, spec, antennas: list | None = None, bow_info=None) -> dict:
    """What an inspection of ``lat`` should find (see the module doc); global coordinates, azimuths from +y."""
    from ..inspection.plumb import azimuth_deg

    ids = _level_nodes(lat, spec)
    pos = lat.nodes[ids] + lat.offset
    centre = pos.mean(axis=1)
    face = np.roll(pos, -1, axis=1)[..., :2] - pos[..., :2]
    ang = np.degrees(np.arctan2(face[..., 1], face[..., 0]))
    twist = (((ang - ang[:1]) + 180) % 360 - 180).mean(axis=1)
    levels = []
    for j in range(len(centre)):
        off = centre[j, :2] - centre[0, :2]
        levels.append({"level": j, "height_m": float(centre[j, 2] - centre[0, 2]), "offset_x_m": float(off[0]),
                       "offset_y_m": float(off[1]), "offset_m": float(np.hypot(*off)), "twist_deg": float(twist[j])})
    d = _deformation(spec)
    truth = {"tilt_deg": float(spec.tilt_deg),
             "tilt_towards_azimuth_deg": float((90.0 - spec.tilt_azimuth_deg) % 360.0) if spec.tilt_deg else None,
             "twist_top_deg": float(twist[-1]), "twist_applied_deg": d["twist_deg"], "levels": levels}
    if bow_info is not None:
        A, B, out = bow_info
        truth["bow"] = {"bow_m": d["bow_m"], "leg": d["bow_leg"], "level": d["bow_level"],
                        "from": (A + lat.offset).tolist(), "to": (B + lat.offset).tolist(),
                        "direction": out.tolist(), "azimuth_deg": float(azimuth_deg(out[0], out[1]))}
    items = []
    for rec in antennas or []:
        n = rec["boresight"]
        c = lat.nodes[rec["mount"]] + lat.offset
        items.append({"kind": "panel", "x": float(c[0]), "y": float(c[1]), "z": float(c[2]),
                      "mount_height_m": float(c[2] - centre[0, 2]), "azimuth_deg": float(azimuth_deg(n[0], n[1])),
                      "downtilt_deg": float(np.degrees(-np.arcsin(np.clip(n[2], -1, 1)))),
                      "length_m": spec.antenna_size[0], "width_m": spec.antenna_size[1],
                      "depth_m": spec.antenna_size[2]})
    truth["antennas"] = items
    return truth


# ------------------------------------------------------------------ changes between two surveys
#
# A later survey of the same tower is generated from a changed copy of the earlier truth:
# :func:`plant_changes` applies a list of changes and records them (``meta["planted_changes"]``, global
# frame) for the comparison's tests and benchmark (towerskel.core.compare).  Members are named by their
# index in the truth's edges (:func:`find_member` picks one by class and length); appliances by their id in
# ``meta["appliances"]`` (the records of :mod:`.appliances`, whose bodies the sampled cloud follows).
#
# * ``{"kind": "bow", "member": k, "rise_m": 0.02, "turn_deg": 0}`` -- member ``k`` split into
#   :data:`BOW_SEGMENTS` members along a parabola rising to ``rise_m`` at mid-member, perpendicular to it,
#   outward from the tower's axis (turned by ``turn_deg`` about the member);
# * ``{"kind": "missing", "member": k}`` -- member ``k`` taken out (the cloud then shows no points there);
# * ``{"kind": "move", "appliance": id, "delta": (dx, dy, dz)}`` -- an appliance moved (m, global axes);
# * ``{"kind": "turn", "appliance": id, "azimuth_deg": a, "tilt_deg": t}`` -- re-aimed / re-tilted;
# * ``{"kind": "add", "record": ApplianceRecord or its dict}`` -- an appliance added (global frame);
# * ``{"kind": "remove", "appliance": id}`` -- an appliance taken away.

PLANTED_KINDS = ("bow", "missing", "move", "turn", "add", "remove")


def find_member(truth: Lattice, cls: str, length_m: float | None = None, z_m: float | None = None) -> int:
    """The index of a member of class ``cls`` of ``truth``: the one whose length is nearest ``length_m``
    (and, among equals, whose mid-point height above the lowest node is nearest ``z_m``)."""
    classes = np.asarray(truth.edge_class, dtype=object)
    cand = np.flatnonzero(classes == cls)
    if len(cand) == 0:
        raise ParameterError(f"the tower has no member of class {cls!r}")
    L = truth.edge_lengths()[cand]
    z = 0.5 * (truth.nodes[truth.edges[cand, 0], 2] + truth.nodes[truth.edges[cand, 1], 2]) - truth.nodes[:, 2].min()
    cost = (np.abs(L - length_m) if length_m is not None else 0.0) * 1000.0 + \
           (np.abs(z - z_m) if z_m is not None else 0.0)
    return int(cand[np.argmin(cost + 1e-9 * np.arange(len(cand)))])


def _member_meta(truth: Lattice, keep: np.ndarray, extra_src: list) -> dict:
    """The truth's meta with its per-member lists taken for the edges ``keep`` then ``extra_src``."""
    from .tower import MEMBER_META_KEYS

    meta = dict(truth.meta)
    src = list(np.flatnonzero(keep)) + list(extra_src)
    for key in MEMBER_META_KEYS:
        if key in meta and len(meta[key]) == truth.n_edges:
            meta[key] = [meta[key][k] for k in src]
    return meta


def _node_kinds(nodes, edges, classes) -> np.ndarray:
    from ..lattice import NODE_END, NODE_JOINT, NODE_OTHER
    from .tower import STRUCTURAL_CLASSES

    structural = np.isin(np.array(classes, dtype=object), STRUCTURAL_CLASSES)
    sdeg = np.bincount(edges[structural].ravel(), minlength=len(nodes))
    deg = np.bincount(edges.ravel(), minlength=len(nodes))
    return np.where(sdeg >= 3, NODE_JOINT, np.where(deg == 1, NODE_END, NODE_OTHER)).astype(np.int8)


def _check_member(truth: Lattice, k) -> int:
    if isinstance(k, bool) or int(k) != k or not 0 <= int(k) < truth.n_edges:
        raise ParameterError(f"member must be an edge index 0-{truth.n_edges - 1} of the truth, got {k!r}")
    return int(k)


def _bow_direction(truth: Lattice, k: int, turn_deg: float) -> np.ndarray:
    a, b = truth.nodes[truth.edges[k]]
    u = (b - a) / np.linalg.norm(b - a)
    axis = np.asarray(truth.meta.get("axis", (0.0, 0.0, 1.0)), dtype=np.float64)
    mid = 0.5 * (a + b)
    out = mid - (mid @ axis) * axis  # from the tower's axis (the base centre is the local origin)
    out = out - (out @ u) * u
    if np.linalg.norm(out) < 1e-6:  # a member through the axis (a plan brace): bow it upward
        out = axis - (axis @ u) * u
    out /= np.linalg.norm(out)
    th = math.radians(turn_deg)
    return math.cos(th) * out + math.sin(th) * np.cross(u, out)


def _plant_bow(truth: Lattice, k: int, rise: float, turn_deg: float) -> tuple[Lattice, dict]:
    if not 0 < rise <= 1:
        raise ParameterError(f"a planted bow's rise must lie in (0, 1] m, got {rise:g}")
    a, b = (int(v) for v in truth.edges[k])
    out = _bow_direction(truth, k, turn_deg)
    pa, pb = truth.nodes[a], truth.nodes[b]
    t = np.arange(1, BOW_SEGMENTS) / BOW_SEGMENTS
    inner = pa + np.outer(t, pb - pa) + rise * (4 * t * (1 - t))[:, None] * out
    nodes = np.vstack([truth.nodes, inner])
    ids = [a] + list(range(truth.n_nodes, truth.n_nodes + len(inner))) + [b]
    keep = np.ones(truth.n_edges, dtype=bool)
    keep[k] = False
    new = np.array(list(zip(ids[:-1], ids[1:])), dtype=np.int64)
    edges = np.vstack([truth.edges[keep], new])
    classes = [c for c, kk in zip(truth.edge_class, keep) if kk] + [truth.edge_class[k]] * len(new)
    meta = _member_meta(truth, keep, [k] * len(new))
    lat = Lattice(nodes, edges, offset=truth.offset.copy(), node_kind=_node_kinds(nodes, edges, classes),
                  edge_class=classes, meta=meta)
    rec = {"kind": "bow", "class": truth.edge_class[k], "rise_m": float(rise), "length_m": float(np.linalg.norm(pb - pa)),
           "from": (pa + truth.offset).tolist(), "to": (pb + truth.offset).tolist(), "direction": out.tolist()}
    return lat, rec


def _plant_missing(truth: Lattice, k: int) -> tuple[Lattice, dict]:
    keep = np.ones(truth.n_edges, dtype=bool)
    keep[k] = False
    a, b = truth.nodes[truth.edges[k]]
    edges = truth.edges[keep]
    classes = [c for c, kk in zip(truth.edge_class, keep) if kk]
    lat = Lattice(truth.nodes.copy(), edges, offset=truth.offset.copy(),
                  node_kind=_node_kinds(truth.nodes, edges, classes), edge_class=classes,
                  meta=_member_meta(truth, keep, []))
    rec = {"kind": "missing", "class": truth.edge_class[k], "length_m": float(np.linalg.norm(b - a)),
           "from": (a + truth.offset).tolist(), "to": (b + truth.offset).tolist()}
    return lat, rec


def plant_changes(truth: Lattice, changes) -> Lattice:
    """A copy of ``truth`` with ``changes`` made (see the section's comment); ``meta["planted_changes"]``
    lists what was made, in the global frame.  Member indices refer to ``truth`` as given (they are applied
    from the highest index down, so one change does not renumber another's member)."""
    from . import appliances as app

    changes = [dict(c) for c in changes]
    for c in changes:
        if c.get("kind") not in PLANTED_KINDS:
            raise ParameterError(f"unknown planted change {c.get('kind')!r}; choose from {', '.join(PLANTED_KINDS)}")
    lat = Lattice(truth.nodes.copy(), truth.edges.copy(), offset=truth.offset.copy(), node_kind=truth.node_kind.copy(),
                  edge_class=list(truth.edge_class), meta=dict(truth.meta))
    if "appliances" in lat.meta:
        lat.meta["appliances"] = [dict(d) for d in lat.meta["appliances"]]
    records = list(lat.meta.get("planted_changes", []))
    member_changes = [c for c in changes if c["kind"] in ("bow", "missing")]
    for c in member_changes:
        c["member"] = _check_member(truth, c.get("member"))
    if len({c["member"] for c in member_changes}) < len(member_changes):
        raise ParameterError("two planted changes name the same member")
    for c in sorted(member_changes, key=lambda c: -c["member"]):
        if c["kind"] == "bow":
            lat, rec = _plant_bow(lat, c["member"], float(c.get("rise_m", 0.02)), float(c.get("turn_deg", 0.0)))
        else:
            lat, rec = _plant_missing(lat, c["member"])
        rec["member"] = c["member"]
        records.append(rec)
    for c in changes:
        if c["kind"] in ("bow", "missing"):
            continue
        if c["kind"] != "add" and "appliances" not in lat.meta:
            lat.meta["appliances"] = [r.to_dict() for r in app.appliance_records(lat)]
        if c["kind"] == "move":
            before = _appliance(lat, c["appliance"])
            app.move_appliance(lat, c["appliance"], c["delta"])
            records.append({"kind": "move", "appliance": c["appliance"], "type": before["type"],
                            "delta": [float(v) for v in c["delta"]], "from": list(before["centre"]),
                            "to": list(_appliance(lat, c["appliance"])["centre"])})
        elif c["kind"] == "turn":
            before = _appliance(lat, c["appliance"])
            app.turn_appliance(lat, c["appliance"], float(c.get("azimuth_deg", 0.0)), float(c.get("tilt_deg", 0.0)))
            after = _appliance(lat, c["appliance"])
            records.append({"kind": "turn", "appliance": c["appliance"], "type": before["type"],
                            "azimuth_deg": float(c.get("azimuth_deg", 0.0)), "tilt_deg": float(c.get("tilt_deg", 0.0)),
                            "at": list(after["centre"]), "azimuth_before_deg": before.get("azimuth_deg"),
                            "azimuth_after_deg": after.get("azimuth_deg"), "tilt_before_deg": before.get("tilt_deg"),
                            "tilt_after_deg": after.get("tilt_deg")})
        elif c["kind"] == "add":
            from ..inventory.record import ApplianceRecord

            rec = c["record"] if isinstance(c["record"], ApplianceRecord) else ApplianceRecord.from_dict(c["record"])
            if "appliances" not in lat.meta:
                lat.meta["appliances"] = [r.to_dict() for r in app.appliance_records(lat)]
            ident = app.add_appliance(lat, rec)
            records.append({"kind": "add", "appliance": ident, "type": rec.type, "at": list(rec.centre)})
        else:
            before = _appliance(lat, c["appliance"])
            app.remove_appliance(lat, c["appliance"])
            records.append({"kind": "remove", "appliance": c["appliance"], "type": before["type"],
                            "at": list(before["centre"])})
    lat.meta["planted_changes"] = records
    lat.validate()
    return lat


def _appliance(truth: Lattice, ident: str) -> dict:
    for d in truth.meta.get("appliances", []):
        if d.get("id") == ident:
            return d
    raise ParameterError(f"no appliance {ident!r} in the truth")
