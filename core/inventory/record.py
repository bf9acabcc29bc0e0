"""One appliance on a tower: the record every part of the inventory speaks.

An :class:`ApplianceRecord` is what the generator's truth, the inventory found
in a cloud, the Blender *Appliances* collection, the DXF / IFC exports and a
comparison of two surveys all hold for one item mounted on a tower (a panel
antenna, a remote radio unit, a microwave dish, an omni antenna, or something
else).  Its fields are stable: code that matches appliances across surveys may
rely on them.

Frame and conventions
---------------------
* ``centre`` is in **global** coordinates (metres, float64: the cloud's
  ``local + offset``).  For an antenna it is the **RAD centre** (the centre of
  the radiating aperture): the middle of a panel's body, the centre of a dish's
  aperture (the rim circle), the middle of an omni's radome; for a radio unit
  or another item the middle of its body.
* ``rad_height_m`` is the centre's height above the tower's base (the lowest
  level of the legs; for the generator's truth the ground).
* ``length_m`` / ``width_m`` / ``depth_m``: a panel or a radio unit's outer
  box (length along its long axis ``up``, width across, depth along the
  boresight); a dish's diameter (``length_m == width_m``) and depth (rim to
  back); an omni's length and diameter (``width_m == depth_m``).
* ``boresight`` (unit vector, global axes) points where the antenna radiates
  (a panel's front face normal, a dish's axis out of its aperture; for a radio
  unit the normal of its face away from the tower); ``up`` (unit vector) is the
  body's long axis (a panel's, an omni's, a radio unit's) or, for a dish, the
  aperture's "up" in-plane direction.  An omni has no boresight (``None``).
* ``azimuth_deg``: the boresight's horizontal direction, clockwise from north,
  0..360; ``north`` says which north (``"true north"``, ``"grid north of
  EPSG:..."`` or ``"the cloud's +y axis"``) and ``north_offset_deg`` where it
  lies: its own azimuth clockwise from the cloud's +y axis (for true north
  the meridian convergence of the cloud's CRS there, see
  :mod:`.north`), so ``azimuth = azimuth of the boresight from +y -
  north_offset_deg``.  The vectors stay in the cloud's axes.
* ``tilt_deg``: mechanical tilt, the angle of the boresight **below** the
  horizontal (positive: pointing down, a panel's top leaning out).
* ``mount``: how it is held (:data:`MOUNT_KINDS`); ``mount_ref``: on what
  (e.g. ``"beam 812 (leg)"``, ``"platform at 30.2 m"``, ``"pole"``).
* ``operator``: the operator it belongs to (the generator's truth, or assigned
  by the contract check; ``""`` when unknown).
* ``confidence`` in [0, 1] from its points (count, fill of its outline,
  residual of its faces); ``points``: cloud points on it.
* ``id``: unique within one inventory (``P03``: type letter and number,
  ordered by height then azimuth); ``source``: ``"measured"``, ``"truth"`` or
  ``"hand"`` (edited in Blender).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from ..errors import ParameterError

#: Appliance types, in the order of DXF layers and reports.
APPLIANCE_TYPES = ("panel", "rru", "dish", "omni", "other")
#: Type words accepted for a type (contracts, hand-written files).
TYPE_ALIASES = {"panel": "panel", "antenna": "panel", "panel antenna": "panel", "sector": "panel",
                "rru": "rru", "rrh": "rru", "radio": "rru", "radio unit": "rru", "remote radio unit": "rru",
                "dish": "dish", "mw": "dish", "microwave": "dish", "microwave dish": "dish",
                "omni": "omni", "cylinder": "omni", "omni antenna": "omni", "other": "other"}
#: The letter of each type in an id.
TYPE_LETTER = {"panel": "P", "rru": "R", "dish": "D", "omni": "O", "other": "X"}
#: How an appliance is held.
MOUNT_KINDS = ("pipe", "t-arm", "side-arm", "platform", "pole", "leg", "face", "unknown")

#: The columns of the CSV inventory, in order (vectors written as three columns each).
CSV_COLUMNS = ("id", "type", "operator", "x", "y", "z", "rad_height_m", "azimuth_deg", "tilt_deg", "length_m",
               "width_m", "depth_m", "mount", "mount_ref", "confidence", "points", "north", "north_offset_deg",
               "boresight_x", "boresight_y", "boresight_z", "up_x", "up_y", "up_z", "source")


def normalise_type(word: str) -> str:
    """The appliance type of ``word`` (see :data:`TYPE_ALIASES`); ParameterError if unknown."""
    key = " ".join(str(word).strip().lower().replace("_", " ").replace("-", " ").split())
    if key not in TYPE_ALIASES:
        raise ParameterError(f"unknown appliance type {word!r}; choose from {', '.join(APPLIANCE_TYPES)}")
    return TYPE_ALIASES[key]


def azimuth_of(v) -> float:
    """Clockwise angle from +y of the horizontal part of ``v``, degrees in [0, 360)."""
    return float(math.degrees(math.atan2(float(v[0]), float(v[1]))) % 360.0)


def tilt_of(v) -> float:
    """Angle of ``v`` below the horizontal, degrees (positive: pointing down)."""
    n = float(np.linalg.norm(v))
    return float(math.degrees(-math.asin(max(-1.0, min(1.0, float(v[2]) / max(n, 1e-12))))))


def boresight_from(azimuth_deg: float, tilt_deg: float) -> np.ndarray:
    """The unit boresight of an azimuth (clockwise from +y) and a downtilt (degrees)."""
    a, t = math.radians(azimuth_deg), math.radians(tilt_deg)
    return np.array([math.sin(a) * math.cos(t), math.cos(a) * math.cos(t), -math.sin(t)])


def _vec(v, name: str) -> tuple[float, float, float] | None:
    if v is None:
        return None
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.size != 3 or not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} must be three finite numbers, got {v!r}")
    return tuple(float(x) for x in a)


def _unit(v, name: str) -> tuple[float, float, float] | None:
    t = _vec(v, name)
    if t is None:
        return None
    n = math.sqrt(sum(x * x for x in t))
    if n < 1e-12:
        raise ParameterError(f"{name} must not be the zero vector")
    return t if abs(n - 1.0) < 1e-12 else tuple(x / n for x in t)  # a unit vector kept as given: exact round trips


@dataclass
class ApplianceRecord:
    """One appliance (see the module doc for every field's meaning)."""

    type: str
    centre: tuple[float, float, float]
    length_m: float
    width_m: float
    depth_m: float
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    boresight: tuple[float, float, float] | None = None
    rad_height_m: float | None = None
    mount: str = "unknown"
    mount_ref: str = ""
    operator: str = ""
    confidence: float = 1.0
    points: int = 0
    north: str = "the cloud's +y axis"
    north_offset_deg: float = 0.0
    id: str = ""
    source: str = "measured"
    extra: dict = field(default_factory=dict)  # anything else (e.g. the truth's radome flag, a fit's residual)

    def __post_init__(self):
        self.type = normalise_type(self.type)
        self.centre = _vec(self.centre, "centre")
        self.up = _unit(self.up, "up")
        self.boresight = _unit(self.boresight, "boresight")
        for name in ("length_m", "width_m", "depth_m"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"{name} must be a size >= 0, got {getattr(self, name)!r}")
            setattr(self, name, v)
        if self.rad_height_m is not None:
            self.rad_height_m = float(self.rad_height_m)
        if self.mount not in MOUNT_KINDS:
            raise ParameterError(f"unknown mount {self.mount!r}; choose from {', '.join(MOUNT_KINDS)}")
        self.confidence = float(min(max(float(self.confidence), 0.0), 1.0))
        self.points = int(self.points)
        self.operator = str(self.operator or "")
        self.north_offset_deg = float(self.north_offset_deg)

    # ------------------------------------------------------------ derived
    @property
    def size(self) -> tuple[float, float, float]:
        return (self.length_m, self.width_m, self.depth_m)

    @property
    def azimuth_deg(self) -> float | None:
        """The boresight's azimuth, clockwise from ``north`` (None without a boresight)."""
        return None if self.boresight is None else (azimuth_of(self.boresight) - self.north_offset_deg) % 360.0

    @property
    def tilt_deg(self) -> float | None:
        """The boresight's angle below the horizontal, degrees (None without a boresight)."""
        return None if self.boresight is None else tilt_of(self.boresight)

    def axes(self) -> np.ndarray:
        """(3, 3) rows: the length axis, the width axis, the depth axis (the boresight), right-handed.

        Without a boresight (an omni), the depth axis is any horizontal perpendicular to ``up``.
        """
        u = np.asarray(self.up, dtype=np.float64)
        if self.boresight is not None:
            n = np.asarray(self.boresight, dtype=np.float64)
            n = n - (n @ u) * u
            if np.linalg.norm(n) < 1e-9:  # boresight along up: take any perpendicular
                n = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
        else:
            n = np.cross(u, [0.0, 0.0, 1.0]) if abs(u[2]) < 0.99 else np.array([0.0, 1.0, 0.0])
            n = n - (n @ u) * u
        n /= np.linalg.norm(n)
        w = np.cross(n, u)
        return np.stack([u, w, n])

    def with_(self, **changes) -> "ApplianceRecord":
        return replace(self, **changes)

    # ------------------------------------------------------------ I/O
    def to_dict(self) -> dict:
        """JSON-ready, with the derived azimuth and tilt."""
        d = asdict(self)
        d["centre"] = list(self.centre)
        d["up"] = list(self.up)
        d["boresight"] = None if self.boresight is None else list(self.boresight)
        d["azimuth_deg"] = self.azimuth_deg
        d["tilt_deg"] = self.tilt_deg
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ApplianceRecord":
        """The record of :meth:`to_dict` (derived fields and unknown keys ignored; ``azimuth_deg`` /
        ``tilt_deg`` give the boresight when it is missing)."""
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in names}
        if kw.get("boresight") is None and d.get("azimuth_deg") is not None:
            kw["boresight"] = boresight_from(float(d["azimuth_deg"]) + float(d.get("north_offset_deg") or 0.0),
                                             float(d.get("tilt_deg") or 0.0))
        return cls(**kw)

    def csv_row(self) -> dict:
        """The row of :data:`CSV_COLUMNS` (numbers rounded to the millimetre / 0.01 degree)."""
        b = self.boresight or (None, None, None)
        r = {"id": self.id, "type": self.type, "operator": self.operator, "x": self.centre[0], "y": self.centre[1],
             "z": self.centre[2], "rad_height_m": self.rad_height_m, "azimuth_deg": self.azimuth_deg,
             "tilt_deg": self.tilt_deg, "length_m": self.length_m, "width_m": self.width_m, "depth_m": self.depth_m,
             "mount": self.mount, "mount_ref": self.mount_ref, "confidence": self.confidence, "points": self.points,
             "north": self.north, "north_offset_deg": self.north_offset_deg,
             "boresight_x": b[0], "boresight_y": b[1], "boresight_z": b[2],
             "up_x": self.up[0], "up_y": self.up[1], "up_z": self.up[2], "source": self.source}
        for k, v in r.items():
            if isinstance(v, float):
                r[k] = round(v, 2 if k in ("azimuth_deg", "tilt_deg") else 4 if k in ("confidence", "north_offset_deg") or
                             k.startswith(("boresight", "up_")) else 3)
        return r


def assign_ids(records: list[ApplianceRecord]) -> list[ApplianceRecord]:
    """Records ordered by type, then height (highest first), then azimuth; ids ``P01``, ``R01``, ... set."""
    order = sorted(records, key=lambda r: (APPLIANCE_TYPES.index(r.type), -(r.rad_height_m if r.rad_height_m is not
                                                                           None else r.centre[2]),
                                           r.azimuth_deg if r.azimuth_deg is not None else 0.0))
    count: dict[str, int] = {}
    for r in order:
        count[r.type] = count.get(r.type, 0) + 1
        r.id = f"{TYPE_LETTER[r.type]}{count[r.type]:02d}"
    return order
