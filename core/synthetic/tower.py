"""Geometry of a synthetic steel lattice tower: the ground truth.

:class:`TowerSpec` describes a tower (size, taper, section, bracing, member
sizes, ancillary items, tilt, georeferencing, and the defaults for sampling
its cloud); :func:`build_tower` turns it into a :class:`Lattice` whose nodes
are the true joints and whose edges are the true members, each with its
class (``leg``, ``diagonal``, ``horizontal``, ``plan``, or ``other`` for the
antenna pole, arms, panel antennas and the ladder).

Modelling decisions
-------------------
* A member runs from joint to joint.  A leg is split at every level joint
  (and at the mid-height joint of a K panel); an X-brace's two diagonals are
  bolted where they cross, so the crossing is a joint of degree 4 and each
  diagonal is two members; plan bracing is an X (4 legs) or a Y (3 legs)
  with a joint at the tower axis.
* The faces of one level are planar trapezoids (legs are straight over the
  whole taper), so X crossings are exact intersections.
* Ancillary items (class ``other``) are for precision only: the scorer
  counts lattice length near them as correct but does not ask for them in
  recall.  Their joints (ladder rungs, arm ends) are not "true joints".
* Partial towers (``cut_height``, ``missing_face``): the truth leaves out
  the members the cloud does not show (see :mod:`.partial`); ``meta``
  then holds ``partial`` with the number of members left out.
* Coordinates: the base centre is the local origin; the tower is turned by
  ``azimuth_deg`` about the vertical, then tilted by ``tilt_deg`` towards
  ``tilt_azimuth_deg`` about the base centre; ``origin`` becomes the
  lattice's offset (global = local + origin).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from ..errors import ParameterError
from ..lattice import NODE_END, NODE_JOINT, NODE_OTHER, Lattice
from .crossings import PLANE, back_to_back, crossing_layout, flange_hint, outward_normal, split_trim
from .partial import leave_out

SECTIONS = ("rectangular", "square", "triangular")
BRACINGS = ("X", "K", "single")
PROFILES = ("angle", "box", "round")
STRUCTURAL_CLASSES = ("leg", "diagonal", "horizontal", "plan")

#: The fields of :class:`TowerSpec` that shape the sampled cloud, not the truth (``sample_cloud`` options).
CLOUD_FIELDS = ("noise", "fuzz_fraction", "fuzz_sigma", "blob_fraction", "blob_sigma", "blob_spacing", "blob_offset",
                "outlier_fraction", "outlier_margin", "ground_fraction", "ground_margin", "vegetation_fraction",
                "vegetation_height", "gap_fraction", "gap_length", "density_falloff", "density_variation",
                "merge_overlaps", "spacing", "quantize")

#: (field, low, high, high bound excluded) for the cloud options (a range field: both ends).
_CLOUD_RANGES = (
    ("noise", 0.0, 10.0, False), ("fuzz_fraction", 0.0, 1.0, False), ("fuzz_sigma", 0.0, 5.0, False),
    ("blob_fraction", 0.0, 1.0, True), ("blob_sigma", 0.0, 5.0, False), ("blob_spacing", 0.01, 1000.0, False),
    ("blob_offset", 0.0, 10.0, False), ("outlier_fraction", 0.0, 1.0, True), ("outlier_margin", 0.0, 100.0, False),
    ("ground_fraction", 0.0, 1.0, True), ("ground_margin", 0.0, 1000.0, False), ("gap_fraction", 0.0, 1.0, False),
    ("gap_length", 0.0, 1000.0, False), ("density_falloff", 0.0, 1.0, True), ("density_variation", 0.0, 10.0, False),
    ("spacing", 0.0, 1.0, False), ("vegetation_fraction", 0.0, 1.0, True), ("vegetation_height", 0.1, 20.0, False),
    ("quantize", 0.0, 1.0, False),
)

_BRACING_ALIASES = {"x": "X", "k": "K", "single": "single", "single-diagonal": "single", "z": "single",
                    "diagonal": "single"}


@dataclass
class TowerSpec:
    """Everything that defines a synthetic tower and the default look of its cloud.

    Lengths in metres, angles in degrees.  ``base``/``top`` are (width along
    x, depth along y) of the section for a 4-leg tower and (side, side) for a
    triangular one.
    """

    # --- overall shape
    height: float = 35.0
    base: tuple[float, float] = (4.0, 3.57)
    top: tuple[float, float] = (1.80, 1.80)
    taper_levels: int = 5  # levels over which the section shrinks from base to top
    straight_levels: int = 4  # levels of constant (top) section above them
    taper_height_share: float = 0.6  # share of the height taken by the taper levels
    level_heights: tuple[float, ...] | None = None  # explicit heights of the levels (bottom first)
    section: str = "rectangular"  # rectangular | square | triangular
    # --- bracing
    bracing: str | tuple[str, ...] = "X"  # X | K | single, for all faces or one per face
    horizontals: bool = True  # a horizontal on every face at each level joint (not at the ground)
    base_horizontals: bool = False  # also at ground level
    plan_levels: tuple[int, ...] | None = None  # level joints (1 = top of level 1) with plan bracing; None: auto
    # --- member sizes (outer width of the angle / box / tube section)
    leg_width: tuple[float, float] = (0.12, 0.08)  # at the base, at the top
    diagonal_width: float = 0.06
    diagonal_width_top: float | None = None  # the diagonals' width at the top (None: diagonal_width everywhere)
    horizontal_width: float = 0.07
    plan_width: float = 0.05
    profile: str = "angle"  # section of legs and bracing: angle | box | round
    # --- how the diagonals of an X panel meet at their crossing (see .crossings), shares of the X panels
    crossing_back_to_back: float = 0.0  # angles bolted back to back: axes (w_a + w_b) / 4 + packing apart
    crossing_packing: tuple[float, float] = (0.005, 0.025)  # ... the gap between their flanges (a range), m
    crossing_split: float = 0.0  # one diagonal continuous, the other cut at the crossing (coplanar)
    crossing_horizontal: float = 0.0  # a horizontal through the crossing (leg to leg at its height)
    crossing_redundant: float = 0.0  # a redundant member through it (lower horizontal's middle to the upper's)
    crossing_seed: int = 0  # the draws of the panels' crossings
    # --- ancillary items (class "other")
    pole: bool = True
    pole_length: float = 3.0  # above the top
    pole_width: float = 0.114
    arms: int = 3  # panel antennas on this many arms around the pole
    arm_height: float = 1.8  # above the top
    arm_length: float = 1.2
    arm_width: float = 0.06
    antenna_size: tuple[float, float, float] = (1.4, 0.30, 0.10)  # height, width, depth of a panel
    ladder: bool = True
    ladder_width: float = 0.40
    rung_spacing: float = 0.30
    # --- appliances of operators (see .appliances): a layout name ("" none, busy, random, light) and its seed;
    # with a layout the pole carries no arms of its own (the layout's mounts replace them)
    appliances: str = ""
    appliance_seed: int = 0
    # --- placement
    azimuth_deg: float = 0.0
    tilt_deg: float = 0.0
    tilt_azimuth_deg: float = 0.0
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)  # global position of the base centre
    # --- known deformations and antenna orientation, for inspections (see .deform)
    twist_deg: float = 0.0  # rotation of the top about the axis, growing linearly with height
    bow_m: float = 0.0  # rise at mid-panel of one bowed leg panel (0: none)
    bow_leg: int = 0  # ... of this leg (counter-clockwise from the -x/-y corner)
    bow_level: int = 1  # ... between level joints bow_level and bow_level + 1
    bow_turn_deg: float = 0.0  # ... bowing outward, turned by this much about the leg
    antenna_downtilt_deg: float | tuple[float, ...] = 0.0  # mechanical downtilt of the panels (one, or one each)
    # --- partial towers (the truth leaves out what the cloud does not show, see .partial)
    cut_height: float | None = None  # nothing above this height (metres above the base): the top is missing
    missing_face: int | None = None  # this face (0 = between legs 0 and 1, counter-clockwise) shows no bracing
    # --- defaults for the sampled cloud (see sample_cloud)
    noise: float = 0.015  # gaussian jitter, metres (standard deviation per axis)
    fuzz_fraction: float = 0.0  # share of the member points with a further, wider jitter
    fuzz_sigma: float = 0.08  # ... of this standard deviation per axis, metres
    blob_fraction: float = 0.03  # share of points in fuzzy blobs near members
    blob_sigma: tuple[float, float] = (0.015, 0.05)  # range of the blobs' gaussian spread, metres
    blob_spacing: float = 2.5  # at most one blob per this many metres of structural members
    blob_offset: tuple[float, float] = (0.0, 0.06)  # range of a member blob's centre distance from the surface, m
    outlier_fraction: float = 0.005  # share of points scattered in the bounding box
    outlier_margin: float = 1.0  # ... of the truth grown by this much on every side, metres
    ground_fraction: float = 0.0  # share of points on the ground around the base (0: no ground)
    ground_margin: float = 3.0  # the ground patch reaches this far beyond the base section, metres
    vegetation_fraction: float = 0.0  # share of points in bushes around the legs' feet (not in the truth)
    vegetation_height: float = 2.0  # the bushes' tops reach up to this height above the base, metres
    gap_fraction: float = 0.12  # share of members with an occlusion gap
    gap_length: tuple[float, float] = (0.10, 0.35)  # gap length range, metres
    density_falloff: float = 0.5  # density at the top is (1 - falloff) of the density at the ground
    density_variation: float = 0.3  # amplitude of the smooth azimuthal density variation
    merge_overlaps: bool = False  # members overlapping at a joint get one surface's density, not the sum
    spacing: float = 0.0  # at most one member point per cube of this side, metres (0: no limit)
    quantize: float = 0.0  # round global coordinates to multiples of this, metres (LAS: 0.001); 0: off

    def __post_init__(self):
        self.section = str(self.section).lower()
        if self.section not in SECTIONS:
            raise ParameterError(f"section must be one of {', '.join(SECTIONS)}, not {self.section!r}")
        self.profile = str(self.profile).lower()
        if self.profile not in PROFILES:
            raise ParameterError(f"profile must be one of {', '.join(PROFILES)}, not {self.profile!r}")
        self.base = tuple(float(v) for v in np.broadcast_to(self.base, 2))
        self.top = tuple(float(v) for v in np.broadcast_to(self.top, 2))
        self.origin = tuple(float(v) for v in self.origin)
        self.leg_width = tuple(float(v) for v in np.broadcast_to(self.leg_width, 2))
        self.crossing_packing = tuple(float(v) for v in np.broadcast_to(self.crossing_packing, 2))
        self.blob_sigma = tuple(float(v) for v in np.broadcast_to(self.blob_sigma, 2))
        self.blob_offset = tuple(float(v) for v in np.broadcast_to(self.blob_offset, 2))
        if self.plan_levels is not None:
            self.plan_levels = tuple(int(v) for v in self.plan_levels)
        if self.level_heights is not None:
            self.level_heights = tuple(float(v) for v in self.level_heights)
        self.bracing = _normalise_bracing(self.bracing, self.n_legs)
        from .appliances import check_layout

        self.appliances = check_layout(self.appliances)
        if isinstance(self.appliance_seed, bool) or int(self.appliance_seed) != self.appliance_seed \
                or self.appliance_seed < 0:
            raise ParameterError(f"appliance_seed must be a whole number >= 0, got {self.appliance_seed!r}")
        self.appliance_seed = int(self.appliance_seed)
        for f in fields(self):  # NaN passes every bound below (comparisons are false): refuse it first
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            if any(isinstance(x, float) and not math.isfinite(x) for x in vals):
                raise ParameterError(f"{f.name} must be finite, got {v}")
        if self.height <= 0 or min(self.base) <= 0 or min(self.top) <= 0:
            raise ParameterError("height, base and top sizes must be positive")
        if not (1.0 <= self.height <= 1000.0 and max(self.base) <= 100.0 and max(self.top) <= 100.0):
            raise ParameterError(f"height must be 1-1000 m and base/top sizes at most 100 m, got height {self.height:g} m, "
                                 f"base {self.base}, top {self.top}")
        if self.taper_levels < 0 or self.straight_levels < 0 or self.n_levels < 1:
            raise ParameterError("the tower needs at least one level")
        if self.level_heights is not None:
            if len(self.level_heights) != self.n_levels or min(self.level_heights) <= 0:
                raise ParameterError(f"level_heights needs {self.n_levels} positive values")
        if not 0 < self.taper_height_share < 1 and self.taper_levels and self.straight_levels:
            raise ParameterError("taper_height_share must lie strictly between 0 and 1")
        if self.cut_height is not None:
            self.cut_height = float(self.cut_height)
            if not 0 < self.cut_height:
                raise ParameterError(f"cut_height must be above the ground (> 0 m), got {self.cut_height:g}")
        if self.missing_face is not None:
            if isinstance(self.missing_face, bool) or int(self.missing_face) != self.missing_face \
                    or not 0 <= int(self.missing_face) < self.n_legs:
                raise ParameterError(f"missing_face must be a face number 0-{self.n_legs - 1}, "
                                     f"got {self.missing_face!r}")
            self.missing_face = int(self.missing_face)
        if self.diagonal_width_top is not None and not 0 < self.diagonal_width_top <= 2.0:
            raise ParameterError(f"diagonal_width_top must lie in (0, 2] m, got {self.diagonal_width_top}")
        from .crossings import check_crossing_options

        check_crossing_options(self)
        self._check_cloud_options()

    def _check_cloud_options(self) -> None:
        """Every cloud option in its range (one-line errors naming the option)."""
        for name, lo, hi, hi_open in _CLOUD_RANGES:
            v = getattr(self, name)
            if not all(lo <= x and (x < hi if hi_open else x <= hi) for x in (v if isinstance(v, tuple) else (v,))):
                raise ParameterError(f"{name} must lie in [{lo:g}, {hi:g}{')' if hi_open else ']'}, got {v}")
        for name in ("blob_sigma", "blob_offset", "gap_length"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ParameterError(f"{name} is a range (low, high): low {lo:g} is above high {hi:g}")
        if self.blob_sigma[0] <= 0:
            raise ParameterError(f"blob_sigma must be positive, got {self.blob_sigma}")
        if self.blob_fraction + self.outlier_fraction + self.ground_fraction + self.vegetation_fraction >= 1:
            raise ParameterError("blob_fraction + outlier_fraction + ground_fraction + vegetation_fraction must stay "
                                 "below 1")

    # -------------------------------------------------------------- derived
    @property
    def n_legs(self) -> int:
        return 3 if self.section == "triangular" else 4

    @property
    def n_levels(self) -> int:
        return self.taper_levels + self.straight_levels

    def level_z(self) -> np.ndarray:
        """Heights of the level joints, ground first: ``n_levels + 1`` values from 0 to ``height``."""
        if self.level_heights is not None:
            h = np.array(self.level_heights, dtype=np.float64)
            h *= self.height / h.sum()
        elif self.taper_levels and self.straight_levels:
            ht = self.height * self.taper_height_share
            h = np.r_[np.full(self.taper_levels, ht / self.taper_levels),
                      np.full(self.straight_levels, (self.height - ht) / self.straight_levels)]
        else:
            h = np.full(self.n_levels, self.height / self.n_levels)
        return np.r_[0.0, np.cumsum(h)]

    def plan_joints(self) -> tuple[int, ...]:
        """Level joints with plan bracing: ``plan_levels``, or by default every second joint
        from the third, the top of the taper and the top (3, 5, 7, 9 for the case study)."""
        if self.plan_levels is not None:
            return self.plan_levels
        nl = self.n_levels
        auto = set(range(3, nl + 1, 2)) | {nl} | ({self.taper_levels} if self.taper_levels else set())
        return tuple(sorted(j for j in auto if j >= 1))

    def to_dict(self) -> dict:
        d = asdict(self)
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict) -> "TowerSpec":
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ParameterError(f"unknown tower parameter(s): {', '.join(unknown)}")
        return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()})

    def with_(self, **changes) -> "TowerSpec":
        return replace(self, **changes)


def _normalise_bracing(bracing, n_faces: int) -> tuple[str, ...]:
    items = [bracing] if isinstance(bracing, str) else list(bracing)
    out = []
    for b in items:
        key = _BRACING_ALIASES.get(str(b).strip().lower())
        if key is None:
            raise ParameterError(f"bracing must be X, K or single (single-diagonal), not {b!r}")
        out.append(key)
    if len(set(out)) == 1:  # one pattern for every face (also after changing the number of legs)
        out = out[:1] * n_faces
    if len(out) != n_faces:
        raise ParameterError(f"bracing needs one pattern or {n_faces} (one per face), got {len(out)}")
    return tuple(out)


# ------------------------------------------------------------------ builder
class _Builder:
    """Collects nodes by key and members with their attributes."""

    def __init__(self):
        self.pos: list[np.ndarray] = []
        self.keys: dict = {}
        self.edges: list[tuple[int, int]] = []
        self.cls: list[str] = []
        self.item: list[str] = []
        self.width: list[float] = []
        self.depth: list[float] = []
        self.profile: list[str] = []
        self.uhint: list[np.ndarray] = []
        self.face: list[int] = []  # face of a bracing member or horizontal, -1 for the others
        self.end_offset: list[np.ndarray] = []  # (2, 3) per member: its axis's offset from its nodes at each end

    def node(self, key, p) -> int:
        if key not in self.keys:
            self.keys[key] = len(self.pos)
            self.pos.append(np.asarray(p, dtype=np.float64))
        return self.keys[key]

    def edge(self, a: int, b: int, cls: str, item: str, width: float, profile: str,
             depth: float | None = None, uhint=None, face: int = -1, end_offset=None) -> None:
        if a == b:
            return
        self.end_offset.append(np.zeros((2, 3)) if end_offset is None else np.asarray(end_offset, dtype=np.float64))
        self.face.append(int(face))
        self.edges.append((a, b))
        self.cls.append(cls)
        self.item.append(item)
        self.width.append(float(width))
        self.depth.append(float(width if depth is None else depth))
        self.profile.append(profile)
        self.uhint.append(np.zeros(3) if uhint is None else np.asarray(uhint, dtype=np.float64))


def _section_corners(spec: TowerSpec, size: tuple[float, float]) -> np.ndarray:
    """Leg positions (n_legs, 2) in plan, counter-clockwise; face i joins leg i and leg i+1."""
    w, d = size
    if spec.section == "triangular":
        s = w
        r = s / math.sqrt(3.0)
        return np.array([[-s / 2, -r / 2], [s / 2, -r / 2], [0.0, r]])
    if spec.section == "square":
        d = w
    return np.array([[-w / 2, -d / 2], [w / 2, -d / 2], [w / 2, d / 2], [-w / 2, d / 2]])


def _line_intersection(p1, p2, q1, q2) -> np.ndarray:
    """Mid-point of the closest approach of lines p1p2 and q1q2 (their crossing when coplanar)."""
    u, v, w0 = p2 - p1, q2 - q1, p1 - q1
    a, b, c, d, e = u @ u, u @ v, v @ v, u @ w0, v @ w0
    den = a * c - b * b
    s = (b * e - c * d) / den
    t = (a * e - b * d) / den
    return 0.5 * ((p1 + s * u) + (q1 + t * v))


def _diagonal_width(spec: TowerSpec, z: float) -> float:
    """The diagonals' width at height ``z``: ``diagonal_width``, or from it at the base to
    ``diagonal_width_top`` at the top."""
    if spec.diagonal_width_top is None:
        return spec.diagonal_width
    return float(np.interp(z, [0.0, spec.height], [spec.diagonal_width, spec.diagonal_width_top]))


def _x_diagonals(B: "_Builder", pc, corners, ids, ic: int, X: np.ndarray, w: float, prof: str, f: int) -> None:
    """The four halves of an X panel's diagonals, from each corner to the crossing ``ic`` at ``X``, as
    ``pc`` (:class:`.crossings.PanelCrossing`) has them meet: in the face plane, back to back (each
    diagonal's axis shifted out of the plane, its outstanding flange away from the other), or one
    diagonal cut at the crossing (its halves ending at the continuous one's edge)."""
    BL, BR, TL, TR = corners
    iBL, iBR, iTL, iTR = ids
    halves = ((iBL, BL, 0), (iTR, TR, 0), (iBR, BR, 1), (iTL, TL, 1))  # (node, position, diagonal)
    if pc.kind == "back-to-back" and prof == "angle":
        normal = outward_normal(BL, BR, TL, TR)
        shifts = back_to_back(normal, w, w, pc.packing)
        sides = (normal, -normal)
        for end, p, k in halves:
            B.edge(end, ic, "diagonal", "diagonal", w, prof, face=f, uhint=flange_hint(sides[k], X - p),
                   end_offset=(shifts[k], shifts[k]))
    elif pc.kind == "split":
        cont = pc.continuous
        trim = split_trim(TR - BL, TL - BR, w)
        for end, p, k in halves:
            off = None
            if k != cont:  # the cut one: its end at the crossing stops short, towards its corner
                back = (p - X) / max(float(np.linalg.norm(p - X)), 1e-12)
                off = (np.zeros(3), trim * back)
            B.edge(end, ic, "diagonal", "diagonal", w, prof, face=f, end_offset=off)
    else:
        for end, _, _ in halves:
            B.edge(end, ic, "diagonal", "diagonal", w, prof, face=f)


def _rotation(spec: TowerSpec) -> np.ndarray:
    az = math.radians(spec.azimuth_deg)
    rz = np.array([[math.cos(az), -math.sin(az), 0.0], [math.sin(az), math.cos(az), 0.0], [0.0, 0.0, 1.0]])
    if spec.tilt_deg == 0:
        return rz
    ta = math.radians(spec.tilt_azimuth_deg)
    k = np.array([-math.sin(ta), math.cos(ta), 0.0])  # rotating about k moves +z towards (cos ta, sin ta)
    th = math.radians(spec.tilt_deg)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    rt = np.eye(3) + math.sin(th) * kx + (1 - math.cos(th)) * (kx @ kx)
    return rt @ rz


def build_tower(spec: TowerSpec | None = None) -> Lattice:
    """The ground-truth lattice of ``spec`` (default: the case-study tower).

    ``meta`` holds ``spec`` (dict), ``levels_z``, ``axis`` (unit vector of the
    tower axis), and per member ``member_item`` (leg, diagonal, ..., pole,
    arm, antenna, ladder_rail, ladder_rung), ``member_width``,
    ``member_depth``, ``member_profile`` and ``member_uhint`` for the cloud
    sampler.
    """
    spec = spec or TowerSpec()
    zl = spec.level_z()
    nl, n = spec.n_levels, spec.n_legs
    sizes = []
    for j in range(nl + 1):
        f = min(j, spec.taper_levels) / spec.taper_levels if spec.taper_levels else 1.0
        sizes.append(tuple(spec.base[i] + (spec.top[i] - spec.base[i]) * f for i in range(2)))
    corners = np.stack([_section_corners(spec, s) for s in sizes])  # (nl+1, n, 2)

    def corner(leg: int, j: int) -> np.ndarray:
        return np.r_[corners[j, leg], zl[j]]

    B = _Builder()
    prof = spec.profile
    layout = crossing_layout(spec, nl, n)
    hmid: dict = {}  # (face, level) -> the node in the middle of that horizontal (a redundant member's end)
    leg_nodes: list[list[tuple[float, int]]] = [[] for _ in range(n)]
    for j in range(nl + 1):
        for leg in range(n):
            leg_nodes[leg].append((zl[j], B.node(("c", leg, j), corner(leg, j))))

    # face bracing, panel by panel
    for j in range(nl):
        for f in range(n):
            a, b = f, (f + 1) % n
            BL, BR, TL, TR = corner(a, j), corner(b, j), corner(a, j + 1), corner(b, j + 1)
            iBL, iBR, iTL, iTR = (B.keys[("c", a, j)], B.keys[("c", b, j)], B.keys[("c", a, j + 1)],
                                  B.keys[("c", b, j + 1)])
            w = _diagonal_width(spec, 0.5 * (zl[j] + zl[j + 1]))
            pattern = spec.bracing[f]
            if pattern == "X":
                X = _line_intersection(BL, TR, BR, TL)
                ic = B.node(("x", j, f), X)
                pc = layout.get((j, f), PLANE)
                _x_diagonals(B, pc, (BL, BR, TL, TR), (iBL, iBR, iTL, iTR), ic, X, w, prof, f)
                if pc.through == "horizontal":  # leg to leg at the crossing's height, the legs jointed there
                    s_ = (X[2] - zl[j]) / (zl[j + 1] - zl[j])
                    ends = []
                    for leg, lo_, hi_ in ((a, BL, TL), (b, BR, TR)):
                        ih = B.node(("xh", leg, j, round(float(X[2]), 6)), lo_ + s_ * (hi_ - lo_))
                        if all(i != ih for _, i in leg_nodes[leg]):
                            leg_nodes[leg].append((float(X[2]), ih))
                        ends.append(ih)
                    B.edge(ends[0], ic, "horizontal", "horizontal", spec.horizontal_width, prof, face=f)
                    B.edge(ic, ends[1], "horizontal", "horizontal", spec.horizontal_width, prof, face=f)
                elif pc.through == "redundant" and spec.horizontals and (j >= 1 or spec.base_horizontals):
                    # the lower horizontal's middle to the upper one's, through the crossing
                    mids = []
                    for lev, p, q in ((j, BL, BR), (j + 1, TL, TR)):
                        mids.append(hmid.setdefault((f, lev), B.node(("hm", f, lev), 0.5 * (p + q))))
                    B.edge(mids[0], ic, "diagonal", "redundant", w, prof, face=f)
                    B.edge(ic, mids[1], "diagonal", "redundant", w, prof, face=f)
            elif pattern == "single":
                if (j + f) % 2 == 0:
                    B.edge(iBL, iTR, "diagonal", "diagonal", w, prof, face=f)
                else:
                    B.edge(iBR, iTL, "diagonal", "diagonal", w, prof, face=f)
            else:  # K: both diagonals meet at mid-height of the face's first leg
                zm = 0.5 * (zl[j] + zl[j + 1])
                im = B.node(("k", a, j), 0.5 * (BL + TL))
                leg_nodes[a].append((zm, im))
                B.edge(im, iBR, "diagonal", "diagonal", w, prof, face=f)
                B.edge(im, iTR, "diagonal", "diagonal", w, prof, face=f)

    # legs: consecutive joints along each leg
    for leg in range(n):
        chain = sorted(leg_nodes[leg])
        for (za, ia), (zb, ib) in zip(chain[:-1], chain[1:]):
            width = float(np.interp(0.5 * (za + zb), [0.0, spec.height], spec.leg_width))
            B.edge(ia, ib, "leg", "leg", width, prof)

    # horizontals at level joints
    if spec.horizontals:
        for j in range(0 if spec.base_horizontals else 1, nl + 1):
            for f in range(n):
                ends = [B.keys[("c", f, j)], B.keys[("c", (f + 1) % n, j)]]
                if (f, j) in hmid:  # a redundant member meets it in the middle
                    ends.insert(1, hmid[(f, j)])
                for ia, ib in zip(ends[:-1], ends[1:]):
                    B.edge(ia, ib, "horizontal", "horizontal", spec.horizontal_width, prof, face=f)

    # plan bracing: X (4 legs) or Y (3 legs) with a joint on the axis
    for j in spec.plan_joints():
        if not 0 <= j <= nl:
            raise ParameterError(f"plan level {j} is outside 0..{nl}")
        ic = B.node(("axis", j), [0.0, 0.0, zl[j]])
        for leg in range(n):
            B.edge(B.keys[("c", leg, j)], ic, "plan", "plan", spec.plan_width, prof)

    # ancillary: pole with arms and panel antennas, ladder
    H = spec.height
    if spec.pole and spec.pole_length > 0:
        base = B.node(("axis", nl), [0.0, 0.0, H])
        top = B.node(("pole", "top"), [0.0, 0.0, H + spec.pole_length])
        if spec.arms and 0 < spec.arm_height < spec.pole_length and not spec.appliances:
            mid = B.node(("pole", "arms"), [0.0, 0.0, H + spec.arm_height])
            B.edge(base, mid, "other", "pole", spec.pole_width, "round")
            B.edge(mid, top, "other", "pole", spec.pole_width, "round")
            ah, aw, ad = spec.antenna_size
            for k in range(spec.arms):
                phi = math.pi / 2 + 2 * math.pi * k / spec.arms
                rad = np.array([math.cos(phi), math.sin(phi), 0.0])
                tang = np.array([-math.sin(phi), math.cos(phi), 0.0])
                end_p = np.array([0.0, 0.0, H + spec.arm_height]) + spec.arm_length * rad
                ie = B.node(("arm", k), end_p)
                B.edge(mid, ie, "other", "arm", spec.arm_width, "round")
                lo = B.node(("ant", k, 0), end_p - [0, 0, ah / 2])
                hi = B.node(("ant", k, 1), end_p + [0, 0, ah / 2])
                B.edge(lo, ie, "other", "antenna", aw, "box", depth=ad, uhint=tang)
                B.edge(ie, hi, "other", "antenna", aw, "box", depth=ad, uhint=tang)
        else:
            B.edge(base, top, "other", "pole", spec.pole_width, "round")
    if spec.ladder:
        inner = np.abs(_section_corners(spec, spec.top)[:, 1]).min()  # distance of the front face from the axis
        y = -0.55 * inner
        rungs = np.arange(spec.rung_spacing, H - 1e-9, spec.rung_spacing) if spec.rung_spacing > 0 else np.zeros(0)
        zs = np.r_[0.0, rungs, H]
        for side, x in enumerate((-spec.ladder_width / 2, spec.ladder_width / 2)):
            ids = [B.node(("rail", side, i), [x, y, z]) for i, z in enumerate(zs)]
            for ia, ib in zip(ids[:-1], ids[1:]):
                B.edge(ia, ib, "other", "ladder_rail", 0.06, "box", depth=0.012, uhint=[1.0, 0.0, 0.0])
        for i in range(1, len(zs) - 1):
            B.edge(B.keys[("rail", 0, i)], B.keys[("rail", 1, i)], "other", "ladder_rung", 0.025, "round")

    plan = None
    if spec.appliances:  # the operators' mounts: members of class "other" (their bodies are surfaces, see .appliances)
        from .appliances import plan_appliances

        plan = plan_appliances(spec)
        for k, bar in enumerate(plan.bars):
            ends = [B.node(("app",) + tuple(np.round(p, 4).tolist()), p) for p in (bar.a, bar.b)]
            B.edge(ends[0], ends[1], "other", bar.item, bar.width, bar.profile, depth=bar.depth, uhint=bar.uhint)

    nodes = np.array(B.pos)
    edges = np.array(B.edges, dtype=np.int64)
    partial = spec.cut_height is not None or spec.missing_face is not None
    if partial:
        n_all = len(edges)
        nodes, edges, src = leave_out(nodes, edges, np.array(B.face), spec.cut_height, spec.missing_face)
        for name in ("cls", "item", "width", "depth", "profile", "uhint", "end_offset"):
            setattr(B, name, [getattr(B, name)[i] for i in src])
        if len(edges) == 0:
            raise ParameterError("the partial tower has no members left (cut_height at the ground?)")
    R = _rotation(spec)
    nodes = nodes @ R.T
    uh = np.array(B.uhint) @ R.T
    end_offset = np.array(B.end_offset).reshape(-1, 2, 3) @ R.T
    structural = np.isin(np.array(B.cls), STRUCTURAL_CLASSES)
    sdeg = np.bincount(edges[structural].ravel(), minlength=len(nodes))
    deg = np.bincount(edges.ravel(), minlength=len(nodes))
    kind = np.where(sdeg >= 3, NODE_JOINT, np.where(deg == 1, NODE_END, NODE_OTHER)).astype(np.int8)
    meta = {
        "generator": "towerskel.synthetic",
        "spec": spec.to_dict(),
        "levels_z": zl.tolist(),
        "axis": (R @ np.array([0.0, 0.0, 1.0])).tolist(),
        "member_item": B.item,
        "member_width": B.width,
        "member_depth": B.depth,
        "member_profile": B.profile,
        "member_uhint": uh.tolist(),
        "member_end_offset": end_offset.tolist(),
    }
    if partial:
        meta["partial"] = {"cut_height": spec.cut_height, "missing_face": spec.missing_face,
                           "members_left_out": int(n_all - len(edges))}
    lat = Lattice(nodes=nodes, edges=edges, offset=np.array(spec.origin), node_kind=kind,
                  edge_class=list(B.cls), meta=meta)
    lat.validate()
    from .deform import deform_tower

    lat = deform_tower(lat, replace(spec, antenna_downtilt_deg=0.0) if spec.appliances else spec)
    if plan is not None:  # (a layout's panels carry their own tilts; antenna_downtilt_deg is for the pole's arms)
        from .appliances import attach_appliances

        attach_appliances(lat, spec, plan)
    return lat


#: Per-member meta keys (one entry per edge); dropped from the text file's header.
MEMBER_META_KEYS = ("member_item", "member_width", "member_depth", "member_profile", "member_uhint",
                    "member_end_offset")


def truth_joints(truth: Lattice) -> np.ndarray:
    """Indices of the true joints: nodes where three or more structural members meet."""
    cls = np.array(truth.edge_class, dtype=object)
    structural = np.isin(cls, STRUCTURAL_CLASSES) if len(cls) else np.zeros(0, bool)
    sdeg = np.bincount(truth.edges[structural].ravel(), minlength=truth.n_nodes)
    return np.flatnonzero(sdeg >= 3)
