"""Hostile inputs to the readers: each is read correctly or refused in one line naming the file
and what is wrong -- and a cloud read in blocks says what the whole-file reader says.

Files that once made lazrs abort the process (a chunk table of 0xFF) are read in a subprocess here, so
that a regression fails this test instead of killing the test run.
"""

from __future__ import annotations

import os
import re
import struct
import subprocess
import sys

import laspy
import numpy as np
import pytest

from towerskel.core.errors import InputFileError
from towerskel.core.io import read_cloud, write_ply
from towerskel.core.stream import StreamedCloud

RNG = np.random.default_rng(25)
XYZ = np.c_[np.linspace(0, 3, 600), 0.3 * np.sin(np.linspace(0, 3, 600)), np.linspace(0, 9, 600)] \
    + RNG.normal(0, 0.01, (600, 3))


def refused(path, pattern, blocks: bool = True, **kw) -> str:
    """read_cloud (and, where the format is read in blocks, the stream) refuse ``path`` in one line naming it."""
    with pytest.raises(InputFileError) as info:
        read_cloud(path, **kw)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(os.fspath(path)), msg
    assert re.search(pattern, info.value.problem), info.value.problem
    if blocks:
        with pytest.raises(InputFileError) as streamed:
            StreamedCloud.open(path, chunk_points=97, classes=kw.get("classes"))
        assert streamed.value.problem == info.value.problem  # the same words, read in blocks
    return info.value.problem


def _las(path, xyz=XYZ, fmt=3, version="1.2", scale=0.001, classification=15):
    h = laspy.LasHeader(point_format=fmt, version=version)
    h.scales = [scale] * 3
    h.offsets = [0.0, 0.0, 0.0]
    las = laspy.LasData(h)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.classification = np.full(len(xyz), classification, np.uint8)
    las.write(str(path))
    return path


def _patch(path, offset, fmt, value, out=None):
    data = bytearray(path.read_bytes())
    struct.pack_into(fmt, data, offset, value)
    out = out or path
    out.write_bytes(bytes(data))
    return out


def _chunk_table(path) -> int:
    data = path.read_bytes()
    start = struct.unpack_from("<I", data, 96)[0]
    return struct.unpack_from("<q", data, start)[0]


# ------------------------------------------------------------------ LAS / LAZ ----

def _read_in_subprocess(path) -> subprocess.CompletedProcess:
    code = ("import sys\nfrom towerskel.core.io import read_cloud\nfrom towerskel.core.errors import InputFileError\n"
            "try:\n    read_cloud(sys.argv[1])\nexcept InputFileError as e:\n    print(e.problem)\n    sys.exit(2)\n")
    return subprocess.run([sys.executable, "-c", code, os.fspath(path)], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("fill, pattern", [
    (b"\xff", r"corrupt LAZ chunk table: version 4294967295"),  # lazrs asked for 64 GB and aborted
    (b"\x00\x00\x00\x00\xff\xff\xff\xff", r"declares 600 points, 1 chunk of 50,000, but its chunk table lists 4,294"),
    (b"\x00\x00\x00\x00\x01\x00\x00\x00\xff", r"corrupt LAZ chunk table: the sizes of its 1 chunk add up to"),  # a panic
], ids=["all-0xff", "count-0xff", "sizes-0xff"])
def test_laz_with_a_garbage_chunk_table_is_refused_without_aborting(tmp_path, fill, pattern):
    path = _las(tmp_path / "c.laz")
    data = bytearray(path.read_bytes())
    table = _chunk_table(path)
    tail = len(data) - table
    data[table:] = (fill * tail)[:tail] if len(fill) == 1 else (fill + b"\xff" * tail)[:tail]
    path.write_bytes(bytes(data))
    done = _read_in_subprocess(path)
    assert done.returncode == 2, (done.returncode, done.stderr[-400:])
    assert re.search(pattern, done.stdout), done.stdout
    assert "panicked" not in done.stderr and "Traceback" not in done.stderr


def test_laz_with_damaged_points_is_corrupt_not_truncated(tmp_path):
    path = _las(tmp_path / "f.laz")
    data = bytearray(path.read_bytes())
    start = struct.unpack_from("<I", data, 96)[0]
    for p in range(start + 40, start + 240, 7):
        data[p] ^= 0xFF
    path.write_bytes(bytes(data))
    done = _read_in_subprocess(path)
    assert done.returncode == 2 and "corrupt LAZ: the compressed points do not decode" in done.stdout, done.stdout
    assert "truncated" not in done.stdout


def test_laz_cut_before_its_chunk_table_is_truncated(tmp_path):
    path = _las(tmp_path / "t.laz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])
    assert re.search(r"truncated LAZ: its chunk table should be at byte [\d,]+ but the file ends",
                     _read_in_subprocess(path).stdout)


def test_laz_header_overstating_the_points_against_its_chunk_table(tmp_path):
    path = _patch(_las(tmp_path / "n.laz"), 107, "<I", 10**9)
    done = _read_in_subprocess(path)
    assert done.returncode == 2
    assert "declares 1,000,000,000 points, 20,000 chunks of 50,000, but its chunk table lists 1" in done.stdout


def _variable_chunk_laz(path, xyz, splits):
    """A LAZ of variable-size chunks (as COPC and LAStools -variable write), compressed with lazrs itself."""
    import lazrs

    h = laspy.LasHeader(point_format=3, version="1.2")
    h.scales, h.offsets = [0.001] * 3, [0.0] * 3
    pts = laspy.ScaleAwarePointRecord.zeros(len(xyz), header=h)
    pts.x, pts.y, pts.z = xyz.T
    h.point_count, h.mins, h.maxs = len(xyz), xyz.min(axis=0), xyz.max(axis=0)
    vlr = lazrs.LazVlr.new_for_compression(3, 0, True)
    h.vlrs.append(laspy.vlrs.known.LasZipVlr(vlr.record_data()))
    h.are_points_compressed = True
    raw, rec = pts.array.tobytes(), h.point_format.size
    with open(path, "wb") as f:
        h.write_to(f)
        comp = lazrs.LasZipCompressor(f, vlr)
        for a, b in zip([0] + splits, splits + [len(xyz)]):
            comp.compress_many(raw[a * rec: b * rec])
            comp.finish_current_chunk()
        comp.done()
    return path


def test_laz_of_variable_size_chunks_is_read_and_its_counts_checked(tmp_path):
    path = _variable_chunk_laz(tmp_path / "v.laz", XYZ + 5.0, [100, 170, 400])
    np.testing.assert_allclose(read_cloud(path).global_xyz(), XYZ + 5.0, atol=5e-4)
    assert StreamedCloud.open(path, chunk_points=97).n_points == len(XYZ)
    _patch(path, 107, "<I", 700)
    done = _read_in_subprocess(path)
    assert "the LAZ header declares 700 points but its chunk table holds 600" in done.stdout, done.stdout


def test_las_declaring_4g_variable_length_records_is_refused_at_once(tmp_path):
    path = _patch(_las(tmp_path / "v.las"), 100, "<I", 0xFFFFFFFF)  # laspy looped for minutes over them
    refused(path, r"impossible LAS header: it declares 4,294,967,295 variable-length records, but only 0 fit")


def test_las_1_4_extended_records_beyond_the_file(tmp_path):
    path = _las(tmp_path / "e.las", fmt=6, version="1.4")
    size = path.stat().st_size
    _patch(path, 235, "<Q", size - 30)  # start of the first EVLR
    _patch(path, 243, "<I", 10**6)
    refused(path, r"before extended record 1 of 1,000,000")


def test_las_point_offset_beyond_the_file_is_an_impossible_header_not_truncation(tmp_path):
    path = _patch(_las(tmp_path / "o.las"), 96, "<I", 10**7)
    problem = refused(path, r"impossible LAS header: the points start at byte 10,000,000, beyond the end of the "
                            r"file \([\d,]+ bytes; the header and its records end at byte 227\)")
    assert "truncated" not in problem
    cut = _las(tmp_path / "c.las")
    cut.write_bytes(cut.read_bytes()[:200])
    refused(cut, r"truncated LAS: the file ends inside its header")


@pytest.mark.parametrize("scale", [1e-300, 1e-14])
def test_las_with_a_vanishing_scale_is_refused_before_reading(tmp_path, scale):
    path = _las(tmp_path / "s.las")
    for off in (131, 139, 147):
        _patch(path, off, "<d", scale)
    refused(path, rf"impossible LAS header: the x scale is {scale:g}, so every x of the file lies within")


def test_a_usual_small_las_scale_is_read(tmp_path):
    path = _las(tmp_path / "u.las", xyz=XYZ * 1e-3 + 0.5, scale=1e-7)  # geographic degrees use 1e-7
    np.testing.assert_allclose(read_cloud(path).global_xyz(), XYZ * 1e-3 + 0.5, atol=1e-7)


# ------------------------------------------------------------- any cloud ----

def test_identical_points_are_refused_before_the_automatic_parameters(tmp_path):
    path = tmp_path / "same.xyz"
    np.savetxt(path, np.tile([[1.0, 2.0, 3.0]], (60_000, 1)))  # took 7 GB in the neighbour search, then a TypeError
    refused(path, r"all 60,000 points lie at one place: nothing to build a lattice from")
    tiny = tmp_path / "tiny.npy"
    np.save(tiny, XYZ * 1e-5)
    refused(tiny, r"all 600 points lie within 9e-05 m")


def test_a_fifo_and_a_device_are_refused_before_any_reader_opens_them(tmp_path):
    fifo = tmp_path / "cloud.ply"
    os.mkfifo(fifo)
    refused(fifo, r"is a named pipe \(FIFO\), not a regular file", blocks=False)
    from towerskel.core.io.chunks import declared_points, open_chunked

    with pytest.raises(InputFileError, match="named pipe"):
        open_chunked(fifo)  # would block in open() otherwise
    assert declared_points(fifo) is None
    refused("/dev/zero", r"is a device, not a regular file", blocks=False)


def test_a_symlink_into_proc_is_named_a_pseudo_file_not_empty(tmp_path):
    link = tmp_path / "status.xyz"
    link.symlink_to("/proc/self/status")
    problem = refused(link, r"is a pseudo-file of the operating system \(/proc/\S+/status: its size is not known",
                      blocks=False)
    assert "empty" not in problem
    (tmp_path / "e.xyz").write_bytes(b"")
    refused(tmp_path / "e.xyz", r"file is empty \(0 bytes\)", blocks=False)


def test_a_name_too_long_for_the_file_system(tmp_path):
    refused(tmp_path / ("n" * 300 + ".ply"), r"file name too long: a name in the path is 304 bytes long, more "
                                             r"than the 255", blocks=False)


def test_unicode_names_are_read(tmp_path):
    path = tmp_path / "mât_塔_🗼.ply"
    write_ply(path, XYZ)
    np.testing.assert_array_equal(read_cloud(path).global_xyz(), XYZ)


# ------------------------------------------------------------------- text ----

def _text(path, lines, bom=False):
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + ("\n".join(lines) + "\n").encode())
    return path


def _same(path, xyz=XYZ):
    whole = read_cloud(path)
    np.testing.assert_allclose(whole.global_xyz(), xyz, rtol=0, atol=1e-12)
    blocks = StreamedCloud.open(path, chunk_points=97)
    assert blocks.n_points == len(xyz)
    np.testing.assert_array_equal(blocks.sample(sizes=(len(xyz),)).global_xyz(), whole.global_xyz())


def test_csv_with_a_bom_and_columns_x_z_y_keeps_y_and_z(tmp_path):
    path = _text(tmp_path / "b.csv", ["x,z,y"] + [f"{a!r},{c!r},{b!r}" for a, b, c in XYZ], bom=True)
    _same(path)  # the BOM made 'x' unknown: the columns were read in file order, y and z swapped


def test_xyz_with_a_bom_keeps_its_first_point(tmp_path):
    _same(_text(tmp_path / "b.xyz", [" ".join(map(repr, p)) for p in XYZ], bom=True))


def test_inline_comments_are_not_a_header(tmp_path):
    _same(_text(tmp_path / "c.xyz", [" ".join(map(repr, p)) + f"  # point {k}" for k, p in enumerate(XYZ)]))
    _same(_text(tmp_path / "c.txt", [" ".join(map(repr, p)) + " // scan 2" for p in XYZ]))


@pytest.mark.parametrize("count, pattern", [
    (700, r"line 1 declares 700 points but the file holds 600: it is cut short, or the count is wrong"),
    (500, r"line 1 declares 500 points but the file holds 600 \(several scans in one file, or a wrong count\)"),
], ids=["more", "fewer"])
def test_pts_count_line_against_the_rows(tmp_path, count, pattern):
    refused(_text(tmp_path / "p.pts", [str(count)] + [" ".join(map(repr, p)) for p in XYZ]), pattern)
    _same(_text(tmp_path / "ok.pts", [str(len(XYZ))] + [" ".join(map(repr, p)) for p in XYZ]))


def test_header_with_axis_words_and_one_missing_axis(tmp_path):
    _same(_text(tmp_path / "e.csv", ["Easting,Northing,Height"] + [",".join(map(repr, p)) for p in XYZ]))
    refused(_text(tmp_path / "m.csv", ["x,y,intensity"] + [",".join(map(repr, p)) for p in XYZ]),
            r"the header line names no z column \(it has: x, y, intensity\)")


# -------------------------------------------------------------------- PLY ----

def test_ascii_ply_with_ragged_lines_that_add_up_is_refused(tmp_path):
    head = (f"ply\nformat ascii 1.0\nelement vertex {len(XYZ)}\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n")
    flat = [f"{v:.4f}" for v in XYZ.reshape(-1)]
    rows, i, k = [], 0, 0
    while i < len(flat):  # 2 then 4 values a line: the line count and the total both match the header
        w = 2 if k % 2 == 0 else 4
        rows.append(" ".join(flat[i:i + w]))
        i, k = i + w, k + 1
    path = tmp_path / "r.ply"
    path.write_text(head + "\n".join(rows) + "\n")
    refused(path, r"vertex line 1 \(file line 8\) has 2 values, the header declares 3 properties", blocks=False)


def test_a_comment_mentioning_end_header_is_a_comment(tmp_path):
    path = tmp_path / "c.ply"
    write_ply(path, XYZ)
    data = path.read_bytes().replace(b"format binary_little_endian 1.0\n",
                                     b"format binary_little_endian 1.0\ncomment the next line says end_header\n", 1)
    path.write_bytes(data)
    _same(path)


def test_big_endian_binary_ply(tmp_path):
    rows = XYZ.astype(">f8")
    head = (f"ply\nformat binary_big_endian 1.0\nelement vertex {len(XYZ)}\nproperty double x\nproperty double y\n"
            "property double z\nend_header\n").encode()
    (tmp_path / "be.ply").write_bytes(head + rows.tobytes())
    _same(tmp_path / "be.ply")


def _float_class_ply(path, codes):
    head = (f"ply\nformat ascii 1.0\nelement vertex {len(XYZ)}\nproperty double x\nproperty double y\n"
            "property double z\nproperty float classification\nend_header\n")
    path.write_text(head + "".join(f"{a!r} {b!r} {c!r} {k}\n" for (a, b, c), k in zip(XYZ, codes)))
    return path


def test_a_float_classification_that_is_no_class_code(tmp_path):
    path = _float_class_ply(tmp_path / "f.ply", [271 if i % 2 else 15 for i in range(len(XYZ))])
    problem = refused(path, r"a class filter \(15\) was given but its 'classification' values are not class codes "
                            r"0-255 \(e.g. 271\)", blocks=False, classes=[15])  # 271 wrapped to 15: all were kept
    cloud = read_cloud(path)
    assert cloud.classification is None and len(cloud) == len(XYZ)
    assert any("classification is left out" in w for w in cloud.warnings), (cloud.warnings, problem)
    good = read_cloud(_float_class_ply(tmp_path / "g.ply", [2.0 if i % 3 else 15.0 for i in range(len(XYZ))]),
                      classes=[15])
    assert len(good) == len(XYZ[::3])


# -------------------------------------------------------------------- NPY ----

def test_float16_npy_says_its_real_rounding(tmp_path):
    path = tmp_path / "h.npy"
    np.save(path, XYZ.astype(np.float16))
    cloud = read_cloud(path)
    np.testing.assert_array_equal(cloud.global_xyz(), XYZ.astype(np.float16).astype(np.float64))
    assert any("16-bit floats: at 9 m they are rounded to 8 mm steps" in w for w in cloud.warnings), cloud.warnings
    assert StreamedCloud.open(path, chunk_points=97).warnings == cloud.warnings


def test_a_transposed_npy_is_said_to_be_transposed(tmp_path):
    np.save(tmp_path / "t.npy", XYZ.T.copy())
    problem = refused(tmp_path / "t.npy", r"\.npy array is 3 x 600: one point per column, it looks transposed")
    assert "only 3 points" not in problem


# ----------------------------------------------------------------- output ----

def test_a_long_cloud_name_runs_and_its_outputs_fit_the_file_system(tmp_path, monkeypatch):
    from towerskel.core.cli import main

    path = tmp_path / ("L" * 246 + ".ply")  # 250 bytes: <name>_towerskel and <name>_lattice.dxf would not fit
    write_ply(path, XYZ)
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(path), "-r", "0.1", "-t", "1", "-q", "--formats", "txt", "--no-plots"]) == 0
    out = [p for p in tmp_path.rglob("*_lattice.txt")]
    assert len(out) == 1 and len(out[0].name.encode()) <= 255 and len(out[0].parent.name.encode()) <= 255
    assert "~" in out[0].name  # cut, with the hash of the whole name


# --------------------------------------------------------------- lattices ----

FRAME = np.array([[0, 0, 0], [0, 0, 10], [2, 0, 10], [2, 0, 0]], dtype=np.float64)
BARS = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2)]


def _lattice_refused(read, path, pattern) -> str:
    with pytest.raises(InputFileError) as info:
        read(path)
    assert "\n" not in str(info.value) and str(info.value).startswith(os.fspath(path)), str(info.value)
    assert re.search(pattern, info.value.problem), info.value.problem
    return info.value.problem


def _frame_ok(lat, offset=(0.0, 0.0, 0.0)):
    g = lat.nodes + lat.offset
    assert lat.n_nodes == 4 and lat.n_edges == 5
    np.testing.assert_allclose(np.sort(g, axis=0), np.sort(FRAME + offset, axis=0), atol=1e-9)


def test_a_lattice_text_file_with_a_bom_is_read(tmp_path):
    from towerskel.core.export.text_format import read_lattice_text, write_lattice_text
    from towerskel.core.lattice import Lattice

    path = write_lattice_text(Lattice(nodes=FRAME, edges=np.array(BARS)), tmp_path / "l.txt")
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())  # Notepad's UTF-8: 'not a TowerSkel lattice' before
    _frame_ok(read_lattice_text(path))


def _dxf(path, units, scale, extra=()):
    import ezdxf

    doc = ezdxf.new("R2010")
    doc.units = units
    msp = doc.modelspace()
    for a, b in BARS:
        msp.add_line(FRAME[a] * scale, FRAME[b] * scale, dxfattribs={"layer": "BEAMS_LEG"})
    for a, b in extra:
        msp.add_line(a, b)
    doc.saveas(path)
    return path


@pytest.mark.parametrize("code, scale, name", [(4, 1000.0, "millimetres"), (2, 1 / 0.3048, "feet"),
                                               (21, 3937 / 1200, "US survey feet")], ids=["mm", "ft", "us-ft"])
def test_a_dxf_in_millimetres_or_feet_is_scaled_to_metres(tmp_path, code, scale, name):
    from towerskel.core.export.dxf import read_dxf

    lat = read_dxf(_dxf(tmp_path / "u.dxf", code, scale))
    _frame_ok(lat)
    assert lat.edge_class == ["leg"] * 5
    assert any(f"the drawing is in {name} ($INSUNITS = {code}): coordinates scaled to metres" in w
               for w in lat.meta["warnings"]), lat.meta


def test_zero_length_and_repeated_dxf_lines_are_dropped_with_a_note(tmp_path):
    from towerskel.core.export.dxf import read_dxf

    extra = [(FRAME[0], FRAME[1]), (FRAME[1], FRAME[0]), ((1, 1, 1), (1, 1, 1)), ((5, 5, 5), (5, 5, 5))]
    lat = read_dxf(_dxf(tmp_path / "d.dxf", 6, 1.0, extra))
    _frame_ok(lat)  # 9 LINEs: 5 beams, 4 nodes (the two dots leave no node behind)
    notes = " | ".join(lat.meta["warnings"])
    assert "2 zero-length LINEs (both ends within 1e-06 m) dropped" in notes
    assert "2 LINEs repeating another (the same two nodes and path) dropped" in notes


def test_beams_between_the_same_nodes_along_different_paths_are_kept(tmp_path):
    from towerskel.core.export.dxf import read_dxf, write_dxf
    from towerskel.core.lattice import Lattice

    bow = np.array([[0, 0, 0], [0.5, 0, 5], [0, 0, 10]], dtype=np.float64)
    lat = Lattice(nodes=FRAME[:2], edges=np.array([[0, 1], [0, 1]]), edge_paths=[FRAME[:2], bow])
    back = read_dxf(write_dxf(lat, tmp_path / "two.dxf"))
    assert back.n_edges == 2 and not back.meta.get("warnings")


@pytest.mark.parametrize("command", ["convert", "clean"])
def test_a_dxf_coordinate_of_1e300_is_refused_in_convert_and_clean(tmp_path, capsys, command):
    from towerskel.core.cli import main

    path = _dxf(tmp_path / "far.dxf", 6, 1.0, [((0, 0, 0), (1e300, 0, 10))])  # the KD-tree overflowed
    argv = (["convert", path, tmp_path / "far.txt"] if command == "convert"
            else ["clean", "--raw", path, "-r", "0.1", "-o", tmp_path / "o", "-q"])
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == (f"error: {path}: a LINE end lies at [1e+300, 0.0, 10.0]: not a finite coordinate within "
                       "±1e+08 m (1 such; a damaged file or wrong units)"), err


def _ifc(path, schema="IFC4", prefix=None, scale=1.0, georef=None):
    """A hand-made IFC of the frame (members with an Axis polyline only): the project's length unit
    ``prefix`` METRE, coordinates times ``scale``; ``georef``: (Scale attribute, MapUnit metre?, Eastings
    factor) of an IfcMapConversion to EPSG:28992 at 155000 463000 10 (in the map unit)."""
    import ifcopenshell
    import ifcopenshell.guid

    f = ifcopenshell.file(schema=schema)
    owner = None
    if schema == "IFC2X3":  # owner history is mandatory there
        org = f.createIfcOrganization(Name="t")
        app = f.createIfcApplication(org, "1", "t", "t")
        owner = f.createIfcOwnerHistory(f.createIfcPersonAndOrganization(f.createIfcPerson(), org), app, None,
                                        "ADDED", None, None, None, 0)
    units = f.createIfcUnitAssignment([f.createIfcSIUnit(None, "LENGTHUNIT", prefix, "METRE")])
    origin = f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, 0.0)))
    ctx = f.createIfcGeometricRepresentationContext(None, "Model", 3, 1e-5, origin, None)
    f.createIfcProject(ifcopenshell.guid.new(), owner, "p", None, None, None, None, [ctx], units)
    for a, b in BARS:
        place = f.createIfcLocalPlacement(None, f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, 0.0))))
        line = f.createIfcPolyline([f.createIfcCartesianPoint(tuple(FRAME[a] * scale)),
                                    f.createIfcCartesianPoint(tuple(FRAME[b] * scale))])
        shape = f.createIfcProductDefinitionShape(None, None, [f.createIfcShapeRepresentation(ctx, "Axis", "Curve3D",
                                                                                               [line])])
        f.createIfcMember(ifcopenshell.guid.new(), owner, "m", None, "leg", place, shape, None)
    if georef is not None:
        scale_attr, map_metre, en = georef
        unit = f.createIfcSIUnit(None, "LENGTHUNIT", None, "METRE") if map_metre else None
        crs = f.createIfcProjectedCRS("EPSG:28992", None, None, None, None, None, unit)
        f.createIfcMapConversion(ctx, crs, 155000.0 * en, 463000.0 * en, 10.0 * en, 1.0, 0.0, scale_attr)
    f.write(str(path))
    return path


@pytest.mark.parametrize("georef", [None, (0.001, True, 1.0), (None, True, 1.0), (None, False, 1000.0)],
                         ids=["no-georef", "scale-0.001-to-metres", "no-scale-to-metres", "map-in-mm"])
def test_an_ifc_in_millimetres_is_read_in_metres(tmp_path, georef):
    from towerskel.core.export.ifc import read_ifc

    lat = read_ifc(_ifc(tmp_path / "mm.ifc", prefix="MILLI", scale=1000.0, georef=georef))
    _frame_ok(lat, (0.0, 0.0, 0.0) if georef is None else (155000.0, 463000.0, 10.0))
    assert lat.edge_class == ["leg"] * 5


def test_an_ifc_cut_short_is_refused(tmp_path):
    from towerskel.core.export.ifc import read_ifc

    path = _ifc(tmp_path / "half.ifc")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])  # IfcOpenShell read the members before the cut
    _lattice_refused(read_ifc, path, r"the file is cut short: it does not end with END-ISO-10303-21;")


def test_an_ifc2x3_file_is_read_by_convert(tmp_path, capsys):
    from towerskel.core.cli import main

    path = _ifc(tmp_path / "x3.ifc", schema="IFC2X3")  # 'IfcMapConversion' is not in that schema: a traceback
    assert main(["convert", str(path), str(tmp_path / "x3.txt")]) == 0
    from towerskel.core.export.text_format import read_lattice_text

    _frame_ok(read_lattice_text(tmp_path / "x3.txt"))


@pytest.mark.parametrize("ext", [".txt", ".dxf", ".ifc"])
def test_a_fifo_given_as_a_lattice_is_refused_before_it_is_opened(tmp_path, ext):
    from towerskel.core.cli.cmd_convert import read_lattice

    fifo = tmp_path / f"lattice{ext}"
    os.mkfifo(fifo)
    _lattice_refused(read_lattice, fifo, r"is a named pipe \(FIFO\), not a regular file")


def test_a_pile_of_duplicated_points_beside_a_tower_keeps_the_automatic_parameters_bounded(tmp_path):
    """60 k copies of one point beside 200 others pass the extent check; the members' neighbourhoods then
    held 10^8 indices (7 GB, then a TypeError from scipy's threads): now the crowded ones are left out."""
    xyz = np.vstack([np.tile([[1.0, 2.0, 3.0]], (60_000, 1)), RNG.uniform(0, 5, (200, 3))])
    np.save(tmp_path / "pile.npy", xyz)
    code = ("import resource, sys\nresource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))\n"
            "from towerskel.core.cli import main\nsys.exit(main(sys.argv[1:]))\n")
    done = subprocess.run([sys.executable, "-c", code, "run", str(tmp_path / "pile.npy"), "-o", str(tmp_path / "o"),
                           "-q", "--formats", "txt", "--no-plots"], capture_output=True, text=True, timeout=300)
    assert done.returncode in (0, 2) and "Traceback" not in done.stderr, done.stderr[-800:]
    from towerskel.core.autoparams import MAX_NEIGHBOURS, _bounded_queries
    from scipy.spatial import cKDTree

    tree = cKDTree(xyz)
    kept = _bounded_queries(tree, xyz[::20], 0.15)
    assert 0 < len(kept) < len(xyz[::20])
    assert tree.query_ball_point(kept, 0.15, return_length=True).sum() <= MAX_NEIGHBOURS
    spread = xyz[60_000:]
    assert len(_bounded_queries(cKDTree(spread), spread, 0.15)) == len(spread)  # an ordinary cloud: all kept
