"""Appliances on a synthetic tower: panel antennas, radio units, dishes, omni antennas, their mounts, the truth.

A *layout* (:data:`LAYOUTS`, ``TowerSpec.appliances``; drawn from
``TowerSpec.appliance_seed``) places, per **operator**, panel antennas in
sectors at its own height on its own kind of mount, remote radio units (RRU)
behind or below some panels, microwave dishes on pipe mounts beside the legs,
omni antennas on side arms, and a cable tray up the tower:

* **T-arm**: a horizontal arm from a face centre (or a leg) out to a
  horizontal T-bar that carries vertical pipes, one panel on the front of
  each pipe (adjacent panels of a sector :data:`PANEL_GAP_M` apart, edge to
  edge: 0.4-0.6 m centre to centre for 0.3 m panels);
* **platform**: a ring of beams around the section with radial beams, a
  handrail (posts, mid and top rails) and pipes clamped to the ring and the
  top rail, the panels above the handrail;
* **pole**: arms from the antenna pole on the tower's axis to short T-bars;
* **side-arm**: an arm from a leg with an omni antenna clamped at its end;
* **leg**: two stubs from a leg to a vertical pipe carrying a dish, aimed
  within 30-60 degrees of the leg's outward direction.

Mount bars (pipes, arms, T-bars, clamps, brackets, platform beams, handrails,
the cable tray's rails and rungs) are members of class ``other`` of the truth
lattice (``member_item`` says which), sampled as every member is.  The
appliances' bodies are surfaces (:class:`Shells`): a panel or a radio unit a
box (six faces), an omni a capped cylinder, an open dish a paraboloid bowl
with its feed horn on three struts, a dish with a radome a shroud and a flat
front cover over its bowl.  :func:`.sampling.sample_cloud` samples them with
the tower's density field, noise and stray matches, and an occlusion patch
on a share (``gap_fraction``) of the items.

The truth is ``truth.meta["appliances"]``: one :class:`~..inventory.record.ApplianceRecord`
dict per item in the truth's global frame (see the record's doc for the
conventions: RAD centre, boresight, azimuth from +y, downtilt positive down),
with ``operator``, ``mount`` and ``mount_ref``; a dish's ``extra`` says
``radome`` and its focal length.  Panels of the tower's own arms (the
default tower's three) are listed too (``extra["sampled_as"] = "member"``).
:func:`write_appliance_truth` writes it beside the cloud
(``NAME_appliances.json``).  The cloud follows the records: move, re-aim,
drop or add one (:func:`move_appliance`, :func:`turn_appliance`,
:func:`add_appliance`, :func:`remove_appliance`) and sample again.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError

#: Layouts a tower can carry (``TowerSpec.appliances``); "" carries none beyond the spec's own arms.
LAYOUTS = ("busy", "random", "light")
LAYOUT_NOTES = {
    "busy": "a busy telecom tower: 4 operators, 27 panels, 13 radio units, 8 dishes, 5 omni antennas",
    "random": "1-4 operators on T-arms, a platform or the pole, radio units, 0-8 dishes, 0-5 omni antennas",
    "light": "one operator: 3 panels on T-arms, 3 radio units, 1 dish, 1 omni antenna",
}
#: Panel antennas (length, width, depth), metres: the sizes of common macro panels.
PANEL_SIZES = ((1.0, 0.26, 0.10), (1.3, 0.26, 0.12), (1.4, 0.30, 0.10), (1.9, 0.30, 0.13), (2.0, 0.35, 0.15),
               (2.6, 0.45, 0.18))
#: Remote radio units (length, width, depth), metres.
RRU_SIZES = ((0.40, 0.30, 0.13), (0.45, 0.27, 0.12), (0.50, 0.32, 0.16), (0.60, 0.35, 0.20), (0.70, 0.40, 0.22))
#: Microwave dish diameters, metres (1, 2, 3, 4 and 6 ft).
DISH_DIAMETERS = (0.3, 0.6, 0.9, 1.2, 1.8)
#: Omni antennas: diameter and length ranges, metres.
OMNI_DIAMETER = (0.06, 0.16)
OMNI_LENGTH = (1.0, 3.0)
#: Gap between adjacent panels of a sector, edge to edge (m).
PANEL_GAP_M = (0.10, 0.30)
#: Pipe mounts: outer diameters (m), 2" to 3.5" pipe.
PIPE_DIAMETERS = (0.060, 0.076, 0.089)
#: Clearance kept between the boxes of different mount groups (m).
CLEARANCE_M = 0.25

# ------------------------------------------------------------------ geometry helpers


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / max(float(np.linalg.norm(v)), 1e-12)


def _horizontal(az_rad: float) -> np.ndarray:
    """The horizontal unit vector at ``az_rad`` counter-clockwise from +x."""
    return np.array([math.cos(az_rad), math.sin(az_rad), 0.0])


def _turn(v: np.ndarray, deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([math.cos(a) * v[0] - math.sin(a) * v[1], math.sin(a) * v[0] + math.cos(a) * v[1], v[2]])


def _tilted(d: np.ndarray, tilt_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(boresight, up) of a body facing the horizontal ``d``, turned ``tilt_deg`` down (top leaning out)."""
    t = math.radians(tilt_deg)
    z = np.array([0.0, 0.0, 1.0])
    return math.cos(t) * d - math.sin(t) * z, math.cos(t) * z + math.sin(t) * d


@dataclass
class Bar:
    """A mount member: from ``a`` to ``b`` (tower frame), its section, and what it is."""

    a: np.ndarray
    b: np.ndarray
    width: float
    profile: str
    item: str
    depth: float | None = None
    uhint: np.ndarray | None = None


@dataclass
class Plan:
    """A layout in the tower's frame (base centre at the origin, axis up, before the spec's turn and tilt)."""

    records: list = field(default_factory=list)  # ApplianceRecord, tower frame (local)
    bars: list = field(default_factory=list)  # Bar
    operators: list = field(default_factory=list)  # dicts: name, mount, height, sectors


class _Layout:
    """Places mount groups on the tower of ``spec`` (tower frame), refusing groups that collide."""

    def __init__(self, spec, rng: np.random.Generator):
        from .tower import _section_corners

        self.spec, self.rng = spec, rng
        self.zl = spec.level_z()
        sizes = []
        for j in range(spec.n_levels + 1):
            f = min(j, spec.taper_levels) / spec.taper_levels if spec.taper_levels else 1.0
            sizes.append(tuple(spec.base[i] + (spec.top[i] - spec.base[i]) * f for i in range(2)))
        self.corner_z = np.stack([_section_corners(spec, s) for s in sizes])  # (levels + 1, legs, 2)
        self.plan = Plan()
        self.boxes: list[tuple[np.ndarray, np.ndarray]] = []  # AABBs of the accepted groups' bodies
        self.n_legs = spec.n_legs

    # --- the tower's section
    def corners(self, z: float) -> np.ndarray:
        z = float(np.clip(z, 0.0, self.zl[-1]))
        return np.stack([[np.interp(z, self.zl, self.corner_z[:, i, k]) for k in range(2)]
                         for i in range(self.n_legs)])

    def face(self, f: int, z: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(centre point, outward normal, tangent) of face ``f`` at height ``z`` (3-D, horizontal)."""
        c = self.corners(z)
        a, b = c[f], c[(f + 1) % self.n_legs]
        t = _unit(np.r_[b - a, 0.0])
        n = np.array([t[1], -t[0], 0.0])
        mid = np.r_[0.5 * (a + b), z]
        if n[:2] @ mid[:2] < 0:
            n = -n
        return mid, n, t

    def leg(self, i: int, z: float) -> tuple[np.ndarray, np.ndarray]:
        """(leg point, outward unit along the corner's bisector) at height ``z``."""
        c = self.corners(z)
        p = np.r_[c[i], z]
        return p, _unit(np.r_[c[i], 0.0])

    def inside(self, p: np.ndarray, margin: float = 0.15) -> bool:
        """Whether point ``p`` lies within the section at its height grown by ``margin`` (never above the top)."""
        if p[2] > self.zl[-1] + 0.05:
            return False
        c = self.corners(p[2])
        for f in range(self.n_legs):
            a, b = c[f], c[(f + 1) % self.n_legs]
            t = _unit(b - a)
            n = np.array([t[1], -t[0]])
            if n @ (0.5 * (a + b)) < 0:
                n = -n
            if (p[:2] - a) @ n > margin:
                return False
        return True

    # --- groups: bodies and bars collected, then accepted or refused together
    def try_group(self, build) -> bool:
        """Run ``build(group)``; keep its records and bars when its bodies clear the tower and earlier groups."""
        g = Plan()
        build(g)
        boxes = [_aabb(r) for r in g.records]
        for lo, hi in boxes:
            for plo, phi in self.boxes:
                if np.all(lo - CLEARANCE_M < phi) and np.all(hi + CLEARANCE_M > plo):
                    return False
        for r in g.records:
            corners = _box_corners(r)
            if any(self.inside(q, 0.05) for q in corners) or float(corners[:, 2].min()) < 1.0:
                return False
        self.boxes += boxes
        self.plan.records += g.records
        self.plan.bars += g.bars
        return True


def _aabb(r) -> tuple[np.ndarray, np.ndarray]:
    q = _box_corners(r)
    return q.min(axis=0), q.max(axis=0)


def _box_corners(r) -> np.ndarray:
    """The 8 corners of a record's outer box (a dish: its disc's box)."""
    ax = r.axes()
    h = 0.5 * np.array(r.size)
    c = np.asarray(r.centre)
    if r.type == "dish":  # the centre is the front face's: the body lies behind it
        c = c - ax[2] * h[2]
    s = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=np.float64)
    return c + (s * h) @ ax


def _record(kind, centre, size, up, boresight, operator, mount, mount_ref, **extra):
    from ..inventory.record import ApplianceRecord

    return ApplianceRecord(type=kind, centre=tuple(np.asarray(centre, float)), length_m=size[0], width_m=size[1],
                           depth_m=size[2], up=tuple(up), boresight=None if boresight is None else tuple(boresight),
                           mount=mount, mount_ref=mount_ref, operator=operator, source="truth", extra=dict(extra))


# ------------------------------------------------------------------ the mount groups


def _pipe_with_bodies(g: Plan, rng, foot: np.ndarray, d: np.ndarray, z_panel: float, panel, tilt: float,
                      rru: str, rru_size, pipe_d: float, operator: str, mount: str, ref: str,
                      z_hold: tuple[float, ...]) -> np.ndarray:
    """A vertical pipe at plan point ``foot`` with a panel on its front (facing ``d``), and a radio unit
    behind it, below it or none (``rru``); the pipe reaches every height in ``z_hold`` (where it is
    clamped). Returns the pipe's axis point at ``z_hold[0]``."""
    L, W, D = panel
    r = pipe_d / 2
    bracket = float(rng.uniform(0.05, 0.10))
    b, up = _tilted(d, tilt)
    centre = np.r_[foot[:2], z_panel] + d * (r + bracket + D / 2)
    g.records.append(_record("panel", centre, panel, up, b, operator, mount, ref))
    lo, hi = z_panel - L / 2 - 0.15, z_panel + L / 2 + 0.15
    for s in (-0.35, 0.35):  # brackets from the pipe to the panel's back
        back = centre - b * (D / 2) + up * (s * L)
        g.bars.append(Bar(np.r_[foot[:2], back[2]], back, 0.04, "box", "bracket"))
    if rru == "behind":
        Lr, Wr, Dr = rru_size
        zr = z_panel + L / 2 - Lr / 2 - 0.05
        c = np.r_[foot[:2], zr] - d * (r + 0.03 + Dr / 2)
        g.records.append(_record("rru", c, rru_size, (0, 0, 1), d, operator, mount, ref + ", behind its panel"))
        g.bars.append(Bar(np.r_[foot[:2], zr], c + d * (Dr / 2), 0.04, "box", "bracket"))
    elif rru == "below":
        Lr, Wr, Dr = rru_size
        zr = z_panel - L / 2 - float(rng.uniform(0.12, 0.30)) - Lr / 2
        c = np.r_[foot[:2], zr] + d * (r + 0.03 + Dr / 2)
        g.records.append(_record("rru", c, rru_size, (0, 0, 1), d, operator, mount, ref + ", below its panel"))
        g.bars.append(Bar(np.r_[foot[:2], zr], c - d * (Dr / 2), 0.04, "box", "bracket"))
        lo = min(lo, zr - Lr / 2 - 0.1)
    lo = min([lo] + [z - 0.1 for z in z_hold])
    hi = max([hi] + [z + 0.1 for z in z_hold])
    g.bars.append(Bar(np.r_[foot[:2], lo], np.r_[foot[:2], hi], pipe_d, "round", "pipe"))
    return np.r_[foot[:2], z_hold[0]]


def _sector_panels(g: Plan, rng, start: np.ndarray, out: np.ndarray, tang: np.ndarray, z: float, arm_len: float,
                   n_panels: int, panel, tilt: float, rru_plan: list, rru_size, operator: str, mount: str,
                   ref: str, az_dev: float) -> None:
    """An arm from ``start`` along ``out`` to a T-bar along ``tang`` at height ``z`` carrying ``n_panels`` pipes."""
    L, W, D = panel
    pipe_d = float(rng.choice(PIPE_DIAMETERS))
    gap = float(rng.uniform(*PANEL_GAP_M))
    pitch = W + gap
    end = start + out * arm_len
    g.bars.append(Bar(start, end, 0.08, "box", "t_arm", uhint=np.array([0.0, 0.0, 1.0])))
    half = 0.5 * pitch * (n_panels - 1) + 0.25
    if n_panels > 1:
        g.bars.append(Bar(end - tang * half, end + tang * half, 0.076, "round", "t_bar"))
    d = _turn(out, az_dev)
    z_panel = z + 0.25 + L / 2 - 0.35 * L  # the T-bar at the lower bracket's height, a little above
    for i in range(n_panels):
        s = (i - 0.5 * (n_panels - 1)) * pitch
        on_bar = end + tang * s
        foot = on_bar + out * (0.5 * 0.076 + pipe_d / 2 + 0.01)
        _pipe_with_bodies(g, rng, foot, d, z_panel, panel, tilt, rru_plan[i], rru_size, pipe_d, operator, mount,
                          f"{ref}, pipe {i + 1}", (z,))
        g.bars.append(Bar(on_bar, np.r_[foot[:2], z], 0.04, "box", "clamp"))


def _rru_plan(rng, n: int, scheme: str, panel, want: int | None = None) -> list:
    """Which panels of a sector get a radio unit behind / below (``scheme``: none, behind, below, mixed)."""
    if scheme == "none":
        return ["none"] * n
    k = want if want is not None else int(rng.integers(1, n + 1))
    k = min(k, n)
    chosen = set(rng.choice(n, k, replace=False).tolist())
    plan = []
    for i in range(n):
        if i not in chosen:
            plan.append("none")
        elif scheme == "mixed":
            plan.append(str(rng.choice(["behind", "below"])))
        else:
            plan.append(scheme)
    return plan


def _pick_rru(rng, panel, where: list) -> tuple:
    """A radio unit size that fits behind the panel (above its T-bar) when one goes behind."""
    L = panel[0]
    sizes = [s for s in RRU_SIZES if "behind" not in where or s[0] <= L / 2 + 0.05]
    return sizes[int(rng.integers(len(sizes)))]


def _tarm_operator(lay: _Layout, name: str, z: float, sectors: list, n_panels: list, scheme: str,
                   rru_counts: list | None, on_corners: bool) -> bool:
    """An operator's sectors on T-arms at height ``z`` (from face centres, or from legs)."""
    rng = lay.rng
    panel = PANEL_SIZES[int(rng.integers(len(PANEL_SIZES)))]
    tilt = round(float(rng.uniform(0.0, 8.0)), 1)
    arm_len = float(rng.uniform(1.0, 1.5))

    def build(g):
        for k, s in enumerate(sectors):
            if on_corners:
                start, out = lay.leg(s, z)
                tang = np.array([-out[1], out[0], 0.0])
                where = f"T-arm on leg {s} at {z:.1f} m"
            else:
                start, out, tang = lay.face(s, z)
                where = f"T-arm on face {s} at {z:.1f} m"
            plan = _rru_plan(rng, n_panels[k], scheme, panel, None if rru_counts is None else rru_counts[k])
            size = _pick_rru(rng, panel, plan)
            _sector_panels(g, rng, start, out, tang, z, arm_len, n_panels[k], panel, tilt + float(rng.uniform(-1, 1)),
                           plan, size, name, "t-arm", where, float(rng.uniform(-8, 8)))

    ok = lay.try_group(build)
    if ok:
        lay.plan.operators.append({"operator": name, "mount": "t-arm", "height_m": z, "sectors": len(sectors)})
    return ok


def _pole_operator(lay: _Layout, name: str, z: float, n_sectors: int, n_panels: list, scheme: str,
                   rru_counts: list | None) -> bool:
    """An operator's sectors on short arms from the antenna pole (tower axis) at height ``z``."""
    rng = lay.rng
    panel = PANEL_SIZES[int(rng.integers(0, 4))]  # the smaller panels up the pole
    tilt = round(float(rng.uniform(0.0, 6.0)), 1)
    az0 = float(rng.uniform(0, 360))
    arm_len = float(rng.uniform(0.7, 1.0))

    def build(g):
        for k in range(n_sectors):
            out = _horizontal(math.radians(az0 + 360.0 * k / n_sectors))
            tang = np.array([-out[1], out[0], 0.0])
            start = np.array([0.0, 0.0, z]) + out * (lay.spec.pole_width / 2)
            plan = _rru_plan(rng, n_panels[k], scheme, panel, None if rru_counts is None else rru_counts[k])
            size = _pick_rru(rng, panel, plan)
            _sector_panels(g, rng, start, out, tang, z, arm_len, n_panels[k], panel, tilt + float(rng.uniform(-1, 1)),
                           plan, size, name, "pole", f"arm {k + 1} of the pole at {z:.1f} m", float(rng.uniform(-5, 5)))

    ok = lay.try_group(build)
    if ok:
        lay.plan.operators.append({"operator": name, "mount": "pole", "height_m": z, "sectors": n_sectors})
    return ok


def _platform_operator(lay: _Layout, name: str, z: float, faces: list, n_panels: list, scheme: str,
                       rru_counts: list | None) -> bool:
    """A platform with a handrail around the section at height ``z``; the operator's pipes on its edges."""
    rng = lay.rng
    spec = lay.spec
    c = lay.corners(z)
    n = lay.n_legs
    off = float(rng.uniform(0.9, 1.2))
    normals = []
    for f in range(n):
        _, nf, _ = lay.face(f, z)
        normals.append(nf)
    ring = []
    for i in range(n):
        n0, n1 = normals[i - 1], normals[i]
        ring.append(np.r_[c[i], z] + off * (n0 + n1) / (1.0 + n0 @ n1))
    panel = PANEL_SIZES[int(rng.integers(len(PANEL_SIZES)))]
    tilt = round(float(rng.uniform(0.0, 8.0)), 1)
    rail = 1.1

    def build(g):
        for i in range(n):
            a, b = ring[i], ring[(i + 1) % n]
            g.bars.append(Bar(a, b, 0.10, "angle", "platform_beam"))
            g.bars.append(Bar(np.r_[c[i], z], a, 0.10, "angle", "platform_beam"))
            mid, nf, _ = lay.face(i, z)
            g.bars.append(Bar(mid, 0.5 * (a + b), 0.08, "angle", "platform_beam"))
            span = float(np.linalg.norm(b - a))
            m = max(1, int(math.ceil(span / 1.4)))
            for k in range(m):
                p = a + (b - a) * (k / m)
                g.bars.append(Bar(p, p + [0, 0, rail], 0.042, "round", "handrail_post"))
            for h in (0.5 * rail, rail):
                g.bars.append(Bar(a + [0, 0, h], b + [0, 0, h], 0.042, "round", "handrail"))
        for k, f in enumerate(faces):
            a, b = ring[f], ring[(f + 1) % n]
            t = _unit(b - a)
            nf = normals[f]
            pipe_d = float(rng.choice(PIPE_DIAMETERS))
            gap = float(rng.uniform(*PANEL_GAP_M))
            pitch = panel[1] + gap
            mid = 0.5 * (a + b)
            plan = _rru_plan(rng, n_panels[k], scheme, panel, None if rru_counts is None else rru_counts[k])
            plan = ["behind" if w == "below" else w for w in plan]  # below the panel is the handrail
            size = _pick_rru(rng, panel, plan)
            d = _turn(nf, float(rng.uniform(-8, 8)))
            z_panel = z + rail + 0.2 + panel[0] / 2
            for i in range(n_panels[k]):
                s = (i - 0.5 * (n_panels[k] - 1)) * pitch
                on_ring = mid + t * s
                foot = on_ring + nf * (0.05 + pipe_d / 2)
                _pipe_with_bodies(g, rng, foot, d, z_panel, panel, tilt + float(rng.uniform(-1, 1)), plan[i], size,
                                  pipe_d, name, "platform", f"platform at {z:.1f} m, face {f}, pipe {i + 1}",
                                  (z, z + rail))
                for h in (0.0, rail):
                    g.bars.append(Bar(on_ring + [0, 0, h], np.r_[foot[:2], z + h], 0.04, "box", "clamp"))

    ok = lay.try_group(build)
    if ok:
        lay.plan.operators.append({"operator": name, "mount": "platform", "height_m": z, "sectors": len(faces)})
    return ok


def _omni(lay: _Layout, name: str, leg: int, z: float) -> bool:
    """An omni antenna clamped at the end of a side arm from leg ``leg`` at height ``z``."""
    rng = lay.rng
    dia = round(float(rng.uniform(*OMNI_DIAMETER)), 3)
    length = round(float(rng.uniform(*OMNI_LENGTH)), 2)
    arm_len = float(rng.uniform(0.9, 1.3))
    turn = float(rng.uniform(-25, 25))

    def build(g):
        p, out = lay.leg(leg, z)
        out = _turn(out, turn)
        end = p + out * arm_len
        axis = end + out * (0.03 + dia / 2)
        below = float(rng.uniform(0.2, 0.4))
        centre = axis + np.array([0.0, 0.0, length / 2 - below])
        g.bars.append(Bar(p, end, 0.06, "round", "side_arm"))
        g.bars.append(Bar(end, axis, 0.04, "box", "clamp"))
        g.records.append(_record("omni", centre, (length, dia, dia), (0, 0, 1), None, name, "side-arm",
                                 f"side arm on leg {leg} at {z:.1f} m"))

    return lay.try_group(build)


def _dish(lay: _Layout, name: str, leg: int, z: float, diameter: float, radome: bool) -> bool:
    """A dish on a pipe mount beside leg ``leg`` at height ``z``, aimed near the leg's outward direction."""
    rng = lay.rng
    D = float(diameter)
    dev = float(rng.uniform(-1, 1)) * (60.0 if D <= 0.6 else 30.0)
    elev = float(rng.uniform(-1.5, 1.5))
    focal = D * float(rng.uniform(0.30, 0.40))
    bowl = D * D / (16.0 * focal)
    shroud = 0.12 * D + 0.05 if radome else 0.0
    depth = bowl + shroud
    pipe_d = 0.114 if D >= 1.2 else 0.089

    def build(g):
        p, out = lay.leg(leg, z)
        b_h = _turn(out, dev)
        b, up = _tilted(b_h, -elev)
        reach = 0.25 + pipe_d / 2 + max(0.0, 0.5 * D * abs(math.sin(math.radians(dev))) - 0.1)
        foot = p + out * reach
        vertex = np.r_[foot[:2], z] + b * (pipe_d / 2 + 0.12)
        centre = vertex + b * depth
        extra = {"radome": bool(radome), "focal_m": round(focal, 4), "bowl_depth_m": round(bowl, 4),
                 "shroud_m": round(shroud, 4)}
        g.records.append(_record("dish", centre, (D, D, depth), up, b, name, "leg",
                                 f"pipe on leg {leg} at {z:.1f} m", **extra))
        half = max(0.5, D / 2 + 0.1)
        g.bars.append(Bar(np.r_[foot[:2], z - half], np.r_[foot[:2], z + half], pipe_d, "round", "pipe"))
        for s in (-0.3, 0.3):
            g.bars.append(Bar(p + [0, 0, s], np.r_[foot[:2], z + s], 0.06, "round", "dish_stub"))
        g.bars.append(Bar(np.r_[foot[:2], z], vertex, 0.05, "box", "bracket"))

    return lay.try_group(build)


def _cable_tray(lay: _Layout, face: int) -> None:
    """A vertical cable tray (two rails and rungs every 0.3 m) inside face ``face``, ground to top."""
    spec = lay.spec
    H = float(lay.zl[-1])
    mid, n, t = lay.face(face, H)
    inner = float(np.linalg.norm(mid[:2]))
    p = -n * 0.0 + mid * 0.0 + _unit(mid) * (0.55 * inner)
    p[2] = 0.0
    w = 0.30
    zs = np.arange(0.3, H - 0.2, 0.3)
    for side in (-1, 1):
        q = p + t * (side * w / 2)
        lay.plan.bars.append(Bar(q + [0, 0, 0.3], q + [0, 0, zs[-1]], 0.06, "box", "cable_tray_rail", depth=0.012,
                                 uhint=n))
    for zz in zs[1:-1]:
        lay.plan.bars.append(Bar(p - t * (w / 2) + [0, 0, zz], p + t * (w / 2) + [0, 0, zz], 0.02, "round",
                                 "cable_tray_rung"))


# ------------------------------------------------------------------ layouts


def _operators(k: int) -> list[str]:
    return [f"OP-{chr(ord('A') + i)}" for i in range(k)]


def _place_dishes(lay: _Layout, names: list, diameters: list, radomes: list, z_range: tuple[float, float]) -> int:
    rng = lay.rng
    placed = 0
    for k, (D, rad) in enumerate(zip(diameters, radomes)):
        for _ in range(40):
            leg = int(rng.integers(lay.n_legs))
            z = float(rng.uniform(*z_range))
            if _dish(lay, names[k % len(names)], leg, round(z, 2), D, rad):
                placed += 1
                break
    return placed


def _place_omnis(lay: _Layout, names: list, n: int, z_range: tuple[float, float]) -> int:
    rng = lay.rng
    placed = 0
    for k in range(n):
        for _ in range(40):
            if _omni(lay, names[k % len(names)], int(rng.integers(lay.n_legs)), round(float(rng.uniform(*z_range)), 2)):
                placed += 1
                break
    return placed


def _sectors(lay: _Layout, k: int = 3) -> list[int]:
    n = lay.n_legs
    if n <= k:
        return list(range(n))
    return sorted(lay.rng.choice(n, k, replace=False).tolist())


def _busy(lay: _Layout) -> None:
    """4 operators: a platform at the top (9 panels, 6 RRUs), T-arms 4 and 8 m lower (6 panels and 3 / 2
    RRUs each), the pole (6 panels, 2 RRUs); 8 dishes, 5 omni antennas."""
    spec, rng = lay.spec, lay.rng
    H = float(lay.zl[-1])
    A, B, C, D = _operators(4)
    k = 3
    if not _platform_operator(lay, A, H, _sectors(lay, k), [3] * k, "behind", [2] * k):
        raise ParameterError("the busy layout's platform does not fit this tower")
    for name, dz, scheme, counts in ((B, 4.0, "below", [1, 1, 1]), (C, 8.0, "behind", [1, 1, 0])):
        for attempt in range(30):
            z = H - dz - 0.5 * attempt
            if _tarm_operator(lay, name, round(z, 2), _sectors(lay, k), [2] * k, scheme, counts, bool(attempt % 2)):
                break
        else:
            raise ParameterError(f"the busy layout's operator {name} does not fit this tower")
    ok = spec.pole and spec.pole_length >= 2.0 and any(
        _pole_operator(lay, D, round(H + spec.pole_length - 1.4 - 0.1 * a, 2), k, [2] * k, "behind", [1, 1, 0])
        for a in range(8))
    ok = ok or any(_tarm_operator(lay, D, round(H - 12.0 - 0.5 * a, 2), _sectors(lay, k), [2] * k, "behind",
                                  [1, 1, 0], True) for a in range(20))
    if not ok:
        raise ParameterError(f"the busy layout's operator {D} does not fit this tower")
    diam = [0.3, 0.6, 0.6, 0.9, 0.9, 1.2, 1.2, 1.8]
    rng.shuffle(diam)
    radome = [bool(v) for v in rng.random(8) < 0.5]
    if _place_dishes(lay, [B, C, A], diam, radome, (0.3 * H, max(H - 11.0, 0.3 * H + 6.0))) < 8:
        raise ParameterError("the busy layout's 8 dishes do not fit this tower")
    if _place_omnis(lay, [D, A, B], 5, (0.45 * H, H - 2.5)) < 5:
        raise ParameterError("the busy layout's 5 omni antennas do not fit this tower")
    _cable_tray(lay, int(rng.integers(lay.n_legs)))


def _random(lay: _Layout) -> None:
    spec, rng = lay.spec, lay.rng
    H = float(lay.zl[-1])
    names = _operators(int(rng.integers(1, 5)))
    heights = H - np.arange(len(names)) * float(rng.uniform(3.5, 5.0))
    for i, name in enumerate(names):
        kinds = ["t-arm", "t-arm-leg"] + (["platform"] if i == 0 else []) + \
                (["pole"] if i == len(names) - 1 and spec.pole and spec.pole_length >= 2.0 else [])
        kind = str(rng.choice(kinds))
        k = min(3, lay.n_legs) if rng.random() < 0.8 else lay.n_legs
        per = [int(v) for v in rng.integers(1, 4, k)]
        scheme = str(rng.choice(["none", "behind", "below", "mixed"]))
        for attempt in range(20):
            z = round(float(heights[i]) - 0.5 * attempt, 2)
            if kind == "platform":
                ok = _platform_operator(lay, name, round(float(H), 2), _sectors(lay, k), per, scheme, None)
            elif kind == "pole":
                ok = _pole_operator(lay, name, round(H + spec.pole_length - 1.4 - 0.1 * attempt, 2), k, per,
                                    scheme, None)
            else:
                ok = _tarm_operator(lay, name, z, _sectors(lay, k), per, scheme, None, kind == "t-arm-leg")
            if ok:
                break
            if kind in ("platform", "pole"):
                kind = "t-arm"
    n_dish = int(rng.integers(0, 9))
    diam = [float(v) for v in rng.choice(DISH_DIAMETERS, n_dish)]
    _place_dishes(lay, names, diam, [bool(v) for v in rng.random(n_dish) < 0.5], (0.3 * H, H - 3.0))
    _place_omnis(lay, names, int(rng.integers(0, 6)), (0.4 * H, H - 1.5))
    if rng.random() < 0.7:
        _cable_tray(lay, int(rng.integers(lay.n_legs)))


def _light(lay: _Layout) -> None:
    H = float(lay.zl[-1])
    name = _operators(1)[0]
    for attempt in range(20):
        if _tarm_operator(lay, name, round(H - 2.0 - 0.5 * attempt, 2), _sectors(lay, 3), [1, 1, 1], "below",
                          [1, 1, 1], False):
            break
    _place_dishes(lay, [name], [0.6], [True], (0.4 * H, H - 5.0))
    _place_omnis(lay, [name], 1, (0.5 * H, H - 4.0))


_LAYOUT_FUNCS = {"busy": _busy, "random": _random, "light": _light}


def check_layout(name: str) -> str:
    key = str(name or "").strip().lower()
    if key and key not in LAYOUTS:
        raise ParameterError(f"unknown appliance layout {name!r}; choose from {', '.join(LAYOUTS)}")
    return key


def plan_appliances(spec) -> Plan:
    """The layout ``spec.appliances`` drawn from ``spec.appliance_seed``, in the tower's frame."""
    key = check_layout(spec.appliances)
    if not key:
        return Plan()
    lay = _Layout(spec, np.random.default_rng([int(spec.appliance_seed), 0x6170706C]))
    _LAYOUT_FUNCS[key](lay)
    return lay.plan


# ------------------------------------------------------------------ into the truth's frame


def place_records(plan: Plan, spec, offset) -> list:
    """The plan's records in the truth's global frame: the tower's twist at their height, its turn and tilt,
    its origin (``offset``); heights above the base."""
    from .tower import _rotation

    R = _rotation(spec)
    twist = float(getattr(spec, "twist_deg", 0.0) or 0.0)
    H = float(spec.height)
    out = []
    for r in plan.records:
        c = np.asarray(r.centre, dtype=np.float64)
        turn = twist * min(max(c[2] / H, 0.0), 1.0)
        T = R @ _rz(turn)
        up = T @ np.asarray(r.up)
        bs = None if r.boresight is None else T @ np.asarray(r.boresight)
        g = T @ c + np.asarray(offset, dtype=np.float64)
        out.append(r.with_(centre=tuple(g), up=tuple(up), boresight=None if bs is None else tuple(bs),
                           rad_height_m=float(c[2]), north="the cloud's +y axis", extra=dict(r.extra)))
    return out


def _rz(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])


def arm_panel_records(truth) -> list:
    """Records of the panels on the tower's own arms (``member_item`` "antenna"), from the inspection truth."""
    from ..inventory.record import boresight_from

    spec = truth.meta.get("spec", {})
    size = spec.get("antenna_size", (1.4, 0.30, 0.10))
    out = []
    for k, a in enumerate((truth.meta.get("inspection_truth") or {}).get("antennas", [])):
        b = boresight_from(a["azimuth_deg"], a["downtilt_deg"])
        z = np.array([0.0, 0.0, 1.0])
        up = _unit(z - (z @ b) * b)
        out.append(_record("panel", (a["x"], a["y"], a["z"]), tuple(size), up, b, "", "pole",
                           f"arm {k + 1} of the pole", sampled_as="member").with_(rad_height_m=a["mount_height_m"]))
    return out


def attach_appliances(truth, spec, plan: Plan) -> None:
    """``truth.meta["appliances"]`` (record dicts) and ``["appliance_operators"]`` from ``plan`` and the arms."""
    from ..inventory.record import assign_ids

    records = arm_panel_records(truth) + place_records(plan, spec, truth.offset)
    if spec.cut_height is not None:
        records = [r for r in records if (r.rad_height_m or 0.0) <= spec.cut_height]
    truth.meta["appliances"] = [r.to_dict() for r in assign_ids(records)]
    if plan.operators:
        truth.meta["appliance_operators"] = plan.operators


def appliance_records(truth) -> list:
    """The truth's appliances as :class:`~..inventory.record.ApplianceRecord` (global frame)."""
    from ..inventory.record import ApplianceRecord, assign_ids

    items = (truth.meta or {}).get("appliances")
    if items is None:  # a tower without a layout: the panels on its own arms
        return assign_ids(arm_panel_records(truth))
    return [ApplianceRecord.from_dict(d) for d in items]


# ------------------------------------------------------------------ changing a truth's appliances (survey changes)


def _edit(truth, ident: str, fn) -> None:
    from ..inventory.record import ApplianceRecord

    items = truth.meta.get("appliances", [])
    for k, d in enumerate(items):
        if d.get("id") == ident:
            items[k] = fn(ApplianceRecord.from_dict(d)).to_dict()
            return
    raise ParameterError(f"no appliance {ident!r} in the truth; it has {', '.join(d.get('id', '?') for d in items)}")


def move_appliance(truth, ident: str, delta) -> None:
    """Move appliance ``ident`` of ``truth`` by ``delta`` (m, global axes); the cloud sampled after follows."""
    delta = np.asarray(delta, dtype=np.float64)
    _edit(truth, ident, lambda r: r.with_(centre=tuple(np.asarray(r.centre) + delta),
                                          rad_height_m=(r.rad_height_m or 0.0) + float(delta[2])))


def turn_appliance(truth, ident: str, azimuth_deg: float = 0.0, tilt_deg: float = 0.0) -> None:
    """Re-aim appliance ``ident``: its azimuth turned by ``azimuth_deg`` (clockwise), its downtilt by ``tilt_deg``."""
    def fn(r):
        c = np.asarray(r.centre)
        if r.boresight is None:
            raise ParameterError(f"appliance {ident} has no boresight to turn")
        b = np.asarray(r.boresight)
        up = np.asarray(r.up)
        T = _rz(-azimuth_deg)  # clockwise seen from above
        b, up = T @ b, T @ up
        if tilt_deg:
            axis = _unit(np.cross(b, [0.0, 0.0, 1.0]) if abs(b[2]) < 0.999 else [1.0, 0.0, 0.0])
            b, up = _rotate(b, axis, tilt_deg), _rotate(up, axis, tilt_deg)
        if r.type == "dish":  # a dish turns about its back, not its face
            back = c - np.asarray(r.boresight) * r.depth_m
            c = back + b * r.depth_m
        return r.with_(boresight=tuple(b), up=tuple(up), centre=tuple(c))

    _edit(truth, ident, fn)


def _rotate(v: np.ndarray, axis: np.ndarray, deg: float) -> np.ndarray:
    a = math.radians(deg)
    return v * math.cos(a) + np.cross(axis, v) * math.sin(a) + axis * (axis @ v) * (1 - math.cos(a))


def add_appliance(truth, record) -> str:
    """Add ``record`` (global frame) to ``truth``'s appliances; returns its new id."""
    from ..inventory.record import TYPE_LETTER

    items = truth.meta.setdefault("appliances", [])
    letter = TYPE_LETTER[record.type]
    n = 1 + max([int(d["id"][1:]) for d in items if d.get("id", "").startswith(letter) and d["id"][1:].isdigit()]
                or [0])
    rec = record.with_(id=f"{letter}{n:02d}", source="truth")
    items.append(rec.to_dict())
    return rec.id


def remove_appliance(truth, ident: str) -> None:
    items = truth.meta.get("appliances", [])
    keep = [d for d in items if d.get("id") != ident]
    if len(keep) == len(items):
        raise ParameterError(f"no appliance {ident!r} in the truth")
    truth.meta["appliances"] = keep


# ------------------------------------------------------------------ the surfaces of the bodies


class Shells:
    """The appliances' surfaces as patches (local frame): rectangles, cylinder sides, discs, paraboloid bowls.

    Each patch has an area; points are drawn patch by patch in proportion to area x the density field at
    the patch's centre, uniformly on the patch, with gaussian jitter; an item with an occlusion patch
    loses the points within its occluder (a sphere on its surface).
    """

    def __init__(self, truth, density=None, rng=None, gap_fraction: float = 0.0, gap_length=(0.1, 0.35)):
        self.kind: list[int] = []  # 0 rectangle, 1 cylinder side, 2 disc, 3 bowl
        self.origin: list[np.ndarray] = []
        self.e1: list[np.ndarray] = []
        self.e2: list[np.ndarray] = []
        self.e3: list[np.ndarray] = []
        self.size: list[tuple[float, float]] = []  # rect: unused; cyl: (radius, length); disc: (radius, 0); bowl: (R, h)
        self.area: list[float] = []
        self.item: list[int] = []
        recs = [r for r in appliance_records(truth) if r.extra.get("sampled_as") != "member"]
        off = np.asarray(truth.offset, dtype=np.float64)
        for i, r in enumerate(recs):
            self._add_item(i, r, off)
        self.n_items = len(recs)
        self.kind_a = np.array(self.kind, dtype=np.int8)
        self.area_a = np.array(self.area, dtype=np.float64)
        self.item_a = np.array(self.item, dtype=np.int64)
        self.o = np.array(self.origin).reshape(-1, 3)
        self.a1 = np.array(self.e1).reshape(-1, 3)
        self.a2 = np.array(self.e2).reshape(-1, 3)
        self.a3 = np.array(self.e3).reshape(-1, 3)
        self.sz = np.array(self.size, dtype=np.float64).reshape(-1, 2)
        self.centre = self._centres()
        self.weight = self.area_a.copy()
        if density is not None and len(self.area_a):
            c = self.centre
            self.weight = self.area_a * density(c[:, 0], c[:, 1], c[:, 2])
        self.occ_c = np.zeros((self.n_items, 3))
        self.occ_r = np.zeros(self.n_items)
        if rng is not None and gap_fraction > 0 and self.n_items:
            hit = rng.random(self.n_items) < gap_fraction
            radius = rng.uniform(gap_length[0], gap_length[1], self.n_items)
            for i in np.flatnonzero(hit):
                pts = self._points(rng, np.flatnonzero(self.item_a == i), 64)
                self.occ_c[i] = pts[int(rng.integers(len(pts)))]
                self.occ_r[i] = radius[i]

    @property
    def total_weight(self) -> float:
        return float(self.weight.sum())

    def __len__(self) -> int:
        return len(self.area)

    def _patch(self, item, kind, origin, e1, e2, e3, size, area) -> None:
        self.item.append(item)
        self.kind.append(kind)
        self.origin.append(np.asarray(origin, dtype=np.float64))
        self.e1.append(np.asarray(e1, dtype=np.float64))
        self.e2.append(np.asarray(e2, dtype=np.float64))
        self.e3.append(np.asarray(e3, dtype=np.float64))
        self.size.append(tuple(float(v) for v in size))
        self.area.append(float(area))

    def _box(self, item, c, ax, h) -> None:
        """Six faces of the box at ``c`` with axes ``ax`` (rows) and half sizes ``h``."""
        for k in range(3):
            i, j = (k + 1) % 3, (k + 2) % 3
            for s in (-1.0, 1.0):
                o = c + s * h[k] * ax[k] - h[i] * ax[i] - h[j] * ax[j]
                self._patch(item, 0, o, 2 * h[i] * ax[i], 2 * h[j] * ax[j], ax[k], (0, 0), 4 * h[i] * h[j])

    def _cylinder(self, item, base, axis, radius, length, caps=(True, True)) -> None:
        p1 = _unit(np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0]))
        p2 = np.cross(axis, p1)
        self._patch(item, 1, base, p1, p2, axis, (radius, length), 2 * math.pi * radius * length)
        for cap, at in zip(caps, (0.0, length)):
            if cap:
                self._patch(item, 2, base + axis * at, p1, p2, axis, (radius, 0.0), math.pi * radius * radius)

    def _bowl(self, item, vertex, axis, R, h) -> None:
        p1 = _unit(np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0]))
        p2 = np.cross(axis, p1)
        area = math.pi * R / (6 * h * h) * ((R * R + 4 * h * h) ** 1.5 - R ** 3) if h > 1e-9 else math.pi * R * R
        self._patch(item, 3, vertex, p1, p2, axis, (R, h), area)

    def _add_item(self, i: int, r, off: np.ndarray) -> None:
        c = np.asarray(r.centre, dtype=np.float64) - off
        ax = r.axes()
        h = 0.5 * np.array(r.size)
        if r.type == "omni":
            self._cylinder(i, c - ax[0] * h[0], ax[0], h[1], r.length_m)
        elif r.type == "dish":
            b = ax[2]
            R = 0.5 * r.length_m
            radome = bool(r.extra.get("radome"))
            shroud = float(r.extra.get("shroud_m", 0.0)) if radome else 0.0
            bowl = float(r.extra.get("bowl_depth_m", max(r.depth_m - shroud, 1e-3)))
            vertex = c - b * (shroud + bowl)
            self._bowl(i, vertex, b, R, bowl)
            if radome:
                self._cylinder(i, c - b * shroud, b, R, shroud, caps=(False, True))
            else:
                f = float(r.extra.get("focal_m", 0.35 * r.length_m))
                fd = float(np.clip(0.1 * r.length_m, 0.05, 0.15))
                fl = float(np.clip(0.15 * r.length_m, 0.08, 0.25))
                feed = vertex + b * f
                self._cylinder(i, feed - b * (fl / 2), b, fd / 2, fl)
                for k in range(3):  # struts from the rim to the feed
                    ang = 2 * math.pi * k / 3 + 0.5
                    rim = c + R * 0.95 * (math.cos(ang) * ax[0] + math.sin(ang) * ax[1])
                    d = feed - rim
                    L = float(np.linalg.norm(d))
                    self._cylinder(i, rim, d / L, 0.008, L, caps=(False, False))
        else:
            self._box(i, c, ax, h)

    def _centres(self) -> np.ndarray:
        if not len(self.area):
            return np.zeros((0, 3))
        k = self.kind_a
        c = self.o.copy()
        rect = k == 0
        c[rect] += 0.5 * (self.a1[rect] + self.a2[rect])
        cyl = k == 1
        c[cyl] += 0.5 * self.sz[cyl, 1, None] * self.a3[cyl]
        bowl = k == 3
        c[bowl] += 0.5 * self.sz[bowl, 1, None] * self.a3[bowl]
        return c

    def _points(self, rng, patches: np.ndarray, n: int) -> np.ndarray:
        """``n`` points uniformly on ``patches`` (chosen by area)."""
        p = self.area_a[patches] / self.area_a[patches].sum()
        which = patches[rng.choice(len(patches), n, p=p)]
        return self._on(rng, which)

    def _on(self, rng, which: np.ndarray) -> np.ndarray:
        n = len(which)
        u = rng.random(n)
        v = rng.random(n)
        k = self.kind_a[which]
        o, a1, a2, a3, sz = self.o[which], self.a1[which], self.a2[which], self.a3[which], self.sz[which]
        out = o.copy()
        rect = k == 0
        out[rect] += u[rect, None] * a1[rect] + v[rect, None] * a2[rect]
        ang = 2 * math.pi * v
        cyl = k == 1
        out[cyl] += sz[cyl, 0, None] * (np.cos(ang[cyl])[:, None] * a1[cyl] + np.sin(ang[cyl])[:, None] * a2[cyl]) \
            + (u[cyl] * sz[cyl, 1])[:, None] * a3[cyl]
        disc = k == 2
        rr = sz[disc, 0] * np.sqrt(u[disc])
        out[disc] += rr[:, None] * (np.cos(ang[disc])[:, None] * a1[disc] + np.sin(ang[disc])[:, None] * a2[disc])
        bowl = k == 3
        if bowl.any():  # area-uniform on the paraboloid z = h (rho / R)^2: draw rho^2 by its exact area law
            R, h = sz[bowl, 0], sz[bowl, 1]
            q = 4 * h * h / np.maximum(R ** 4, 1e-12)  # dA = sqrt(1 + q s) ds dtheta / 2 with s = rho^2
            w = u[bowl]
            top = (1 + q * R * R) ** 1.5
            s = np.where(q > 1e-9, (((top - 1) * w + 1) ** (2 / 3) - 1) / np.maximum(q, 1e-12), w * R * R)
            rho = np.sqrt(np.clip(s, 0, None))
            out[bowl] += rho[:, None] * (np.cos(ang[bowl])[:, None] * a1[bowl] + np.sin(ang[bowl])[:, None]
                                         * a2[bowl]) + (h * s / np.maximum(R * R, 1e-12))[:, None] * a3[bowl]
        return out

    def draw(self, rng, out: np.ndarray, noise: float, fuzz: tuple[float, float] = (0.0, 0.0)) -> None:
        """Fill ``out`` (n, 3) with jittered surface points (patches by area x density, occluders honoured)."""
        n = len(out)
        p = self.weight / self.weight.sum()
        have = 0
        while have < n:
            need = n - have
            m = int(need * 1.05 + 64)
            which = rng.choice(len(p), m, p=p)
            pts = self._on(rng, which)
            it = self.item_a[which]
            keep = np.sum((pts - self.occ_c[it]) ** 2, axis=1) >= self.occ_r[it] ** 2
            pts = pts[keep][:need]
            k = len(pts)
            if noise > 0:
                pts = pts + rng.standard_normal((k, 3)) * noise
            if fuzz[0] > 0:
                stray = rng.random(k) < fuzz[0]
                pts[stray] += rng.standard_normal((int(stray.sum()), 3)) * fuzz[1]
            out[have:have + k] = pts
            have += k


def appliance_shells(truth, density=None, rng=None, gap_fraction: float = 0.0, gap_length=(0.1, 0.35)) -> Shells | None:
    """The :class:`Shells` of ``truth``'s appliances (None when it has none to sample as surfaces)."""
    if not (truth.meta or {}).get("appliances"):
        return None
    sh = Shells(truth, density, rng, gap_fraction, gap_length)
    return sh if len(sh) else None


# ------------------------------------------------------------------ the truth file


def appliance_truth_dict(truth, crs: str | None = None) -> dict:
    """What ``NAME_appliances.json`` holds: the records, the operators, counts by type and operator."""
    items = [r.to_dict() for r in appliance_records(truth)]
    by_type: dict[str, int] = {}
    by_op: dict[str, dict] = {}
    for d in items:
        by_type[d["type"]] = by_type.get(d["type"], 0) + 1
        op = by_op.setdefault(d.get("operator") or "", {})
        op[d["type"]] = op.get(d["type"], 0) + 1
    base = float(truth.offset[2] + truth.nodes[:, 2].min()) if truth.n_nodes else float(truth.offset[2])
    return {"generator": "towerskel.synthetic.appliances", "layout": (truth.meta.get("spec") or {}).get("appliances"),
            "appliance_seed": (truth.meta.get("spec") or {}).get("appliance_seed"), "crs": crs,
            "north": "the cloud's +y axis (grid north when the cloud is georeferenced)", "base_z": base,
            "conventions": "centre: RAD centre (panel: body centre; dish: front face centre; omni: radome middle), "
                           "global coordinates; azimuth clockwise from +y; tilt: boresight below the horizontal",
            "counts": by_type, "by_operator": by_op, "operators": truth.meta.get("appliance_operators", []),
            "appliances": items}


def write_appliance_truth(truth, path, crs: str | None = None):
    """Write ``NAME_appliances.json`` (atomically); returns the path."""
    from ..atomic_write import atomic_output

    text = json.dumps(appliance_truth_dict(truth, crs), indent=1) + "\n"
    with atomic_output(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return path


def read_appliance_truth(path) -> list:
    """The records of a ``NAME_appliances.json`` file."""
    from ..errors import InputFileError
    from ..inventory.record import ApplianceRecord

    try:
        data = json.loads(open(path, encoding="utf-8").read())
        return [ApplianceRecord.from_dict(d) for d in data["appliances"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputFileError(f"not an appliance truth file ({exc})", path) from None
