"""Fuzz: valid files of every format, mutated (cut at many offsets, bytes flipped, zeroed, random bytes
behind the right magic, headers that lie, extreme values), driven through the command line.  Every case
ends in a clean result (exit 0) or one ``error: ...`` line naming the file (exit 2) — never a traceback,
never another exit status.

The mutations run in this process (``towerskel.core.cli.main``), so an exception that escapes is a test
failure with its traceback.  Cases are drawn with a fixed seed; the count is printed by
``test_fuzz_case_count`` (run with ``-s``) and checked to stay above a floor.

The hostile inputs users met (``HOSTILE``: the kinds a user met -- a LAZ chunk table of 0xFF, 4 G
VLRs, identical points, a FIFO, a BOM, ...) run through the installed command line as subprocesses
(``run``, ``stats``, ``convert``, ``clean --raw``): a process abort (lazrs), a Rust panic's message on
stderr or a hang (a generous per-command timeout) fails them too.
"""

from __future__ import annotations

import os
import struct

import laspy
import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.io import write_ply

RNG_SEED = 20261215
N_CUTS = 10
N_FLIPS = 8


def _cloud(n=1500, seed=0):
    rng = np.random.default_rng(seed)
    t = rng.uniform(0, 3, n)
    xyz = np.c_[t, 0.3 * np.sin(t), t * 0.2] + rng.normal(0, 0.01, (n, 3))
    return xyz + [229000.0, 579000.0, 0.0]


def _las(path, xyz, compressed=False, point_format=3, version="1.2"):
    header = laspy.LasHeader(point_format=point_format, version=version)
    header.scales = [0.001, 0.001, 0.001]
    header.offsets = [228000.0, 578000.0, 0.0]
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.classification = np.full(len(xyz), 15, dtype=np.uint8)
    las.write(str(path))


def _base_files(d):
    xyz = _cloud()
    files = {}
    write_ply(d / "binary.ply", xyz)
    files["binary.ply"] = d / "binary.ply"
    write_ply(d / "ascii.ply", xyz, binary=False)
    files["ascii.ply"] = d / "ascii.ply"
    _las(d / "cloud.las", xyz)
    files["cloud.las"] = d / "cloud.las"
    _las(d / "cloud.laz", xyz)
    files["cloud.laz"] = d / "cloud.laz"
    np.savetxt(d / "cloud.xyz", xyz, fmt="%.4f")
    files["cloud.xyz"] = d / "cloud.xyz"
    np.savetxt(d / "cloud.csv", xyz, fmt="%.4f", delimiter=",", header="x,y,z", comments="")
    files["cloud.csv"] = d / "cloud.csv"
    np.save(d / "cloud.npy", xyz)
    files["cloud.npy"] = d / "cloud.npy"
    big = d / "big.ply"  # binary big endian, float coordinates and a classification
    head = (f"ply\nformat binary_big_endian 1.0\nelement vertex {len(xyz)}\nproperty float x\nproperty float y\n"
            "property float z\nproperty uchar classification\nend_header\n").encode()
    rows = np.zeros(len(xyz), dtype=[("x", ">f4"), ("y", ">f4"), ("z", ">f4"), ("c", "u1")])
    rows["x"], rows["y"], rows["z"], rows["c"] = *(xyz - [229000.0, 579000.0, 0.0]).T, 15
    big.write_bytes(head + rows.tobytes())
    files["big.ply"] = big
    with open(d / "cloud.pts", "w") as fh:
        fh.write(f"{len(xyz)}\n")
        np.savetxt(fh, xyz, fmt="%.4f")
    files["cloud.pts"] = d / "cloud.pts"
    _las(d / "cloud14.laz", xyz, point_format=6, version="1.4")  # layered compression
    files["cloud14.laz"] = d / "cloud14.laz"
    assert main(["run", str(d / "binary.ply"), "-r", "0.1", "-t", "1", "-o", str(d / "out"), "-q"]) == 0
    files["lattice.txt"] = d / "out" / "binary_lattice.txt"
    files["lattice.dxf"] = d / "out" / "binary_lattice.dxf"
    assert main(["convert", str(files["lattice.txt"]), str(d / "out" / "lattice.ifc"), "-q"]) == 0
    files["lattice.ifc"] = d / "out" / "lattice.ifc"
    return files


def _mutations(name: str, data: bytes, rng):
    """(label, bytes) pairs: cuts, flips, header lies, extreme values."""
    n = len(data)
    cuts = sorted(set([1, 8, 64, 128, 227, 375] + [int(c) for c in rng.integers(1, n, N_CUTS)]))
    for c in cuts:
        if c < n:
            yield f"cut at {c}", data[:c]
    for k in range(N_FLIPS):
        b = bytearray(data)
        pos = int(rng.integers(0, n))
        b[pos] ^= 1 << int(rng.integers(0, 8))
        yield f"bit flip at {pos}", bytes(b)
    b = bytearray(data)
    for pos in rng.integers(0, n, 40):  # a burst of random bytes
        b[int(pos)] = int(rng.integers(0, 256))
    yield "40 random bytes", bytes(b)
    yield "zero bytes", bytes(n)
    magic = {".ply": 4, ".las": 4, ".laz": 4, ".npy": 10, ".ifc": 13, ".dxf": 0}.get(os.path.splitext(name)[1], 0)
    if magic:  # the right magic, then noise: the reader must not trust what follows
        yield "magic then random bytes", data[:magic] + rng.integers(0, 256, n - magic, dtype=np.uint8).tobytes()
    yield "one byte", data[:1]
    if name.endswith(".ply"):
        head_end = data.index(b"end_header\n")
        head = data[:head_end].decode()
        for count in ("0", "1", "999999999", "-5", "1e3"):
            yield f"vertex count {count}", head.replace("element vertex 1500", f"element vertex {count}").encode() + data[head_end:]
        yield "double x", head.replace("property double y", "property double x").encode() + data[head_end:]
        yield "no end_header", data.replace(b"end_header\n", b"end_headr\n")
        yield "unknown type", head.replace("property double z", "property quad z").encode() + data[head_end:]
    if name.endswith((".las", ".laz")):
        for off, fmt, value, label in ((107, "<I", 10**9, "legacy count 10^9"), (107, "<I", 0, "legacy count 0"),
                                       (131, "<d", 0.0, "x scale 0"), (139, "<d", -1.0, "y scale -1"),
                                       (155, "<d", float("nan"), "x offset NaN"), (96, "<I", 10**8, "offset to points 10^8"),
                                       (104, "<B", 77, "point format 77"), (105, "<H", 3, "record length 3")):
            b = bytearray(data)
            struct.pack_into(fmt, b, off, value)
            yield label, bytes(b)
    if name.endswith((".xyz", ".csv")):
        text = data.decode()
        lines = text.splitlines()
        sep = "," if name.endswith(".csv") else " "
        for bad in ("1e300", "nan", "-inf", "abc", "1,5", ""):
            mutated = lines[:5] + [sep.join([bad, "579000.1", "1.0"])] + lines[5:]
            yield f"value {bad!r}", ("\n".join(mutated) + "\n").encode()
        yield "ragged", ("\n".join(lines[:10] + ["229000.1"] + lines[10:]) + "\n").encode()
        yield "decimal commas", text.replace(".", ",").encode()
    if name == "cloud.npy":
        yield "huge value", _npy(np.vstack([_cloud(), [[1e300, 0, 0]]]))
        yield "2 columns", _npy(_cloud()[:, :2])
        yield "strings", _npy(np.array(["a", "b", "c"]))
        yield "object", b"\x93NUMPY\x01\x00v\x00{'descr': '|O', 'fortran_order': False, 'shape': (3,), }" + b" " * 60 + b"\n"
    if name == "lattice.txt":
        text = data.decode()
        lines = text.splitlines()
        node = next(i for i, ln in enumerate(lines) if ln.startswith("node "))
        parts = lines[node].split()
        for bad in ("1e300", "nan", "x"):
            ln = list(lines)
            ln[node] = " ".join(parts[:2] + [bad] + parts[3:])
            yield f"node x {bad}", ("\n".join(ln) + "\n").encode()
        yield "nodes header lies", text.replace("#: nodes = ", "#: nodes = 9").encode()
        beam = next(i for i, ln in enumerate(lines) if ln.startswith("beam "))
        ln = list(lines)
        bp = ln[beam].split()
        ln[beam] = " ".join(bp[:2] + ["999999"] + bp[3:])
        yield "beam to a missing node", ("\n".join(ln) + "\n").encode()
    if name == "lattice.txt":
        yield "BOM", b"\xef\xbb\xbf" + data
    if name == "lattice.dxf":
        text = data.decode()
        yield "no EOF", text.replace("\n  0\nEOF\n", "\n").encode()
        yield "half", data[: n // 2]
        yield "coordinate 1e300", text.replace("\n 10\n", "\n 10\n1e300\n 11\n", 1).encode()
        at = text.index("\nLINE\n")
        first_x = text.index("\n 10\n", at) + len("\n 10\n")
        end = text.index("\n", first_x)
        yield "LINE at 1e300", (text[:first_x] + "1e300" + text[end:]).encode()  # in an entity, not the header
        for code, unit in ((4, "mm"), (2, "ft"), (99, "no unit")):
            yield f"$INSUNITS {unit}", text.replace("$INSUNITS\n 70\n6\n", f"$INSUNITS\n 70\n{code}\n").encode()
    if name == "lattice.ifc":
        text = data.decode()
        yield "no END-ISO", text.replace("END-ISO-10303-21;", "").encode()
        yield "millimetres", text.replace(".LENGTHUNIT.,$,.METRE.", ".LENGTHUNIT.,.MILLI.,.METRE.", 1).encode()
        yield "schema IFC2X3", text.replace("FILE_SCHEMA(('IFC4X3_ADD2'))", "FILE_SCHEMA(('IFC2X3'))").encode()


def _npy(arr) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


def _cases(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    rng = np.random.default_rng(RNG_SEED)
    out = []
    for name, path in _base_files(d).items():
        if os.environ.get("FUZZ_SKIP") and name.endswith(os.environ["FUZZ_SKIP"]):
            continue
        data = path.read_bytes()
        for label, mutated in _mutations(name, data, rng):
            out.append((name, label, mutated))
    return d, out


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    return _cases(tmp_path_factory)


def _drive(capsys, argv):
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_fuzz_case_count(cases):
    _, items = cases
    print(f"{len(items)} mutated files")
    assert len(items) >= 250


def test_every_mutated_file_gives_a_result_or_one_error_line(cases, tmp_path, capsys):
    d, items = cases
    seen = {"ok": 0, "error": 0}
    for k, (name, label, data) in enumerate(items):
        path = tmp_path / f"case{k}_{name}"
        path.write_bytes(data)
        if name.startswith("lattice"):
            commands = [["convert", path, tmp_path / f"case{k}_out.{'dxf' if name.endswith('.txt') else 'txt'}"]]
            if k % 4 == 0 and not name.endswith(".ifc"):
                commands.append(["clean", "--raw", path, "-r", "0.1", "-o", tmp_path / f"clean{k}", "-q"])
        else:
            commands = [["stats", path, "-r", "0.2", "-q"]]
            if k % 4 == 0:  # the whole job on a share of them (the reading is what the mutations hit)
                commands.append(["run", path, "-r", "0.1", "-t", "1", "-o", tmp_path / f"run{k}", "-q",
                                 "--formats", "txt"])
        for argv in commands:
            try:
                code, out, err = _drive(capsys, argv)
            except BaseException as exc:  # noqa: BLE001 - what the test exists to catch
                pytest.fail(f"{name} ({label}), {argv[0]}: {type(exc).__name__}: {exc}")
            assert code in (0, 2), (name, label, argv[0], code, err)
            if code == 2:
                lines = [ln for ln in err.strip().splitlines() if ln.startswith("error:")]
                assert len(lines) == 1 and "Traceback" not in err, (name, label, err)
                assert str(path) in lines[0] or "--" in lines[0] or argv[0] == "convert", (name, label, lines[0])
                seen["error"] += 1
            else:
                assert "Traceback" not in err, (name, label, err)
                seen["ok"] += 1
    print(seen)
    assert seen["error"] > 50 and seen["ok"] > 10  # both outcomes occur: the mutations bite, some are harmless


def test_a_cloud_with_a_point_at_1e300_is_read_with_that_point_dropped(tmp_path, capsys):
    xyz = np.vstack([_cloud(), [[1e300, 579000.0, 1.0]]])
    path = tmp_path / "far.xyz"
    np.savetxt(path, xyz, fmt="%.6g")
    code, out, err = _drive(capsys, ["run", path, "-o", tmp_path / "o", "-q", "--formats", "txt", "json"])
    assert code == 0, err
    assert "beyond" in err and "dropped" in err  # said, not silent
    import json

    rep = json.loads((tmp_path / "o" / "far_report.json").read_text())
    assert rep["points"] == len(xyz) - 1 and any("beyond" in w for w in rep["cloud"]["warnings"])


# ------------------------------------------------------------------------------------------------
# The hostile inputs users met, through the installed command line (one subprocess per command)

TIMEOUT_S = 60  # per command: a hang hits it, a slow machine does not (these take about a second)
_LOCAL = np.c_[np.linspace(0, 3, 800), 0.3 * np.sin(np.linspace(0, 3, 800)), np.linspace(0, 9, 800)] \
    + np.random.default_rng(7).normal(0, 0.01, (800, 3))


def _laz_table(d, name, fill: bytes):
    path = d / name
    _las(path, _cloud(800))
    data = bytearray(path.read_bytes())
    start = struct.unpack_from("<I", data, 96)[0]
    table = struct.unpack_from("<q", data, start)[0]
    data[table:] = (fill + b"\xff" * len(data))[: len(data) - table]
    path.write_bytes(bytes(data))
    return path


def _patched_las(d, name, *edits):
    path = d / name
    _las(path, _cloud(800))
    data = bytearray(path.read_bytes())
    for off, fmt, value in edits:
        struct.pack_into(fmt, data, off, value)
    path.write_bytes(bytes(data))
    return path


def _text_file(d, name, text: str, bom=False):
    path = d / name
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode())
    return path


def _rows(xyz, sep=" ", order=(0, 1, 2), tail=""):
    return "".join(sep.join(repr(p[i]) for i in order) + tail + "\n" for p in xyz)


def _flipped_laz(d):
    path = d / "flipped.laz"
    _las(path, _cloud(800))
    data = bytearray(path.read_bytes())
    start = struct.unpack_from("<I", data, 96)[0]
    for p in range(start + 40, start + 240, 7):
        data[p] ^= 0xFF
    path.write_bytes(bytes(data))
    return path


def _ragged_ply(d):
    flat = [f"{v:.4f}" for v in _LOCAL.reshape(-1)]
    lines, i, k = [], 0, 0
    while i < len(flat):
        w = 2 if k % 2 == 0 else 4
        lines.append(" ".join(flat[i:i + w]))
        i, k = i + w, k + 1
    head = (f"ply\nformat ascii 1.0\nelement vertex {len(_LOCAL)}\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n")
    return _text_file(d, "ragged.ply", head + "\n".join(lines) + "\n")


def _float_class_ply(d):
    head = (f"ply\nformat ascii 1.0\nelement vertex {len(_LOCAL)}\nproperty double x\nproperty double y\n"
            "property double z\nproperty float classification\nend_header\n")
    body = "".join(f"{a!r} {b!r} {c!r} {271 if k % 2 else 15}\n" for k, (a, b, c) in enumerate(_LOCAL))
    return _text_file(d, "float_class.ply", head + body)


def _comment_ply(d):
    path = d / "comment.ply"
    write_ply(path, _LOCAL)
    path.write_bytes(path.read_bytes().replace(b"format binary_little_endian 1.0\n",
                                               b"format binary_little_endian 1.0\ncomment see end_header\n", 1))
    return path


def _special(d, name, make):
    path = d / name
    make(path)
    return path


def _lattice_text(d, name="lattice.txt"):
    from towerskel.core.export.text_format import write_lattice_text
    from towerskel.core.lattice import Lattice

    nodes = np.array([[0, 0, 0], [0, 0, 10], [2, 0, 10], [2, 0, 0]], dtype=np.float64)
    return write_lattice_text(Lattice(nodes=nodes, edges=np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]]),
                                      meta={"resolution": 0.1}), d / name)


def _dxf(d, name, units=6, scale=1.0, extra=()):
    import ezdxf

    doc = ezdxf.new("R2010")
    doc.units = units
    msp = doc.modelspace()
    nodes = np.array([[0, 0, 0], [0, 0, 10], [2, 0, 10], [2, 0, 0]], dtype=np.float64) * scale
    for a, b in ((0, 1), (1, 2), (2, 3), (3, 0), (0, 2)):
        msp.add_line(nodes[a], nodes[b], dxfattribs={"layer": "BEAMS_LEG"})
    for a, b in extra:
        msp.add_line(a, b)
    doc.saveas(d / name)
    return d / name


def _ifc(d, name, edit=None):
    assert main(["convert", str(_lattice_text(d, name + ".txt")), str(d / name), "-q"]) == 0
    if edit:
        (d / name).write_bytes(edit((d / name).read_bytes()))
    return d / name


#: name -> (kind, the first command's outcome, builder(folder) -> path); kind "cloud" runs `stats` (the
#: outcome: "ok" read, "error" refused) and `run --stream`, "lattice" runs `convert` (the outcome) and
#: (text / DXF) `clean --raw`
HOSTILE = {
    "laz chunk table of 0xFF": ("cloud", "error", lambda d: _laz_table(d, "ff.laz", b"")),
    "laz chunk count 0xFFFFFFFF": ("cloud", "error", lambda d: _laz_table(d, "count.laz", b"\0\0\0\0")),
    "laz chunk sizes of 0xFF": ("cloud", "error", lambda d: _laz_table(d, "sizes.laz", b"\0\0\0\0\x01\0\0\0")),
    "laz with flipped bytes": ("cloud", "error", _flipped_laz),
    "laz cut short": ("cloud", "error", lambda d: _special(d, "cut.laz", lambda p: (_las(p, _cloud(800)), p.write_bytes(
        p.read_bytes()[: p.stat().st_size // 2])))),
    "las declaring 4 G VLRs": ("cloud", "error", lambda d: _patched_las(d, "vlr.las", (100, "<I", 0xFFFFFFFF))),
    "las with scale 1e-300": ("cloud", "error", lambda d: _patched_las(d, "scale.las", (131, "<d", 1e-300),
                                                              (139, "<d", 1e-300), (147, "<d", 1e-300))),
    "las point offset beyond the file": ("cloud", "error", lambda d: _patched_las(d, "offset.las", (96, "<I", 10**7))),
    "las 1.4 EVLRs beyond the file": ("cloud", "error", lambda d: _special(d, "evlr.las", lambda p: (
        _las(p, _cloud(800), point_format=6, version="1.4"),
        p.write_bytes(bytes(_evlr_lie(p.read_bytes())))))),
    "60 k identical points": ("cloud", "error", lambda d: _text_file(d, "same.xyz", "1.0 2.0 3.0\n" * 60_000)),
    "60 k duplicates beside 200 points": ("cloud", "ok", lambda d: _text_file(d, "pile.xyz", "1.0 2.0 3.0\n" * 60_000
                                                                          + _rows(_LOCAL[::4]))),
    "a FIFO": ("cloud", "error", lambda d: _special(d, "fifo.ply", os.mkfifo)),
    "a symlink into /proc": ("cloud", "error", lambda d: _special(d, "status.xyz", lambda p: p.symlink_to("/proc/self/status"))),
    "a device": ("cloud", "error", lambda d: _special(d, "zero.ply", lambda p: p.symlink_to("/dev/zero"))),
    "a folder named .ply": ("cloud", "error", lambda d: _special(d, "folder.ply", os.mkdir)),
    "an empty file": ("cloud", "error", lambda d: _text_file(d, "empty.las", "")),
    "a 250-character name": ("cloud", "ok", lambda d: _special(d, "L" * 246 + ".ply", lambda p: write_ply(p, _LOCAL))),
    "a Unicode name": ("cloud", "ok", lambda d: _special(d, "mât_塔_🗼.ply", lambda p: write_ply(p, _LOCAL))),
    "csv with BOM and x,z,y": ("cloud", "ok", lambda d: _text_file(d, "bom.csv", "x,z,y\n" + _rows(_LOCAL, ",", (0, 2, 1)),
                                                             bom=True)),
    "xyz with BOM": ("cloud", "ok", lambda d: _text_file(d, "bom.xyz", _rows(_LOCAL), bom=True)),
    "xyz with inline comments": ("cloud", "ok", lambda d: _text_file(d, "inline.xyz", _rows(_LOCAL, tail=" # a point"))),
    "pts count line over the rows": ("cloud", "error", lambda d: _text_file(d, "count.pts", "900\n" + _rows(_LOCAL))),
    "ascii ply with ragged lines": ("cloud", "error", _ragged_ply),
    "ply comment naming end_header": ("cloud", "ok", _comment_ply),
    "float classification of 271": ("cloud", "ok", _float_class_ply),
    "float16 npy": ("cloud", "ok", lambda d: _special(d, "half.npy", lambda p: np.save(p, _LOCAL.astype(np.float16)))),
    "3 x N npy": ("cloud", "error", lambda d: _special(d, "wide.npy", lambda p: np.save(p, _LOCAL.T.copy()))),
    "lattice text with BOM": ("lattice", "ok", lambda d: _special(d, "bom.txt", lambda p: p.write_bytes(
        b"\xef\xbb\xbf" + _lattice_text(d, "plain.txt").read_bytes()))),
    "lattice text node at 1e300": ("lattice", "error", lambda d: _special(d, "far.txt", lambda p: p.write_text(
        _lattice_text(d, "near.txt").read_text().replace("node 1 0.0 0.0 10.0", "node 1 0.0 0.0 1e300")))),
    "dxf in millimetres": ("lattice", "ok", lambda d: _dxf(d, "mm.dxf", 4, 1000.0)),
    "dxf in feet": ("lattice", "ok", lambda d: _dxf(d, "ft.dxf", 2, 1 / 0.3048)),
    "dxf zero-length and repeated lines": ("lattice", "ok", lambda d: _dxf(d, "dup.dxf", extra=[
        ((0, 0, 0), (0, 0, 10)), ((0, 0, 10), (0, 0, 0)), ((1, 1, 1), (1, 1, 1))])),
    "dxf coordinate 1e300": ("lattice", "error", lambda d: _dxf(d, "far.dxf", extra=[((0, 0, 0), (1e300, 0, 10))])),
    "ifc cut in half": ("lattice", "error", lambda d: _ifc(d, "half.ifc", lambda b: b[: len(b) // 2])),
    "ifc in millimetres": ("lattice", "ok", lambda d: _ifc(d, "mm.ifc", lambda b: b.replace(
        b".LENGTHUNIT.,$,.METRE.", b".LENGTHUNIT.,.MILLI.,.METRE.", 1))),
    "a FIFO lattice": ("lattice", "error", lambda d: _special(d, "fifo.dxf", os.mkfifo)),
}


def _evlr_lie(data: bytes) -> bytearray:
    b = bytearray(data)
    struct.pack_into("<Q", b, 235, len(data) - 30)  # the first EVLR 30 bytes before the end
    struct.pack_into("<I", b, 243, 10**6)
    return b


def _cli(argv, cwd) -> tuple[int, str]:
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "towerskel"] + [str(a) for a in argv]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, cwd=cwd,
                              stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{' '.join(cmd[2:])}: no answer within {TIMEOUT_S} s (a hang)")
    return done.returncode, done.stderr


@pytest.mark.parametrize("case", list(HOSTILE))
def test_hostile_input_through_the_command_line(case, tmp_path):
    kind, expect, build = HOSTILE[case]
    d = tmp_path / "in"
    d.mkdir()
    path = build(d)
    if kind == "cloud":
        commands = [["stats", path, "-r", "0.2", "-q"],
                    ["run", path, "--stream", "-o", tmp_path / "out", "-q", "--formats", "txt", "--no-plots"]]
    else:
        other = "dxf" if path.suffix == ".txt" else "txt"
        commands = [["convert", path, tmp_path / f"out.{other}"]]
        if path.suffix in (".txt", ".dxf"):
            commands.append(["clean", "--raw", path, "-r", "0.1", "-o", tmp_path / "clean", "-q"])
    for k, argv in enumerate(commands):
        code, err = _cli(argv, tmp_path)
        if k == 0:
            assert code == {"ok": 0, "error": 2}[expect], (case, argv[0], code, err[-600:])
        lines = err.strip().splitlines()
        assert code in (0, 2), (case, argv[0], code, err[-600:])
        assert "Traceback" not in err and "panicked" not in err, (case, argv[0], err[-600:])
        assert all(ln.startswith(("error:", "warning:")) for ln in lines), (case, argv[0], lines)
        errors = [ln for ln in lines if ln.startswith("error:")]
        if code == 2:
            assert len(errors) == 1 and os.fspath(path.name) in errors[0], (case, argv[0], errors)
        else:
            assert not errors, (case, argv[0], errors)
