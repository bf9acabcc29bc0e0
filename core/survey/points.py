"""Surveyed and measured points: reading the CSV files and pairing them by id.

File format (both files, the surveyed one in the survey / national grid
frame, the measured one in the cloud's frame)::

    id, x, y, z [, role] [, strip]

* Separator: comma, semicolon, or tabs/spaces, detected from the first
  line.  With a semicolon separator a decimal comma (``12,5``) is accepted.
* Header: optional.  When the first non-comment line's coordinates are not
  numbers it is a header, and its column names choose the columns (any
  order; case-insensitive): ``id|name|point|pt|label``,
  ``x|e|east|easting``, ``y|n|north|northing``,
  ``z|h|height|elevation|elev|alt``, ``role|type|use|kind|class``,
  ``strip|flight|line|group``.  Without a header the columns are positional
  in the order above.
* ``role``: ``GCP`` (ground control point, used for the fit) or ``CP``
  (check point, only for the accuracy report); also ``control``/``check``;
  empty = the command's default.
* Lines starting with ``#`` and blank lines are ignored.

Any malformed row raises :class:`InputFileError` naming the file and row.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputFileError

GCP, CP = "GCP", "CP"

_ROLE_WORDS = {"gcp": GCP, "control": GCP, "ctrl": GCP, "c": GCP, "g": GCP,
               "cp": CP, "check": CP, "chk": CP, "checkpoint": CP, "k": CP}

_COLUMN_NAMES = {
    "id": ("id", "name", "point", "pt", "label", "point_id", "pointid", "pid"),
    "x": ("x", "e", "east", "easting"),
    "y": ("y", "n", "north", "northing"),
    "z": ("z", "h", "height", "elevation", "elev", "alt", "altitude"),
    "role": ("role", "type", "use", "kind", "class"),
    "strip": ("strip", "flight", "line", "group"),
}
_POSITIONAL = ("id", "x", "y", "z", "role", "strip")


@dataclass
class ControlPoints:
    """Points read from one file; ``rows`` are 1-based line numbers in it."""

    ids: list[str]
    xyz: np.ndarray  # (N, 3) float64
    roles: list[str | None]  # GCP, CP or None (not given)
    strips: list[str | None]
    rows: list[int]
    path: str = ""
    has_role: bool = False
    has_strip: bool = False

    def __post_init__(self):
        self.xyz = np.asarray(self.xyz, dtype=np.float64).reshape(-1, 3)

    def __len__(self) -> int:
        return len(self.ids)

    def index(self) -> dict[str, int]:
        return {pid: i for i, pid in enumerate(self.ids)}

    def row_of(self, pid: str) -> int:
        return self.rows[self.ids.index(pid)]

    @classmethod
    def from_arrays(cls, ids, xyz, roles=None, strips=None, path: str = "") -> "ControlPoints":
        ids = [str(i) for i in ids]
        n = len(ids)
        return cls(ids=ids, xyz=np.asarray(xyz, dtype=np.float64).reshape(-1, 3),
                   roles=list(roles) if roles is not None else [None] * n,
                   strips=list(strips) if strips is not None else [None] * n,
                   rows=list(range(1, n + 1)), path=path,
                   has_role=roles is not None, has_strip=strips is not None)


def parse_role(text: str, path, row: int) -> str | None:
    t = text.strip().lower().replace(" ", "")
    if not t:
        return None
    if t in _ROLE_WORDS:
        return _ROLE_WORDS[t]
    raise InputFileError(f"row {row}: role {text.strip()!r} is neither GCP nor CP", path)


def _split(line: str, sep: str | None) -> list[str]:
    if sep is None:
        return line.split()
    return [f.strip() for f in next(csv.reader(io.StringIO(line), delimiter=sep))]


def _detect_sep(line: str) -> str | None:
    if ";" in line:
        return ";"
    if "," in line:
        return ","
    return None  # tabs and/or spaces


def _number(text: str, sep: str | None, path, row: int, col: str) -> float:
    t = text.strip()
    if sep == ";" and "," in t and "." not in t:
        t = t.replace(",", ".")  # decimal comma, European style
    try:
        v = float(t)
    except ValueError:
        raise InputFileError(f"row {row}: {col} = {text.strip()!r} is not a number", path) from None
    if not np.isfinite(v):
        raise InputFileError(f"row {row}: {col} = {text.strip()!r} is not a finite number", path)
    return v


def _is_number(text: str, sep) -> bool:
    t = text.strip()
    if sep == ";":
        t = t.replace(",", ".")
    try:
        float(t)
        return True
    except ValueError:
        return False


def _header_columns(fields: list[str], path, row: int) -> dict[str, int]:
    cols: dict[str, int] = {}
    for i, name in enumerate(fields):
        key = name.strip().lower().lstrip("#").strip()
        for col, names in _COLUMN_NAMES.items():
            if key in names and col not in cols:
                cols[col] = i
                break
    missing = [c for c in ("id", "x", "y", "z") if c not in cols]
    if missing:
        keys = {f.strip().lower().lstrip("#").strip() for f in fields}
        geographic = ("; latitude and longitude are degrees: give the points in the survey's map grid (metres, "
                      "projected to its CRS)" if keys & GEOGRAPHIC_NAMES and {"x", "y"} & set(missing) else "")
        raise InputFileError(f"row {row}: header {', '.join(fields)!r} has no column for {', '.join(missing)} "
                             f"(expected id, x, y, z [, role] [, strip]){geographic}", path)
    return cols


#: header names of geographic coordinates (degrees), which no column of a point file takes
GEOGRAPHIC_NAMES = {"lat", "lon", "long", "lng", "latitude", "longitude", "phi", "lambda"}


def read_text_file(path: str | os.PathLike, what: str) -> str:
    """The text of a small UTF-8 input file; every failure is one InputFileError naming ``what`` was expected."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputFileError(f"{what} not found", path) from None
    except IsADirectoryError:
        raise InputFileError(f"is a folder, expected a {what}", path) from None
    except UnicodeDecodeError:
        raise InputFileError("not UTF-8 text (save it as UTF-8 or plain ASCII)", path) from None
    except OSError as exc:
        raise InputFileError(f"cannot read: {exc.strerror or exc}", path) from None


def read_points(path: str | os.PathLike) -> ControlPoints:
    """Read a point CSV (see the module docstring for the format)."""
    return parse_points(read_text_file(path, "point CSV"), Path(path))


def parse_points(text: str, path: str | os.PathLike = "<text>") -> ControlPoints:
    sep: str | None = None
    cols: dict[str, int] | None = None
    ids, xyz, roles, strips, rows = [], [], [], [], []
    seen: dict[str, int] = {}
    for row, raw in enumerate(text.lstrip("\ufeff").splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if cols is None:
            sep = _detect_sep(line)
            fields = _split(line, sep)
            if len(fields) >= 4 and all(_is_number(f, sep) for f in fields[1:4]):
                cols = {c: i for i, c in enumerate(_POSITIONAL)}
            else:
                cols = _header_columns(fields, path, row)
                continue
        fields = _split(line, sep)
        need = max(cols["id"], cols["x"], cols["y"], cols["z"]) + 1
        if len(fields) < need:
            raise InputFileError(f"row {row}: {len(fields)} field(s), expected at least {need} (id, x, y, z)", path)
        pid = fields[cols["id"]].strip()
        if not pid:
            raise InputFileError(f"row {row}: empty point id", path)
        if pid in seen:
            raise InputFileError(f"row {row}: point id {pid!r} already given on row {seen[pid]}", path)
        seen[pid] = row
        p = [_number(fields[cols[c]], sep, path, row, c) for c in ("x", "y", "z")]
        role = parse_role(fields[cols["role"]], path, row) if "role" in cols and cols["role"] < len(fields) else None
        strip = fields[cols["strip"]].strip() or None if "strip" in cols and cols["strip"] < len(fields) else None
        ids.append(pid)
        xyz.append(p)
        roles.append(role)
        strips.append(strip)
        rows.append(row)
    if not ids:
        raise InputFileError("no points (expected lines id, x, y, z [, role] [, strip])", path)
    return ControlPoints(ids=ids, xyz=np.array(xyz, dtype=np.float64), roles=roles, strips=strips, rows=rows,
                         path=os.fspath(path), has_role=any(r is not None for r in roles),
                         has_strip=any(s is not None for s in strips))


def write_points(path: str | os.PathLike, points: ControlPoints, precision: int = 4) -> None:
    """Write points as ``id,x,y,z,role,strip`` with a header."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["id", "x", "y", "z", "role", "strip"])
        for pid, p, r, s in zip(points.ids, points.xyz, points.roles, points.strips):
            w.writerow([pid] + [f"{v:.{precision}f}" for v in p] + [r or "", s or ""])


@dataclass
class PointPairs:
    """Surveyed (true, T) and measured (P) coordinates of the same ids."""

    ids: list[str]
    surveyed: np.ndarray  # (N, 3) survey frame
    measured: np.ndarray  # (N, 3) cloud frame (or survey frame after a transform)
    roles: list[str]
    strips: list[str | None]
    surveyed_rows: list[int]
    measured_rows: list[int]
    surveyed_path: str = ""
    measured_path: str = ""
    unmatched_surveyed: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.ids)

    def mask(self, role: str) -> np.ndarray:
        return np.array([r == role for r in self.roles], dtype=bool)

    def describe(self, idx) -> str:
        """``P1 (row 3), P7 (row 9)`` for error messages (surveyed-file rows)."""
        return ", ".join(f"{self.ids[i]} (row {self.surveyed_rows[i]})" for i in idx)


def match_points(surveyed: ControlPoints, measured: ControlPoints, default_role: str = GCP) -> PointPairs:
    """Pair points by id.

    Every measured id must exist in the surveyed file (a measured id with no
    survey is a typo or a wrong file: an error naming its row).  Surveyed
    points that were not measured are skipped and listed in
    ``unmatched_surveyed``.  A point's role and strip come from the surveyed
    file, else from the measured file, else ``default_role`` / no strip.
    """
    sidx = surveyed.index()
    missing = [(pid, row) for pid, row in zip(measured.ids, measured.rows) if pid not in sidx]
    if missing:
        shown = ", ".join(f"{pid!r} (row {row})" for pid, row in missing[:5])
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        if len(missing) == len(measured):
            raise InputFileError(f"none of the measured ids ({shown}{more}) is in the surveyed file {surveyed.path}",
                                 measured.path)
        raise InputFileError(f"id {shown}{more} not found in the surveyed file {surveyed.path}", measured.path)
    order = [sidx[pid] for pid in measured.ids]
    roles = []
    strips = []
    for m, s in enumerate(order):
        roles.append(surveyed.roles[s] or measured.roles[m] or default_role)
        strips.append(surveyed.strips[s] or measured.strips[m])
    got = set(measured.ids)
    return PointPairs(
        ids=list(measured.ids),
        surveyed=surveyed.xyz[order].copy(),
        measured=measured.xyz.copy(),
        roles=roles,
        strips=strips,
        surveyed_rows=[surveyed.rows[s] for s in order],
        measured_rows=list(measured.rows),
        surveyed_path=surveyed.path,
        measured_path=measured.path,
        unmatched_surveyed=[pid for pid in surveyed.ids if pid not in got],
    )
