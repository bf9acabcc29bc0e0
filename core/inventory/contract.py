"""The contract check: what each operator may have on the tower, against what the inventory found.

The contract CSV
----------------
One line per declaration (a header line first; column names in any order and
case; ``#`` starts a comment line; empty cells mean "no limit"):

=====================  ========  ==================================================================
column                 needed    meaning
=====================  ========  ==================================================================
``operator``           yes       who holds the declaration (any text)
``type``               yes       ``panel``, ``rru``, ``dish``, ``omni`` or ``other`` (or an alias:
                                 antenna, radio, microwave, cylinder, ...)
``count``              yes       how many of that type the declaration allows (whole number >= 0)
``height_min_m``       no        lowest RAD centre height above the tower's base (m)
``height_max_m``       no        highest RAD centre height (m)
``azimuth_from_deg``   no        the sector the boresights must point into, clockwise from
``azimuth_to_deg``     no        ``azimuth_from_deg`` to ``azimuth_to_deg`` (through 360 when
                                 ``to < from``; both or neither; degrees from the inventory's north;
                                 0 to 360 is every azimuth)
``max_length_m``       no        the largest size allowed: length (a dish's diameter) ...
``max_width_m``        no        ... width ...
``max_depth_m``        no        ... depth
``label``              no        the declaration's own name in the report (default: its row)
=====================  ========  ==================================================================

A bad file is refused in one line naming the file and the row
(:class:`~..errors.InputFileError`).

The check
---------
Every found appliance is first given to a declaration it fully satisfies (its
type, its RAD height in the band, its azimuth in the sector, within the
sizes), as many as each declaration's count allows (a matching of items to
declaration slots, the most constrained items first).  What is left is, per
operator, *out of band*, *out of sector* or *over size* when a declaration of
its type with room left fails only that (the closest such declaration; it
then uses a slot), else *installed but not declared*: the operator's extra
beyond its count when it fits one of its declarations, else nobody's
(``undeclared`` at the top level).  Slots left over are *declared but not
found*.  Each item keeps its operator in the records.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputFileError
from .record import normalise_type

COLUMNS = ("operator", "type", "count", "height_min_m", "height_max_m", "azimuth_from_deg", "azimuth_to_deg",
           "max_length_m", "max_width_m", "max_depth_m", "label")
REQUIRED = ("operator", "type", "count")
#: the most items one declaration may allow (each slot left over is listed as declared but not found)
MAX_COUNT = 10_000


@dataclass
class Declaration:
    row: int
    operator: str
    type: str
    count: int
    height: tuple[float, float] = (-math.inf, math.inf)
    sector: tuple[float, float] | None = None
    max_size: tuple[float | None, float | None, float | None] = (None, None, None)
    label: str = ""

    def as_dict(self) -> dict:
        return {"row": self.row, "label": self.label, "operator": self.operator, "type": self.type,
                "count": self.count, "height_m": [None if math.isinf(v) else v for v in self.height],
                "sector_deg": list(self.sector) if self.sector else None, "max_size_m": list(self.max_size)}


def _number(text: str, what: str, row: int, path, decimal_comma: bool = False) -> float | None:
    """The cell as a number (None when empty); ``decimal_comma``: a file separated by ';' or tabs, as a
    spreadsheet saves it where the decimal mark is a comma ('32,5')."""
    t = text.strip()
    if not t:
        return None
    if decimal_comma and t.count(",") == 1 and "." not in t:
        t = t.replace(",", ".")
    try:
        v = float(t)
    except ValueError:
        raise InputFileError(f"row {row}: {what} must be a number, got {t!r}", path) from None
    if not math.isfinite(v):
        raise InputFileError(f"row {row}: {what} must be finite, got {t!r}", path)
    return v


def read_contract(path) -> list[Declaration]:
    """The declarations of a contract CSV (see the module doc); one-line errors naming the file and row."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError("no such contract file" if not path.exists() else "is not a file", path)
    try:
        raw = path.read_bytes()
        # UTF-8 (with or without a byte order mark), or UTF-16 with its mark (a spreadsheet's 'Unicode text')
        text = raw.decode("utf-16") if raw[:2] in (b"\xff\xfe", b"\xfe\xff") else raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputFileError("is not a text (UTF-8) file", path) from None
    except OSError as exc:
        raise InputFileError(f"cannot read: {exc.strerror or exc}", path) from None
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip() and
             not line.lstrip().startswith("#")]
    if not lines:
        raise InputFileError("the contract is empty: it needs a header line and one line per declaration", path)
    try:
        dialect = csv.Sniffer().sniff(lines[0][1], delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel
    rows: list[list[str]] = []
    try:
        for cells in csv.reader(io.StringIO("\n".join(line for _, line in lines)), dialect, strict=True):
            rows.append(cells)
    except csv.Error as exc:  # a quote opened and never closed, a stray quote inside a cell
        row = lines[min(len(rows), len(lines) - 1)][0]
        raise InputFileError(f"row {row}: not a CSV line ({exc}): a quote (\") opened in it is never closed?",
                             path) from None
    header = [h.strip().lower().replace(" ", "_") for h in rows[0]]
    # columns without a name (a spreadsheet's trailing separator, 'operator,type,count,'): dropped when empty
    for k in [k for k, h in enumerate(header) if not h][::-1]:
        filled = next(((row, cells[k]) for (row, _), cells in zip(lines[1:], rows[1:])
                       if k < len(cells) and cells[k].strip()), None)
        if filled:
            raise InputFileError(f"row {lines[0][0]}: column {k + 1} has no name but row {filled[0]} has "
                                 f"{filled[1].strip()!r} in it; name it (the columns are {', '.join(COLUMNS)})",
                                 path)
        del header[k]
        rows = [cells[:k] + cells[k + 1:] for cells in rows]
    decimal_comma = getattr(dialect, "delimiter", ",") != ","
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:
        raise InputFileError(f"row {lines[0][0]}: column(s) {', '.join(map(repr, twice))} given more than once", path)
    unknown = [h for h in header if h not in COLUMNS]
    if unknown:
        raise InputFileError(f"row {lines[0][0]}: unknown column(s) {', '.join(map(repr, unknown))}; the columns are "
                             f"{', '.join(COLUMNS)}", path)
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise InputFileError(f"row {lines[0][0]}: the header lacks {', '.join(missing)} (needed: "
                             f"{', '.join(REQUIRED)})", path)
    out = []
    for (row, _), cells in zip(lines[1:], rows[1:]):
        if len(cells) > len(header) and not any(c.strip() for c in cells[len(header):]):
            cells = cells[:len(header)]  # empty cells after the last column (a trailing separator) say nothing
        if len(cells) > len(header):
            raise InputFileError(f"row {row}: {len(cells)} cells for {len(header)} columns", path)
        if any("\n" in c for c in cells):  # a quote opened and never closed swallowed the lines after it
            raise InputFileError(f"row {row}: a quote (\") opened in this row is never closed", path)
        d = dict(zip(header, [c.strip() for c in cells] + [""] * (len(header) - len(cells))))
        for need in REQUIRED:
            if not d[need]:
                raise InputFileError(f"row {row}: the {need} is empty", path)
        try:
            kind = normalise_type(d["type"])
        except Exception as exc:  # ParameterError: name the row
            raise InputFileError(f"row {row}: {exc}", path) from None
        count = _number(d["count"], "count", row, path, decimal_comma)
        if count is None or count < 0 or count != int(count):
            raise InputFileError(f"row {row}: count must be a whole number >= 0, got {d['count']!r}", path)
        if count > MAX_COUNT:
            raise InputFileError(f"row {row}: count {d['count']} is more than one declaration can allow (at most "
                                 f"{MAX_COUNT:,})", path)
        lo = _number(d.get("height_min_m", ""), "height_min_m", row, path, decimal_comma)
        hi = _number(d.get("height_max_m", ""), "height_max_m", row, path, decimal_comma)
        lo = -math.inf if lo is None else lo
        hi = math.inf if hi is None else hi
        if lo > hi:
            raise InputFileError(f"row {row}: height_min_m {lo:g} is above height_max_m {hi:g}", path)
        a = _number(d.get("azimuth_from_deg", ""), "azimuth_from_deg", row, path, decimal_comma)
        b = _number(d.get("azimuth_to_deg", ""), "azimuth_to_deg", row, path, decimal_comma)
        if (a is None) != (b is None):
            raise InputFileError(f"row {row}: a sector needs both azimuth_from_deg and azimuth_to_deg", path)
        if a is not None and kind == "omni":
            raise InputFileError(f"row {row}: an omni antenna has no boresight: leave its sector empty", path)
        sizes = tuple(_number(d.get(k, ""), k, row, path, decimal_comma)
                      for k in ("max_length_m", "max_width_m", "max_depth_m"))
        if any(v is not None and v <= 0 for v in sizes):
            raise InputFileError(f"row {row}: a maximum size must be positive", path)
        # a sector of a full turn or more (0 to 360) is every azimuth: taken modulo 360 it was 0 to 0, north only
        sector = None if a is None else (0.0, 360.0) if b - a >= 360.0 else (a % 360.0, b % 360.0)
        out.append(Declaration(row, d["operator"], kind, int(count), (lo, hi), sector, sizes,
                               d.get("label") or f"row {row}"))
    if not out:
        raise InputFileError("the contract has a header but no declaration", path)
    return out


def in_sector(az: float, sector: tuple[float, float]) -> bool:
    a, b = sector
    az %= 360.0
    return a <= az <= b if a <= b else (az >= a or az <= b)


def _sector_miss(az: float, sector: tuple[float, float]) -> float:
    """Degrees outside the sector (0 inside)."""
    if in_sector(az, sector):
        return 0.0
    a, b = sector
    return min(abs((az - a + 180) % 360 - 180), abs((az - b + 180) % 360 - 180))


def violations(rec, dec: Declaration) -> dict:
    """What keeps ``rec`` from satisfying ``dec`` (type aside): band, sector, size; with how far off."""
    out = {}
    h = rec.rad_height_m
    lo, hi = dec.height
    if h is not None and not (lo <= h <= hi):
        out["band"] = round(float(lo - h if h < lo else h - hi), 3)
    if dec.sector is not None and rec.azimuth_deg is not None:
        miss = _sector_miss(rec.azimuth_deg, dec.sector)
        if miss > 0:
            out["sector"] = round(miss, 2)
    over = []
    for name, have, limit in zip(("length", "width", "depth"), rec.size, dec.max_size):
        if limit is not None and have > limit:
            over.append(f"{name} {have:.2f} > {limit:.2f} m")
    if over:
        out["size"] = over
    return out


def _assign(records: list, decs: list[Declaration]) -> dict[int, int]:
    """Item index -> declaration index for the items that satisfy a declaration, within the counts
    (augmenting paths over declaration slots; the items with the fewest choices first)."""
    ok = {i: [j for j, d in enumerate(decs) if d.type == r.type and not violations(r, d)] for i, r in enumerate(records)}
    slots = {j: d.count for j, d in enumerate(decs)}
    held: dict[int, list[int]] = {j: [] for j in range(len(decs))}
    owner: dict[int, int] = {}

    def place(i, seen):
        for j in ok[i]:
            if j in seen:
                continue
            seen.add(j)
            if len(held[j]) < slots[j]:
                held[j].append(i)
                owner[i] = j
                return True
            for k in list(held[j]):
                if place_other(k, j, seen):
                    held[j].remove(k)
                    held[j].append(i)
                    owner[i] = j
                    return True
        return False

    def place_other(k, away, seen):
        for j in ok[k]:
            if j == away or j in seen:
                continue
            seen.add(j)
            if len(held[j]) < slots[j]:
                held[j].append(k)
                owner[k] = j
                return True
        return False

    for i in sorted(ok, key=lambda i: len(ok[i])):
        if ok[i]:
            place(i, set())
    return owner


def _item(rec, extra=None) -> dict:
    d = {"id": rec.id, "type": rec.type, "rad_height_m": None if rec.rad_height_m is None else round(rec.rad_height_m, 3),
         "azimuth_deg": None if rec.azimuth_deg is None else round(rec.azimuth_deg, 2),
         "size_m": [round(v, 3) for v in rec.size], "centre": [round(v, 3) for v in rec.centre],
         "points": rec.points, "confidence": rec.confidence}
    if extra:
        d.update(extra)
    return d


def check_contract(records: list, decs: list[Declaration], source: str = "") -> dict:
    """The check of the module doc; sets each record's ``operator``.  Returns the JSON-ready result."""
    owner = _assign(records, decs)
    used = {j: 0 for j in range(len(decs))}
    for j in owner.values():
        used[j] += 1
    ops: dict[str, dict] = {}
    for d in decs:
        ops.setdefault(d.operator, {"declared": [], "conforming": [], "out_of_band": [], "out_of_sector": [],
                                    "over_size": [], "not_found": [], "undeclared": []})
    for j, d in enumerate(decs):
        ops[d.operator]["declared"].append(d.as_dict())
    for i, j in owner.items():
        records[i].operator = decs[j].operator
        ops[decs[j].operator]["conforming"].append(_item(records[i], {"declaration": decs[j].label}))
    undeclared = []
    for i, r in enumerate(records):
        if i in owner:
            continue
        best = None
        for j, d in enumerate(decs):
            if d.type != r.type or used[j] >= d.count:
                continue
            v = violations(r, d)
            cost = (len(v), float(v.get("band", 0)) + float(v.get("sector", 0)) / 10.0)
            if best is None or cost < best[0]:
                best = (cost, j, v)
        if best is None:  # beyond every count: an operator's extra when it fits one's declaration, else nobody's
            fits = [j for j, d in enumerate(decs) if d.type == r.type and not violations(r, d)]
            if fits:
                d = decs[fits[0]]
                r.operator = d.operator
                ops[d.operator]["undeclared"].append(_item(r, {"declaration": d.label, "beyond_count": d.count}))
            else:
                r.operator = ""
                undeclared.append(_item(r))
            continue
        _, j, v = best
        used[j] += 1
        d = decs[j]
        r.operator = d.operator
        entry = _item(r, {"declaration": d.label, "violations": v})
        for key, name in (("band", "out_of_band"), ("sector", "out_of_sector"), ("size", "over_size")):
            if key in v:
                ops[d.operator][name].append(entry)
    for j, d in enumerate(decs):
        for _ in range(max(d.count - used[j], 0)):
            ops[d.operator]["not_found"].append({"declaration": d.label, "type": d.type,
                                                 "height_m": [None if math.isinf(x) else x for x in d.height],
                                                 "sector_deg": list(d.sector) if d.sector else None})
    summary = {op: {k: len(v) for k, v in o.items() if k != "declared"} for op, o in ops.items()}
    for op, o in ops.items():
        summary[op]["declared"] = sum(x["count"] for x in o["declared"])
    # the findings: every item that breaks a declaration (once, out of band and over size alike), every item
    # an operator has beyond its count, every slot not found, every item nobody declared
    issues = sum(len({id(x) for k in ("out_of_band", "out_of_sector", "over_size") for x in o[k]})
                 + len(o["undeclared"]) + len(o["not_found"]) for o in ops.values()) + len(undeclared)
    return {"contract": source, "declarations": [d.as_dict() for d in decs], "operators": ops,
            "undeclared": undeclared, "summary": summary, "issues": issues}
