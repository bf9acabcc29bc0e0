"""Synthetic transmission pylons as an airborne laser scan sees them, with their ground truth.

Three types (:data:`PYLON_TYPES`), all four-legged with square or
rectangular bodies whose legs splay below a waist (a knee in every leg):

* ``donau`` -- two conductor levels: a long lower cross-arm carrying two
  conductors a side (mid-arm and tip), a shorter upper one carrying one, and
  an earth-wire peak above;
* ``single`` -- one level: one long cross-arm with three conductors a side and
  an earth-wire peak above (a single-level pylon);
* ``barrel`` -- three conductor levels (the middle arm no shorter than the top
  one) and a short earth-wire arm on top, like the shared AHN pylon.

:func:`build_pylon` makes the truth: a :class:`Lattice` of the pylon's
members (classes ``leg``, ``diagonal``, ``horizontal``, ``plan`` and
``arm`` for every member of a cross-arm truss) and the wires
(:class:`Wire`: insulator strings hanging from the arms, the conductor
bundles and earth wires running along the line direction, y).  The pylon's
cross-arms run along x.  ``meta["pylon"]`` holds what a scorer needs
without the members: the body (foot and top of the legs), the arm levels
and their spans, the attachment points.

:func:`sample_pylon` scans it from the air (:mod:`.airborne`), and
:func:`write_pylon` writes the cloud as LAZ with classification codes
(2 ground, 3 low and 5 high vegetation, 14 wires, 15 pylon; a share of
the wire points near the pylon mislabelled 15, as in real deliveries), the
truth as lattice text and DXF, and a JSON file with the scorer's truth.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputFileError, ParameterError
from ..lattice import NODE_END, NODE_JOINT, NODE_OTHER, Lattice

PYLON_TYPES = ("donau", "single", "barrel")

#: ASPRS classification codes the scan carries
CLASS_GROUND, CLASS_LOW_VEGETATION, CLASS_HIGH_VEGETATION, CLASS_WIRE, CLASS_PYLON = 2, 3, 5, 14, 15

#: one line per type for --help
PYLON_NOTES = {
    "donau": "two conductor levels (2 + 1 a side) and an earth-wire peak, 40 m",
    "single": "one level of three conductors a side and an earth-wire peak, 31 m",
    "barrel": "three conductor levels and an earth-wire arm on top, 37 m (like the AHN pylon)",
}


@dataclass
class ArmSpec:
    """One cross-arm level: both sides alike, along +x and -x."""

    height: float  # of its top chords above the ground (m)
    span: float  # from the pylon's axis to the tip (m)
    attach: tuple[float, ...] = ()  # distances from the axis of the wires' attachment points (the tip: span)
    depth: float = 1.6  # truss height at the root (m)
    tip_depth: float = 0.3  # ... at the tip
    tip_width: float = 0.5  # width across the line at the tip (m)
    earth: bool = False  # carries earth wires (no insulators)

    def __post_init__(self):
        self.attach = tuple(float(a) for a in (self.attach or (self.span,)))


@dataclass
class PylonSpec:
    """A pylon and the look of its airborne scan.  Lengths in metres, angles in degrees.

    Widths are (along the arms x, across y) of the body's section; the legs are straight between
    ``(0, base)``, ``(waist_height, waist)``, ``(body_top, top)`` and ``(height, peak_top)``.
    """

    kind: str = "donau"
    height: float = 40.0  # top of the peak
    base: tuple[float, float] = (6.0, 6.0)
    waist: tuple[float, float] = (2.6, 2.6)
    waist_height: float = 13.0
    top: tuple[float, float] = (1.6, 1.6)  # at body_top (the top conductor arm)
    body_top: float = 29.0
    peak_top: tuple[float, float] = (0.5, 0.5)
    arms: tuple = ()
    panel: float = 3.0  # body panel height (m)
    plan_at_arms: bool = True  # plan bracing at the waist and at every arm level
    leg_width: float = 0.16
    brace_width: float = 0.08
    arm_width: float = 0.10
    # --- wires
    insulator: float = 3.5  # length of a suspension string (m)
    insulator_style: str = "I"  # I: one vertical string; V: two strings from points 1.5 m apart
    bundle: int = 2  # sub-conductors per phase, 0.4 m apart
    wire_reach: float = 25.0  # the wires run this far each way along the line in the scan (m)
    wire_slope: float = 0.08  # the conductors fall by this much per metre away from the pylon
    # --- the scan (see .airborne)
    density: float = 20.0  # pulses per square metre on the ground
    altitude: float = 500.0  # flying height (m)
    strips: tuple = ((120.0, 0.75), (-160.0, 0.25))  # (across-track offset of the flight line, share of the pulses)
    flight_azimuth: float = 90.0  # direction of flight, degrees from the arms' axis x
    footprint: float = 0.12  # radius of the laser footprint (m)
    noise: float = 0.04  # gaussian jitter per axis (m)
    shadow: float = 0.35  # detection factor for a face turned away from the flight line
    mislabel: float = 0.6  # share of the wire points within mislabel_reach of the pylon labelled as pylon
    mislabel_reach: float = 5.0  # (m along the line from the attachment; insulators always count)
    ground: bool = True
    vegetation: int = 3  # trees around the pylon (plus bushes at two of its feet)
    margin: float = 6.0  # the scan covers the pylon's plan box grown by this (m, and wire_reach along y)
    # --- placement
    azimuth: float = 0.0  # the arms' axis, degrees counter-clockwise from east
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    #: the kinds this spec builds (:class:`.pylon_families.FamilySpec` builds more)
    KINDS = PYLON_TYPES

    def __post_init__(self):
        self.kind = str(self.kind).strip().lower()
        if self.kind not in self.KINDS:
            raise ParameterError(f"pylon type must be one of {', '.join(self.KINDS)}, not {self.kind!r}")
        for name in ("base", "waist", "top", "peak_top"):
            setattr(self, name, tuple(float(v) for v in np.broadcast_to(getattr(self, name), 2)))
        self.origin = tuple(float(v) for v in self.origin)
        self.arms = tuple(a if isinstance(a, ArmSpec) else ArmSpec(**a) for a in self.arms)
        self.strips = tuple((float(o), float(s)) for o, s in self.strips)
        if not 0 < self.waist_height < self.body_top <= self.height <= 200:
            raise ParameterError("a pylon needs 0 < waist_height < body_top <= height <= 200 m")
        if not 1.0 <= self.density <= 200.0:
            raise ParameterError(f"density must be 1-200 pulses per square metre, got {self.density:g}")
        if not 0 <= self.mislabel <= 1 or not 0 <= self.shadow <= 1:
            raise ParameterError("mislabel and shadow are shares between 0 and 1")
        if self.insulator_style not in ("I", "V"):
            raise ParameterError(f"insulator_style must be I or V, not {self.insulator_style!r}")
        if not self.strips or not all(s > 0 for _, s in self.strips):
            raise ParameterError("the scan needs at least one strip with a positive share")
        for a in self.arms:
            if not self.waist_height < a.height <= self.height or a.span <= 0:
                raise ParameterError(f"an arm at {a.height:g} m must lie above the waist and below the top")

    def half_widths(self, z) -> np.ndarray:
        """(len(z), 2) half-widths of the body along x and y at heights ``z``."""
        zk = [0.0, self.waist_height, self.body_top, self.height]
        w = np.array([self.base, self.waist, self.top, self.peak_top]) / 2.0
        z = np.atleast_1d(np.asarray(z, dtype=np.float64))
        return np.stack([np.interp(z, zk, w[:, 0]), np.interp(z, zk, w[:, 1])], axis=1)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["arms"] = [asdict(a) for a in self.arms]
        return d


def _type_spec(kind: str) -> PylonSpec:
    if kind == "donau":
        return PylonSpec(kind="donau", height=40.0, base=(6.0, 6.0), waist=(2.6, 2.6), waist_height=13.0,
                         top=(1.6, 1.6), body_top=29.0, peak_top=(0.5, 0.5),
                         arms=(ArmSpec(22.0, 10.0, (5.5, 10.0), depth=1.8),
                               ArmSpec(29.0, 6.5, (6.5,), depth=1.4)))
    if kind == "single":
        return PylonSpec(kind="single", height=31.0, base=(5.5, 5.5), waist=(2.6, 2.6), waist_height=11.0,
                         top=(1.8, 1.8), body_top=24.0, peak_top=(0.5, 0.5),
                         arms=(ArmSpec(24.0, 12.0, (4.5, 8.2, 12.0), depth=1.8),))
    return PylonSpec(kind="barrel", height=37.0, base=(5.6, 4.0), waist=(3.0, 2.2), waist_height=14.0,
                     top=(1.2, 1.2), body_top=35.5, peak_top=(0.4, 0.4),
                     arms=(ArmSpec(17.0, 8.0, depth=1.2), ArmSpec(23.5, 7.0, depth=1.1),
                           ArmSpec(30.0, 6.3, depth=1.0), ArmSpec(35.5, 3.0, depth=0.6, earth=True)),
                     insulator=2.5, insulator_style="V")


def pylon_spec(kind: str = "donau", seed: int | None = None, **changes) -> PylonSpec:
    """The nominal pylon of ``kind``; with ``seed``, its sizes, heights and spans drawn within about
    +-15 % and the scan's geometry (flight azimuth, strip offsets, the pylon's azimuth) varied."""
    key = str(kind).strip().lower()
    if key not in PYLON_TYPES:
        raise ParameterError(f"unknown pylon type {kind!r}; choose one of {', '.join(PYLON_TYPES)}")
    s = _type_spec(key)
    if seed is not None:
        rng = np.random.default_rng([int(seed), 7919])
        k = float(rng.uniform(0.87, 1.15))  # overall scale of the heights
        wk = float(rng.uniform(0.85, 1.15))  # of the widths
        arms = []
        for a in s.arms:
            f = float(rng.uniform(0.9, 1.1))  # the attachment points move with the tip
            arms.append(replace(a, height=a.height * k, span=a.span * f, attach=tuple(x * f for x in a.attach)))
        s = replace(s, height=s.height * k, waist_height=s.waist_height * k, body_top=s.body_top * k,
                    base=tuple(v * wk for v in s.base), waist=tuple(v * wk for v in s.waist),
                    top=tuple(v * wk for v in s.top), arms=tuple(arms),
                    flight_azimuth=float(rng.uniform(0.0, 180.0)),
                    strips=((float(rng.uniform(60, 180)), 0.75), (-float(rng.uniform(60, 180)), 0.25)),
                    azimuth=float(rng.uniform(0.0, 360.0)))
    return replace(s, **changes) if changes else s


# ---------------------------------------------------------------------------------------------- geometry
class _Builder:
    """Nodes keyed by a name (one node per key) and edges with class, width and face."""

    def __init__(self):
        self.keys: dict = {}
        self.pos: list = []
        self.edges: list = []
        self.cls: list = []
        self.width: list = []
        self.face: list = []

    def node(self, key, p) -> int:
        if key not in self.keys:
            self.keys[key] = len(self.pos)
            self.pos.append(np.asarray(p, dtype=np.float64))
        return self.keys[key]

    def edge(self, a: int, b: int, cls: str, width: float, face: int = -1) -> None:
        if a != b:
            self.edges.append((a, b))
            self.cls.append(cls)
            self.width.append(float(width))
            self.face.append(int(face))


#: the four legs (signs along x and y), counter-clockwise; face f lies between legs f and f + 1
LEG_SIGNS = np.array([(1, -1), (1, 1), (-1, 1), (-1, -1)], dtype=np.float64)
#: outward normal (in plan) of each face: +x, +y, -x, -y
FACE_NORMALS = np.array([(1, 0), (0, 1), (-1, 0), (0, -1)], dtype=np.float64)


@dataclass
class Wire:
    """A wire as straight pieces: ``points`` (K, 3) a polyline, local pylon frame before placement."""

    kind: str  # insulator | conductor | earth
    points: np.ndarray
    width: float
    arm: int  # the arm level it hangs from (-1: the peak)
    side: int  # +1 / -1 along x (0: the peak)
    attachment: np.ndarray = field(default_factory=lambda: np.zeros(3))  # where it leaves the pylon


def _levels(spec: PylonSpec) -> np.ndarray:
    """Heights of the body's panel joints: knees, arm chords and even panels between them."""
    fixed = [0.0, spec.waist_height, spec.body_top, spec.height]
    for a in spec.arms:
        fixed += [a.height, a.height - a.depth]
    return panel_levels(fixed, spec.panel)


def panel_levels(fixed, panel: float) -> np.ndarray:
    """The ``fixed`` heights and even panels of about ``panel`` between them (a joint closer than 0.6 m
    to the one below is dropped, or moved onto it, unless it is a fixed one)."""
    fixed = np.unique(np.round(fixed, 6))
    out = [fixed[0]]
    for lo, hi in zip(fixed[:-1], fixed[1:]):
        n = max(1, int(round((hi - lo) / panel)))
        out += list(np.linspace(lo, hi, n + 1)[1:])
    z = np.unique(np.round(out, 6))
    keep = [z[0]]
    for v in z[1:]:  # drop a joint closer than 0.6 m to the one below unless it is a fixed one
        if v - keep[-1] < 0.6 and not np.any(np.isclose(v, fixed)):
            continue
        if v - keep[-1] < 0.6 and not np.any(np.isclose(keep[-1], fixed)):
            keep[-1] = v
            continue
        keep.append(v)
    return np.array(keep)


def _corner(spec: PylonSpec, leg: int, z: float) -> np.ndarray:
    hw = spec.half_widths(z)[0]
    return np.array([LEG_SIGNS[leg, 0] * hw[0], LEG_SIGNS[leg, 1] * hw[1], z])


def _cross(p0, p1, q0, q1) -> np.ndarray:
    """Where two coplanar segments cross (the least-squares closest point of the two lines)."""
    d1, d2 = p1 - p0, q1 - q0
    A = np.array([[d1 @ d1, -d1 @ d2], [d1 @ d2, -d2 @ d2]])
    s, t = np.linalg.solve(A, [(q0 - p0) @ d1, (q0 - p0) @ d2])
    return 0.5 * (p0 + s * d1 + q0 + t * d2)


def _body(B: _Builder, spec: PylonSpec, zl: np.ndarray) -> None:
    legs = [[] for _ in range(4)]
    for j, z in enumerate(zl):
        for leg in range(4):
            legs[leg].append(B.node(("c", leg, j), _corner(spec, leg, z)))
    for leg in range(4):
        for j in range(len(zl) - 1):
            B.edge(legs[leg][j], legs[leg][j + 1], "leg", spec.leg_width)
    for f in range(4):
        a, b = f, (f + 1) % 4
        for j in range(len(zl) - 1):
            bl, br = _corner(spec, a, zl[j]), _corner(spec, b, zl[j])
            tl, tr = _corner(spec, a, zl[j + 1]), _corner(spec, b, zl[j + 1])
            if j >= 1 or zl[j] > 0:
                B.edge(legs[a][j], legs[b][j], "horizontal", spec.brace_width, face=f)
            if zl[j] >= spec.body_top - 1e-9:  # the peak: one diagonal a panel
                B.edge(legs[a][j], legs[b][j + 1], "diagonal", spec.brace_width, face=f)
                continue
            ic = B.node(("x", f, j), _cross(bl, tr, br, tl))
            for end in (legs[a][j], legs[b][j + 1], legs[b][j], legs[a][j + 1]):
                B.edge(end, ic, "diagonal", spec.brace_width, face=f)
        B.edge(legs[a][-1], legs[b][-1], "horizontal", spec.brace_width, face=f)
    plan = {spec.waist_height} | ({a.height for a in spec.arms} if spec.plan_at_arms else set())
    for z in sorted(plan):
        j = int(np.argmin(np.abs(zl - z)))
        ic = B.node(("axis", j), [0.0, 0.0, zl[j]])
        for leg in range(4):
            B.edge(legs[leg][j], ic, "plan", spec.brace_width)


def _arm_point(spec: PylonSpec, arm: ArmSpec, side: int, x: float, top: bool, front: int) -> np.ndarray:
    """A point of an arm's chord at distance ``x`` from the axis (the root at the body's face)."""
    z_root = arm.height if top else arm.height - arm.depth
    root = spec.half_widths(z_root)[0]
    t = np.clip((x - root[0]) / max(arm.span - root[0], 1e-9), 0.0, 1.0)
    half_y = (1 - t) * root[1] + t * arm.tip_width / 2
    z = arm.height if top else arm.height - ((1 - t) * arm.depth + t * arm.tip_depth)
    return np.array([side * x, front * half_y, z])


def _arms(B: _Builder, spec: PylonSpec, zl: np.ndarray) -> None:
    for i, arm in enumerate(spec.arms):
        jt = int(np.argmin(np.abs(zl - arm.height)))
        jb = int(np.argmin(np.abs(zl - (arm.height - arm.depth))))
        for side in (1, -1):
            root_x = spec.half_widths(arm.height)[0][0]
            n = max(2, int(round((arm.span - root_x) / 1.5)))
            xs = np.linspace(root_x, arm.span, n + 1)
            legs = {1: (0, 1), -1: (3, 2)}[side]  # the face's legs at y < 0 and y > 0
            ids = {}
            for top in (True, False):
                for fi, front in enumerate((-1, 1)):
                    chain = []
                    for k, x in enumerate(xs):
                        if k == 0:
                            chain.append(B.keys[("c", legs[fi], jt if top else jb)])
                        else:
                            chain.append(B.node(("arm", i, side, top, front, k),
                                                _arm_point(spec, arm, side, x, top, front)))
                    ids[top, front] = chain
                    for a, b in zip(chain[:-1], chain[1:]):
                        B.edge(a, b, "arm", spec.arm_width)
            for k in range(1, n + 1):  # verticals, cross members and web diagonals
                for front in (-1, 1):
                    B.edge(ids[True, front][k], ids[False, front][k], "arm", spec.arm_width * 0.6)
                    B.edge(ids[True, front][k - 1], ids[False, front][k], "arm", spec.arm_width * 0.6)
                B.edge(ids[True, -1][k], ids[True, 1][k], "arm", spec.arm_width * 0.6)
                B.edge(ids[False, -1][k], ids[False, 1][k], "arm", spec.arm_width * 0.6)
                B.edge(ids[True, -1][k - 1] if k % 2 else ids[True, 1][k - 1],
                       ids[True, 1][k] if k % 2 else ids[True, -1][k], "arm", spec.arm_width * 0.6)


def _wires(spec: PylonSpec) -> list[Wire]:
    """Insulator strings, conductor bundles and earth wires (pylon frame, before placement)."""
    wires = []
    ys = np.linspace(0.0, spec.wire_reach, int(spec.wire_reach / 0.5) + 1)[1:]
    for i, arm in enumerate(spec.arms):
        for side in (1, -1):
            for a in arm.attach:
                p_top = _arm_point(spec, arm, side, a, top=False, front=1)
                p_top[1] = 0.0
                if arm.earth:
                    clamp = p_top
                else:
                    clamp = p_top - [0, 0, spec.insulator]
                    if spec.insulator_style == "V":
                        for dx in (-0.9, 0.9):
                            ax = np.clip(a + dx, spec.half_widths(arm.height)[0][0], arm.span)
                            hang = _arm_point(spec, arm, side, ax, top=False, front=1)
                            hang[1] = 0.0
                            wires.append(Wire("insulator", np.array([hang, clamp]), 0.22, i, side, hang))
                    else:
                        wires.append(Wire("insulator", np.array([p_top, clamp]), 0.22, i, side, p_top))
                n_sub = 1 if arm.earth else max(1, spec.bundle)
                for k in range(n_sub):
                    dx = (k - (n_sub - 1) / 2) * 0.4
                    for way in (1, -1):
                        pts = np.c_[np.full(len(ys), clamp[0] + side * dx), way * ys,
                                    clamp[2] - spec.wire_slope * ys + ys ** 2 / 3000.0]
                        pts = np.vstack([clamp + [side * dx, 0, 0], pts])
                        wires.append(Wire("earth" if arm.earth else "conductor", pts, 0.03, i, side, clamp))
    if not any(a.earth for a in spec.arms):  # an earth wire on the peak
        top = np.array([0.0, 0.0, spec.height])
        for way in (1, -1):
            pts = np.vstack([top, np.c_[np.zeros(len(ys)), way * ys, spec.height - 0.5 * spec.wire_slope * ys]])
            wires.append(Wire("earth", pts, 0.02, -1, 0, top))
    return wires


def _rotation(spec: PylonSpec) -> np.ndarray:
    a = math.radians(spec.azimuth)
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])


def build_pylon(spec: PylonSpec | str = "donau") -> tuple[Lattice, list[Wire]]:
    """The pylon's truth lattice and its wires, both placed (local frame, offset ``spec.origin``).

    ``lattice.meta["pylon"]``: ``legs`` (four polylines foot to top), ``body_height`` (their height
    span), ``arms`` (per level: height, span each side, tips), ``attachments`` (where each wire
    leaves the pylon), and ``meta["member_face"]`` (the face of each body member, -1 elsewhere).
    A :class:`.pylon_families.FamilySpec` (any family, any bracing) is built by
    :func:`.pylon_families.build_family`.
    """
    spec = pylon_spec(spec) if isinstance(spec, str) else spec
    if spec.KINDS is not PYLON_TYPES:
        from .pylon_families import build_family

        return build_family(spec)
    B = _Builder()
    zl = _levels(spec)
    _body(B, spec, zl)
    _arms(B, spec, zl)
    R = _rotation(spec)
    nodes = np.array(B.pos) @ R.T
    edges = np.array(B.edges, dtype=np.int64)
    deg = np.bincount(edges.ravel(), minlength=len(nodes))
    kind = np.where(deg >= 3, NODE_JOINT, np.where(deg == 1, NODE_END, NODE_OTHER)).astype(np.int8)
    wires = _wires(spec)
    for w in wires:
        w.points = w.points @ R.T
        w.attachment = w.attachment @ R.T
    legs = [(np.array([_corner(spec, leg, z) for z in (0.0, spec.waist_height, spec.body_top, spec.height)]) @ R.T)
            .tolist() for leg in range(4)]
    arms = []
    for i, a in enumerate(spec.arms):
        tips = [(_arm_point(spec, a, s, a.span, True, 1) * [1, 0, 1]) @ R.T for s in (1, -1)]
        arms.append({"height": a.height, "span": [a.span, a.span], "root": float(spec.half_widths(a.height)[0][0]),
                     "tips": [t.tolist() for t in tips], "earth": a.earth})
    meta = {"generator": "towerskel.synthetic.pylons", "spec": spec.to_dict(), "axis": [0.0, 0.0, 1.0],
            "member_width": B.width, "member_face": B.face,
            "pylon": {"type": spec.kind, "legs": legs, "body_height": spec.height, "foot": 0.0,
                      "arms": arms, "arm_direction": (R @ [1.0, 0.0, 0.0]).tolist(),
                      "line_direction": (R @ [0.0, 1.0, 0.0]).tolist(),
                      "attachments": _attachments(wires)}}
    lat = Lattice(nodes=nodes, edges=edges, offset=np.array(spec.origin), node_kind=kind, edge_class=list(B.cls),
                  meta=meta)
    lat.validate()
    return lat, wires


def _attachments(wires: list[Wire]) -> list[dict]:
    seen, out = set(), []
    for w in wires:
        key = (w.arm, w.side, tuple(np.round(w.attachment, 3)), w.kind == "insulator")
        if key in seen or (w.kind == "conductor"):
            continue
        seen.add(key)
        out.append({"arm": w.arm, "side": w.side, "kind": w.kind, "position": w.attachment.tolist()})
    return out


#: per-member meta keys (one entry per edge), left out of the truth file's header
PYLON_MEMBER_KEYS = ("member_width", "member_face", "member_bracing", "member_part", "member_role", "member_points",
                     "member_seen")


# ------------------------------------------------------------------------------------------------ scan
def sample_pylon(spec: PylonSpec | str = "donau", seed: int = 0, with_labels: bool = False,
                 source: str | None = None):
    """The pylon (:func:`build_pylon`) scanned from the air: ``(cloud, truth, wires)``, and the
    per-point labels as a fourth item with ``with_labels`` (>= 0: the pylon member hit; see
    :mod:`.airborne` for the others).  The cloud's classification holds the delivered classes."""
    from .airborne import scan

    spec = pylon_spec(spec) if isinstance(spec, str) else spec
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed must be a whole number >= 0, got {seed!r}")
    truth, wires = build_pylon(spec)
    cloud, labels = scan(truth, wires, spec, seed, source or f"synthetic {spec.kind} pylon seed {seed}")
    return (cloud, truth, wires, labels) if with_labels else (cloud, truth, wires)


def write_pylon(out_dir, spec: PylonSpec | str = "donau", seed: int = 0, dxf: bool = True, name: str = "pylon",
                type_name: str | None = None) -> dict:
    """Scan a pylon from the air and write ``<name>.laz`` (global coordinates, classification),
    ``<name>_truth.txt`` (the members, class column), ``<name>_truth.dxf`` and ``<name>.json`` (the
    spec, the counts per class and the scorer's truth: body, arm levels, attachment points).  Returns
    the paths, the truth lattice, the point count and the seconds."""
    spec = pylon_spec(spec) if isinstance(spec, str) else spec
    return write_scanned_pylon(out_dir, spec, seed, lambda: sample_pylon(spec, seed, with_labels=True), dxf=dxf,
                               name=name, type_name=type_name)


def write_scanned_pylon(out_dir, spec, seed: int, sample, dxf: bool = True, name: str = "pylon",
                        type_name: str | None = None, scan: dict | None = None) -> dict:
    """Write what ``sample()`` returns (``(cloud, truth, wires, labels)`` of any scanner) as
    :func:`write_pylon` does; ``scan`` (the scanner's knobs) goes into the JSON file and the truth's
    header when given."""
    from ..export.text_format import write_lattice_text
    from ..io.las_write import write_las
    from ..atomic_write import atomic_output

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputFileError(f"cannot create the output folder: {exc.strerror or exc}", out) from None
    t0 = time.perf_counter()
    cloud, truth, wires, labels = sample()
    seconds = {"scan": time.perf_counter() - t0}
    t0 = time.perf_counter()
    paths = {"cloud": out / f"{name}.laz", "truth": out / f"{name}_truth.txt", "info": out / f"{name}.json"}
    write_las(paths["cloud"], cloud)
    meta = {k: v for k, v in truth.meta.items() if k not in PYLON_MEMBER_KEYS and k != "pylon"}
    file_truth = Lattice(truth.nodes, truth.edges, truth.offset, node_kind=truth.node_kind,
                         edge_class=truth.edge_class, meta=meta)
    header = {"source": "towerskel generate --pylon", "pylon": spec.kind, "seed": int(seed)}
    if scan is not None:
        header["scan"] = scan.get("kind", "")
    write_lattice_text(file_truth, paths["truth"], header=header)
    paths["truth_dxf"] = None
    if dxf:
        from ..export.dxf import write_dxf

        paths["truth_dxf"] = write_dxf(truth, out / f"{name}_truth.dxf")
    codes, counts = np.unique(cloud.classification, return_counts=True)
    info = {"pylon": type_name or spec.kind, "seed": int(seed), "points": len(cloud),
            "points_by_class": {int(c): int(n) for c, n in zip(codes, counts)},
            "pylon_points": int((labels >= 0).sum()), "spec": spec.to_dict(),
            "cloud_offset": cloud.offset.tolist(), "truth_offset": truth.offset.tolist(),
            "truth": truth.meta["pylon"], "members": truth.n_edges,
            "members_by_class": truth.class_counts(),
            **{k: truth.meta[k] for k in PYLON_MEMBER_KEYS[2:] if k in truth.meta},
            "files": {k: Path(v).name if v else None for k, v in paths.items()}}
    if scan is not None:
        info["scan"] = scan
    with atomic_output(paths["info"], "w", encoding="utf-8") as fh:
        fh.write(json.dumps(info, indent=2) + "\n")
    seconds["write"] = time.perf_counter() - t0
    return {**paths, "truth_lattice": truth, "n_points": len(cloud), "seconds": seconds, "info_dict": info}


def read_pylon_truth(path) -> dict:
    """The scorer's truth (``truth`` of a pylon's JSON file, with the offset), for :mod:`towerskel.core.sparse`."""
    try:
        info = json.loads(Path(path).read_text(encoding="utf-8"))
        return {**info["truth"], "offset": info["truth_offset"]}
    except (OSError, ValueError, KeyError) as exc:
        raise InputFileError(f"not a pylon's truth file: {exc}", path) from None
