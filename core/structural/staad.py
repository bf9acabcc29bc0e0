"""STAAD.Pro input files (``.std``): the frame model in the command language tower engineers' software reads.

STAAD.Pro (and its STAAD Tower module) reads a plain-text command file; the
writer uses its long-stable core commands only::

    STAAD SPACE                      a 3-D frame
    SET Z UP                         z is vertical, as in the lattice
    UNIT METER KN                    lengths m, forces kN (E in kN/m², density kN/m³)
    JOINT COORDINATES                n x y z;   (local coordinates: real-world = local + offset)
    MEMBER INCIDENCES                m i j;
    DEFINE MATERIAL START ... END DEFINE MATERIAL   the steel (E, POISSON, DENSITY, ALPHA, FY, FU)
    MEMBER PROPERTY                  list PRIS AX a IX j IY i IZ i   (the estimated sections)
    CONSTANTS / MATERIAL <name> ALL
    SUPPORTS                         list PINNED | FIXED   (the leg feet)
    MEMBER TRUSS                     list   (with bracing = truss)
    MEMBER RELEASE                   list START|END MY MZ   (truss bracing's braces continuous through a
                                     joint, pin-ended at their other ends)
    LOAD 1 LOADTYPE DEAD TITLE SELF WEIGHT / SELFWEIGHT Z -1
    LOAD 2 LOADTYPE WIND TITLE LATERAL AT THE TOP / JOINT LOAD: list FX fx FY fy
    PERFORM ANALYSIS / FINISH

Comment lines start with ``*`` (the title, the offset and CRS, which member
is which lattice beam); lines are at most 79 characters (``INPUT WIDTH 79``),
longer lists continue with ``-`` at the end of the line; member and joint
lists use ``a TO b`` ranges.  The sections are prismatic (``PRIS``), not
catalogue names: the widths are estimates (see :mod:`.sections`).

:func:`read_staad` reads that subset back (any file of these commands, not
only ours: ``;`` or new lines between records, ``TO`` ranges, ``-``
continuations, ``*`` comments) into a :class:`StaadModel`, which the tests
compare with the model written.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path

import numpy as np

from ..atomic_write import atomic_output
from ..errors import InputFileError
from .model import TRUSS, FrameModel, inferred_words

WIDTH = 79
MATERIAL_PREFIX = "STEEL_"


def _ranges(ids) -> list[str]:
    """Sorted ids as STAAD list words: ``1 2 5 TO 9``."""
    ids = sorted(int(i) for i in ids)
    out, i = [], 0
    while i < len(ids):
        j = i
        while j + 1 < len(ids) and ids[j + 1] == ids[j] + 1:
            j += 1
        if j - i >= 2:
            out += [str(ids[i]), "TO", str(ids[j])]
        else:
            out += [str(v) for v in ids[i:j + 1]]
        i = j + 1
    return out


def _wrap(words: list[str], tail: list[str] = ()) -> list[str]:
    """``words + tail`` as lines of at most :data:`WIDTH` characters, continued with `` -``."""
    words = list(words) + list(tail)
    lines, cur = [], ""
    for w in words:
        if cur and len(cur) + 1 + len(w) > WIDTH - 2:
            lines.append(cur + " -")
            cur = w
        else:
            cur = f"{cur} {w}" if cur else w
    if cur:
        lines.append(cur)
    return lines


def _comment(text: str) -> list[str]:
    """``text`` as ``*`` comment lines of at most :data:`WIDTH` characters."""
    words, lines, cur = text.split(), [], "*"
    for w in words:
        if len(cur) + 1 + len(w) > WIDTH:
            lines.append(cur)
            cur = "*"
        cur += " " + w
    return lines + ([cur] if cur != "*" else [])


def _num(x: float) -> str:
    """A coordinate or constant: the shortest text that reads back as the same float64."""
    return repr(float(x)) if x != 0 else "0"


def _prop(x: float) -> str:
    """A section property: 8 significant digits (the section is an estimate)."""
    return f"{float(x):.8g}"


def staad_lines(model: FrameModel, lateral_force: float, azimuth_deg: float = 0.0, title: str = "") -> list[str]:
    """The lines of the STAAD input file of ``model`` (units m, kN): the part that supports hold
    (:func:`.mechanisms.analysed_part`), the members left out named in a comment."""
    from .. import __version__
    from .mechanisms import analysed_part

    model, left_out = analysed_part(model)
    st = model.steel
    name = (title or model.source or "towerskel lattice").replace("\n", " ")
    mat = MATERIAL_PREFIX + st.name
    lines = ["STAAD SPACE", f"* {name}"[:WIDTH], f"* written by towerskel {__version__}: estimated sections, "
             "check them", f"* real-world = local + offset {', '.join(f'{v:.3f}' for v in model.offset)} m, CRS "
             f"{model.crs or 'not known'}"[:WIDTH], "* which lattice beam each member is: the '* n: <class> <beam>' comments",
             *_comment(f"left out, no support holds them: lattice beams {' '.join(str(e) for e in left_out)}"
                       if left_out else ""),
             *_comment(f"inferred, the points do not back them ({inferred_words(model.inferred_origins())}): "
                       f"members {' '.join(_ranges(np.flatnonzero(model.inferred()) + 1))}"
                       if model.inferred().any() else ""), "START JOB INFORMATION", f"ENGINEER DATE {date.today().isoformat()}", "END JOB INFORMATION",
             f"INPUT WIDTH {WIDTH}", "SET Z UP", "UNIT METER KN", "JOINT COORDINATES"]
    lines += [f"{i + 1} {_num(x)} {_num(y)} {_num(z)};" for i, (x, y, z) in enumerate(model.nodes)]
    lines.append("MEMBER INCIDENCES")
    names = model.names()
    lines += [f"{k + 1} {int(a) + 1} {int(b) + 1};" for k, (a, b) in enumerate(model.elements)]
    lines += [f"* {k + 1}: {n}"[:WIDTH] for k, n in enumerate(names)]
    lines += ["DEFINE MATERIAL START", f"ISOTROPIC {mat}", f"E {_num(st.E / 1e3)}", f"POISSON {_num(st.nu)}",
              f"DENSITY {_num(st.unit_weight / 1e3)}", f"ALPHA {_num(st.alpha)}", "DAMP 0.03", "TYPE STEEL",
              f"STRENGTH FY {_num(st.fy / 1e3)} FU {_num(st.fu / 1e3)} RY 1 RT 1", "END DEFINE MATERIAL",
              "MEMBER PROPERTY"]
    for s_idx, sec in enumerate(model.sections):
        members = np.flatnonzero(model.section_of == s_idx) + 1
        if len(members):
            lines.append(f"* {sec.name}")
            lines += _wrap(_ranges(members), ["PRIS", "AX", _prop(sec.area), "IX", _prop(sec.torsion),
                                              "IY", _prop(sec.inertia), "IZ", _prop(sec.inertia)])
    lines += ["CONSTANTS", f"MATERIAL {mat} ALL", "SUPPORTS"]
    if len(model.support_nodes):
        lines += _wrap(_ranges(model.support_nodes + 1), ["PINNED" if model.support == "pinned" else "FIXED"])
    truss = [k + 1 for k, t in enumerate(model.element_type) if t == TRUSS]
    if truss:
        lines.append("MEMBER TRUSS")
        lines += _wrap(_ranges(truss))
    released = model.end_released()
    if released.any():
        lines.append("MEMBER RELEASE")
        for end, word in ((0, "START"), (1, "END")):
            ids = np.flatnonzero(released[:, end]) + 1
            if len(ids):
                lines += _wrap(_ranges(ids), [word, "MY", "MZ"])
    lines += ["LOAD 1 LOADTYPE DEAD TITLE SELF WEIGHT", "SELFWEIGHT Z -1",
              "LOAD 2 LOADTYPE WIND TITLE LATERAL AT THE TOP"]
    loads = model.lateral_loads(lateral_force, azimuth_deg)
    rows = [(i, loads[i]) for i in model.top_nodes]
    if not rows and lateral_force > 0:  # nowhere to put it (no leg reaches the top in the part supports hold)
        lines += _comment("no top node in the part the supports hold: this load case applies no load")
    if rows:
        lines.append("JOINT LOAD")
        fx, fy = rows[0][1][0] / 1e3, rows[0][1][1] / 1e3  # equal shares
        words = []
        if abs(fx) > 1e-12:
            words += ["FX", _num(fx)]
        if abs(fy) > 1e-12:
            words += ["FY", _num(fy)]
        if words:
            lines += _wrap(_ranges([i + 1 for i, _ in rows]), words)
    lines += ["PERFORM ANALYSIS", "FINISH"]
    return lines


def write_staad(model: FrameModel, path, lateral_force: float, azimuth_deg: float = 0.0, title: str = "") -> Path:
    """Write the STAAD input file of ``model`` to ``path``; returns the path."""
    path = Path(path)
    text = "\n".join(staad_lines(model, lateral_force, azimuth_deg, title)) + "\n"
    with atomic_output(path, "w", encoding="ascii", errors="replace", newline="\r\n") as fh:
        fh.write(text)
    return path


# ------------------------------------------------------------------ reader
@dataclass
class StaadModel:
    """What :func:`read_staad` understood of a STAAD input file (units as the file's last ``UNIT``)."""

    joints: dict = field(default_factory=dict)  # id -> (x, y, z)
    members: dict = field(default_factory=dict)  # id -> (i, j)
    properties: dict = field(default_factory=dict)  # member id -> {"AX": .., "IX": .., "IY": .., "IZ": ..}
    supports: dict = field(default_factory=dict)  # joint id -> "PINNED" | "FIXED"
    truss: set = field(default_factory=set)  # member ids
    releases: dict = field(default_factory=dict)  # member id -> {"START": {"MY", "MZ"}, "END": ...}
    materials: dict = field(default_factory=dict)  # name -> {"E": .., "POISSON": .., "DENSITY": .., ...}
    loads: dict = field(default_factory=dict)  # load number -> {"title": .., "selfweight": (axis, f), "joint": {id: {..}}}
    units: tuple = ("METER", "KN")
    z_up: bool = False


_LIST_WORD = re.compile(r"^(\d+|TO)$", re.IGNORECASE)


def _ids(words: list[str]) -> tuple[list[int], list[str]]:
    """The leading id list of ``words`` (``1 2 5 TO 9``) and the rest."""
    ids: list[int] = []
    i = 0
    while i < len(words) and _LIST_WORD.match(words[i]):
        if words[i].upper() == "TO":
            if not ids or i + 1 >= len(words) or not words[i + 1].isdigit():
                raise ValueError("TO without two ends")
            ids += list(range(ids[-1] + 1, int(words[i + 1]) + 1))
            i += 2
        else:
            ids.append(int(words[i]))
            i += 1
    return ids, words[i:]


def _records(text: str) -> list[str]:
    """Records of a STAAD file: comments dropped, ``-`` continuations joined, split at ``;`` and new lines."""
    out, cur = [], ""
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("*"):
            continue
        if line.endswith("-") and not re.search(r"\d[eE]-$", line):
            cur += line[:-1] + " "
            continue
        cur += line
        out += [r.strip() for r in cur.split(";") if r.strip()]
        cur = ""
    if cur.strip():
        out += [r.strip() for r in cur.split(";") if r.strip()]
    return out


_SECTIONS = ("JOINT COORDINATES", "MEMBER INCIDENCES", "MEMBER PROPERTY", "SUPPORTS", "MEMBER TRUSS", "MEMBER RELEASE",
             "DEFINE MATERIAL START", "CONSTANTS", "JOINT LOAD")


def read_staad(path) -> StaadModel:
    """Read the commands :func:`write_staad` writes (see the module doc); a malformed record raises
    :class:`InputFileError` naming the file and the record."""
    path = Path(path)
    try:
        text = path.read_text(encoding="ascii", errors="replace")
    except OSError as exc:
        raise InputFileError(f"cannot read: {exc.strerror or exc}", path) from None
    records = _records(text)
    if not records or not records[0].upper().startswith("STAAD"):
        raise InputFileError("not a STAAD input file (the first command is not STAAD ...)", path)
    st = StaadModel()
    section, load, material = "", None, None
    for rec in records[1:]:
        up = " ".join(rec.upper().split())
        words = rec.split()
        try:
            if up in _SECTIONS or up.startswith("MEMBER PROPERTY"):
                section = "MEMBER PROPERTY" if up.startswith("MEMBER PROPERTY") else up
                continue
            if up == "END DEFINE MATERIAL":
                section = ""
                continue
            if up.startswith("UNIT "):
                st.units = tuple(words[1:3])
                continue
            if up == "SET Z UP":
                st.z_up = True
                continue
            if up.startswith("LOAD ") and words[1].isdigit():
                load = st.loads.setdefault(int(words[1]), {"title": "", "selfweight": None, "joint": {}})
                if "TITLE" in up:
                    load["title"] = rec[up.index("TITLE") + 6:].strip()
                section = ""
                continue
            if up.startswith("SELFWEIGHT") and load is not None:
                load["selfweight"] = (words[1].upper(), float(words[2]))
                continue
            if up in ("PERFORM ANALYSIS", "FINISH") or up.startswith(("PERFORM ANALYSIS", "START JOB", "END JOB",
                                                                      "ENGINEER", "JOB ", "INPUT WIDTH")):
                section = "" if up != "FINISH" else section
                continue
            if section == "JOINT COORDINATES":
                st.joints[int(words[0])] = tuple(float(v) for v in words[1:4])
            elif section == "MEMBER INCIDENCES":
                st.members[int(words[0])] = (int(words[1]), int(words[2]))
            elif section == "MEMBER PROPERTY":
                ids, rest = _ids(words)
                if not rest or rest[0].upper() != "PRIS":
                    raise ValueError("only PRIS properties are read")
                vals = {rest[i].upper(): float(rest[i + 1]) for i in range(1, len(rest) - 1, 2)}
                for m in ids:
                    st.properties[m] = vals
            elif section == "DEFINE MATERIAL START":
                if words[0].upper() == "ISOTROPIC":
                    material = st.materials.setdefault(words[1], {})
                elif material is not None and len(words) >= 2:
                    key = words[0].upper()
                    if key == "STRENGTH":
                        material.update({words[i].upper(): float(words[i + 1]) for i in range(1, len(words) - 1, 2)})
                    elif key != "TYPE":
                        material[key] = float(words[1])
            elif section == "CONSTANTS":
                pass
            elif section == "SUPPORTS":
                ids, rest = _ids(words)
                for j in ids:
                    st.supports[j] = rest[0].upper()
            elif section == "MEMBER TRUSS":
                ids, _ = _ids(words)
                st.truss.update(ids)
            elif section == "MEMBER RELEASE":
                ids, rest = _ids(words)
                if not rest or rest[0].upper() not in ("START", "END"):
                    raise ValueError("a release is START or END")
                for m in ids:
                    st.releases.setdefault(m, {}).setdefault(rest[0].upper(), set()).update(w.upper() for w in rest[1:])
            elif section == "JOINT LOAD" and load is not None:
                ids, rest = _ids(words)
                vals = {rest[i].upper(): float(rest[i + 1]) for i in range(0, len(rest) - 1, 2)}
                for j in ids:
                    load["joint"][j] = vals
            else:
                raise ValueError("a record outside the commands this reader knows")
        except (ValueError, IndexError) as exc:
            raise InputFileError(f"cannot read STAAD record {rec[:60]!r}: {exc}", path) from None
    for m, (i, j) in st.members.items():
        if i not in st.joints or j not in st.joints:
            raise InputFileError(f"member {m} refers to a joint that is not defined", path)
    return st
