"""A UAV (drone) laser scan of a pylon: a rotating line scanner flown along the line, first and later returns.

The sensor flies one or several passes (:attr:`UavScan.passes`) parallel to
the line direction (the pylon's y), each at its own lateral offset along the
arms (x; 0 is right above) and height above the pylon's top, at ``speed``
m/s.  Its mirror turns ``line_rate`` times a second and fires ``pulse_rate``
pulses a second, so each scan line is a fan of rays in a plane through the
sensor (perpendicular to the flight, or tilted by ``pitch`` / turned by
``yaw``), ``2 pi line_rate / pulse_rate`` radians apart, with a random phase
per line.

Everything is vectorized over (line, target) and (line, pulse) pairs, no
brute force over all pairs:

* **Targets** are the truth's members (radius: half the member's width) and
  the wires (insulator strings, conductors, earth wires: thin members).  A
  target meets a line's plane where its axis is within ``radius x sin`` of
  the plane; since the planes of a pass are parallel and equally spaced, the
  lines that meet a target are one range of line numbers, found directly.  In
  the plane the target is a short (crossing) or long (lying in the plane)
  thick segment; the pulses whose angle falls within its angular extent plus
  its angular half-width ``radius / range`` and half the beam divergence hit
  it, each taking the share of the beam's energy the target covers.
* **Ground and vegetation**: every pulse of a line that lands in the scanned
  box (the pylon's plan box grown by ``margin``, and ``reach`` along the line)
  hits the ground (a gentle slope with ``relief``, flat at the feet) and the
  tree crowns and bushes on its way (ellipsoids: a return on the crown, and
  one inside with some probability).
* **Returns**: along each pulse, in range order, an intercept is recorded with
  a probability that grows with the energy it takes (``SURE_SHARE`` of the beam
  or more: always), so a member behind another is hidden (occlusion), edges
  and thin wires are hit now and then; returns within ``separation`` in range
  of the previous one are lost, at most ``max_returns`` a pulse, and a share
  ``dropout`` of all returns is lost at random.
* **Noise**: ``noise`` (sigma, m) along the ray, ``jitter`` (sigma, rad) across.

The point spacing along members is then what real UAV scans show: the line
spacing ``speed / line_rate`` along members that cross the scan lines, the
pulse spacing ``range x angular step`` along members that lie in them (0.1-0.3 m
with the defaults), and the two sides differ by range and occlusion.

:func:`scan_uav` scans any truth lattice with wires; :func:`uav_pylon_spec`,
:func:`sample_uav_pylon` and :func:`write_uav_pylon` are the pylon API
(the same outputs as :func:`.pylons.write_pylon`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

import numpy as np
from scipy.spatial import cKDTree

from ..cloud import PointCloud
from ..errors import ParameterError
from .airborne import (LABEL_CONDUCTOR, LABEL_EARTH_WIRE, LABEL_GROUND, LABEL_HIGH_VEG, LABEL_INSULATOR,
                       LABEL_LOW_VEG)

#: an intercept taking this share of the beam's energy (at full energy) is always detected
SURE_SHARE = 0.5
#: reflectivity of the wires (members: 1)
_REFLECT = {LABEL_INSULATOR: 0.8, LABEL_CONDUCTOR: 0.9, LABEL_EARTH_WIRE: 0.9}
_WIRE_LABELS = {"insulator": LABEL_INSULATOR, "conductor": LABEL_CONDUCTOR, "earth": LABEL_EARTH_WIRE}
#: the energy a crown's first return and a return inside it take
CROWN_SHARE, INNER_SHARE = 0.55, 0.35
#: a pass's lines are scanned in chunks of at most this many pulses landing in the box (one chunk for
#: usual flights: up to 0.1 M pulses a pass)
MAX_GROUND_PULSES = 250_000


#: the passes ``--passes N`` flies (the first N): alternating sides, different offsets and heights
DEFAULT_PASSES = ((22.0, 15.0), (-32.0, 22.0), (0.0, 18.0), (38.0, 30.0), (-15.0, 12.0), (30.0, 35.0))


@dataclass
class UavScan:
    """The flight and the scanner.  Lengths in metres, angles of the scan plane in degrees."""

    #: (lateral offset along the arms' axis x, + on the +x side, 0 right above; height above the pylon's top)
    passes: tuple = DEFAULT_PASSES[:2]
    speed: float = 6.0  # m/s along the line (the passes alternate in direction)
    line_rate: float = 50.0  # scan lines a second
    pulse_rate: float = 80000.0  # pulses a second over the mirror's full turn (360 degrees)
    pitch: float = 15.0  # the scan plane tilted forward (+) / back from vertical, degrees (0: perpendicular)
    yaw: float = 0.0  # the scan lines turned from perpendicular to the flight, degrees
    noise: float = 0.025  # range noise sigma along the ray (m)
    jitter: float = 0.0002  # angular jitter sigma across the ray (rad)
    divergence: float = 0.002  # full beam divergence along the scan line (rad)
    dropout: float = 0.05  # share of the returns lost at random
    max_returns: int = 4  # per pulse (1: first return only)
    separation: float = 1.0  # two returns of one pulse at least this far apart in range (m)
    mislabel: float = 0.3  # share of the wire points within mislabel_reach of the pylon labelled as pylon
    mislabel_reach: float = 3.0  # (m along the line beyond the body; insulator strings always count)
    ground: bool = True
    relief: float = 0.4  # amplitude of the ground's undulation (m), none at the feet
    vegetation: int = 4  # trees around the pylon (not under the body or on the line's corridor)
    bushes: int = 2  # bushes at that many of the feet
    margin: float = 6.0  # the scan keeps the pylon's plan box grown by this (m)
    reach: float | None = None  # ... and this far along the line each way (m; None: the wires' reach)
    gaps: float = 0.0  # stretches of a member no pass shows (a plate, a member in front), per metre of member
    gap_length: float = 1.5  # their mean length (m; each drawn 0.5-1.5 times it)

    def __post_init__(self):
        try:
            self.passes = tuple((float(o), float(h)) for o, h in self.passes)
        except (TypeError, ValueError):
            raise ParameterError("passes must be (lateral offset, height above the top) pairs") from None
        if not self.passes:
            raise ParameterError("a UAV scan needs at least one pass")
        for o, h in self.passes:
            if not (math.isfinite(o) and abs(o) <= 200):
                raise ParameterError(f"a pass's lateral offset must be within +-200 m, got {o:g}")
            if not (math.isfinite(h) and 2.0 <= h <= 200):
                raise ParameterError(f"a pass must fly 2-200 m above the pylon's top, got {h:g} m")
        checks = (("speed", 0.5, 30.0), ("line_rate", 1.0, 500.0), ("pulse_rate", 1000.0, 5e6),
                  ("pitch", -45.0, 45.0), ("yaw", -45.0, 45.0), ("noise", 0.0, 1.0), ("jitter", 0.0, 0.01),
                  ("divergence", 0.0, 0.01), ("dropout", 0.0, 0.95), ("separation", 0.0, 10.0),
                  ("mislabel", 0.0, 1.0), ("mislabel_reach", 0.0, 1000.0), ("relief", 0.0, 5.0),
                  ("margin", 0.0, 100.0), ("gaps", 0.0, 0.5), ("gap_length", 0.1, 5.0))
        for name, lo, hi in checks:
            v = float(getattr(self, name))
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ParameterError(f"{name} must be within {lo:g}-{hi:g}, got {v:g}")
            setattr(self, name, v)
        if int(self.max_returns) != self.max_returns or not 1 <= self.max_returns <= 8:
            raise ParameterError(f"max_returns must be 1-8, got {self.max_returns!r}")
        self.max_returns = int(self.max_returns)
        for name in ("vegetation", "bushes"):
            v = getattr(self, name)
            if int(v) != v or not 0 <= v <= 50:
                raise ParameterError(f"{name} must be a whole number 0-50, got {v!r}")
            setattr(self, name, int(v))
        if self.reach is not None and not (math.isfinite(float(self.reach)) and 0 < float(self.reach) <= 500):
            raise ParameterError(f"reach must be 0-500 m, got {self.reach!r}")
        self.ground = bool(self.ground)

    @property
    def angular_step(self) -> float:
        """Radians between two pulses of a line."""
        return 2.0 * math.pi * self.line_rate / self.pulse_rate

    @property
    def line_spacing(self) -> float:
        """Metres the sensor moves between two lines."""
        return self.speed / self.line_rate

    def to_dict(self) -> dict:
        d = asdict(self)
        d["passes"] = [list(p) for p in self.passes]
        if not self.gaps:  # a scan without gaps described as before they were an option
            d.pop("gaps")
            d.pop("gap_length")
        return d


#: the scan's field names (the others of :func:`uav_pylon_spec`'s changes go to the pylon)
SCAN_FIELDS = tuple(f.name for f in fields(UavScan))


@dataclass
class UavPylonSpec:
    """A pylon (:class:`.pylon_families.FamilySpec`, or a :class:`.pylons.PylonSpec`) and its UAV scan
    (:class:`UavScan`)."""

    pylon: object
    scan: UavScan

    @property
    def kind(self) -> str:
        return self.pylon.kind

    def to_dict(self) -> dict:
        return {"pylon": self.pylon.to_dict(), "scan": self.scan.to_dict()}


def _random_scan(seed: int) -> UavScan:
    """A flight drawn within what UAV corridor surveys fly: 1-3 passes 10-40 m either side or above,
    10-40 m over the top, 3-8 m/s, lines 0.1-0.25 m apart, pulses 0.08-0.16 m apart at 30 m, the scan
    plane tilted 8-25 degrees fore or aft and turned up to 8 degrees, a 1-3 mrad beam."""
    rng = np.random.default_rng([int(seed), 104729])
    n = int(rng.choice([1, 2, 2, 3]))
    side = float(rng.choice([-1.0, 1.0]))
    passes = []
    for i in range(n):
        if i == 2:  # a third pass right above
            passes.append((float(rng.uniform(-3, 3)), float(rng.uniform(10, 25))))
        else:
            passes.append((side * float(rng.uniform(10, 40)), float(rng.uniform(10, 40))))
            side = -side
    passes = tuple((round(o, 1), round(h, 1)) for o, h in passes)
    speed = round(float(rng.uniform(3.0, 8.0)), 1)
    line_rate = round(float(np.clip(speed / rng.uniform(0.1, 0.25), 20.0, 100.0)))
    step = float(rng.uniform(0.08, 0.16)) / 30.0
    pitch = float(rng.uniform(8.0, 25.0)) * float(rng.choice([-1.0, 1.0]))
    return UavScan(passes=passes, speed=speed, line_rate=line_rate,
                   pulse_rate=round(2 * math.pi * line_rate / step, -2), pitch=round(pitch, 1),
                   yaw=round(float(rng.uniform(-8.0, 8.0)), 1), divergence=round(float(rng.uniform(0.001, 0.003)), 4),
                   noise=round(float(rng.uniform(0.02, 0.03)), 3), dropout=round(float(rng.uniform(0.02, 0.1)), 3),
                   vegetation=int(rng.integers(2, 7)))


def dense_scan(seed: int | None = None) -> UavScan:
    """A low, slow, dense flight as the scanned 500 kV towers show (their member points 0.07-0.09 m
    apart): two or three passes 8-20 m to the sides (the third right above), 8-20 m over the top,
    2-5 m/s, lines 0.07-0.12 m apart, pulses 0.06-0.1 m apart at 30 m, the plane tilted 8-20 degrees,
    a 0.5-1.5 mrad beam, range noise 0.015-0.025 m.  Drawn from ``seed`` (None: its middle values)."""
    if seed is None:
        return UavScan(passes=((14.0, 12.0), (-14.0, 14.0)), speed=3.0, line_rate=33.0, pulse_rate=78000.0,
                       pitch=14.0, divergence=0.001, noise=0.02)
    rng = np.random.default_rng([int(seed), 611953])
    n = int(rng.choice([2, 3]))
    side = float(rng.choice([-1.0, 1.0]))
    passes = []
    for i in range(n):
        if i == 2:
            passes.append((float(rng.uniform(-3, 3)), float(rng.uniform(8, 20))))
        else:
            passes.append((side * float(rng.uniform(8, 20)), float(rng.uniform(8, 20))))
            side = -side
    speed = round(float(rng.uniform(2.0, 5.0)), 1)
    line_rate = round(float(np.clip(speed / rng.uniform(0.07, 0.12), 20.0, 100.0)))
    step = float(rng.uniform(0.06, 0.1)) / 30.0
    pitch = float(rng.uniform(8.0, 20.0)) * float(rng.choice([-1.0, 1.0]))
    return UavScan(passes=tuple((round(o, 1), round(h, 1)) for o, h in passes), speed=speed, line_rate=line_rate,
                   pulse_rate=round(2 * math.pi * line_rate / step, -2), pitch=round(pitch, 1),
                   yaw=round(float(rng.uniform(-5.0, 5.0)), 1), divergence=round(float(rng.uniform(0.0005, 0.0015)), 4),
                   noise=round(float(rng.uniform(0.015, 0.025)), 3), dropout=round(float(rng.uniform(0.02, 0.08)), 3),
                   vegetation=int(rng.integers(2, 7)))


#: a ``+heavy`` pylon's flight leaves gaps along its members: this many per metre of member (drawn in the range) ...
HEAVY_GAPS = (0.03, 0.08)
#: ... this long on the mean (m, drawn in the range)
HEAVY_GAP_LENGTH = (1.0, 2.0)


def heavy_scan(scan: UavScan, seed: int | None = None) -> UavScan:
    """``scan`` with the gaps along members the scanned heavy towers show (:data:`HEAVY_GAPS`,
    :data:`HEAVY_GAP_LENGTH`; a leg seen with one to three stretches of a metre or two missing), drawn from
    ``seed`` (None: the middle values)."""
    if seed is None:
        return replace(scan, gaps=round(float(np.mean(HEAVY_GAPS)), 3), gap_length=float(np.mean(HEAVY_GAP_LENGTH)))
    rng = np.random.default_rng([int(seed), 52301])
    return replace(scan, gaps=round(float(rng.uniform(*HEAVY_GAPS)), 3),
                   gap_length=round(float(rng.uniform(*HEAVY_GAP_LENGTH)), 2))


def uav_pylon_spec(kind: str = "donau", seed: int | None = None, **changes) -> UavPylonSpec:
    """The pylon of ``kind`` and a UAV flight over it; with ``seed`` both drawn (the pylon's sizes as
    :func:`.pylons.pylon_spec` draws them, the passes, speed, rates, tilt, noise and vegetation).

    ``kind`` is any of :data:`.pylon_families.FAMILIES`, or ``"<family>+real"``: the family as scanned
    500 kV towers look (:func:`.pylon_families.real_like`) under a dense low flight (:func:`dense_scan`), or
    ``"<family>+heavy"``: that with their heavy body and built-up legs (:func:`.pylon_families.heavy_like`).
    ``changes`` named like a :class:`UavScan` field
    change the scan (``passes``, ``speed``, ``noise``, ``mislabel``, ...), the others the pylon
    (``height``, ``panel``, ``bracing``, ...); ``pylon=`` / ``scan=`` give either whole."""
    from .pylon_families import family_spec, is_heavy, is_scanned_like

    pylon = changes.pop("pylon", None)
    scan = changes.pop("scan", None)
    scan_changes = {k: changes.pop(k) for k in list(changes) if k in SCAN_FIELDS}
    if pylon is None:
        pylon = family_spec(kind, seed, **changes)
    elif changes:
        pylon = replace(pylon, **changes)
    if scan is None and is_scanned_like(kind):
        scan = dense_scan(seed)
        if is_heavy(kind):
            scan = heavy_scan(scan, seed)
    if scan is None:
        scan = _random_scan(seed) if seed is not None else UavScan()
    if scan_changes:
        scan = replace(scan, **scan_changes)
    return UavPylonSpec(pylon=pylon, scan=scan)


# ---------------------------------------------------------------------------------------------- targets
#: an angle section's flange is scanned as this many thin rods side by side across its width
FLANGE_RODS = 3


def _targets(truth, wires):
    """Segments (P0, P1), radii, labels and reflectivity of the members and the wires' pieces (members with
    ``meta["member_flanges"]``: each flange FLANGE_RODS rods side by side from the heel line out; the legs in
    ``meta["leg_cross"]``, built up of four angles: four flanges of its ``width`` from the leg's line, both
    ways along its two faces, besides the leg itself)."""
    P0, P1 = [truth.nodes[truth.edges[:, 0]]], [truth.nodes[truth.edges[:, 1]]]
    width = truth.meta.get("member_width")
    radius = [0.5 * (np.asarray(width, dtype=np.float64) if width is not None else np.full(truth.n_edges, 0.1))]
    label = [np.arange(truth.n_edges)]
    flanges = truth.meta.get("member_flanges")
    if flanges is not None:
        F = np.asarray(flanges, dtype=np.float64).reshape(truth.n_edges, 2, 3)
        w = 2.0 * radius[0]
        a, b = P0[0], P1[0]
        P0, P1, radius, label = [], [], [], []
        for f in range(2):
            for i in range(FLANGE_RODS):
                off = F[:, f] * (w * (i + 0.5) / FLANGE_RODS)[:, None]
                P0.append(a + off)
                P1.append(b + off)
                radius.append(w / (2 * FLANGE_RODS))
                label.append(np.arange(truth.n_edges))
    cross = truth.meta.get("leg_cross")
    if cross:  # a built-up leg: four flanges from its line, both ways along its two faces
        e = np.asarray(cross["edges"], dtype=np.int64)
        F = np.asarray(cross["flanges"], dtype=np.float64).reshape(len(e), 2, 3)
        w = float(cross["width"])
        a, b = truth.nodes[truth.edges[e, 0]], truth.nodes[truth.edges[e, 1]]
        for f in range(2):
            for sign in (1.0, -1.0):
                for i in range(FLANGE_RODS):
                    off = sign * F[:, f] * (w * (i + 0.5) / FLANGE_RODS)
                    P0.append(a + off)
                    P1.append(b + off)
                    radius.append(np.full(len(e), w / (2 * FLANGE_RODS)))
                    label.append(e)
    for w in wires or ():
        p = np.asarray(w.points, dtype=np.float64)
        P0.append(p[:-1])
        P1.append(p[1:])
        radius.append(np.full(len(p) - 1, 0.5 * w.width))
        label.append(np.full(len(p) - 1, _WIRE_LABELS[w.kind]))
    label = np.concatenate(label)
    reflect = np.ones(len(label))
    for k, v in _REFLECT.items():
        reflect[label == k] = v
    return np.concatenate(P0), np.concatenate(P1), np.concatenate(radius), label, reflect


def _expand(counts: np.ndarray):
    """(owner, rank) of a ragged expansion: ``counts[i]`` rows for owner ``i``, ranks 0..counts[i]-1."""
    counts = np.maximum(counts, 0)
    owner = np.repeat(np.arange(len(counts)), counts)
    rank = np.arange(len(owner)) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, rank


def _frame(truth):
    """Unit vectors of the arms (x') and the line (y') in the truth's local frame."""
    info = truth.meta.get("pylon", {})
    ux = np.asarray(info.get("arm_direction", (1.0, 0.0, 0.0)), dtype=np.float64)
    uy = np.asarray(info.get("line_direction", (0.0, 1.0, 0.0)), dtype=np.float64)
    ux = np.r_[ux[:2], 0.0] / np.linalg.norm(ux[:2])
    uy = np.r_[uy[:2], 0.0] / np.linalg.norm(uy[:2])
    return ux, uy


class _Pass:
    """One pass's geometry: sensor positions, the scan plane's basis, pulse phases."""

    def __init__(self, rng, scan: UavScan, offset, height, direction, ux, uy, top, hy):
        self.delta = scan.angular_step
        z = np.array([0.0, 0.0, 1.0])
        yaw, pitch = math.radians(scan.yaw), math.radians(scan.pitch)
        fdir = direction * uy
        self.e1 = math.cos(yaw) * ux + math.sin(yaw) * fdir  # across the flight, horizontal (yaw: with the craft)
        f = np.cross(z, self.e1)  # horizontal, perpendicular to e1, forward
        f = f if f @ fdir >= 0 else -f
        self.e2 = -math.cos(pitch) * z + math.sin(pitch) * f  # "down" in the plane (forward with pitch > 0)
        self.n = np.cross(self.e1, self.e2)
        self.n /= np.linalg.norm(self.n)
        zs = top + height
        # the plane at the sensor meets the ground (and the pylon) up to zs * tan(pitch) ahead; with yaw it
        # leans across the box: the pass starts and ends far enough out to cover the box
        extra = zs * abs(math.tan(pitch)) + 2 * hy * abs(math.tan(yaw)) + 2.0
        y0 = -direction * (hy + extra)
        length = 2 * (hy + extra)
        self.step = scan.line_spacing * fdir
        self.n_lines = int(length / scan.line_spacing) + 1
        start = offset * ux + (y0 + direction * rng.uniform(0, scan.line_spacing)) * uy + zs * z
        self.S0 = start
        self.phase = rng.uniform(0.0, self.delta, self.n_lines)

    def sensors(self, k):
        return self.S0 + k[:, None] * self.step

    def rays(self, theta):
        return np.sin(theta)[:, None] * self.e1 + np.cos(theta)[:, None] * self.e2


def _member_hits(ps: _Pass, P0, P1, R, beta, k0: int = 0, k1: int | None = None):
    """Every (pulse, target) intercept of a pass's lines ``k0 .. k1 - 1``: line k, pulse j, target, range,
    energy share, pulse angle."""
    k1 = ps.n_lines if k1 is None else k1
    c0, dc = ps.n @ ps.S0, ps.n @ ps.step
    h0, h1 = P0 @ ps.n, P1 @ ps.n
    d = P1 - P0
    L = np.maximum(np.linalg.norm(d, axis=1), 1e-12)
    un = (d @ ps.n) / L
    slab = R * np.sqrt(np.maximum(0.0, 1.0 - un * un))
    lo, hi = np.minimum(h0, h1) - slab, np.maximum(h0, h1) + slab
    a, b = (lo - c0) / dc, (hi - c0) / dc
    k_lo = np.maximum(np.ceil(np.minimum(a, b)), k0).astype(np.int64)
    k_hi = np.minimum(np.floor(np.maximum(a, b)), k1 - 1).astype(np.int64)
    ti, r = _expand(k_hi - k_lo + 1)
    k = k_lo[ti] + r
    c = c0 + k * dc
    dh = h1[ti] - h0[ti]
    flat = np.abs(dh) < 1e-12
    dh = np.where(flat, 1.0, dh)
    ta = np.where(flat, 0.0, (c - slab[ti] - h0[ti]) / dh)
    tb = np.where(flat, 1.0, (c + slab[ti] - h0[ti]) / dh)
    ta, tb = np.clip(np.minimum(ta, tb), 0, 1), np.clip(np.maximum(ta, tb), 0, 1)
    S = ps.sensors(k)
    A = P0[ti] + ta[:, None] * d[ti] - S
    B = P0[ti] + tb[:, None] * d[ti] - S
    ax, az, bx, bz = A @ ps.e1, A @ ps.e2, B @ ps.e1, B @ ps.e2
    tha, thb = np.arctan2(ax, az), np.arctan2(bx, bz)
    ra, rb = np.maximum(np.hypot(ax, az), 1e-6), np.maximum(np.hypot(bx, bz), 1e-6)
    Rt = R[ti]
    wa, wb = np.arcsin(np.minimum(1.0, Rt / ra)), np.arcsin(np.minimum(1.0, Rt / rb))
    core_lo, core_hi = np.minimum(tha - wa, thb - wb), np.maximum(tha + wa, thb + wb)
    ph = ps.phase[k]
    j_lo = np.ceil((core_lo - beta / 2 - ph) / ps.delta).astype(np.int64)
    j_hi = np.floor((core_hi + beta / 2 - ph) / ps.delta).astype(np.int64)
    pi, r = _expand(j_hi - j_lo + 1)
    j = j_lo[pi] + r
    th = ph[pi] + j * ps.delta
    if beta > 0:
        share = np.clip((np.minimum(th + beta / 2, core_hi[pi]) - np.maximum(th - beta / 2, core_lo[pi])) / beta, 0, 1)
    else:
        share = np.ones(len(th))
    rx, rz = np.sin(th), np.cos(th)
    ax, az, bx, bz = ax[pi], az[pi], bx[pi], bz[pi]
    ex, ez = bx - ax, bz - az
    cr_er = ex * rz - ez * rx
    cr_ar = ax * rz - az * rx
    ok = np.abs(cr_er) > 1e-9
    lam = np.where(ok, -cr_ar / np.where(ok, cr_er, 1.0), np.where(ra[pi] <= rb[pi], 0.0, 1.0))
    lam = np.clip(lam, 0.0, 1.0)
    qx, qz = ax + lam * ex, az + lam * ez
    rho = qx * rx + qz * rz
    q = np.abs(qx * rz - qz * rx)
    rho = rho - np.sqrt(np.maximum(Rt[pi] ** 2 - q * q, 0.0))
    keep = (share > 0) & (rho > 0.5)
    return k[pi][keep], j[keep], ti[pi][keep], rho[keep], share[keep], th[keep]


def _ground_z(xy: np.ndarray, relief: float, feet: float) -> np.ndarray:
    """The ground's height at plan points (pylon frame at the axis): a slope and an undulation of
    amplitude ``relief``, fading to none within ``feet`` of the axis (the foundations)."""
    x, y = xy[:, 0], xy[:, 1]
    r = np.hypot(x, y)
    fade = 1.0 - np.exp(-(np.maximum(r - feet, 0.0) / 4.0) ** 2)
    wave = relief * (0.6 * np.sin(0.21 * x + 0.7) * np.cos(0.17 * y - 0.3) + 0.4 * np.sin(0.09 * (x + y) + 1.1))
    return fade * (wave + 0.01 * x - 0.006 * y)


def _ground_counts(ps: _Pass, ux, uy, hx, hy):
    """(first pulse, pulses) of each line of the pass that land within the scanned box."""
    k = np.arange(ps.n_lines)
    S = ps.sensors(k)
    mu = S[:, 2] / max(-ps.e2[2], 1e-6)  # along e2 to the level z = 0
    base = S + mu[:, None] * ps.e2
    bx, by = base @ ux, base @ uy
    e1x, e1y = ps.e1 @ ux, ps.e1 @ uy
    s_lo, s_hi = np.full(len(k), -np.inf), np.full(len(k), np.inf)
    for bv, ev, h in ((bx, e1x, hx + 1.0), (by, e1y, hy + 1.0)):
        if abs(ev) > 1e-9:
            s1, s2 = (-h - bv) / ev, (h - bv) / ev
            s_lo, s_hi = np.maximum(s_lo, np.minimum(s1, s2)), np.minimum(s_hi, np.maximum(s1, s2))
        else:
            out = np.abs(bv) > h
            s_lo, s_hi = np.where(out, np.inf, s_lo), np.where(out, -np.inf, s_hi)
    th_lo, th_hi = np.arctan2(s_lo, mu), np.arctan2(s_hi, mu)
    j_lo = np.ceil((th_lo - ps.phase) / ps.delta)
    j_hi = np.floor((th_hi - ps.phase) / ps.delta)
    n = np.where(s_hi > s_lo, j_hi - j_lo + 1, 0).astype(np.int64)
    return np.where(n > 0, j_lo, 0).astype(np.int64), np.maximum(n, 0)


def _ground_rays(ps: _Pass, j_lo, n, k0: int, k1: int):
    """(line, pulse, angle) of the pulses of lines ``k0 .. k1 - 1`` that land within the scanned box."""
    kk, r = _expand(n[k0:k1])
    kk = kk + k0
    j = j_lo[kk] + r
    return kk, j, ps.phase[kk] + j * ps.delta


def _chunks(n: np.ndarray, most: int) -> list:
    """(k0, k1) line ranges holding at most ``most`` ground pulses each (one range when all fit)."""
    bounds, start, acc = [], 0, 0
    for k, c in enumerate(n.tolist()):
        if acc + c > most and k > start:
            bounds.append((start, k))
            start, acc = k, 0
        acc += c
    bounds.append((start, len(n)))
    return bounds


def _ground_hits(ps: _Pass, kk, th, ux, uy, relief, feet):
    S = ps.sensors(kk)
    ray = ps.rays(th)
    down = np.maximum(-ray[:, 2], 1e-6)
    rho = S[:, 2] / down
    for _ in range(3):  # fixed-point on the relief (gentle slopes: converges at once)
        X = S + rho[:, None] * ray
        zg = _ground_z(np.c_[X @ ux, X @ uy], relief, feet)
        rho = (S[:, 2] - zg) / down
    return rho


def _crown_hits(rng, ps: _Pass, kk, th, trees):
    """(index into the rays, range, share, label) of the crown returns."""
    S = ps.sensors(kk)
    ray = ps.rays(th)
    out = [np.zeros(0, dtype=np.int64)], [np.zeros(0)], [np.zeros(0)], [np.zeros(0, dtype=np.int64)]
    for centre, axes, label in trees:
        o = (S - centre) / axes
        v = ray / axes
        A = (v * v).sum(axis=1)
        B = 2 * (o * v).sum(axis=1)
        C = (o * o).sum(axis=1) - 1
        disc = B * B - 4 * A * C
        idx = np.flatnonzero(disc > 0)
        if not len(idx):
            continue
        sq = np.sqrt(disc[idx])
        l1, l2 = (-B[idx] - sq) / (2 * A[idx]), (-B[idx] + sq) / (2 * A[idx])
        inner = l1 + rng.random(len(idx)) * (l2 - l1)
        for rho, share in ((l1, CROWN_SHARE), (inner, INNER_SHARE)):
            out[0].append(idx)
            out[1].append(rho)
            out[2].append(np.full(len(idx), share))
            out[3].append(np.full(len(idx), label))
    return tuple(np.concatenate(x) for x in out)


def _trees(rng, scan: UavScan, ux, uy, hx, hy, foot_x, foot_y):
    """(centre, semi-axes, label) of the trees (off the body and the line's corridor) and the bushes at
    some of the pylon's feet."""
    out = []
    tries = 0
    while len(out) < scan.vegetation and tries < 400:
        tries += 1
        px, py = rng.uniform(-hx, hx), rng.uniform(-hy, hy)
        if abs(py) < foot_y + 3.0 and abs(px) < foot_x + 6.0:  # not on the pylon's site
            continue
        a, b = rng.uniform(1.5, 3.5), rng.uniform(2.0, 5.0)
        c = px * ux + py * uy + np.array([0.0, 0.0, rng.uniform(1.0, 3.0) + b])
        out.append((c, np.array([a, a, b]), LABEL_HIGH_VEG))
    n_b = min(scan.bushes, 4)
    for leg in rng.choice(4, size=n_b, replace=False) if n_b else ():
        sx, sy = [(1, -1), (1, 1), (-1, 1), (-1, -1)][int(leg)]
        r = rng.uniform(0.6, 1.3)
        p = sx * (foot_x + rng.uniform(0.5, 1.2)) * ux + sy * (foot_y + rng.uniform(0.5, 1.2)) * uy
        out.append((p + np.array([0.0, 0.0, r * 0.55]), np.array([r, r, r * 0.75]), LABEL_LOW_VEG))
    return out


def _returns(rng, scan: UavScan, pid, rho, share, reflect):
    """Which intercepts become returns: in range order per pulse, with the energy left (see the module)."""
    order = np.lexsort((rho, pid))
    pid, rho, share, reflect = pid[order], rho[order], share[order], reflect[order]
    loss = np.log1p(-np.minimum(share, 1.0) * 0.999)
    csum = np.cumsum(loss)
    start = np.r_[0, np.flatnonzero(np.diff(pid)) + 1] if len(pid) else np.zeros(0, dtype=np.int64)
    first = np.repeat(start, np.diff(np.r_[start, len(pid)]))
    energy = np.exp(csum - loss - (csum[first] - loss[first]))
    p = np.minimum(1.0, energy * share / SURE_SHARE) * reflect * (1.0 - scan.dropout)
    seen = np.flatnonzero(rng.random(len(p)) < p)
    if len(seen):
        keep = np.ones(len(seen), dtype=bool)  # the dead zone after each return, then max_returns a pulse
        same = np.r_[False, pid[seen][1:] == pid[seen][:-1]]
        gap = np.r_[np.inf, np.diff(rho[seen])]
        keep = ~same | (gap >= scan.separation)
        seen = seen[keep]
        s = np.r_[0, np.flatnonzero(np.diff(pid[seen])) + 1]
        rank = np.arange(len(seen)) - np.repeat(s, np.diff(np.r_[s, len(seen)]))
        seen = seen[rank < scan.max_returns]
    return order[seen]


#: a member has at most this many gaps (:attr:`UavScan.gaps`)
MAX_GAPS = 4


def _in_gaps(truth, xyz: np.ndarray, lab: np.ndarray, scan: UavScan, seed: int) -> np.ndarray:
    """Which points (``xyz`` in the truth's frame, ``lab`` their labels) lie in a gap of their member: per
    member a Poisson number (mean ``scan.gaps`` x its length, at most :data:`MAX_GAPS`) of stretches centred
    anywhere along it, each 0.5-1.5 times ``scan.gap_length`` long."""
    rng = np.random.default_rng([int(seed), 90001])
    n = truth.n_edges
    A, B = truth.nodes[truth.edges[:, 0]], truth.nodes[truth.edges[:, 1]]
    L = np.linalg.norm(B - A, axis=1)
    count = np.minimum(rng.poisson(scan.gaps * L), MAX_GAPS)
    centre = rng.random((n, MAX_GAPS)) * L[:, None]
    half = 0.5 * scan.gap_length * rng.uniform(0.5, 1.5, (n, MAX_GAPS))
    half = np.where(np.arange(MAX_GAPS)[None, :] < count[:, None], half, -1.0)  # no gap: nothing within
    out = np.zeros(len(lab), dtype=bool)
    own = np.flatnonzero((lab >= 0) & (lab < n))
    e = lab[own]
    u = (B[e] - A[e]) / np.maximum(L[e], 1e-12)[:, None]
    t = ((xyz[own] - A[e]) * u).sum(axis=1)
    out[own] = (np.abs(t[:, None] - centre[e]) <= half[e]).any(axis=1)
    return out


def scan_uav(truth, wires, scan: UavScan, seed: int = 0, source: str = "synthetic UAV scan",
             origin=None) -> tuple[PointCloud, np.ndarray]:
    """The UAV scan of ``truth`` (its members' widths from ``meta["member_width"]``, its frame from
    ``meta["pylon"]``: x along the arms, y along the line) and ``wires``: the cloud (global coordinates,
    ``origin`` -- default the truth's offset -- added to the truth's local frame; ASPRS classes) and the
    per-point labels (>= 0: the member hit; the ``LABEL_*`` codes of :mod:`.airborne` for the others)."""
    from .pylons import CLASS_GROUND, CLASS_HIGH_VEGETATION, CLASS_LOW_VEGETATION, CLASS_PYLON, CLASS_WIRE

    rng = np.random.default_rng([int(seed), 31337])
    P0, P1, R, label, reflect = _targets(truth, wires)
    ux, uy = _frame(truth)
    nodes = truth.nodes
    top = float(max(P0[:, 2].max(), P1[:, 2].max())) if len(P0) else float(nodes[:, 2].max())
    nx, ny = np.abs(nodes @ ux), np.abs(nodes @ uy)
    foot = nodes[:, 2] <= nodes[:, 2].min() + 0.05
    foot_x, foot_y = float(nx[foot].max()), float(ny[foot].max())
    wire_y = max((float(np.abs(np.asarray(w.points) @ uy).max()) for w in wires or ()), default=0.0)
    hx = float(nx.max()) + scan.margin
    hy = max(float(scan.reach) if scan.reach is not None else wire_y, float(ny.max()) + scan.margin)
    trees = _trees(rng, scan, ux, uy, hx, hy, foot_x, foot_y)
    feet = math.hypot(foot_x, foot_y) + 1.0
    pts, labs, planes = [], [], []
    for p, (offset, height) in enumerate(scan.passes):
        ps = _Pass(rng, scan, offset, height, 1 if p % 2 == 0 else -1, ux, uy, top, hy)
        J = int(math.ceil(2 * math.pi / ps.delta)) + 4
        g_lo, g_n = _ground_counts(ps, ux, uy, hx, hy)
        for k0, k1 in _chunks(g_n, MAX_GROUND_PULSES):  # lines in chunks: memory bounded on dense flights
            mk, mj, mt, mrho, mshare, mth = _member_hits(ps, P0, P1, R, scan.divergence, k0, k1)
            gk, gj, gth = _ground_rays(ps, g_lo, g_n, k0, k1)
            grho = _ground_hits(ps, gk, gth, ux, uy, scan.relief, feet)
            ci, crho, cshare, clab = _crown_hits(rng, ps, gk, gth, trees)
            pid = np.r_[mk * J + mj, gk * J + gj, gk[ci] * J + gj[ci]]
            rho = np.r_[mrho, grho, crho]
            share = np.r_[mshare, np.ones(len(gk)), cshare]
            lab = np.r_[label[mt], np.full(len(gk), LABEL_GROUND), clab]
            ref = np.r_[reflect[mt], np.ones(len(gk)), np.ones(len(ci))]
            th = np.r_[mth, gth, gth[ci]]
            kk = np.r_[mk, gk, gk[ci]]
            sel = _returns(rng, scan, pid, rho, share, ref)
            if not scan.ground:
                sel = sel[lab[sel] != LABEL_GROUND]
            th_n = th[sel] + rng.normal(0.0, scan.jitter, len(sel))
            rho_n = rho[sel] + rng.normal(0.0, scan.noise, len(sel))
            X = ps.sensors(kk[sel]) + rho_n[:, None] * ps.rays(th_n)
            X += (rho_n * rng.normal(0.0, scan.jitter, len(sel)))[:, None] * ps.n
            pts.append(X)
            labs.append(lab[sel])
    xyz, lab = np.vstack(pts), np.concatenate(labs).astype(np.int64)
    x, y = xyz @ ux, xyz @ uy
    inside = (np.abs(x) <= hx) & (np.abs(y) <= hy)
    xyz, lab, y = xyz[inside], lab[inside], y[inside]
    if scan.gaps > 0:  # stretches of members no pass shows: their own random stream (the rest as without them)
        keep = ~_in_gaps(truth, xyz, lab, scan, seed)
        xyz, lab, y = xyz[keep], lab[keep], y[keep]
    cls = np.select([lab >= 0, lab == LABEL_GROUND, lab == LABEL_LOW_VEG, lab == LABEL_HIGH_VEG],
                    [CLASS_PYLON, CLASS_GROUND, CLASS_LOW_VEGETATION, CLASS_HIGH_VEGETATION], CLASS_WIRE)
    is_wire = np.isin(lab, list(_WIRE_LABELS.values()))
    near = is_wire & ((lab == LABEL_INSULATOR) | (np.abs(y) <= scan.mislabel_reach + float(ny.max())))
    cls = np.where(near & (rng.random(len(lab)) < scan.mislabel), CLASS_PYLON, cls).astype(np.uint8)
    order = rng.permutation(len(xyz))
    xyz, lab, cls = xyz[order], lab[order], cls[order]
    off = truth.offset if origin is None else np.asarray(origin, dtype=np.float64)
    cloud = PointCloud.from_global(xyz + off, classification=cls, source=source)
    return cloud, lab


# ------------------------------------------------------------------------------------------------- API
#: a member is *seen* along the stretches with one of its own points within this distance (m)
SEEN_RADIUS = 0.3
#: ... and counts as seen when that is this share of its length or more
SEEN_SHARE = 0.7


def member_visibility(truth, cloud: PointCloud, labels: np.ndarray, radius: float = SEEN_RADIUS,
                      step: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """(points, seen share) of each truth member: how many scan points hit it, and the share of its length
    (test positions every ``step``) with one of *its own* points within ``radius`` -- what the scan shows
    of it, with no other member's points counted."""
    from ..sparse.support import sample_segments

    n = truth.n_edges
    own = labels >= 0
    counts = np.bincount(labels[own], minlength=n)[:n]
    if not own.any() or not n:
        return counts, np.zeros(n)
    big = 10.0 * (float(np.ptp(truth.nodes, axis=0).max()) + 10 * radius)  # members apart in a 4th coordinate
    p = cloud.xyz[own] + cloud.offset - truth.offset
    tree = cKDTree(np.c_[p, labels[own] * big])
    q, owner = sample_segments(truth.nodes[truth.edges[:, 0]], truth.nodes[truth.edges[:, 1]], step)
    d, _ = tree.query(np.c_[q, owner * big], distance_upper_bound=radius)
    seen = np.bincount(owner, weights=np.isfinite(d), minlength=n) / np.bincount(owner, minlength=n)
    return counts, seen


def sample_uav_pylon(spec: UavPylonSpec | str = "donau", seed: int = 0, with_labels: bool = False,
                     source: str | None = None):
    """The pylon scanned by a UAV: ``(cloud, truth, wires)``, and the per-point labels as a fourth item
    with ``with_labels`` (>= 0: the truth member hit; the ``LABEL_*`` codes of :mod:`.airborne` else).
    The truth is the pylon's truth lattice (global = local + its offset, as the cloud's); its meta adds
    what the scan shows of each member (:func:`member_visibility`): ``member_points``, ``member_seen``
    (the share of its length with its own points within :data:`SEEN_RADIUS`) and, in ``meta["pylon"]``,
    ``seen_length_share`` (the share of the truth's length in members seen along :data:`SEEN_SHARE` of
    theirs or more: what a lattice drawn from the cloud alone can reach)."""
    from .pylons import build_pylon

    spec = uav_pylon_spec(spec) if isinstance(spec, str) else spec
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed must be a whole number >= 0, got {seed!r}")
    truth, wires = build_pylon(spec.pylon)
    cloud, labels = scan_uav(truth, wires, spec.scan, seed,
                             source or f"synthetic {spec.kind} pylon, UAV scan, seed {seed}")
    counts, seen = member_visibility(truth, cloud, labels)
    truth.meta["member_points"] = counts.astype(int).tolist()
    truth.meta["member_seen"] = np.round(seen, 3).tolist()
    L = truth.edge_lengths()
    truth.meta["pylon"]["seen_length_share"] = round(float(L[seen >= SEEN_SHARE].sum() / max(L.sum(), 1e-12)), 4)
    return (cloud, truth, wires, labels) if with_labels else (cloud, truth, wires)


def write_uav_pylon(out_dir, spec: UavPylonSpec | str = "donau", seed: int = 0, dxf: bool = True,
                    name: str = "pylon", type_name: str | None = None) -> dict:
    """Scan a pylon by UAV and write it as :func:`.pylons.write_pylon` does (``<name>.laz``,
    ``<name>_truth.txt`` / ``.dxf``, ``<name>.json`` with the scan's knobs under ``"scan"``)."""
    from .pylons import write_scanned_pylon

    spec = uav_pylon_spec(spec) if isinstance(spec, str) else spec
    return write_scanned_pylon(out_dir, spec.pylon, seed, lambda: sample_uav_pylon(spec, seed, with_labels=True),
                               dxf=dxf, name=name, type_name=type_name,
                               scan={"kind": "uav", **spec.scan.to_dict()})
