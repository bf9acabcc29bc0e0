"""Transmission pylon families with their ground truth: body shapes, heads and bracing per face panel.

:data:`FAMILIES` (one line each in :data:`FAMILY_NOTES`):

* ``donau``, ``single``, ``barrel`` -- the airborne generator's three types (:mod:`.pylons`); with
  their nominal bracing (X everywhere, horizontals at every level, plan bracing at the waist and
  the arms) :func:`build_family` gives the same members as :func:`.pylons.build_pylon`;
* ``cathead`` -- the body's top splits at the neck into two inclined lattice columns that widen to
  the shoulders (short arms with the outer phases) and lean in again to a top beam: an empty window
  where the middle phase hangs, no member across it;
* ``wineglass`` -- at the neck the body splits into two V-shaped columns (steep, then flaring: a
  glass) carrying a wide top beam with cantilevered ends (outer phases outside the V, the middle in
  the window);
* ``delta`` -- like the wine-glass with a triangular head: straight columns from the neck to the ends
  of the beam, short stubs beyond them for the outer phases;
* ``tension`` -- a dry-type tension (dead-end) tower: heavy body with an earth-wire peak, cross-arms
  of different lengths on the two sides, tension strings along the line, jumper loops held by jumper
  supports (small frames under the arm tips with a suspension string);
* ``double`` -- double circuit: three arms a side, the middle one longest, an earth-wire peak;
* ``portal`` -- two lattice masts joined by a lattice cross beam carrying three phases.

Bodies are square or rectangular, with or without a knee (:attr:`FamilySpec.knee`).  Each body
section (below / above the waist) has its own bracing (:data:`BRACINGS`): ``X`` (one X a panel,
bolted where the diagonals cross), ``diamond`` (staggered X: each X spans two panels, the crossing
points of neighbouring faces one panel apart), ``K`` (both diagonals of a panel meet at mid-height
of one leg), ``single`` (one diagonal a panel, alternating), ``X+redundant`` (X with secondary
members: each half-diagonal split at its middle, a horizontal redundant from there to the leg).
Horizontals sit at every level, every second level or only where arms and frames need them
(:attr:`FamilySpec.horizontal_every`); plan bracing at chosen heights only (:attr:`FamilySpec.plan_at`).

What scanned 500 kV lattice towers show and the families above did not, as options (their defaults
give the families' members unchanged): a leg extension at the foot (:attr:`FamilySpec.leg_extension`:
inverted-V ``chevron`` diagonals from the feet to the middle of a horizontal, no member across the
foot, the triangles between leg and diagonal cut by short redundant horizontals and diagonals), trusses
with a Warren web (:attr:`FamilySpec.arm_web`: zig-zag diagonals without verticals, the top and bottom
faces zig-zagged too), plan bracing as a diaphragm of K-frames (:attr:`FamilySpec.plan_style`
``diamond``: the midpoints of a level's four horizontals joined) and angle sections
(:attr:`FamilySpec.angle_sections`: ``meta["member_flanges"]``, the L's two flanges off the member's line,
which the UAV scanner sees instead of a round member).  ``"<family>+real"`` (any family but
the portal) draws them with long X panels and no horizontals between (:func:`real_like`);
``"<family>+heavy"`` adds the scanned towers' heavy body: 1.5-2 times as wide, legs built up of four
angles in a cross (:attr:`FamilySpec.leg_cross`, :func:`heavy_like`).

:func:`family_spec` gives the nominal pylon of a family, or with a seed its sizes, body shape,
knee, bracing, horizontals and plan levels drawn; :func:`build_family` its truth :class:`Lattice`
(classes ``leg`` / ``diagonal`` / ``horizontal`` / ``plan`` / ``arm``; ``meta`` per member:
``member_width``, ``member_face``, ``member_bracing`` (the pattern of the panel it braces, "" for
chords and frames), ``member_part`` (body, peak, head, beam, arm, mast, jumper support),
``member_role`` (primary or redundant); ``meta["pylon"]`` the scorer's truth, with the sections'
bracing, the horizontal and plan levels and the head's window) and its wires.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np
from scipy.spatial import cKDTree

from ..components import component_labels
from ..errors import ParameterError
from ..lattice import NODE_END, NODE_JOINT, NODE_OTHER, Lattice
from .pylons import (LEG_SIGNS, PYLON_TYPES, ArmSpec, PylonSpec, Wire, _attachments, _cross, _rotation, _type_spec,
                     panel_levels, pylon_spec)

FAMILIES = PYLON_TYPES + ("cathead", "wineglass", "delta", "tension", "double", "portal")
BRACINGS = ("X", "diamond", "K", "single", "X+redundant")
#: the bracing of a leg extension (:attr:`FamilySpec.leg_extension`): inverted V, the feet to the top's middle
CHEVRON = "chevron"
#: the short redundant members in a chevron's triangles sit about this far apart in height (m)
CHEVRON_STEP = 2.0
ARM_WEBS = ("pratt", "warren")
PLAN_STYLES = ("X", "diamond")
#: the options scanned towers show, with the values that leave a family as it was (see :func:`real_like`)
REAL_OPTIONS = {"leg_extension": 0.0, "arm_web": "pratt", "plan_style": "X", "angle_sections": False,
                "leg_cross": 0.0}
REAL_SUFFIX = "+real"
#: ``"<family>+heavy"``: the ``+real`` variant with a heavy body (:func:`heavy_like`)
HEAVY_SUFFIX = "+heavy"
#: a heavy body's plan widths (foot, waist, top) are the family's times a factor drawn in this range
HEAVY_WIDTHS = (1.5, 2.0)
#: ... and its legs built up of four angles in a cross, each flange drawn this wide (m)
HEAVY_LEG_FLANGE = (0.08, 0.14)
#: a joint on a chord this close in height (m) to another one on it is that one (no stubs of a few mm)
SNAP = 0.15
HEAD_STYLES = ("cathead", "wineglass", "delta", "portal")

#: one line per family for --help
FAMILY_NOTES = {
    "donau": "two conductor levels (2 + 1 a side) and an earth-wire peak, 40 m",
    "single": "one level of three conductors a side and an earth-wire peak, 31 m",
    "barrel": "three conductor levels and an earth-wire arm on top, 37 m (like the AHN pylon)",
    "cathead": "cat-head: the body splits into two columns round an empty window (middle phase), 42 m",
    "wineglass": "wine-glass: V-shaped upper columns under a wide top beam, 38 m",
    "delta": "delta: straight columns from the neck to the beam's ends, a triangular window, 36 m",
    "tension": "dry-type tension tower: arms of different lengths a side, tension strings, jumpers, 34 m",
    "double": "double circuit: three arms a side (the middle longest), earth-wire peak, 46 m",
    "portal": "portal: two lattice masts joined by a lattice cross beam, three phases, 22 m",
}


@dataclass
class FamilyArm(ArmSpec):
    """A cross-arm level (:class:`.pylons.ArmSpec`) that may differ on the two sides."""

    span_neg: float | None = None  # the -x side's span (None: as the +x side)
    attach_neg: tuple = ()  # its attachment points (default: the +x side's, scaled with the span)
    tension: bool = False  # tension strings along the line and a jumper loop (a dead-end tower)
    style: str = "truss"  # truss (a cantilever off the body) | beam (the head's top beam: built by the head)

    def __post_init__(self):
        super().__post_init__()
        if self.span_neg is None:
            self.span_neg = self.span
        self.span_neg = float(self.span_neg)
        f = self.span_neg / self.span
        self.attach_neg = tuple(float(a) for a in (self.attach_neg or tuple(a * f for a in self.attach)))
        if self.style not in ("truss", "beam"):
            raise ParameterError(f"an arm's style is truss or beam, not {self.style!r}")

    def side_span(self, side: int) -> float:
        return self.span if side > 0 else self.span_neg

    def side_attach(self, side: int) -> tuple:
        return self.attach if side > 0 else self.attach_neg


@dataclass
class HeadSpec:
    """The head of a cat-head, wine-glass, delta or portal (pylon frame: x along the arms, z up)."""

    style: str
    top: float  # height of the top beam's top chords (m)
    top_x: float  # distance from the axis of the columns' outer chords at the top (portal: the masts' axes)
    column: float = 1.0  # width of a head column along x (m)
    top_depth: float = 0.8  # half-depth (along y) of the head columns at the top
    shoulder: tuple = ()  # (height, distance from the axis) of the columns' outer chords' bend
    beam_depth: float = 1.4  # the top beam's truss height (m)
    beam_span: float = 0.0  # the beam's half-length (wine-glass: beyond the columns; 0: to the columns)
    peak: float = 2.5  # earth-wire peaks' height above the beam (0: none, the earth wires on the beam)
    column_panel: float = 2.2  # panel length of the head columns and beams (m)

    def __post_init__(self):
        if self.style not in HEAD_STYLES:
            raise ParameterError(f"a head's style is one of {', '.join(HEAD_STYLES)}, not {self.style!r}")
        self.shoulder = tuple(float(v) for v in self.shoulder)


@dataclass
class FamilySpec(PylonSpec):
    """A pylon of any family (:data:`FAMILIES`): a :class:`.pylons.PylonSpec` (its fields: the body,
    the arms, the wires and the airborne scan's look) with the body's bracing and the head.

    ``bracing`` gives the pattern of the lower body (foot to waist) and the upper body (waist to
    ``body_top``; the head columns and masts take the upper one); the peak above ``body_top`` has
    single diagonals.  ``horizontal_every``: 1 at every level, 2 at every second, 0 only where an arm,
    a frame, the knee or the top needs one.  ``plan_at``: heights of the plan bracing (None: the waist
    and every arm level)."""

    KINDS = FAMILIES
    knee: bool = True  # the legs bend at the waist (False: straight from the foot to body_top)
    bracing: tuple = ("X", "X")
    horizontal_every: int = 1
    plan_at: tuple | None = None
    head: HeadSpec | None = None
    jumper_drop: float = 2.2  # tension towers: how far the jumper loop hangs below the strings (m)
    leg_extension: float = 0.0  # height of a chevron-braced leg extension at the foot (m; 0: none)
    arm_web: str = "pratt"  # the trusses' web: pratt (verticals and diagonals) | warren (zig-zag, no verticals)
    plan_style: str = "X"  # plan bracing: X (the corners to the axis) | diamond (K-frames: midpoints joined)
    angle_sections: bool = False  # members as L angles (two flanges of the member's width off its heel line)
    leg_cross: float = 0.0  # legs built up of four angles back to back in a cross: each flange this wide (m; 0: none)

    def __post_init__(self):
        self.arms = tuple(a if isinstance(a, FamilyArm) else
                          FamilyArm(**asdict(a)) if isinstance(a, ArmSpec) else FamilyArm(**a) for a in self.arms)
        if isinstance(self.head, dict):
            self.head = HeadSpec(**self.head)
        if isinstance(self.bracing, str):
            self.bracing = (self.bracing, self.bracing)
        self.bracing = tuple(self.bracing)
        if len(self.bracing) != 2 or any(b not in BRACINGS for b in self.bracing):
            raise ParameterError(f"bracing is two of {', '.join(BRACINGS)} (lower and upper body), "
                                 f"not {self.bracing!r}")
        if self.horizontal_every not in (0, 1, 2):
            raise ParameterError(f"horizontal_every is 0, 1 or 2, not {self.horizontal_every!r}")
        if self.plan_at is not None:
            self.plan_at = tuple(float(z) for z in self.plan_at)
        if self.arm_web not in ARM_WEBS:
            raise ParameterError(f"arm_web is one of {', '.join(ARM_WEBS)}, not {self.arm_web!r}")
        if self.plan_style not in PLAN_STYLES:
            raise ParameterError(f"plan_style is one of {', '.join(PLAN_STYLES)}, not {self.plan_style!r}")
        self.leg_extension = float(self.leg_extension)
        self.angle_sections = bool(self.angle_sections)
        self.leg_cross = float(self.leg_cross)
        if not (math.isfinite(self.leg_cross) and 0.0 <= self.leg_cross <= 0.5):
            raise ParameterError(f"leg_cross (a built-up leg's flange width) must be 0-0.5 m, got {self.leg_cross:g}")
        if not (math.isfinite(self.leg_extension) and 0.0 <= self.leg_extension <= self.waist_height - 1.0):
            raise ParameterError(f"leg_extension must be 0 (none) up to 1 m below the waist "
                                 f"({self.waist_height:g} m), got {self.leg_extension:g}")
        if self.leg_extension > 0 and self.kind == "portal":
            raise ParameterError("a portal's masts take no leg extension")
        super().__post_init__()
        if self.head is not None and not self.waist_height < self.body_top < self.head.top <= self.height + 1e-9:
            raise ParameterError("a head needs waist_height < body_top (its neck) < head.top <= height")

    def to_dict(self) -> dict:
        d = super().to_dict()
        for k, v in REAL_OPTIONS.items():  # at their defaults the options are left out: the families' meta as it was
            if d.get(k) == v:
                d.pop(k)
        return d

    def half_widths(self, z) -> np.ndarray:
        """(len(z), 2) half-widths of the body along x and y at heights ``z`` (without a knee the legs
        run straight from the foot to ``body_top``; ``waist`` is then not used)."""
        if self.knee:
            return super().half_widths(z)
        zk = [0.0, self.body_top, self.height]
        w = np.array([self.base, self.top, self.peak_top]) / 2.0
        z = np.atleast_1d(np.asarray(z, dtype=np.float64))
        return np.stack([np.interp(z, zk, w[:, 0]), np.interp(z, zk, w[:, 1])], axis=1)


# ----------------------------------------------------------------------------------------- nominal specs
def _nominal(kind: str) -> FamilySpec:
    if kind in PYLON_TYPES:
        s = _type_spec(kind)
        d = {k: v for k, v in s.to_dict().items()}
        d["arms"] = tuple(FamilyArm(**a) for a in d["arms"])
        return FamilySpec(**d)
    if kind == "cathead":
        return FamilySpec(kind=kind, height=42.0, base=(7.0, 7.0), waist=(3.4, 3.4), waist_height=14.0,
                          top=(2.4, 2.4), body_top=27.0, peak_top=(2.4, 2.4),
                          arms=(FamilyArm(33.0, 8.8, depth=1.4, tip_depth=0.4),
                                FamilyArm(40.5, 0.0 + 3.2, depth=1.4, style="beam", attach=(0.0,))),
                          head=HeadSpec("cathead", top=40.5, top_x=3.8, column=1.2, top_depth=0.7,
                                        shoulder=(33.0, 6.0), beam_depth=1.4, peak=2.5),
                          bracing=("diamond", "X"), horizontal_every=0, plan_at=(14.0, 27.0), insulator=3.5)
    if kind in ("wineglass", "delta"):
        glass = kind == "wineglass"
        top = 36.0 if glass else 34.0
        return FamilySpec(kind=kind, height=top + 2.5, base=(6.5, 6.5), waist=(3.0, 3.0), waist_height=12.0,
                          top=(2.0, 2.0), body_top=24.0 if glass else 22.0, peak_top=(2.0, 2.0),
                          arms=(FamilyArm(top, 11.5 if glass else 9.6, attach=(11.0 if glass else 9.2, 0.0),
                                          depth=1.6, tip_depth=0.5, style="beam"),),
                          head=HeadSpec(kind, top=top, top_x=7.0 if glass else 8.0, column=1.0, top_depth=0.7,
                                        shoulder=(29.0, 2.2) if glass else (), beam_depth=1.6,
                                        beam_span=11.5 if glass else 9.6, peak=2.5),
                          bracing=("X+redundant", "X") if glass else ("diamond", "K"),
                          horizontal_every=2 if glass else 0, plan_at=(12.0,), insulator=3.5)
    if kind == "tension":
        return FamilySpec(kind=kind, height=34.0, base=(8.0, 8.0), waist=(3.8, 3.8), waist_height=12.0,
                          top=(2.4, 2.4), body_top=27.0, peak_top=(0.6, 0.6), knee=False,
                          arms=(FamilyArm(20.0, 8.5, depth=1.8, span_neg=6.5, tension=True),
                                FamilyArm(27.0, 6.0, depth=1.6, span_neg=7.5, tension=True)),
                          bracing=("X+redundant", "diamond"), horizontal_every=2, plan_at=(20.0, 27.0),
                          leg_width=0.2, brace_width=0.1, arm_width=0.12, insulator=4.0)
    if kind == "double":
        return FamilySpec(kind=kind, height=46.0, base=(7.0, 6.0), waist=(3.0, 2.6), waist_height=16.0,
                          top=(1.8, 1.8), body_top=40.0, peak_top=(0.5, 0.5),
                          arms=(FamilyArm(25.0, 7.5, depth=1.6), FamilyArm(32.5, 9.0, depth=1.7),
                                FamilyArm(40.0, 7.0, depth=1.5)),
                          bracing=("X", "single"), horizontal_every=1, insulator=3.5)
    if kind == "portal":
        return FamilySpec(kind=kind, height=24.0, base=(2.4, 2.4), waist=(1.6, 1.6), waist_height=8.0,
                          top=(1.2, 1.2), body_top=20.5, peak_top=(1.2, 1.2), knee=False,
                          arms=(FamilyArm(22.0, 11.0, attach=(6.0, 0.0), depth=1.5, tip_depth=1.5, style="beam"),),
                          head=HeadSpec("portal", top=22.0, top_x=9.0, beam_depth=1.5, peak=2.0),
                          bracing=("X", "single"), horizontal_every=0, plan_at=(), insulator=3.0)
    raise ParameterError(f"unknown pylon family {kind!r}; choose one of {', '.join(FAMILIES)}")


def family_spec(kind: str = "donau", seed: int | None = None, **changes) -> FamilySpec:
    """The nominal pylon of family ``kind``; with ``seed`` its heights, widths and spans drawn within
    about +-15 %, the body square or rectangular, with or without a knee, each section's bracing, the
    horizontals and the plan levels drawn, and the airborne scan's geometry varied (as
    :func:`.pylons.pylon_spec`)."""
    key = str(kind).strip().lower().replace("-", "").replace("_", "")
    heavy = key.endswith(HEAVY_SUFFIX)
    key = key[:-len(HEAVY_SUFFIX)] + REAL_SUFFIX if heavy else key
    real = key.endswith(REAL_SUFFIX)
    key = key[:-len(REAL_SUFFIX)] if real else key
    key = {"cat": "cathead", "glass": "wineglass", "drytype": "tension", "dry": "tension"}.get(key, key)
    if key not in FAMILIES:
        raise ParameterError(f"unknown pylon family {kind!r}; choose one of {', '.join(FAMILIES)}"
                             f" (each but portal also as <family>{REAL_SUFFIX} or <family>{HEAVY_SUFFIX})")
    s = _nominal(key)
    if seed is not None:
        s = _drawn(s, int(seed))
    if real:
        s = real_like(s, 0 if seed is None else int(seed))
    if heavy:
        s = heavy_like(s, 0 if seed is None else int(seed))
    return replace(s, **changes) if changes else s


def is_heavy(kind: str) -> bool:
    """Whether ``kind`` names a ``+heavy`` variant."""
    return str(kind).strip().lower().replace("-", "").replace("_", "").endswith(HEAVY_SUFFIX)


def is_scanned_like(kind: str) -> bool:
    """Whether ``kind`` names a ``+real`` or ``+heavy`` variant (scanned under the dense flight)."""
    key = str(kind).strip().lower().replace("-", "").replace("_", "")
    return key.endswith(REAL_SUFFIX) or key.endswith(HEAVY_SUFFIX)


def heavy_like(s: FamilySpec, seed: int = 0) -> FamilySpec:
    """``s`` (a :func:`real_like` pylon) with the heavy body of the scanned 500 kV towers: its plan widths at
    the foot, the waist and the top :data:`HEAVY_WIDTHS` times the family's (a body about a quarter as wide
    as it is tall at the foot, a head on a neck several metres wide) and legs built up of four angles back to
    back in a cross (:attr:`FamilySpec.leg_cross`, flanges :data:`HEAVY_LEG_FLANGE` wide: a UAV scan shows a
    leg as a band of points some decimetres across, not a line).  Drawn from ``seed``; the truth's members
    are the pylon's lines as ever (a leg one member along its axis)."""
    rng = np.random.default_rng([int(seed), 70607, FAMILIES.index(s.kind)])
    k = float(rng.uniform(*HEAVY_WIDTHS))
    flange = float(rng.uniform(*HEAVY_LEG_FLANGE))
    xy = lambda v: (round(v[0] * k, 3), round(v[1] * k, 3))  # noqa: E731
    return replace(s, base=xy(s.base), waist=xy(s.waist), top=xy(s.top),
                   peak_top=s.peak_top if s.head is not None else xy(s.peak_top), leg_cross=round(flange, 3))


def real_like(s: FamilySpec, seed: int = 0) -> FamilySpec:
    """``s`` as the scanned 500 kV lattice towers look: a chevron leg extension 45-70 % of the waist's
    height, faces of X bracing (plain, staggered or with redundants) over long panels (3.8-5 m) with no
    horizontal between them, plan bracing as K-frame diaphragms at the extension's top, the waist and the
    arms, cross-arms and beams with a Warren web.  Drawn from ``seed``; any family but the portal."""
    if s.kind == "portal":
        raise ParameterError(f"the portal has no {REAL_SUFFIX} variant (its masts take no leg extension)")
    rng = np.random.default_rng([int(seed), 50021, FAMILIES.index(s.kind)])
    ext = min(float(rng.uniform(0.45, 0.7)) * s.waist_height, s.waist_height - 1.5)
    lower = str(rng.choice(["X", "diamond", "X+redundant"], p=[0.5, 0.25, 0.25]))
    upper = str(rng.choice(["X", "X+redundant", "diamond"], p=[0.5, 0.3, 0.2]))
    plan = (ext, s.waist_height) + tuple(a.height for a in s.arms if a.style == "truss" and a.height <= s.body_top + 1e-9)
    return replace(s, leg_extension=round(ext, 3), arm_web="warren", plan_style="diamond", horizontal_every=0,
                   panel=round(float(rng.uniform(3.8, 5.0)), 3), bracing=(lower, upper), plan_at=plan)


def _drawn(s: FamilySpec, seed: int) -> FamilySpec:
    rng = np.random.default_rng([seed, 7919, 2 + FAMILIES.index(s.kind)])
    k = float(rng.uniform(0.87, 1.15))  # heights
    wk = float(rng.uniform(0.85, 1.15))  # widths
    ratio = 1.0 if rng.random() < 0.5 or s.kind == "portal" else float(rng.uniform(0.7, 0.9))  # rectangular
    knee = s.knee if s.kind in ("portal",) else bool(rng.random() < 0.7)
    arms = []
    for a in s.arms:
        f = float(rng.uniform(0.9, 1.1))
        fn = f if not a.tension else float(rng.uniform(0.75, 1.25)) * f
        arms.append(replace(a, height=a.height * k, span=a.span * f, attach=tuple(x * f for x in a.attach),
                            span_neg=a.span_neg * fn, attach_neg=tuple(x * fn for x in a.attach_neg)))
    weights = np.array([0.3, 0.25, 0.1, 0.1, 0.25])
    lower = str(rng.choice(BRACINGS, p=weights / weights.sum()))
    upper = str(rng.choice(BRACINGS, p=np.array([0.35, 0.2, 0.15, 0.2, 0.1])))
    u = float(rng.random())  # no horizontal between panels is common on real bodies
    h_every = 0 if u < 0.5 else 2 if u < 0.75 else 1
    plan = [s.waist_height * k] if rng.random() < 0.8 else []
    plan += [a.height for a in arms if a.style == "truss" and rng.random() < 0.5]
    head = s.head
    if head is not None:
        sh = (head.shoulder[0] * k, head.shoulder[1] * wk) if head.shoulder else ()
        head = replace(head, top=head.top * k, top_x=head.top_x * (wk if s.kind != "portal" else f),
                       shoulder=sh, beam_span=head.beam_span * f)
    xy = lambda v: (v[0] * wk, v[1] * wk * ratio)  # noqa: E731
    return replace(s, height=s.height * k, waist_height=s.waist_height * k, body_top=s.body_top * k,
                   base=xy(s.base), waist=xy(s.waist), top=xy(s.top), peak_top=xy(s.peak_top) if head else s.peak_top,
                   arms=tuple(arms), knee=knee, bracing=(lower, upper), horizontal_every=h_every,
                   plan_at=tuple(plan), head=head,
                   flight_azimuth=float(rng.uniform(0.0, 180.0)),
                   strips=((float(rng.uniform(60, 180)), 0.75), (-float(rng.uniform(60, 180)), 0.25)),
                   azimuth=float(rng.uniform(0.0, 360.0)))


# --------------------------------------------------------------------------------------------- builder
@dataclass
class _Member:
    a: int
    b: int
    cls: str
    width: float
    face: int = -1
    pattern: str = ""
    part: str = "body"
    role: str = "primary"


class _Builder:
    """Nodes keyed by a name and members with their class, width, face, pattern, part and role."""

    def __init__(self):
        self.keys: dict = {}
        self.pos: list = []
        self.members: list[_Member] = []
        self.tips: dict = {}  # arm index -> {side: distance of its tip from the axis}
        self.roots: dict = {}  # arm index -> distance of its root from the axis (default: the body's face)

    def node(self, key, p) -> int:
        if key not in self.keys:
            self.keys[key] = len(self.pos)
            self.pos.append(np.asarray(p, dtype=np.float64))
        return self.keys[key]

    def edge(self, a: int, b: int, cls: str, width: float, face: int = -1, pattern: str = "", part: str = "body",
             role: str = "primary") -> None:
        if a != b:
            self.members.append(_Member(a, b, cls, float(width), int(face), pattern, part, role))

    def p(self, i: int) -> np.ndarray:
        return self.pos[i]


def _face_of(normal_xy) -> int:
    """0 +x, 1 +y, 2 -x, 3 -y: the plan direction a face's outward normal is closest to."""
    return int(np.argmax(np.asarray([[1, 0], [0, 1], [-1, 0], [0, -1]]) @ np.asarray(normal_xy, dtype=float)))


def _column(B: _Builder, tag, C: np.ndarray, sections, horizontal_levels, part: str, spec: FamilySpec,
            faces=None, leg_width=None, skip_horizontals=()) -> None:
    """A four-chord lattice column through the frames ``C`` (levels, 4 corners in LEG_SIGNS order, 3):
    chords (class leg), face bracing by ``sections`` ((j0, j1, pattern) each), horizontals at
    ``horizontal_levels`` (level indices; ``skip_horizontals``: (face, level) pairs left out)."""
    nl = len(C)
    lw = spec.leg_width if leg_width is None else leg_width
    bw = spec.brace_width
    corner = [[B.node((tag, "c", leg, j), C[j, leg]) for leg in range(4)] for j in range(nl)]
    extra = {leg: [] for leg in range(4)}  # (parameter along the chord, node) of joints between levels
    if faces is None:
        centre = C.mean(axis=1)
        faces = []
        for f in range(4):
            mid = 0.5 * (C[:, f] + C[:, (f + 1) % 4]).mean(axis=0) - centre.mean(axis=0)
            faces.append(_face_of(mid[:2]))
    inside = set()  # (face, level) strictly inside a two-panel X: no horizontal there

    def leg_point(leg, ja, jb, z):
        pa, pb = C[ja, leg], C[jb, leg]
        t = (z - pa[2]) / (pb[2] - pa[2]) if abs(pb[2] - pa[2]) > 1e-9 else 0.5
        return ja + t * (jb - ja), pa + t * (pb - pa)

    def leg_node(leg, ja, jb, z):
        """A joint on chord ``leg`` at height ``z`` between levels ja and jb: an existing one within
        SNAP of it (a level, or one the next face made), else a new one."""
        t, p = leg_point(leg, ja, jb, z)
        for tj, nid in [(float(j), corner[j][leg]) for j in (ja, jb)] + extra[leg]:
            if abs(B.p(nid)[2] - p[2]) < SNAP:
                return nid
        nid = B.node((tag, "m", leg, round(t, 6)), p)
        extra[leg].append((t, nid))
        return nid

    for j0, j1, pat in sections:
        for f in range(4):
            a, b = f, (f + 1) % 4
            fc = faces[f]
            if pat == "diamond":
                s = fc % 2
                cuts = sorted(set([j0, j1] + list(range(j0 + s, j1, 2))))
                spans = list(zip(cuts[:-1], cuts[1:]))
                for ja, jb in spans:
                    inside.update((f, j) for j in range(ja + 1, jb))
            elif pat == CHEVRON:  # one inverted V over the whole section
                spans = [(j0, j1)]
                inside.update((f, j) for j in range(j0 + 1, j1))
            else:
                spans = [(j, j + 1) for j in range(j0, j1)]
            for ja, jb in spans:
                BL, BR, TL, TR = C[ja, a], C[ja, b], C[jb, a], C[jb, b]
                iBL, iBR, iTL, iTR = corner[ja][a], corner[ja][b], corner[jb][a], corner[jb][b]
                if pat == "peak":  # one diagonal a panel, always the same way (the pylons' peak)
                    B.edge(iBL, iTR, "diagonal", bw, fc, "single", part)
                elif pat == CHEVRON:
                    _chevron(B, (tag, f, ja, jb), (BL, BR, TL, TR), (iBL, iBR), (a, b), fc, part, bw,
                             lambda leg, z: leg_node(leg, ja, jb, z))
                elif pat == "single":
                    if (ja + fc) % 2 == 0:
                        B.edge(iBL, iTR, "diagonal", bw, fc, pat, part)
                    else:
                        B.edge(iBR, iTL, "diagonal", bw, fc, pat, part)
                elif pat == "K":
                    im = leg_node(a, ja, jb, 0.5 * (BL[2] + TL[2]))
                    B.edge(im, iBR, "diagonal", bw, fc, pat, part)
                    B.edge(im, iTR, "diagonal", bw, fc, pat, part)
                else:  # X, diamond (an X over its span), X+redundant
                    xc = _cross(BL, TR, BR, TL)
                    ic = B.node((tag, "x", f, ja, jb), xc)
                    for end, pos, leg, hi in ((iBL, BL, a, False), (iTR, TR, b, True), (iBR, BR, b, False),
                                              (iTL, TL, a, True)):
                        if pat != "X+redundant":
                            B.edge(end, ic, "diagonal", bw, fc, pat, part)
                            continue
                        pm = 0.5 * (pos + xc)
                        im = B.node((tag, "r", f, ja, jb, end), pm)
                        B.edge(end, im, "diagonal", bw, fc, pat, part)
                        B.edge(im, ic, "diagonal", bw, fc, pat, part)
                        il = leg_node(leg, ja, jb, pm[2])
                        B.edge(im, il, "horizontal", bw * 0.75, fc, pat, part, "redundant")
    for leg in range(4):
        chain = sorted({(float(j), corner[j][leg]) for j in range(nl)} | set(extra[leg]))
        for (_, ia), (_, ib) in zip(chain[:-1], chain[1:]):
            B.edge(ia, ib, "leg", lw, -1, "", part)
    for j in horizontal_levels:
        for f in range(4):
            if (f, j) in inside or (f, j) in skip_horizontals:
                continue
            B.edge(corner[j][f], corner[j][(f + 1) % 4], "horizontal", bw, faces[f], "", part)


def _chevron(B: _Builder, key, corners, feet, legs, fc: int, part: str, bw: float, leg_node) -> None:
    """A leg extension's face: diagonals from the two bottom corners to the middle of the top (an inverted
    V; the top horizontal is split there), each triangle between leg and diagonal cut every ~CHEVRON_STEP
    in height by a redundant horizontal from the leg to the diagonal and a redundant diagonal from there
    up to the diagonal's next point."""
    BL, BR, TL, TR = corners
    M = 0.5 * (TL + TR)
    im = B.node((key, "apex"), M)
    n_sub = max(2, int(round((M[2] - BL[2]) / CHEVRON_STEP)))
    for foot, pos, leg in ((feet[0], BL, legs[0]), (feet[1], BR, legs[1])):
        B.edge(foot, im, "diagonal", bw, fc, CHEVRON, part)
        on_diag = [B.node((key, foot, s), pos + s / n_sub * (M - pos)) for s in range(1, n_sub)] + [im]
        for s, idn in enumerate(on_diag[:-1]):
            il = leg_node(leg, float(B.p(idn)[2]))
            B.edge(il, idn, "horizontal", bw * 0.75, fc, CHEVRON, part, "redundant")
            B.edge(il, on_diag[s + 1], "diagonal", bw * 0.75, fc, CHEVRON, part, "redundant")


def _plan(B: _Builder, tag, C: np.ndarray, j: int, spec: FamilySpec, part: str = "body") -> None:
    if spec.plan_style == "diamond":  # K-frames: the midpoints of the level's horizontals joined
        corner = [B.keys[(tag, "c", leg, j)] for leg in range(4)]
        centre = C[j].mean(axis=0)
        mids = []
        for leg in range(4):
            mid = 0.5 * (C[j, leg] + C[j, (leg + 1) % 4])
            B.edge(corner[leg], corner[(leg + 1) % 4], "horizontal", spec.brace_width, _face_of((mid - centre)[:2]),
                   "", part)  # (a repeat of the level's horizontal is dropped by the clean-up)
            mids.append(B.node((tag, "kframe", j, leg), mid))
        for k in range(4):
            B.edge(mids[k], mids[(k + 1) % 4], "plan", spec.brace_width, -1, "", part)
        return
    ic = B.node((tag, "axis", j), C[j].mean(axis=0))
    for leg in range(4):
        B.edge(B.keys[(tag, "c", leg, j)], ic, "plan", spec.brace_width, -1, "", part)


def _truss(B: _Builder, tag, start: dict, end: dict, xs: np.ndarray, spec: FamilySpec, part: str = "arm",
           start_nodes: dict | None = None, end_nodes: dict | None = None, width=None) -> dict:
    """A four-chord truss along x (a cross-arm, a beam): chords from the ``start`` to the ``end`` points
    (dicts keyed (top, front) with front -1 / +1), nodes at the stations ``xs`` (the first and last: the
    ends); verticals, web diagonals, cross members and a top plan diagonal (the pylons' arm web).
    Returns the chords' node lists."""
    w = spec.arm_width if width is None else width
    ids = {}
    for key in ((True, -1), (True, 1), (False, -1), (False, 1)):
        p0, p1 = np.asarray(start[key], dtype=float), np.asarray(end[key], dtype=float)
        chain = []
        for k, x in enumerate(xs):
            if k == 0 and start_nodes and key in start_nodes:
                chain.append(start_nodes[key])
                continue
            if k == len(xs) - 1 and end_nodes and key in end_nodes:
                chain.append(end_nodes[key])
                continue
            t = (x - p0[0]) / (p1[0] - p0[0]) if abs(p1[0] - p0[0]) > 1e-12 else 0.0
            if k == 0:
                t = 0.0
            if k == len(xs) - 1:
                t = 1.0
            chain.append(B.node((tag, key, k), p0 + t * (p1 - p0)))
        ids[key] = chain
        for a, b in zip(chain[:-1], chain[1:]):
            B.edge(a, b, "arm", w, -1, "", part)
    n = len(xs) - 1
    if spec.arm_web == "warren":
        _warren_web(B, ids, n, w * 0.6, part)
        return ids
    for k in range(1, n + 1):
        for front in (-1, 1):
            B.edge(ids[True, front][k], ids[False, front][k], "arm", w * 0.6, -1, "", part)
            B.edge(ids[True, front][k - 1], ids[False, front][k], "arm", w * 0.6, -1, "", part)
        B.edge(ids[True, -1][k], ids[True, 1][k], "arm", w * 0.6, -1, "", part)
        B.edge(ids[False, -1][k], ids[False, 1][k], "arm", w * 0.6, -1, "", part)
        B.edge(ids[True, -1][k - 1] if k % 2 else ids[True, 1][k - 1],
               ids[True, 1][k] if k % 2 else ids[True, -1][k], "arm", w * 0.6, -1, "", part)
    return ids


def _warren_web(B: _Builder, ids: dict, n: int, w: float, part: str) -> None:
    """A Warren web on a four-chord truss of ``n`` panels: on the front and back faces diagonals zig-zag
    between the top and bottom chords with no vertical but at the end, the top and bottom faces zig-zag
    between the front and back chords (offset by a panel), cross members at the end only."""
    T, Bo = (lambda k, f: ids[True, f][k]), (lambda k, f: ids[False, f][k])
    for k in range(1, n + 1):
        up = k % 2 == 1
        for front in (-1, 1):
            B.edge(T(k - 1, front) if up else Bo(k - 1, front), Bo(k, front) if up else T(k, front), "arm", w, -1, "", part)
        B.edge(T(k - 1, -1 if up else 1), T(k, 1 if up else -1), "arm", w, -1, "", part)
        B.edge(Bo(k - 1, 1 if up else -1), Bo(k, -1 if up else 1), "arm", w, -1, "", part)
    for front in (-1, 1):
        B.edge(T(n, front), Bo(n, front), "arm", w, -1, "", part)
    B.edge(T(n, -1), T(n, 1), "arm", w, -1, "", part)
    B.edge(Bo(n, -1), Bo(n, 1), "arm", w, -1, "", part)


# ------------------------------------------------------------------------------------------------ body
def _half_widths(spec: FamilySpec, z) -> np.ndarray:
    return spec.half_widths(z)


def _frames(spec: FamilySpec, zl: np.ndarray, centre_x: float = 0.0) -> np.ndarray:
    hw = _half_widths(spec, zl)
    C = np.zeros((len(zl), 4, 3))
    for leg in range(4):
        C[:, leg, 0] = centre_x + LEG_SIGNS[leg, 0] * hw[:, 0]
        C[:, leg, 1] = LEG_SIGNS[leg, 1] * hw[:, 1]
        C[:, leg, 2] = zl
    return C


def _sections(zl: np.ndarray, spec: FamilySpec, z_split: float, z_top: float) -> list:
    """(j0, j1, pattern) of the body: the lower bracing to the waist, the upper to ``z_top``, the peak above."""
    j_w = int(np.argmin(np.abs(zl - z_split)))
    j_t = int(np.argmin(np.abs(zl - z_top)))
    out = [(0, j_w, spec.bracing[0]), (j_w, j_t, spec.bracing[1])]
    if spec.leg_extension > 0:
        j_e = int(np.argmin(np.abs(zl - spec.leg_extension)))
        out = [(0, j_e, CHEVRON), (j_e, j_w, spec.bracing[0])] + out[1:]
    if j_t < len(zl) - 1:
        out.append((j_t, len(zl) - 1, "peak"))
    return [s for s in out if s[1] > s[0]]


def _horizontal_levels(zl: np.ndarray, spec: FamilySpec, required, z_peak: float | None) -> list:
    """Levels with horizontals: every (second) level or none by ``horizontal_every``, the ``required``
    heights always, every level of the peak (above ``z_peak``); never at the foot."""
    req = {int(np.argmin(np.abs(zl - z))) for z in required}
    out = []
    for j, z in enumerate(zl):
        if z <= 1e-9:
            continue
        by_rule = spec.horizontal_every == 1 or (spec.horizontal_every == 2 and j % 2 == 0)
        if by_rule or j in req or (z_peak is not None and z >= z_peak - 1e-9):
            out.append(j)
    return out


def _body_levels(spec: FamilySpec, z_top: float, extra=()) -> np.ndarray:
    fixed = [0.0, spec.waist_height, spec.body_top, z_top, *extra]
    if spec.leg_extension > 0:
        fixed.append(spec.leg_extension)
    for a in spec.arms:
        if a.style == "truss":
            fixed += [a.height, a.height - a.depth]
    return panel_levels([z for z in fixed if z <= z_top + 1e-9], spec.panel)


def _body_arms(B: _Builder, spec: FamilySpec, zl: np.ndarray, tag="body", centre_x: float = 0.0) -> list:
    """The cross-arm trusses off the body's corners; the attachment points of their wires."""
    out = []
    for i, arm in enumerate(spec.arms):
        if arm.style != "truss" or arm.height > zl[-1] + 1e-9:
            continue
        jt = int(np.argmin(np.abs(zl - arm.height)))
        jb = int(np.argmin(np.abs(zl - (arm.height - arm.depth))))
        for side in (1, -1):
            legs = {1: (0, 1), -1: (3, 2)}[side]  # the face's legs at y < 0 and y > 0
            root_x = _half_widths(spec, arm.height)[0][0]
            span = arm.side_span(side)
            n = max(2, int(round((span - root_x) / 1.5)))
            xs = side * np.linspace(root_x, span, n + 1)
            start, nodes = {}, {}
            for top, j in ((True, jt), (False, jb)):
                for fi, front in enumerate((-1, 1)):
                    nid = B.keys[(tag, "c", legs[fi], j)]
                    start[top, front] = B.p(nid)
                    nodes[top, front] = nid
            end = {(True, f): (side * span, f * arm.tip_width / 2, arm.height) for f in (-1, 1)}
            end.update({(False, f): (side * span, f * arm.tip_width / 2, arm.height - arm.tip_depth) for f in (-1, 1)})
            _truss(B, ("arm", i, side), start, end, xs, spec, "arm", start_nodes=nodes)
            B.tips.setdefault(i, {})[side] = span
            bottom0, bottom1 = np.asarray(start[False, 1]), np.asarray(end[False, 1])
            for a in arm.side_attach(side):
                out.append(_Attach(i, side, a, bottom0, bottom1, arm, span, root_x))
    return out


@dataclass
class _Attach:
    """Where a phase (or earth wire) hangs: arm ``arm``, side, distance ``x`` from the axis, on the chord
    from ``p0`` to ``p1`` (its bottom chord at y > 0; the point is taken at y = 0)."""

    arm: int
    side: int
    x: float
    p0: np.ndarray
    p1: np.ndarray
    spec_arm: FamilyArm
    span: float
    root_x: float
    centre_x: float = 0.0

    def point(self, x: float | None = None) -> np.ndarray:
        x = self.x if x is None else x
        xa = self.side * x + self.centre_x
        t = (xa - self.p0[0]) / (self.p1[0] - self.p0[0]) if abs(self.p1[0] - self.p0[0]) > 1e-12 else 0.0
        t = float(np.clip(t, 0.0, 1.0))
        p = self.p0 + t * (self.p1 - self.p0)
        return np.array([xa, 0.0, p[2]])


def _body(B: _Builder, spec: FamilySpec, z_top: float, with_peak: bool, extra_levels=(), required=()):
    """The body from the foot to ``z_top`` (and the peak to ``spec.height`` with ``with_peak``)."""
    z_end = spec.height if with_peak else z_top
    zl = _body_levels(spec, z_end, extra_levels)
    C = _frames(spec, zl)
    secs = _sections(zl, spec, spec.waist_height, spec.body_top if with_peak else z_end)
    req = [spec.waist_height if spec.knee else None, z_top, z_end] + list(required)
    for a in spec.arms:
        if a.style == "truss":
            req += [a.height, a.height - a.depth]
    if spec.leg_extension > 0:  # the chevrons' tops
        req.append(spec.leg_extension)
    hl = _horizontal_levels(zl, spec, [z for z in req if z is not None], spec.body_top if with_peak else None)
    _column(B, "body", C, secs, hl, "body", spec)
    plan = spec.plan_at if spec.plan_at is not None else \
        [spec.waist_height] + ([a.height for a in spec.arms if a.style == "truss"] if spec.plan_at_arms else [])
    for z in sorted(set(plan)):
        if z <= (z_end + 1e-9 if with_peak else z_end - 0.5):  # a head's neck is the columns' frame
            _plan(B, "body", C, int(np.argmin(np.abs(zl - z))), spec)
    return zl, C


# ------------------------------------------------------------------------------------------------ heads
def _head_column(B: _Builder, spec: FamilySpec, side: int, path_out: list, neck_frame: np.ndarray, levels_z,
                 part="head"):
    """One head column: outer chords along ``path_out`` ((x, z) knots of the outer chords, x >= 0, from the
    neck up), inner chords ``column`` inside them, depth along y from the neck's to ``top_depth``.
    ``neck_frame``: the body's top corners (4, 3).  Returns the frames (levels, 4, 3)."""
    head = spec.head
    zs = np.asarray(levels_z, dtype=float)
    kx, kz = np.array([p[0] for p in path_out]), np.array([p[1] for p in path_out])
    xo = np.interp(zs, kz, kx)
    xi = np.interp(zs, kz, _inner_knots(kx, head.column))
    y0 = float(np.abs(neck_frame[:, 1]).max())
    yd = np.interp(zs, [kz[0], kz[-1]], [y0, head.top_depth])
    C = np.zeros((len(zs), 4, 3))
    for leg in range(4):
        sx, sy = LEG_SIGNS[leg]
        outer = sx > 0 if side > 0 else sx < 0
        C[:, leg, 0] = side * (xo if outer else xi)
        C[:, leg, 1] = sy * yd
        C[:, leg, 2] = zs
    patt = spec.bracing[1] if spec.bracing[1] in ("X", "single", "K") else "X"
    _column(B, ("head", side), C, [(0, len(zs) - 1, patt)], list(range(len(zs))), part, spec,
            leg_width=spec.leg_width * 0.8)
    return C


def _inner_knots(kx: np.ndarray, column: float) -> np.ndarray:
    """The inner chords' distances from the axis at the knots of the outer ones: ``column`` inside them,
    from the axis at the neck when the neck is narrower than a column (the two columns' V)."""
    xi = np.asarray(kx, dtype=float) - column
    xi[0] = xi[0] if xi[0] > 0.4 else 0.0  # no sill shorter than 0.8 m: the columns meet on the axis
    if np.any(xi[1:] <= 0.2):
        raise ParameterError("the head's columns are wider than the head: make column smaller or top_x larger")
    return xi


def _beam_over_columns(B: _Builder, levels, part: str) -> None:
    """The columns' (masts') frame members along x at the beam's chord heights are the beam's chords where
    it runs over them: class arm, part beam."""
    for k, m in enumerate(B.members):
        if m.part != part or m.cls != "horizontal":
            continue
        pa, pb = B.p(m.a), B.p(m.b)
        if abs(pa[1] - pb[1]) < 1e-9 and any(abs(pa[2] - z) < 1e-6 and abs(pb[2] - z) < 1e-6 for z in levels):
            B.members[k] = replace(m, cls="arm", part="beam", face=-1)


def _column_levels(z0: float, z1: float, knots, panel: float, extra=()) -> np.ndarray:
    fixed = [z0, z1, *knots, *extra]
    return panel_levels([z for z in fixed if z0 - 1e-9 <= z <= z1 + 1e-9], panel)


def _earth_peak(B: _Builder, spec: FamilySpec, tag, frame_ids: list, height: float) -> np.ndarray:
    """A small pyramid on four nodes (an earth-wire peak); returns its apex."""
    pts = np.array([B.p(i) for i in frame_ids])
    apex = np.r_[pts[:, :2].mean(axis=0), pts[:, 2].max() + height]
    ia = B.node((tag, "apex"), apex)
    for i in frame_ids:
        B.edge(i, ia, "leg", spec.leg_width * 0.6, -1, "", "peak")
    return apex


def _build_head(B: _Builder, spec: FamilySpec, zl: np.ndarray, C: np.ndarray):
    """The head of a cat-head / wine-glass / delta on the body's top frame; its attachments and window."""
    head = spec.head
    neck = spec.body_top
    j_n = len(zl) - 1
    neck_frame = C[j_n]
    hw = float(neck_frame[0, 0])
    top, depth = head.top, head.beam_depth
    beam = next(i for i, a in enumerate(spec.arms) if a.style == "beam")
    arm = spec.arms[beam]
    if head.style == "cathead":
        path = [(hw, neck), (head.shoulder[1], head.shoulder[0]), (head.top_x, top)]
    elif head.style == "wineglass":
        path = [(hw, neck), (head.shoulder[1], head.shoulder[0]), (head.top_x, top)]
    else:  # delta: straight
        path = [(hw, neck), (head.top_x, top)]
    knots = [p[1] for p in path[1:-1]]
    extra = [top - depth]
    stubs = [a for a in spec.arms if a.style == "truss" and a.height > neck + 1e-9]
    for a in stubs:
        extra += [a.height, a.height - a.depth]
    levels = _column_levels(neck, top, knots, head.column_panel, extra)
    cols = {}
    for side in (1, -1):
        cols[side] = _head_column(B, spec, side, path, neck_frame, levels)
    # (the inner chords start on the body's top horizontals of the faces +-y: the clean-up splits them there)
    # the top beam between the columns' inner chords (wine-glass: cantilevered beyond them)
    j_top = len(levels) - 1
    j_bot = int(np.argmin(np.abs(levels - (top - depth))))
    inner = {1: (3, 2), -1: (0, 1)}  # the column's inner legs at y < 0, y > 0 (LEG_SIGNS order)
    outer = {1: (0, 1), -1: (3, 2)}
    start, end, s_nodes, e_nodes = {}, {}, {}, {}
    for top_chord, j in ((True, j_top), (False, j_bot)):
        for fi, front in enumerate((-1, 1)):
            for side, dst, nd in ((-1, start, s_nodes), (1, end, e_nodes)):
                nid = B.keys[(("head", side), "c", inner[side][fi], j)]
                dst[top_chord, front] = B.p(nid)
                nd[top_chord, front] = nid
    x_in = float(end[True, 1][0])
    n_mid = max(2, 2 * int(round(x_in / head.column_panel)))  # even: a station on the axis
    _truss(B, "beam", start, end, np.linspace(-x_in, x_in, n_mid + 1), spec, "beam", s_nodes, e_nodes)
    attaches = []
    mid_bottom = (np.asarray(start[False, 1]), np.asarray(end[False, 1]))
    for side in (1, -1):
        x_out = abs(float(cols[side][j_top, outer[side][0], 0]))
        B.tips.setdefault(beam, {})[side] = x_out
        if head.style != "cathead":  # the beam's ends beyond the columns (wine-glass: long, delta: stubs)
            span = arm.side_span(side)
            tip_x = span if head.style == "wineglass" else max(span, x_out + 1.5)
            st, sn = {}, {}
            for top_chord, j in ((True, j_top), (False, j_bot)):
                for fi, front in enumerate((-1, 1)):
                    nid = B.keys[(("head", side), "c", outer[side][fi], j)]
                    st[top_chord, front] = B.p(nid)
                    sn[top_chord, front] = nid
            en = {(True, f): (side * tip_x, f * arm.tip_width / 2, top) for f in (-1, 1)}
            en.update({(False, f): (side * tip_x, f * arm.tip_width / 2, top - arm.tip_depth) for f in (-1, 1)})
            n = max(1, int(round((tip_x - x_out) / 1.5)))
            _truss(B, ("cant", side), st, en, side * np.linspace(x_out, tip_x, n + 1), spec, "beam", sn)
            B.tips[beam][side] = tip_x
            for a in arm.side_attach(side):
                if a > 1e-9:
                    attaches.append(_Attach(beam, side, float(np.clip(a, x_out, tip_x)), np.asarray(st[False, 1]),
                                            np.asarray(en[False, 1]), arm, tip_x, x_out))
        if head.peak > 0:  # earth-wire peaks on the columns' tops
            apex = _earth_peak(B, spec, ("peak", side), [B.keys[(("head", side), "c", leg, j_top)] for leg in range(4)],
                               head.peak)
            attaches.append(_EarthAt(-1, side, apex))
    if any(abs(a) < 1e-9 for a in arm.attach):  # the middle phase in the window
        attaches.append(_Attach(beam, 1, 0.0, mid_bottom[0], mid_bottom[1], arm, 0.0, 0.0))
    for i, a in enumerate(stubs):  # the cat-head's short arms off the shoulders
        jt = int(np.argmin(np.abs(levels - a.height)))
        jb = int(np.argmin(np.abs(levels - (a.height - a.depth))))
        ai = spec.arms.index(a)
        for side in (1, -1):
            st, sn = {}, {}
            for top_chord, j in ((True, jt), (False, jb)):
                for fi, front in enumerate((-1, 1)):
                    nid = B.keys[(("head", side), "c", outer[side][fi], j)]
                    st[top_chord, front] = B.p(nid)
                    sn[top_chord, front] = nid
            x0 = abs(float(st[True, 1][0]))
            span = a.side_span(side)
            en = {(True, f): (side * span, f * a.tip_width / 2, a.height) for f in (-1, 1)}
            en.update({(False, f): (side * span, f * a.tip_width / 2, a.height - a.tip_depth) for f in (-1, 1)})
            n = max(1, int(round((span - x0) / 1.5)))
            _truss(B, ("stub", ai, side), st, en, side * np.linspace(x0, span, n + 1), spec, "arm", sn)
            B.tips.setdefault(ai, {})[side] = span
            B.roots[ai] = x0
            for x in a.side_attach(side):
                attaches.append(_Attach(ai, side, x, np.asarray(st[False, 1]), np.asarray(en[False, 1]), a, span, x0))
    _beam_over_columns(B, (top, top - depth), "head")
    # the window: between the columns' inner chords, above the neck, below the beam's bottom chords
    zs = np.linspace(neck, top - depth, 24)
    xi = np.interp(zs, [p[1] for p in path], _inner_knots(np.array([p[0] for p in path]), head.column))
    window = [[float(-x), float(z)] for x, z in zip(xi, zs)] + [[float(x), float(z)] for x, z in zip(xi[::-1], zs[::-1])]
    return attaches, {"x_z": window, "y": float(np.abs(neck_frame[:, 1]).max())}


@dataclass
class _EarthAt:
    arm: int
    side: int
    apex: np.ndarray


def _build_portal(B: _Builder, spec: FamilySpec):
    """Two masts (the body's section, at +-top_x) and the cross beam between their inner chords."""
    head = spec.head
    top, depth = head.top, head.beam_depth
    zl = panel_levels([0.0, spec.waist_height, top - depth, top], spec.panel)
    masts = {}
    for side in (1, -1):
        C = _frames(spec, zl, centre_x=side * head.top_x)
        j_w = int(np.argmin(np.abs(zl - spec.waist_height)))
        secs = [s for s in ((0, j_w, spec.bracing[0]), (j_w, len(zl) - 1, spec.bracing[1])) if s[1] > s[0]]
        req = [top - depth, top] + ([spec.waist_height] if spec.knee else [])
        hl = _horizontal_levels(zl, spec, req, None)
        _column(B, ("mast", side), C, secs, hl, "mast", spec)
        masts[side] = C
        for z in spec.plan_at or ():
            _plan(B, ("mast", side), C, int(np.argmin(np.abs(zl - z))), spec, "mast")
    j_top, j_bot = len(zl) - 1, int(np.argmin(np.abs(zl - (top - depth))))
    inner = {1: (3, 2), -1: (0, 1)}
    start, end, s_nodes, e_nodes = {}, {}, {}, {}
    for top_chord, j in ((True, j_top), (False, j_bot)):
        for fi, front in enumerate((-1, 1)):
            for side, dst, nd in ((-1, start, s_nodes), (1, end, e_nodes)):
                nid = B.keys[(("mast", side), "c", inner[side][fi], j)]
                dst[top_chord, front] = B.p(nid)
                nd[top_chord, front] = nid
    x_in = float(end[True, 1][0])
    n = max(2, 2 * int(round(x_in / head.column_panel)))
    _truss(B, "beam", start, end, np.linspace(-x_in, x_in, n + 1), spec, "beam", s_nodes, e_nodes)
    _beam_over_columns(B, (top, top - depth), "mast")
    arm = spec.arms[0]
    B.tips[0] = {1: x_in, -1: x_in}
    attaches = []
    b0, b1 = np.asarray(start[False, 1]), np.asarray(end[False, 1])
    for a in arm.attach:
        for side in ((1, -1) if a > 1e-9 else (1,)):
            attaches.append(_Attach(0, side, a, b0, b1, arm, x_in, 0.0))
    for side in (1, -1):
        if head.peak > 0:
            apex = _earth_peak(B, spec, ("peak", side), [B.keys[(("mast", side), "c", leg, j_top)] for leg in range(4)],
                               head.peak)
            attaches.append(_EarthAt(-1, side, apex))
    legs = [masts[s][:, leg].tolist() for s in (1, -1) for leg in range(4)]
    x0, x1 = float(masts[1][0, 3, 0]), float(masts[1][j_bot, 3, 0])  # the masts' inner chords at the foot, the beam
    return attaches, legs, {"x_z": [[-x0, 0.0], [x0, 0.0], [x1, top - depth], [-x1, top - depth]],
                            "y": float(spec.base[1] / 2)}


# ---------------------------------------------------------------------------------------------- wires
def _wires(spec: FamilySpec, attaches: list, B: _Builder) -> list[Wire]:
    """Insulator strings, conductor bundles and earth wires (pylon frame), as :func:`.pylons._wires` makes
    them; tension arms get strings along the line and a jumper loop held by a jumper support."""
    wires = []
    ys = np.linspace(0.0, spec.wire_reach, int(spec.wire_reach / 0.5) + 1)[1:]
    earth_at = [a for a in attaches if isinstance(a, _EarthAt)]
    for at in attaches:
        if isinstance(at, _EarthAt):
            continue
        arm, side = at.spec_arm, at.side
        p_top = at.point()
        if arm.earth:
            clamps = [(p_top, None)]
        elif arm.tension:
            clamps = []
        else:
            clamp = p_top - [0, 0, spec.insulator]
            clamps = [(clamp, None)]
            if spec.insulator_style == "V":
                for dx in (-0.9, 0.9):
                    ax = np.clip(at.x + dx, at.root_x, at.span)
                    hang = at.point(ax)
                    wires.append(Wire("insulator", np.array([hang, clamp]), 0.22, at.arm, side, hang))
            else:
                wires.append(Wire("insulator", np.array([p_top, clamp]), 0.22, at.arm, side, p_top))
        if arm.tension:  # strings along the line from the tip's front and back, a jumper between their ends
            ends = []
            for way in (-1, 1):
                hang = p_top + [0.0, way * arm.tip_width / 2, 0.0]
                end = hang + [0.0, way * spec.insulator, -0.25]
                wires.append(Wire("insulator", np.array([hang, end]), 0.22, at.arm, side, hang))
                ends.append(end)
                n_sub = max(1, spec.bundle)
                for k in range(n_sub):
                    dx = (k - (n_sub - 1) / 2) * 0.4
                    yy = end[1] + way * ys
                    pts = np.c_[np.full(len(ys), end[0] + side * dx), yy,
                                end[2] - spec.wire_slope * ys + ys ** 2 / 3000.0]
                    wires.append(Wire("conductor", np.vstack([end + [side * dx, 0, 0], pts]), 0.03, at.arm, side, end))
            yj = np.linspace(ends[0][1], ends[1][1], 25)
            L = abs(ends[1][1] - ends[0][1]) / 2
            zj = ends[0][2] - spec.jumper_drop * (1 - (yj / max(L, 1e-9)) ** 2)
            jumper = np.c_[np.full(len(yj), p_top[0]), yj, zj]
            wires.append(Wire("conductor", jumper, 0.03, at.arm, side, ends[0]))
            # the jumper support: a frame hanging under the tip, a suspension string from its foot to the loop
            low = np.array([p_top[0], 0.0, zj.min()])
            foot = _jumper_support(B, spec, at, p_top, low)
            wires.append(Wire("insulator", np.array([foot, low]), 0.16, at.arm, side, foot))
            continue
        for clamp, _ in clamps:
            n_sub = 1 if arm.earth else max(1, spec.bundle)
            for k in range(n_sub):
                dx = (k - (n_sub - 1) / 2) * 0.4
                for way in (1, -1):
                    pts = np.c_[np.full(len(ys), clamp[0] + side * dx), way * ys,
                                clamp[2] - spec.wire_slope * ys + ys ** 2 / 3000.0]
                    pts = np.vstack([clamp + [side * dx, 0, 0], pts])
                    wires.append(Wire("earth" if arm.earth else "conductor", pts, 0.03, at.arm, side, clamp))
    for e in earth_at:
        for way in (1, -1):
            pts = np.vstack([e.apex, np.c_[np.full(len(ys), e.apex[0]), way * ys,
                                            e.apex[2] - 0.5 * spec.wire_slope * ys]])
            wires.append(Wire("earth", pts, 0.02, -1, e.side, e.apex))
    if not earth_at and not any(a.earth for a in spec.arms):  # an earth wire on the peak
        top = np.array([0.0, 0.0, spec.height])
        for way in (1, -1):
            pts = np.vstack([top, np.c_[np.zeros(len(ys)), way * ys, spec.height - 0.5 * spec.wire_slope * ys]])
            wires.append(Wire("earth", pts, 0.02, -1, 0, top))
    return wires


def _jumper_support(B: _Builder, spec: FamilySpec, at: _Attach, p_top: np.ndarray, low: np.ndarray) -> np.ndarray:
    """A frame of two hangers and a bar under the arm's tip (class arm, part jumper support); returns the
    middle of the bar, where the jumper's string hangs."""
    arm = at.spec_arm
    drop = max(0.6, min(1.2, 0.35 * (p_top[2] - low[2])))
    x = p_top[0]
    bar_z = p_top[2] - drop
    tops, bots = [], []
    for f in (-1, 1):
        tops.append(B.node(("jsup", at.arm, at.side, "t", f), (x, f * arm.tip_width / 2, p_top[2])))
        bots.append(B.node(("jsup", at.arm, at.side, "b", f), (x, f * arm.tip_width / 2, bar_z)))
        B.edge(tops[-1], bots[-1], "arm", spec.arm_width * 0.6, -1, "", "jumper support")
    mid = B.node(("jsup", at.arm, at.side, "m"), (x, 0.0, bar_z))
    for b in bots:
        B.edge(b, mid, "arm", spec.arm_width * 0.6, -1, "", "jumper support")
    return np.array([x, 0.0, bar_z])


# ------------------------------------------------------------------------------------------ clean-up
def _finish(B: _Builder):
    """Merge coincident nodes, drop repeated members, split members at nodes lying on them, merge
    straight chord joints nothing else meets: (nodes, members)."""
    pos = np.array(B.pos)
    members = list(B.members)
    # coincident nodes
    pairs = cKDTree(pos).query_pairs(1e-6, output_type="ndarray")
    lab = component_labels(len(pos), pairs) if len(pairs) else np.arange(len(pos))
    _, first, inv = np.unique(lab, return_index=True, return_inverse=True)
    pos = pos[first]
    for m in members:
        m.a, m.b = int(inv[m.a]), int(inv[m.b])
    members = [m for m in members if m.a != m.b]
    seen, uniq = set(), []
    for m in members:
        key = (min(m.a, m.b), max(m.a, m.b))
        if key not in seen:
            seen.add(key)
            uniq.append(m)
    members = uniq
    # nodes lying inside a member
    tree = cKDTree(pos)
    out = []
    for m in members:
        a, b = pos[m.a], pos[m.b]
        L = float(np.linalg.norm(b - a))
        mid = 0.5 * (a + b)
        cand = [i for i in tree.query_ball_point(mid, L / 2 + 1e-6) if i not in (m.a, m.b)]
        if cand:
            p = pos[cand]
            t = (p - a) @ (b - a) / (L * L)
            d = np.linalg.norm(p - (a + t[:, None] * (b - a)), axis=1)
            on = (d < 1e-5) & (t > 1e-6) & (t < 1 - 1e-6)
            if on.any():
                order = np.argsort(t[on])
                chain = [m.a] + [cand[i] for i in np.flatnonzero(on)[order]] + [m.b]
                for u, v in zip(chain[:-1], chain[1:]):
                    out.append(replace(m, a=u, b=v))
                continue
        out.append(m)
    seen, members = set(), []
    for m in out:
        key = (min(m.a, m.b), max(m.a, m.b))
        if key not in seen:
            seen.add(key)
            members.append(m)
    # straight chord joints of degree 2 (a level nothing meets on this chord)
    changed = True
    while changed:
        changed = False
        deg = np.bincount([x for m in members for x in (m.a, m.b)], minlength=len(pos))
        at = {}
        for k, m in enumerate(members):
            for x in (m.a, m.b):
                if deg[x] == 2:
                    at.setdefault(x, []).append(k)
        drop = set()
        for x, (k1, k2) in ((x, ks) for x, ks in at.items() if len(ks) == 2):
            if k1 in drop or k2 in drop:
                continue
            m1, m2 = members[k1], members[k2]
            if (m1.cls, m1.part, m1.pattern, m1.role) != (m2.cls, m2.part, m2.pattern, m2.role) or m1.cls != "leg":
                continue
            u = m1.a if m1.b == x else m1.b
            v = m2.a if m2.b == x else m2.b
            d1, d2 = pos[x] - pos[u], pos[v] - pos[x]
            if np.linalg.norm(np.cross(d1, d2)) > 1e-9 * np.linalg.norm(d1) * np.linalg.norm(d2) + 1e-12:
                continue
            members[k1] = replace(m1, a=u, b=v)
            drop.add(k2)
            changed = True
        members = [m for k, m in enumerate(members) if k not in drop]
    used = np.unique([x for m in members for x in (m.a, m.b)])
    remap = -np.ones(len(pos), dtype=np.int64)
    remap[used] = np.arange(len(used))
    for m in members:
        m.a, m.b = int(remap[m.a]), int(remap[m.b])
    return pos[used], members


# ------------------------------------------------------------------------------------------------ build
def build_family(spec: FamilySpec | str = "donau") -> tuple[Lattice, list[Wire]]:
    """The truth lattice and the wires of a pylon of any family, placed (local frame, offset
    ``spec.origin``); the meta as :func:`.pylons.build_pylon` gives it, plus ``member_bracing``,
    ``member_part``, ``member_role`` and, in ``meta["pylon"]``, ``family``, ``bracing`` (the body's
    sections: heights and pattern), ``horizontal_levels``, ``plan_levels`` and ``window`` (cat-head,
    wine-glass, delta, portal: the head's opening as an x-z polygon in the pylon's frame)."""
    spec = family_spec(spec) if isinstance(spec, str) else spec
    if not isinstance(spec, FamilySpec):
        raise ParameterError(f"build_family needs a FamilySpec, not {type(spec).__name__}")
    B = _Builder()
    window = None
    head = spec.head
    if head is not None and head.style == "portal":
        attaches, legs_poly, window = _build_portal(B, spec)
        body_z = head.top
        zl = None
    elif head is not None:
        zl, C = _body(B, spec, spec.body_top, with_peak=False)
        _body_arms(B, spec, zl)
        attaches, window = _build_head(B, spec, zl, C)
        body_z = head.top
        legs_poly = None
    else:
        zl, C = _body(B, spec, spec.body_top, with_peak=True)
        attaches = _body_arms(B, spec, zl)
        body_z = spec.height
        legs_poly = None
    wires = _wires(spec, attaches, B)
    pos, members = _finish(B)
    R = _rotation(spec)
    nodes = pos @ R.T
    edges = np.array([(m.a, m.b) for m in members], dtype=np.int64)
    deg = np.bincount(edges.ravel(), minlength=len(nodes))
    kind = np.where(deg >= 3, NODE_JOINT, np.where(deg == 1, NODE_END, NODE_OTHER)).astype(np.int8)
    for w in wires:
        w.points = w.points @ R.T
        w.attachment = w.attachment @ R.T
    if legs_poly is None:
        legs_poly = _leg_polylines(spec, head)
    legs = [(np.asarray(p) @ R.T).tolist() for p in legs_poly]
    arms = []
    for i, a in enumerate(spec.arms):
        tips = [np.array([s * B.tips.get(i, {}).get(s, a.side_span(s)), 0.0, a.height]) @ R.T for s in (1, -1)]
        root = B.roots.get(i, float(spec.half_widths(a.height)[0][0]) if a.style == "truss" else 0.0)
        arms.append({"height": a.height, "span": [float(np.linalg.norm(tips[0][:2])), float(np.linalg.norm(tips[1][:2]))],
                     "root": root, "tips": [t.tolist() for t in tips], "earth": a.earth, "tension": a.tension,
                     "style": a.style})
    zl_info = zl if zl is not None else np.array([])
    sections = []
    if zl is not None:
        sections = [{"from": float(zl[j0]), "to": float(zl[j1]), "pattern": p}
                    for j0, j1, p in _sections(zl, spec, spec.waist_height,
                                               spec.body_top if head is None else float(zl[-1]))]
    hz = sorted({round(float(np.mean([pos[m.a, 2], pos[m.b, 2]])), 3) for m in members
                 if m.cls == "horizontal" and m.role == "primary" and m.part in ("body", "mast")})
    pz = sorted({round(float(pos[m.a, 2]), 3) for m in members if m.cls == "plan"})
    meta = {"generator": "towerskel.synthetic.pylon_families", "spec": spec.to_dict(), "axis": [0.0, 0.0, 1.0],
            "member_width": [m.width for m in members], "member_face": [m.face for m in members],
            "member_bracing": [m.pattern for m in members], "member_part": [m.part for m in members],
            "member_role": [m.role for m in members],
            "pylon": {"type": spec.kind, "family": spec.kind, "legs": legs, "body_height": body_z, "foot": 0.0,
                      "arms": arms, "arm_direction": (R @ [1.0, 0.0, 0.0]).tolist(),
                      "line_direction": (R @ [0.0, 1.0, 0.0]).tolist(), "attachments": _attachments(wires),
                      "bracing": sections, "horizontal_levels": hz, "plan_levels": pz,
                      "knee": bool(spec.knee), "window": window, "levels": [float(z) for z in zl_info]}}
    if spec.angle_sections:
        meta["member_flanges"] = np.round(_angle_flanges(pos, members) @ R.T, 6).tolist()
    if spec.leg_cross > 0:  # built-up legs: the scanner sees four flanges from the leg's line, each way in its faces
        legs_e = np.flatnonzero([m.cls == "leg" for m in members])
        F = _angle_flanges(pos, [members[i] for i in legs_e]) @ R.T
        meta["leg_cross"] = {"edges": legs_e.tolist(), "flanges": np.round(F, 6).tolist(), "width": spec.leg_cross}
    lat = Lattice(nodes=nodes, edges=edges, offset=np.array(spec.origin), node_kind=kind,
                  edge_class=[m.cls for m in members], meta=meta)
    lat.validate()
    return lat, wires


def _unit_across(v: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``v`` (rows) made perpendicular to the unit axes ``d`` and unit; and its length before (0: along d)."""
    v = v - (v * d).sum(axis=1, keepdims=True) * d
    n = np.linalg.norm(v, axis=1)
    return v / np.maximum(n, 1e-12)[:, None], n


def _angle_flanges(pos: np.ndarray, members: list) -> np.ndarray:
    """(members, 2, 3) unit directions of each member's two flanges as an L angle off its heel (the truth's
    line), in the pylon's frame before its azimuth: a leg's flanges run in its two faces towards the axis;
    another member's first flange points to the axis (down where it runs towards it: an arm's chord), its
    second lies across both, turned towards the axis (or down)."""
    A = pos[[m.a for m in members]]
    B = pos[[m.b for m in members]]
    d = (B - A) / np.maximum(np.linalg.norm(B - A, axis=1), 1e-12)[:, None]
    mid = 0.5 * (A + B)
    inward = np.c_[-mid[:, 0], -mid[:, 1], np.zeros(len(mid))]
    down = np.tile([0.0, 0.0, -1.0], (len(mid), 1))
    f1, n1 = _unit_across(inward, d)
    g, ng = _unit_across(down, d)
    f1 = np.where((n1 < 0.2 * np.maximum(np.linalg.norm(inward, axis=1), 1e-12))[:, None], g, f1)
    f2 = np.cross(d, f1)
    turn = (f2 * inward).sum(axis=1)
    turn = np.where(np.abs(turn) < 1e-9, (f2 * down).sum(axis=1), turn)
    f2 = np.where((turn < 0)[:, None], -f2, f2)
    leg = np.array([m.cls == "leg" for m in members])
    if leg.any():
        sx = np.where(mid[leg, 0] >= 0, -1.0, 1.0)
        sy = np.where(mid[leg, 1] >= 0, -1.0, 1.0)
        ax, _ = _unit_across(np.c_[sx, np.zeros(len(sx)), np.zeros(len(sx))], d[leg])
        ay, _ = _unit_across(np.c_[np.zeros(len(sy)), sy, np.zeros(len(sy))], d[leg])
        f1[leg], f2[leg] = ax, ay
    return np.stack([f1, f2], axis=1)


def _leg_polylines(spec: FamilySpec, head) -> list:
    """The four legs foot to top (through the head's outer chords for a head family)."""
    out = []
    for leg in range(4):
        sx, sy = LEG_SIGNS[leg]
        if head is None:
            zs = (0.0, spec.waist_height, spec.body_top, spec.height)
            hw = spec.half_widths(zs)
            out.append([[sx * h[0], sy * h[1], z] for h, z in zip(hw, zs)])
            continue
        zs = (0.0, spec.waist_height, spec.body_top)
        hw = spec.half_widths(zs)
        poly = [[sx * h[0], sy * h[1], z] for h, z in zip(hw, zs)]
        knots = ([head.shoulder[::-1]] if head.shoulder else []) + [(head.top_x, head.top)]
        for x, z in ((k[0], k[1]) for k in knots):
            poly.append([sx * x, sy * head.top_depth if z == head.top else sy * hw[-1][1], z])
        out.append(poly)
    return out
