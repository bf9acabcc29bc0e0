"""Every bad input is one InputFileError line naming the file and the problem."""

import os

import laspy
import numpy as np
import pycolmap
import pytest

from towerskel.core.errors import InputFileError, TowerSkelError
from towerskel.core.io import MIN_POINTS, read_cloud, write_ply

PTS = np.random.default_rng(0).random((20, 3)) * 10


def expect_error(path, pattern, **kw):
    """read_cloud must raise one InputFileError line that names the file and matches ``pattern``."""
    with pytest.raises(InputFileError) as info:
        read_cloud(path, **kw)
    err = info.value
    text = str(err)
    assert "\n" not in text, text
    assert os.fspath(path) in text and err.path.startswith(os.fspath(path))  # the file, or one inside the folder
    assert isinstance(err, TowerSkelError)
    assert err.__cause__ is None or isinstance(err.__cause__, InputFileError)  # no numpy chain shown
    import re

    assert re.search(pattern, err.problem), err.problem
    return err.problem


@pytest.fixture
def good_ply(tmp_path):
    path = tmp_path / "good.ply"
    write_ply(path, PTS)
    return path


def _split_header(path):
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    return data, end


# ------------------------------------------------------------ any format ----

def test_missing_file(tmp_path):
    expect_error(tmp_path / "nope.ply", "file not found")


def test_unknown_extension_lists_supported(tmp_path):
    (tmp_path / "cloud.e57").write_bytes(b"x")
    msg = expect_error(tmp_path / "cloud.e57", r"unknown file type '\.e57'")
    for ext in (".ply", ".las", ".laz", ".xyz", ".csv", ".npy", "COLMAP"):
        assert ext in msg
    (tmp_path / "noext").write_bytes(b"x")
    expect_error(tmp_path / "noext", r"unknown file type '\(none\)'")


@pytest.mark.parametrize("ext", [".ply", ".las", ".laz", ".xyz", ".csv", ".npy"])
def test_empty_file(tmp_path, ext):
    (tmp_path / f"e{ext}").write_bytes(b"")
    expect_error(tmp_path / f"e{ext}", r"empty \(0 bytes\)")


def test_nan_and_inf_points_are_dropped_and_counted(tmp_path):
    pts = PTS.copy()
    pts[3] = np.nan
    pts[5, 1] = np.inf
    pts[7, 2] = -np.inf
    write_ply(tmp_path / "n.ply", pts, colors=np.arange(60, dtype=np.uint8).reshape(20, 3))
    c = read_cloud(tmp_path / "n.ply")
    assert len(c) == 17 and c.dropped_nonfinite == 3
    keep = np.ones(20, bool)
    keep[[3, 5, 7]] = False
    np.testing.assert_array_equal(c.global_xyz(), pts[keep])
    np.testing.assert_array_equal(c.colors, np.arange(60).reshape(20, 3)[keep])  # attributes stay aligned
    np.save(tmp_path / "n.npy", pts)
    assert read_cloud(tmp_path / "n.npy").dropped_nonfinite == 3
    (tmp_path / "n.xyz").write_text("".join(f"{a} {b} {c}\n" for a, b, c in pts))
    assert read_cloud(tmp_path / "n.xyz").dropped_nonfinite == 3


def test_all_nonfinite_is_refused(tmp_path):
    write_ply(tmp_path / "n.ply", np.full((10, 3), np.nan))
    expect_error(tmp_path / "n.ply", "all 10 points have NaN or infinite coordinates")


def test_too_few_points(tmp_path):
    write_ply(tmp_path / "f.ply", PTS[: MIN_POINTS - 1])
    expect_error(tmp_path / "f.ply", rf"only {MIN_POINTS - 1} points; at least {MIN_POINTS} are needed")
    pts = PTS[: MIN_POINTS + 1].copy()
    pts[:2] = np.nan
    write_ply(tmp_path / "g.ply", pts)
    expect_error(tmp_path / "g.ply", r"2 NaN/inf points dropped")
    assert len(read_cloud(tmp_path / "f.ply", min_points=1)) == MIN_POINTS - 1


def test_zero_points(tmp_path):
    write_ply(tmp_path / "z.ply", PTS[:0])
    expect_error(tmp_path / "z.ply", "no points")


# ------------------------------------------------------------------- PLY ----

def test_ply_truncated_binary(good_ply):
    data, end = _split_header(good_ply)
    good_ply.write_bytes(data[: end + 100])
    expect_error(good_ply, r"truncated PLY: the header declares 20 vertices \(480 bytes\) but only 100 bytes "
                           r"follow \(4 complete vertices\)")


def test_ply_header_only(good_ply):
    data, end = _split_header(good_ply)
    good_ply.write_bytes(data[:end])
    expect_error(good_ply, "truncated PLY.*only 0 bytes follow")


@pytest.mark.parametrize("binary", [True, False])
def test_ply_header_lies_about_count(tmp_path, binary):
    path = tmp_path / "lie.ply"
    write_ply(path, PTS, binary=binary)
    data = path.read_bytes()
    path.write_bytes(data.replace(b"element vertex 20", b"element vertex 18"))
    expect_error(path, r"declares 18 vertices but the file holds 20.*understates")
    path.write_bytes(data.replace(b"element vertex 20", b"element vertex 25"))
    expect_error(path, r"declares 25 vertices.*(only 480 bytes follow|holds 20 data lines).*overstates")


def test_ply_lying_count_with_faces_after_vertices(tmp_path):
    head = "ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\nproperty float z\n" \
           "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
    rows = "".join(f"{i} {i} {i}\n" for i in range(6)) + "3 0 1 2\n3 3 4 5\n"
    (tmp_path / "f.ply").write_text(head.replace("vertex 6", "vertex 7") + rows)
    expect_error(tmp_path / "f.ply", r"declares 9 data lines \(7 vertex, 2 face\) but the file holds 8")


@pytest.mark.parametrize("change, pattern", [
    ((b"ply\n", b"plx\n"), "not a PLY file"),
    ((b"end_header\n", b"end_hdr\n"), "no 'end_header' line"),
    ((b"binary_little_endian", b"binary_middle_endian"), "unknown format on line 2"),
    ((b"format binary_little_endian 1.0\n", b""), "no 'format' line"),
    ((b"property double y", b"property quad y"), "bad property on line"),
    ((b"element vertex 20", b"element vertex twenty"), "bad element line"),
    ((b"comment written by TowerSkel", b"remark hello"), "unexpected line 3"),
    ((b"property double x", b"property double u"), r"no x, y, z properties \(it has: u, y, z\)"),
    ((b"element vertex", b"element point"), "no 'vertex' element"),
])
def test_ply_malformed_header(good_ply, change, pattern):
    good_ply.write_bytes(good_ply.read_bytes().replace(*change, 1))
    expect_error(good_ply, pattern)


def test_ply_ascii_non_numeric_and_short_rows(tmp_path):
    path = tmp_path / "a.ply"
    write_ply(path, PTS, binary=False)
    lines = path.read_text().split("\n")
    first_data = lines.index("end_header") + 1
    bad = list(lines)
    bad[first_data + 7] = "1.0 abc 2.0"
    path.write_text("\n".join(bad))
    expect_error(path, rf"non-numeric value 'abc' on vertex line 8 \(file line {first_data + 8}\)")
    bad = list(lines)
    bad[first_data + 2] = "1.0 2.0"
    path.write_text("\n".join(bad))
    expect_error(path, r"vertex line 3 .* has 2 values, the header declares 3 properties")


def test_ply_truncated_inside_faces(tmp_path):
    head = (b"ply\nformat binary_little_endian 1.0\nelement face 3\nproperty list uchar int vertex_indices\n"
            b"element vertex 6\nproperty float x\nproperty float y\nproperty float z\nend_header\n")
    face = np.array([3], "u1").tobytes() + np.array([0, 1, 2], "<i4").tobytes()
    (tmp_path / "t.ply").write_bytes(head + face * 2)
    expect_error(tmp_path / "t.ply", "truncated PLY.*'face'")


def test_class_filter_on_file_without_classes(good_ply):
    expect_error(good_ply, r"class filter \(15\) was given but the file has no classification", classes=[15])


# ------------------------------------------------------------------- LAS ----

def _las(path, n=50, classes=2):
    header = laspy.LasHeader(point_format=6, version="1.4")
    header.scales = [0.001] * 3
    las = laspy.LasData(header)
    las.x, las.y, las.z = (np.random.default_rng(1).random((3, n)) * 10)
    las.classification = np.full(n, classes, np.uint8)
    las.write(str(path))
    return path


def test_las_zero_points_after_class_filter_names_classes(tmp_path):
    path = _las(tmp_path / "c.las")
    expect_error(path, r"no points of class 15 \(classes in file: 2 \(50 pts\)\)", classes=[15])


def test_las_truncated_and_lying(tmp_path):
    path = _las(tmp_path / "t.las")
    with laspy.open(str(path)) as reader:
        rec = reader.header.point_format.size
    data = path.read_bytes()
    path.write_bytes(data[:-300])
    expect_error(path, r"truncated LAS: the header declares 50 points but the file holds only \d+")
    path.write_bytes(data + data[-2 * rec:])
    expect_error(path, "declares 50 points but the file holds 52: the header understates")


def test_laz_truncated(tmp_path):
    path = _las(tmp_path / "t.laz", n=5000)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    expect_error(path, "truncated LAZ")


@pytest.mark.parametrize("ext", [".las", ".laz"])
def test_las_garbage(tmp_path, ext):
    (tmp_path / f"g{ext}").write_bytes(b"hello, not a lidar file" * 10)
    expect_error(tmp_path / f"g{ext}", "not a valid LAS/LAZ file")


# ------------------------------------------------------------------ text ----

@pytest.mark.parametrize("text, pattern", [
    ("1 2 3\n4 5 6\n7 x 9\n1 1 1\n2 2 2\n", r"non-numeric value 'x' on line 3, column 2"),
    ("1,2,3\n4,5\n7,8,9\n1,1,1\n2,2,2\n", r"line 2 has 2 columns, 3 are needed"),
    ("# comment\nx y z\n", "has a header but no data lines"),
    ("# only a comment\n\n", "holds no data lines"),
    ("x;y;z\n1;2;3\n4;5;6\n7;8;nine\n1;1;1\n", r"non-numeric value 'nine' on line 4, column 3"),
    ("1,5;2,25;3\n4;5;6\n", "decimal commas"),
])
def test_text_bad_content(tmp_path, text, pattern):
    (tmp_path / "p.xyz").write_text(text)
    expect_error(tmp_path / "p.xyz", pattern)


def test_text_binary_content(tmp_path):
    (tmp_path / "p.txt").write_bytes(bytes(range(256)) * 4)
    expect_error(tmp_path / "p.txt", "binary data")


# ------------------------------------------------------------------- npy ----

def test_npy_bad(tmp_path):
    (tmp_path / "g.npy").write_bytes(b"\x93NUMPY garbage")
    expect_error(tmp_path / "g.npy", "not a valid .npy file")
    np.save(tmp_path / "w.npy", np.zeros((10, 2)))
    expect_error(tmp_path / "w.npy", r"N x 3 \(or wider\), got shape \(10, 2\)")
    np.save(tmp_path / "s.npy", np.array([["a", "b", "c"]] * 10))
    expect_error(tmp_path / "s.npy", "non-numeric dtype")
    np.save(tmp_path / "r.npy", np.zeros(10, dtype=[("a", "f8")]))
    expect_error(tmp_path / "r.npy", "no x, y, z fields")
    np.save(tmp_path / "t.npy", np.zeros((1000, 3)))
    data = (tmp_path / "t.npy").read_bytes()
    (tmp_path / "t.npy").write_bytes(data[:-100])
    expect_error(tmp_path / "t.npy", "not a valid .npy file")


# ---------------------------------------------------------------- COLMAP ----

def test_colmap_bad_folders(tmp_path):
    (tmp_path / "empty").mkdir()
    expect_error(tmp_path / "empty", "not a COLMAP model or workspace")
    model = tmp_path / "m"
    model.mkdir()
    (model / "points3D.txt").write_text("1 0 0 0 255 0 0 0.5\n")
    expect_error(model, r"incomplete COLMAP model: cameras.txt, images.txt missing")


def test_colmap_corrupt_points_file(tmp_path):
    opts = pycolmap.SyntheticDatasetOptions()
    opts.num_points3D = 20
    opts.num_rigs = 1
    opts.num_frames_per_rig = 2
    model = tmp_path / "m"
    model.mkdir()
    pycolmap.synthesize_dataset(opts).write_binary(str(model))
    data = (model / "points3D.bin").read_bytes()
    (model / "points3D.bin").write_bytes(data[: len(data) // 3])
    expect_error(model, r"truncated points3D.bin: it declares 20 points but ends (after|inside point) \d+")
    (model / "points3D.bin").write_bytes(data + data[-60:])
    expect_error(model, "points3D.bin declares 20 points but holds 60 more bytes")
    (model / "points3D.bin").write_bytes(data)
    (model / "cameras.bin").write_bytes(b"\x07" * 5)
    expect_error(model, "cannot read COLMAP model")


# ------------------------------------------------------ unexpected errors ----

def test_unexpected_library_errors_are_wrapped(good_ply, monkeypatch):
    import towerskel.core.io.ply as ply_module

    def explode(path):
        raise RuntimeError("deep inside\na C++ library")

    monkeypatch.setattr(ply_module, "read_ply", explode)
    msg = expect_error(good_ply, r"cannot read the file \(RuntimeError: deep inside a C\+\+ library\)")
    assert "\n" not in msg
