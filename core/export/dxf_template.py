"""The document :func:`~.dxf.write_dxf` writes, without importing ezdxf.

Importing ezdxf costs about 0.15 s per process (more than writing a raw
lattice's entities), and the part of a DXF file that is not entities --
header, classes, tables, blocks, objects -- is the same text every time but
for a few fields.  So :func:`document_text` fills those fields into a copy of
the text ezdxf writes for :func:`~.dxf.ezdxf_document_text`, stored below:

* the layers (one LAYER record each) and the LAYER table's count;
* the handles ezdxf's records written on save take, after the entities;
* the ``TOWERSKEL_OFFSET`` and ``TOWERSKEL_SOURCE`` properties and the
  model space's extents (also in the header's ``$EXTMIN`` / ``$EXTMAX``,
  which ezdxf fills only when neither corner is the origin: such extents are
  left to ezdxf);
* what ezdxf stamps on every file: the creation and update dates (Julian
  days, as ezdxf computes them), two GUIDs and its version with the time
  (``CREATED_BY_EZDXF``, ``WRITTEN_BY_EZDXF``).

The stored text is made by :func:`build_template` from ezdxf's own output
(documents with marked values, compared field by field) and is used only
with the ezdxf version it was made with; with another version, a layer name
or property it does not cover, or no extents, ezdxf writes the document
(``None`` from :func:`document_text`).  The order of ezdxf's CLASSES
records follows Python's string hashing; the stored text has the order of
``PYTHONHASHSEED=0``.  ``tests/test_dxf_template.py`` checks the stored text
against :func:`build_template` and whole files against ezdxf's.  After an
ezdxf upgrade, regenerate it:

    PYTHONHASHSEED=0 .venv/bin/python -m towerskel.core.export.dxf_template --write
"""

from __future__ import annotations

import re
import uuid
from datetime import datetime, timezone
from math import floor

#: a layer name the stored LAYER record is used for (anything else: ezdxf writes the document)
_PLAIN_NAME = re.compile(r"[A-Za-z0-9_\-]{1,64}\Z")

#: set False to have ezdxf write every document (tests compare the two)
ENABLED = True

_installed = None


def _installed_ezdxf_version() -> str | None:
    """ezdxf's version as its ``version.py`` says, found without importing ezdxf (None: not found)."""
    global _installed
    if _installed is None:
        _installed = ""
        try:
            import importlib.util
            import os

            spec = importlib.util.find_spec("ezdxf")
            if spec is not None and spec.submodule_search_locations:
                path = os.path.join(list(spec.submodule_search_locations)[0], "version.py")
                with open(path, encoding="utf-8") as fh:
                    m = re.search(r'^__version__\s*=\s*"([^"]+)"', fh.read(), re.M)
                _installed = m.group(1) if m else ""
        except Exception:  # no such file or layout: ezdxf writes the documents
            _installed = ""
    return _installed or None


def juliandate(date: datetime) -> float:
    """ezdxf's Julian day of ``date`` (``ezdxf.tools.juliandate``, whole seconds)."""
    y = date.year + (float(date.month) - 2.85) / 12.0
    a = floor(367.0 * y) - 1.75 * floor(y) + date.day
    b = floor(a) - 0.75 * floor(y / 100.0)
    day = floor(b) + 1721115.0
    return day + (date.hour * 3600.0 + date.minute * 60.0 + date.second) / 86400.0


def _guid() -> str:
    return "{" + str(uuid.uuid4()).upper() + "}"


def _stamps(version: str) -> dict:
    """What ezdxf writes into every document at this moment."""
    now = datetime.now()
    td = repr(juliandate(now))
    marker = version + " @ " + datetime.now(tz=timezone.utc).isoformat()
    return {"TDCREATE": td, "TDUPDATE": td, "FINGERPRINTGUID": _guid(), "VERSIONGUID": _guid(),
            "CREATED": marker, "WRITTEN": marker}


def fill(template: dict, layers, offset_value: str, source_value: str | None, extents, n_handles: int,
         stamps: dict | None = None) -> tuple[str, int, str]:
    """``template`` (as :func:`build_template` returns it) filled in: ``(text, first entity handle,
    model space block record handle)``, what :func:`~.dxf.ezdxf_document_text` returns."""
    appid = template["appid_handle"]
    first = appid + 1 + len(layers)
    entries = "".join(template["layer"].replace("@@LH@@", f"{appid + 1 + i:X}").replace("@@LNAME@@", name)
                      .replace("@@LCOLOUR@@", str(int(colour))) for i, (name, colour) in enumerate(layers))
    values = dict(stamps or _stamps(template["version"]))
    values["LAYERS"] = entries
    values["LAYER_COUNT"] = str(template["layer_count"] + len(layers))
    values["OFFSET"] = offset_value
    values["SOURCE_BLOCK"] = "" if source_value is None else template["source_block"].replace("@@SOURCE@@",
                                                                                              source_value)
    for i, v in enumerate([*extents[0], *extents[1]]):
        values[f"EXT{i}"] = values[f"HEXT{i}"] = repr(float(v))
    for k in range(template["save_handles"]):
        values[f"SAVE{k}"] = f"{first + n_handles + k:X}"
    parts = template["text"].split("@@")
    parts[1::2] = [values[name] for name in parts[1::2]]
    return "".join(parts), first, template["owner"]


def document_text(layers, offset_value: str | None, source_value: str | None, extents,
                  n_handles: int) -> tuple[str, int, str] | None:
    """:func:`~.dxf.ezdxf_document_text`'s result from the stored text, or None where it does not apply
    (another ezdxf version, no offset or extents, a layer name or property value it does not cover)."""
    if not ENABLED or offset_value is None or extents is None:
        return None
    if not all(max(abs(float(v)) for v in corner) > 1e-6 for corner in extents):
        return None  # a corner at (or near) the origin: ezdxf's header extents rule decides
    if _installed_ezdxf_version() != TEMPLATE["version"]:
        return None
    if not all(_PLAIN_NAME.match(str(name)) and isinstance(colour, int) for name, colour in layers):
        return None
    for value in (offset_value, source_value or ""):
        if not (value.isascii() and value.isprintable()) or "@@" in value or "^" in value:
            return None
    return fill(TEMPLATE, layers, offset_value, source_value, extents, n_handles)


# ------------------------------------------------------------------ making the stored text
_META = {  # header variable -> the group code line before its value
    "TDCREATE": " 40", "TDUPDATE": " 40", "FINGERPRINTGUID": "  2", "VERSIONGUID": "  2",
}
_MARKER = re.compile(r"\d[\w.]* @ \d{4}-\d\d-\d\dT[\d:.]+\+00:00")


def mark_stamps(text: str) -> tuple[str, dict]:
    """``text`` with ezdxf's dates, GUIDs and version markers replaced by tokens, and their values."""
    values = {}
    for name, code in _META.items():
        pat = re.compile(rf"(  9\n\${name}\n{code}\n)([^\n]*)\n")
        found = pat.findall(text)
        if len(found) != 1:
            raise RuntimeError(f"ezdxf wrote ${name} {len(found)} times")
        values[name] = found[0][1]
        text = pat.sub(lambda m: m.group(1) + f"@@{name}@@\n", text)
    markers = _MARKER.findall(text)
    at_created, at_written = text.find("\nCREATED_BY_EZDXF\n"), text.find("\nWRITTEN_BY_EZDXF\n")
    if len(markers) != 2 or not 0 <= at_created < at_written:
        raise RuntimeError("ezdxf's version markers are not where they were")
    for name, value in zip(("CREATED", "WRITTEN"), markers):
        values[name] = value
        text = text.replace(value, f"@@{name}@@", 1)
    return text, values


def _lines_differing(a: str, b: str) -> list[int]:
    la, lb = a.split("\n"), b.split("\n")
    if len(la) != len(lb):
        raise RuntimeError("ezdxf's documents differ in more than values")
    return [i for i, (x, y) in enumerate(zip(la, lb)) if x != y]


def build_template() -> dict:
    """The stored text made anew from ezdxf's output (needs ezdxf), checked on a few documents."""
    import ezdxf

    from .dxf import APPID, ezdxf_document_text

    ext1 = ((1.5, 2.5, 3.5), (4.5, 5.5, 6.5))
    ext2 = ((7.25, 8.25, 9.25), (10.25, 11.25, 12.25))
    layer = [("@@LNAME@@", 77)]

    def probe(layers=layer, source="@@SOURCE@@", extents=ext1, n=0):
        text, first, owner = ezdxf_document_text(layers, "@@OFFSET@@", source, extents, n)
        return mark_stamps(text)[0], first, owner

    text, first, owner = probe()
    # the handles written on save: the lines that move with the entities' handle count
    far, _, _ = probe(n=0x100000)
    lines = text.split("\n")
    far_lines = far.split("\n")
    save = set()
    for i in _lines_differing(text, far):
        k = int(lines[i], 16) - first
        if int(far_lines[i], 16) - int(lines[i], 16) != 0x100000 or not 0 <= k < 16:
            raise RuntimeError(f"line {i} of ezdxf's document moves unlike a handle")
        lines[i] = f"@@SAVE{k}@@"
        save.add(k)
    if save != set(range(len(save))):
        raise RuntimeError("ezdxf's handles written on save are not consecutive")
    # the model space's extents
    # (in the LAYOUT record, and in the header's $EXTMIN / $EXTMAX, which ezdxf sets only when
    # neither corner is the null vector: document_text leaves such extents to ezdxf)
    moved, _, _ = probe(extents=ext2)
    flat = [*ext1[0], *ext1[1]]
    header_end = text.count("\n", 0, text.index("  0\nENDSEC\n"))
    for i in _lines_differing(text, moved):
        lines[i] = f"@@{'HEXT' if i < header_end else 'EXT'}{flat.index(float(lines[i]))}@@"
    text = "\n".join(lines)
    # the layer record and the LAYER table's count
    at = text.index("\n  2\n@@LNAME@@\n")
    start = text.rindex("  0\nLAYER\n", 0, at)
    end = text.index("  0\n", at + 1)
    record = text[start:end]
    m = re.search(r"  0\nAPPID\n  5\n([0-9A-F]+)\n(?:(?!  0\n).*\n)*?  2\n" + APPID + "\n", text)
    appid = int(m.group(1), 16)
    if first != appid + 2 or f"  5\n{appid + 1:X}\n" not in record or " 62\n77\n" not in record:
        raise RuntimeError("ezdxf's layer record is not as expected")
    record = record.replace(f"  5\n{appid + 1:X}\n", "  5\n@@LH@@\n", 1).replace(" 62\n77\n", " 62\n@@LCOLOUR@@\n", 1)
    text = text[:start] + "@@LAYERS@@" + text[end:]
    table = text.index("  0\nTABLE\n  2\nLAYER\n")
    count = re.compile(r" 70\n(\d+)\n")
    c = count.search(text, table)
    layer_count = int(c.group(1)) - 1
    text = text[:c.start()] + " 70\n@@LAYER_COUNT@@\n" + text[c.end():]
    # the source property: present or not
    s0 = text.index("  9\n$CUSTOMPROPERTYTAG\n  1\nTOWERSKEL_SOURCE\n")
    s1 = text.index("@@SOURCE@@\n", s0) + len("@@SOURCE@@\n")
    source_block = text[s0:s1]
    text = text[:s0] + "@@SOURCE_BLOCK@@" + text[s1:]
    template = {"version": ezdxf.__version__, "owner": owner, "appid_handle": appid, "layer_count": layer_count,
                "save_handles": len(save), "layer": record, "source_block": source_block, "text": text}
    _check(template)
    return template


def _check(template: dict) -> None:
    """The filled text equals ezdxf's document for a few layer lists, properties, extents and sizes."""
    from .dxf import ezdxf_document_text

    cases = [
        ([("NODES", 7), ("BEAMS", 4), ("PATHS", 2)], "123456.789 -0.30000000000000004 1e-07", "tower.ply",
         ((0.1, -2.5e-05, 3.0), (123456.123456789, 1e20, -0.0)), 12345),
        ([("NODES", 7), ("BEAMS", 4), ("BEAMS_LEG", 1), ("BEAMS_DIAGONAL", 3), ("BEAMS_HORIZONTAL", 5),
          ("BEAMS_PLAN", 6), ("BEAMS_OTHER", 8), ("BEAMS_ARM", 9)], "0.0 0.0 0.0", None,
         ((1.0, 2.0, 3.0), (4.0, 5.0, 6.0)), 0),
        ([("NODES", 7), ("BEAMS", 4)], "5.0 6.0 7.0", "C:/data/a tower (1).las", ((0.0, 0.0, 1.0), (0.0, 2.0, 0.0)), 1),
    ]
    for layers, offset, source, extents, n in cases:
        text, first, owner = ezdxf_document_text(layers, offset, source, extents, n)
        marked, stamps = mark_stamps(text)
        mine, my_first, my_owner = fill(template, layers, offset, source, extents, n, stamps)
        if (mine, my_first, my_owner) != (text, first, owner):
            raise RuntimeError(f"the stored text differs from ezdxf's document for layers {layers}")


# ------------------------------------------------------------------ the stored text
# (generated by ``python -m towerskel.core.export.dxf_template --write``; do not edit by hand)
# --- generated
TEMPLATE: dict = {
    'version': '1.4.5',
    'owner': '17',
    'appid_handle': 47,
    'layer_count': 2,
    'save_handles': 4,
    'layer': """\
  0
LAYER
  5
@@LH@@
330
1
100
AcDbSymbolTableRecord
100
AcDbLayerTableRecord
  2
@@LNAME@@
 70
0
 62
@@LCOLOUR@@
  6
Continuous
370
-3
390
13
347
21
""",
    'source_block': """\
  9
$CUSTOMPROPERTYTAG
  1
TOWERSKEL_SOURCE
  9
$CUSTOMPROPERTY
  1
@@SOURCE@@
""",
    'text': """\
  0
SECTION
  2
HEADER
  9
$ACADVER
  1
AC1024
  9
$ACADMAINTVER
 70
6
  9
$DWGCODEPAGE
  3
ANSI_1252
  9
$LASTSAVEDBY
  1
ezdxf
  9
$CUSTOMPROPERTYTAG
  1
TOWERSKEL_OFFSET
  9
$CUSTOMPROPERTY
  1
@@OFFSET@@
@@SOURCE_BLOCK@@  9
$INSBASE
 10
0.0
 20
0.0
 30
0.0
  9
$EXTMIN
 10
@@HEXT0@@
 20
@@HEXT1@@
 30
@@HEXT2@@
  9
$EXTMAX
 10
@@HEXT3@@
 20
@@HEXT4@@
 30
@@HEXT5@@
  9
$LIMMIN
 10
0.0
 20
0.0
  9
$LIMMAX
 10
420.0
 20
297.0
  9
$ORTHOMODE
 70
0
  9
$REGENMODE
 70
1
  9
$FILLMODE
 70
1
  9
$QTEXTMODE
 70
0
  9
$MIRRTEXT
 70
1
  9
$LTSCALE
 40
1.0
  9
$ATTMODE
 70
1
  9
$TEXTSIZE
 40
2.5
  9
$TRACEWID
 40
1.0
  9
$TEXTSTYLE
  7
Standard
  9
$CLAYER
  8
0
  9
$CELTYPE
  6
ByLayer
  9
$CECOLOR
 62
256
  9
$CELTSCALE
 40
1.0
  9
$DISPSILH
 70
0
  9
$DIMSCALE
 40
1.0
  9
$DIMASZ
 40
2.5
  9
$DIMEXO
 40
0.625
  9
$DIMDLI
 40
3.75
  9
$DIMRND
 40
0.0
  9
$DIMDLE
 40
0.0
  9
$DIMEXE
 40
1.25
  9
$DIMTP
 40
0.0
  9
$DIMTM
 40
0.0
  9
$DIMTXT
 40
2.5
  9
$DIMCEN
 40
2.5
  9
$DIMTSZ
 40
0.0
  9
$DIMTOL
 70
0
  9
$DIMLIM
 70
0
  9
$DIMTIH
 70
0
  9
$DIMTOH
 70
0
  9
$DIMSE1
 70
0
  9
$DIMSE2
 70
0
  9
$DIMTAD
 70
1
  9
$DIMZIN
 70
8
  9
$DIMBLK
  1

  9
$DIMASO
 70
1
  9
$DIMSHO
 70
1
  9
$DIMPOST
  1

  9
$DIMAPOST
  1

  9
$DIMALT
 70
0
  9
$DIMALTD
 70
3
  9
$DIMALTF
 40
0.03937007874
  9
$DIMLFAC
 40
1.0
  9
$DIMTOFL
 70
1
  9
$DIMTVP
 40
0.0
  9
$DIMTIX
 70
0
  9
$DIMSOXD
 70
0
  9
$DIMSAH
 70
0
  9
$DIMBLK1
  1

  9
$DIMBLK2
  1

  9
$DIMSTYLE
  2
ISO-25
  9
$DIMCLRD
 70
0
  9
$DIMCLRE
 70
0
  9
$DIMCLRT
 70
0
  9
$DIMTFAC
 40
1.0
  9
$DIMGAP
 40
0.625
  9
$DIMJUST
 70
0
  9
$DIMSD1
 70
0
  9
$DIMSD2
 70
0
  9
$DIMTOLJ
 70
0
  9
$DIMTZIN
 70
8
  9
$DIMALTZ
 70
0
  9
$DIMALTTZ
 70
0
  9
$DIMUPT
 70
0
  9
$DIMDEC
 70
2
  9
$DIMTDEC
 70
2
  9
$DIMALTU
 70
2
  9
$DIMALTTD
 70
3
  9
$DIMTXSTY
  7
Standard
  9
$DIMAUNIT
 70
0
  9
$DIMADEC
 70
0
  9
$DIMALTRND
 40
0.0
  9
$DIMAZIN
 70
0
  9
$DIMDSEP
 70
44
  9
$DIMATFIT
 70
3
  9
$DIMFRAC
 70
0
  9
$DIMLDRBLK
  1

  9
$DIMLUNIT
 70
2
  9
$DIMLWD
 70
-2
  9
$DIMLWE
 70
-2
  9
$DIMTMOVE
 70
0
  9
$DIMFXL
 40
1.0
  9
$DIMFXLON
 70
0
  9
$DIMJOGANG
 40
0.785398163397
  9
$DIMTFILL
 70
0
  9
$DIMTFILLCLR
 70
0
  9
$DIMARCSYM
 70
0
  9
$DIMLTYPE
  6

  9
$DIMLTEX1
  6

  9
$DIMLTEX2
  6

  9
$DIMTXTDIRECTION
 70
0
  9
$LUNITS
 70
2
  9
$LUPREC
 70
4
  9
$SKETCHINC
 40
1.0
  9
$FILLETRAD
 40
10.0
  9
$AUNITS
 70
0
  9
$AUPREC
 70
2
  9
$MENU
  1
.
  9
$ELEVATION
 40
0.0
  9
$PELEVATION
 40
0.0
  9
$THICKNESS
 40
0.0
  9
$LIMCHECK
 70
0
  9
$CHAMFERA
 40
0.0
  9
$CHAMFERB
 40
0.0
  9
$CHAMFERC
 40
0.0
  9
$CHAMFERD
 40
0.0
  9
$SKPOLY
 70
0
  9
$TDCREATE
 40
@@TDCREATE@@
  9
$TDUCREATE
 40
2458532.153996898
  9
$TDUPDATE
 40
@@TDUPDATE@@
  9
$TDUUPDATE
 40
2458532.1544311
  9
$TDINDWG
 40
0.0
  9
$TDUSRTIMER
 40
0.0
  9
$USRTIMER
 70
1
  9
$ANGBASE
 50
0.0
  9
$ANGDIR
 70
0
  9
$PDMODE
 70
0
  9
$PDSIZE
 40
0.0
  9
$PLINEWID
 40
0.0
  9
$SPLFRAME
 70
0
  9
$SPLINETYPE
 70
6
  9
$SPLINESEGS
 70
8
  9
$HANDSEED
  5
@@SAVE3@@
  9
$SURFTAB1
 70
6
  9
$SURFTAB2
 70
6
  9
$SURFTYPE
 70
6
  9
$SURFU
 70
6
  9
$SURFV
 70
6
  9
$UCSBASE
  2

  9
$UCSNAME
  2

  9
$UCSORG
 10
0.0
 20
0.0
 30
0.0
  9
$UCSXDIR
 10
1.0
 20
0.0
 30
0.0
  9
$UCSYDIR
 10
0.0
 20
1.0
 30
0.0
  9
$UCSORTHOREF
  2

  9
$UCSORTHOVIEW
 70
0
  9
$UCSORGTOP
 10
0.0
 20
0.0
 30
0.0
  9
$UCSORGBOTTOM
 10
0.0
 20
0.0
 30
0.0
  9
$UCSORGLEFT
 10
0.0
 20
0.0
 30
0.0
  9
$UCSORGRIGHT
 10
0.0
 20
0.0
 30
0.0
  9
$UCSORGFRONT
 10
0.0
 20
0.0
 30
0.0
  9
$UCSORGBACK
 10
0.0
 20
0.0
 30
0.0
  9
$PUCSBASE
  2

  9
$PUCSNAME
  2

  9
$PUCSORG
 10
0.0
 20
0.0
 30
0.0
  9
$PUCSXDIR
 10
1.0
 20
0.0
 30
0.0
  9
$PUCSYDIR
 10
0.0
 20
1.0
 30
0.0
  9
$PUCSORTHOREF
  2

  9
$PUCSORTHOVIEW
 70
0
  9
$PUCSORGTOP
 10
0.0
 20
0.0
 30
0.0
  9
$PUCSORGBOTTOM
 10
0.0
 20
0.0
 30
0.0
  9
$PUCSORGLEFT
 10
0.0
 20
0.0
 30
0.0
  9
$PUCSORGRIGHT
 10
0.0
 20
0.0
 30
0.0
  9
$PUCSORGFRONT
 10
0.0
 20
0.0
 30
0.0
  9
$PUCSORGBACK
 10
0.0
 20
0.0
 30
0.0
  9
$USERI1
 70
0
  9
$USERI2
 70
0
  9
$USERI3
 70
0
  9
$USERI4
 70
0
  9
$USERI5
 70
0
  9
$USERR1
 40
0.0
  9
$USERR2
 40
0.0
  9
$USERR3
 40
0.0
  9
$USERR4
 40
0.0
  9
$USERR5
 40
0.0
  9
$WORLDVIEW
 70
1
  9
$SHADEDGE
 70
3
  9
$SHADEDIF
 70
70
  9
$TILEMODE
 70
1
  9
$MAXACTVP
 70
64
  9
$PINSBASE
 10
0.0
 20
0.0
 30
0.0
  9
$PLIMCHECK
 70
0
  9
$PEXTMIN
 10
1e+20
 20
1e+20
 30
1e+20
  9
$PEXTMAX
 10
-1e+20
 20
-1e+20
 30
-1e+20
  9
$PLIMMIN
 10
0.0
 20
0.0
  9
$PLIMMAX
 10
420.0
 20
297.0
  9
$UNITMODE
 70
0
  9
$VISRETAIN
 70
1
  9
$PLINEGEN
 70
0
  9
$PSLTSCALE
 70
1
  9
$TREEDEPTH
 70
3020
  9
$CMLSTYLE
  2
Standard
  9
$CMLJUST
 70
0
  9
$CMLSCALE
 40
20.0
  9
$PROXYGRAPHICS
 70
1
  9
$MEASUREMENT
 70
1
  9
$CELWEIGHT
370
-1
  9
$ENDCAPS
280
0
  9
$JOINSTYLE
280
0
  9
$LWDISPLAY
290
0
  9
$INSUNITS
 70
6
  9
$HYPERLINKBASE
  1

  9
$STYLESHEET
  1

  9
$XEDIT
290
1
  9
$CEPSNTYPE
380
0
  9
$PSTYLEMODE
290
1
  9
$FINGERPRINTGUID
  2
@@FINGERPRINTGUID@@
  9
$VERSIONGUID
  2
@@VERSIONGUID@@
  9
$EXTNAMES
290
1
  9
$PSVPSCALE
 40
0.0
  9
$OLESTARTUP
290
0
  9
$SORTENTS
280
127
  9
$INDEXCTL
280
0
  9
$HIDETEXT
280
1
  9
$XCLIPFRAME
280
1
  9
$HALOGAP
280
0
  9
$OBSCOLOR
 70
257
  9
$OBSLTYPE
280
0
  9
$INTERSECTIONDISPLAY
280
0
  9
$INTERSECTIONCOLOR
 70
257
  9
$DIMASSOC
280
2
  9
$PROJECTNAME
  1

  9
$CAMERADISPLAY
290
0
  9
$LENSLENGTH
 40
50.0
  9
$CAMERAHEIGHT
 40
0.0
  9
$STEPSPERSEC
 40
24.0
  9
$STEPSIZE
 40
100.0
  9
$3DDWFPREC
 40
2.0
  9
$PSOLWIDTH
 40
0.005
  9
$PSOLHEIGHT
 40
0.08
  9
$LOFTANG1
 40
1.570796326795
  9
$LOFTANG2
 40
1.570796326795
  9
$LOFTMAG1
 40
0.0
  9
$LOFTMAG2
 40
0.0
  9
$LOFTPARAM
 70
7
  9
$LOFTNORMALS
280
1
  9
$LATITUDE
 40
37.795
  9
$LONGITUDE
 40
-122.394
  9
$NORTHDIRECTION
 40
0.0
  9
$TIMEZONE
 70
-8000
  9
$LIGHTGLYPHDISPLAY
280
1
  9
$TILEMODELIGHTSYNCH
280
1
  9
$CMATERIAL
347
20
  9
$SOLIDHIST
280
0
  9
$SHOWHIST
280
1
  9
$DWFFRAME
280
2
  9
$DGNFRAME
280
2
  9
$REALWORLDSCALE
290
1
  9
$INTERFERECOLOR
 62
256
  9
$CSHADOW
280
0
  9
$SHADOWPLANELOCATION
 40
0.0
  0
ENDSEC
  0
SECTION
  2
CLASSES
  0
CLASS
  1
ACDBDICTIONARYWDFLT
  2
AcDbDictionaryWithDefault
  3
ObjectDBX Classes
 90
0
 91
0
280
0
281
0
  0
CLASS
  1
SUN
  2
AcDbSun
  3
SCENEOE
 90
1153
 91
0
280
0
281
0
  0
CLASS
  1
VISUALSTYLE
  2
AcDbVisualStyle
  3
ObjectDBX Classes
 90
4095
 91
0
280
0
281
0
  0
CLASS
  1
MATERIAL
  2
AcDbMaterial
  3
ObjectDBX Classes
 90
1153
 91
0
280
0
281
0
  0
CLASS
  1
SCALE
  2
AcDbScale
  3
ObjectDBX Classes
 90
1153
 91
0
280
0
281
0
  0
CLASS
  1
TABLESTYLE
  2
AcDbTableStyle
  3
ObjectDBX Classes
 90
4095
 91
0
280
0
281
0
  0
CLASS
  1
MLEADERSTYLE
  2
AcDbMLeaderStyle
  3
ACDB_MLEADERSTYLE_CLASS
 90
4095
 91
0
280
0
281
0
  0
CLASS
  1
DICTIONARYVAR
  2
AcDbDictionaryVar
  3
ObjectDBX Classes
 90
0
 91
0
280
0
281
0
  0
CLASS
  1
CELLSTYLEMAP
  2
AcDbCellStyleMap
  3
ObjectDBX Classes
 90
1152
 91
0
280
0
281
0
  0
CLASS
  1
MENTALRAYRENDERSETTINGS
  2
AcDbMentalRayRenderSettings
  3
SCENEOE
 90
1024
 91
0
280
0
281
0
  0
CLASS
  1
ACDBDETAILVIEWSTYLE
  2
AcDbDetailViewStyle
  3
ObjectDBX Classes
 90
1025
 91
0
280
0
281
0
  0
CLASS
  1
ACDBSECTIONVIEWSTYLE
  2
AcDbSectionViewStyle
  3
ObjectDBX Classes
 90
1025
 91
0
280
0
281
0
  0
CLASS
  1
RASTERVARIABLES
  2
AcDbRasterVariables
  3
ISM
 90
0
 91
0
280
0
281
0
  0
CLASS
  1
ACDBPLACEHOLDER
  2
AcDbPlaceHolder
  3
ObjectDBX Classes
 90
0
 91
0
280
0
281
0
  0
CLASS
  1
LAYOUT
  2
AcDbLayout
  3
ObjectDBX Classes
 90
0
 91
0
280
0
281
0
  0
ENDSEC
  0
SECTION
  2
TABLES
  0
TABLE
  2
VPORT
  5
8
330
0
100
AcDbSymbolTable
 70
1
  0
VPORT
  5
23
330
8
100
AcDbSymbolTableRecord
100
AcDbViewportTableRecord
  2
*Active
 70
0
 10
0.0
 20
0.0
 11
1.0
 21
1.0
 12
0.0
 22
0.0
 13
0.0
 23
0.0
 14
0.5
 24
0.5
 15
0.5
 25
0.5
 16
0.0
 26
0.0
 36
1.0
 17
0.0
 27
0.0
 37
0.0
 40
1000.0
 41
1.34
 42
50.0
 43
0.0
 44
0.0
 50
0.0
 51
0.0
 71
0
 72
1000
 73
1
 74
3
 75
0
 76
0
 77
0
 78
0
281
0
 65
0
146
0.0
  0
ENDTAB
  0
TABLE
  2
LTYPE
  5
2
330
0
100
AcDbSymbolTable
 70
3
  0
LTYPE
  5
24
330
2
100
AcDbSymbolTableRecord
100
AcDbLinetypeTableRecord
  2
ByBlock
 70
0
  3

 72
65
 73
0
 40
0.0
  0
LTYPE
  5
25
330
2
100
AcDbSymbolTableRecord
100
AcDbLinetypeTableRecord
  2
ByLayer
 70
0
  3

 72
65
 73
0
 40
0.0
  0
LTYPE
  5
26
330
2
100
AcDbSymbolTableRecord
100
AcDbLinetypeTableRecord
  2
Continuous
 70
0
  3

 72
65
 73
0
 40
0.0
  0
ENDTAB
  0
TABLE
  2
LAYER
  5
1
330
0
100
AcDbSymbolTable
 70
@@LAYER_COUNT@@
  0
LAYER
  5
27
330
1
100
AcDbSymbolTableRecord
100
AcDbLayerTableRecord
  2
0
 70
0
 62
7
  6
Continuous
370
-3
390
13
347
21
  0
LAYER
  5
28
330
1
100
AcDbSymbolTableRecord
100
AcDbLayerTableRecord
  2
Defpoints
 70
0
 62
7
  6
Continuous
290
0
370
-3
390
13
347
21
@@LAYERS@@  0
ENDTAB
  0
TABLE
  2
STYLE
  5
5
330
0
100
AcDbSymbolTable
 70
1
  0
STYLE
  5
29
330
5
100
AcDbSymbolTableRecord
100
AcDbTextStyleTableRecord
  2
Standard
 70
0
 40
0.0
 41
1.0
 50
0.0
 71
0
 42
2.5
  3
txt
  4

  0
ENDTAB
  0
TABLE
  2
VIEW
  5
7
330
0
100
AcDbSymbolTable
 70
0
  0
ENDTAB
  0
TABLE
  2
UCS
  5
6
330
0
100
AcDbSymbolTable
 70
0
  0
ENDTAB
  0
TABLE
  2
APPID
  5
3
330
0
100
AcDbSymbolTable
 70
4
  0
APPID
  5
2A
330
3
100
AcDbSymbolTableRecord
100
AcDbRegAppTableRecord
  2
ACAD
 70
0
  0
APPID
  5
2F
330
3
100
AcDbSymbolTableRecord
100
AcDbRegAppTableRecord
  2
TOWERSKEL
 70
0
  0
APPID
  5
@@SAVE0@@
330
3
100
AcDbSymbolTableRecord
100
AcDbRegAppTableRecord
  2
HATCHBACKGROUNDCOLOR
 70
0
  0
APPID
  5
@@SAVE1@@
330
3
100
AcDbSymbolTableRecord
100
AcDbRegAppTableRecord
  2
EZDXF
 70
0
  0
ENDTAB
  0
TABLE
  2
DIMSTYLE
  5
4
330
0
100
AcDbSymbolTable
 70
1
100
AcDbDimStyleTable
  0
DIMSTYLE
105
2B
330
4
100
AcDbSymbolTableRecord
100
AcDbDimStyleTableRecord
  2
Standard
 70
0
 40
1.0
 41
2.5
 42
0.625
 43
3.75
 44
1.25
 45
0.0
 46
0.0
 47
0.0
 48
0.0
 49
2.5
140
2.5
141
2.5
142
0.0
143
0.03937007874
144
1.0
145
0.0
146
1.0
147
0.625
148
0.0
 69
0
 70
0
 71
0
 72
0
 73
0
 74
0
 75
0
 76
0
 77
1
 78
8
 79
3
170
0
171
3
172
1
173
0
174
0
175
0
176
0
177
0
178
0
179
2
271
2
272
2
273
2
274
3
275
0
276
0
277
2
278
44
279
0
280
0
281
0
282
0
283
0
284
8
285
0
286
0
288
0
289
3
290
0
371
-2
372
-2
  0
ENDTAB
  0
TABLE
  2
BLOCK_RECORD
  5
9
330
0
100
AcDbSymbolTable
 70
2
  0
BLOCK_RECORD
  5
17
330
9
100
AcDbSymbolTableRecord
100
AcDbBlockTableRecord
  2
*Model_Space
340
1A
 70
0
280
1
281
0
  0
BLOCK_RECORD
  5
1B
330
9
100
AcDbSymbolTableRecord
100
AcDbBlockTableRecord
  2
*Paper_Space
340
1E
 70
0
280
1
281
0
  0
ENDTAB
  0
ENDSEC
  0
SECTION
  2
BLOCKS
  0
BLOCK
  5
18
330
17
100
AcDbEntity
  8
0
100
AcDbBlockBegin
  2
*Model_Space
 70
0
 10
0.0
 20
0.0
 30
0.0
  3
*Model_Space
  1

  0
ENDBLK
  5
19
330
17
100
AcDbEntity
  8
0
100
AcDbBlockEnd
  0
BLOCK
  5
1C
330
1B
100
AcDbEntity
  8
0
100
AcDbBlockBegin
  2
*Paper_Space
 70
0
 10
0.0
 20
0.0
 30
0.0
  3
*Paper_Space
  1

  0
ENDBLK
  5
1D
330
1B
100
AcDbEntity
  8
0
100
AcDbBlockEnd
  0
ENDSEC
  0
SECTION
  2
ENTITIES
  0
ENDSEC
  0
SECTION
  2
OBJECTS
  0
DICTIONARY
  5
A
330
0
100
AcDbDictionary
281
1
  3
ACAD_COLOR
350
B
  3
ACAD_GROUP
350
C
  3
ACAD_LAYOUT
350
D
  3
ACAD_MATERIAL
350
E
  3
ACAD_MLEADERSTYLE
350
F
  3
ACAD_MLINESTYLE
350
10
  3
ACAD_PLOTSETTINGS
350
11
  3
ACAD_PLOTSTYLENAME
350
12
  3
ACAD_SCALELIST
350
14
  3
ACAD_TABLESTYLE
350
15
  3
ACAD_VISUALSTYLE
350
16
  3
EZDXF_META
350
2D
  0
DICTIONARY
  5
B
330
A
100
AcDbDictionary
281
1
  0
DICTIONARY
  5
C
330
A
100
AcDbDictionary
281
1
  0
DICTIONARY
  5
D
330
A
100
AcDbDictionary
281
1
  3
Model
350
1A
  3
Layout1
350
1E
  0
DICTIONARY
  5
E
330
A
100
AcDbDictionary
281
1
  3
ByBlock
350
1F
  3
ByLayer
350
20
  3
Global
350
21
  0
DICTIONARY
  5
F
330
A
100
AcDbDictionary
281
1
  3
Standard
350
2C
  0
DICTIONARY
  5
10
330
A
100
AcDbDictionary
281
1
  3
Standard
350
22
  0
DICTIONARY
  5
11
330
A
100
AcDbDictionary
281
1
  0
ACDBDICTIONARYWDFLT
  5
12
330
A
100
AcDbDictionary
281
1
  3
Normal
350
13
100
AcDbDictionaryWithDefault
340
13
  0
ACDBPLACEHOLDER
  5
13
330
12
  0
DICTIONARY
  5
14
330
A
100
AcDbDictionary
281
1
  0
DICTIONARY
  5
15
330
A
100
AcDbDictionary
281
1
  0
DICTIONARY
  5
16
330
A
100
AcDbDictionary
281
1
  0
LAYOUT
  5
1A
330
D
100
AcDbPlotSettings
  1

  4
A3
  6

 40
7.5
 41
20.0
 42
7.5
 43
20.0
 44
420.0
 45
297.0
 46
0.0
 47
0.0
 48
0.0
 49
0.0
140
0.0
141
0.0
142
1.0
143
1.0
 70
1024
 72
1
 73
0
 74
5
  7

 75
16
 76
0
 77
2
 78
300
147
1.0
148
0.0
149
0.0
100
AcDbLayout
  1
Model
 70
1
 71
0
 10
0.0
 20
0.0
 11
420.0
 21
297.0
 12
0.0
 22
0.0
 32
0.0
 14
@@EXT0@@
 24
@@EXT1@@
 34
@@EXT2@@
 15
@@EXT3@@
 25
@@EXT4@@
 35
@@EXT5@@
146
0.0
 13
0.0
 23
0.0
 33
0.0
 16
1.0
 26
0.0
 36
0.0
 17
0.0
 27
1.0
 37
0.0
 76
1
330
17
  0
LAYOUT
  5
1E
330
D
100
AcDbPlotSettings
  1

  4
A3
  6

 40
7.5
 41
20.0
 42
7.5
 43
20.0
 44
420.0
 45
297.0
 46
0.0
 47
0.0
 48
0.0
 49
0.0
140
0.0
141
0.0
142
1.0
143
1.0
 70
0
 72
1
 73
0
 74
5
  7

 75
16
 76
0
 77
2
 78
300
147
1.0
148
0.0
149
0.0
100
AcDbLayout
  1
Layout1
 70
1
 71
1
 10
0.0
 20
0.0
 11
420.0
 21
297.0
 12
0.0
 22
0.0
 32
0.0
 14
1e+20
 24
1e+20
 34
1e+20
 15
-1e+20
 25
-1e+20
 35
-1e+20
146
0.0
 13
0.0
 23
0.0
 33
0.0
 16
1.0
 26
0.0
 36
0.0
 17
0.0
 27
1.0
 37
0.0
 76
1
330
1B
  0
MATERIAL
  5
1F
102
{ACAD_REACTORS
330
E
102
}
330
E
100
AcDbMaterial
  1
ByBlock
  2

 70
0
 40
1.0
 71
1
 41
1.0
 91
-1023410177
 42
1.0
 72
1
  3

 73
1
 74
1
 75
1
 44
0.5
 73
0
 45
1.0
 46
1.0
 77
1
  4

 78
1
 79
1
170
1
 48
1.0
171
1
  6

172
1
173
1
174
1
140
1.0
141
1.0
175
1
  7

176
1
177
1
178
1
143
1.0
179
1
  8

270
1
271
1
272
1
145
1.0
146
1.0
273
1
  9

274
1
275
1
276
1
 42
1.0
 72
1
  3

 73
1
 74
1
 75
1
 94
63
  0
MATERIAL
  5
20
102
{ACAD_REACTORS
330
E
102
}
330
E
100
AcDbMaterial
  1
ByLayer
  2

 70
0
 40
1.0
 71
1
 41
1.0
 91
-1023410177
 42
1.0
 72
1
  3

 73
1
 74
1
 75
1
 44
0.5
 73
0
 45
1.0
 46
1.0
 77
1
  4

 78
1
 79
1
170
1
 48
1.0
171
1
  6

172
1
173
1
174
1
140
1.0
141
1.0
175
1
  7

176
1
177
1
178
1
143
1.0
179
1
  8

270
1
271
1
272
1
145
1.0
146
1.0
273
1
  9

274
1
275
1
276
1
 42
1.0
 72
1
  3

 73
1
 74
1
 75
1
 94
63
  0
MATERIAL
  5
21
102
{ACAD_REACTORS
330
E
102
}
330
E
100
AcDbMaterial
  1
Global
  2

 70
0
 40
1.0
 71
1
 41
1.0
 91
-1023410177
 42
1.0
 72
1
  3

 73
1
 74
1
 75
1
 44
0.5
 73
0
 45
1.0
 46
1.0
 77
1
  4

 78
1
 79
1
170
1
 48
1.0
171
1
  6

172
1
173
1
174
1
140
1.0
141
1.0
175
1
  7

176
1
177
1
178
1
143
1.0
179
1
  8

270
1
271
1
272
1
145
1.0
146
1.0
273
1
  9

274
1
275
1
276
1
 42
1.0
 72
1
  3

 73
1
 74
1
 75
1
 94
63
  0
MLINESTYLE
  5
22
102
{ACAD_REACTORS
330
10
102
}
330
10
100
AcDbMlineStyle
  2
Standard
 70
0
  3

 62
256
 51
90.0
 52
90.0
 71
2
 49
0.5
 62
256
  6
BYLAYER
 49
-0.5
 62
256
  6
BYLAYER
  0
MLEADERSTYLE
  5
2C
102
{ACAD_REACTORS
330
F
102
}
330
F
100
AcDbMLeaderStyle
179
2
170
2
171
1
172
0
 90
2
 40
0.0
 41
0.0
173
1
 91
-1056964608
 92
-2
290
1
 42
2.0
291
1
 43
8.0
  3
Standard
 44
4.0
300

342
29
174
1
175
1
176
0
178
1
 93
-1056964608
 45
4.0
292
0
297
0
 46
4.0
 94
-1056964608
 47
1.0
 49
1.0
140
1.0
294
1
141
0.0
177
0
142
1.0
295
0
296
0
143
3.75
271
0
272
9
273
9
  0
DICTIONARY
  5
2D
330
A
100
AcDbDictionary
280
1
281
1
  3
CREATED_BY_EZDXF
350
2E
  3
WRITTEN_BY_EZDXF
350
@@SAVE2@@
  0
DICTIONARYVAR
  5
2E
330
2D
100
DictionaryVariables
280
0
  1
@@CREATED@@
  0
DICTIONARYVAR
  5
@@SAVE2@@
330
2D
100
DictionaryVariables
280
0
  1
@@WRITTEN@@
  0
ENDSEC
  0
EOF
""",
}
# --- end generated


def _module_text(template: dict) -> str:
    """``TEMPLATE = {...}`` as Python source: strings of several lines as triple-quoted blocks."""
    rows = []
    for key, value in template.items():
        if isinstance(value, str) and "\n" in value:
            if "\\" in value or '"""' in value or not all(c.isprintable() or c == "\n" for c in value):
                raise RuntimeError(f"ezdxf's {key} text cannot be stored as it is")
            rows.append(f'    {key!r}: """\\\n{value}""",')
        else:
            rows.append(f"    {key!r}: {value!r},")
    return "TEMPLATE: dict = {\n" + "\n".join(rows) + "\n}\n"


def main(argv=None) -> int:
    import argparse
    import os
    import sys
    from pathlib import Path

    ap = argparse.ArgumentParser(description="make the stored DXF document text from ezdxf's output")
    ap.add_argument("--write", action="store_true", help="write it into this module (else print it)")
    args = ap.parse_args(argv)
    if os.environ.get("PYTHONHASHSEED") != "0":
        sys.exit("run with PYTHONHASHSEED=0 (the order of ezdxf's CLASSES records follows string hashing)")
    block = _module_text(build_template())
    if not args.write:
        sys.stdout.write(block)
        return 0
    path = Path(__file__)
    src = path.read_text(encoding="utf-8")
    head, rest = src.split("# --- generated\n", 1)
    _, tail = rest.split("# --- end generated\n", 1)
    path.write_text(head + "# --- generated\n" + block + "# --- end generated\n" + tail, encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
