"""PLY reader and writer: encodings, scalar types, property order, skipped elements, precision."""

import numpy as np
import pytest

from towerskel.core.errors import InputFileError
from towerskel.core.io import read_cloud, write_ply
from towerskel.core.io.ply import SCALAR_TYPES

PLY_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint",
             "f4": "float", "f8": "double"}


def make_ply(path, fmt, vertex_fields, vertex_rows, before=(), after=(), comments=("comment hello",),
             newline="\n"):
    """Write a PLY by hand. ``vertex_fields``: [(name, 'f4'), ...]; rows: structured array or list of tuples.

    ``before``/``after``: extra elements, each (name, rows) where rows is a list of index lists
    written as ``property list uchar int vertex_indices`` (faces).
    """
    order = {"binary_little_endian": "<", "binary_big_endian": ">", "ascii": "<"}[fmt]
    head = ["ply", f"format {fmt} 1.0", *comments]

    def face_header(name, rows):
        return [f"element {name} {len(rows)}", "property list uchar int vertex_indices"]

    for name, rows in before:
        head += face_header(name, rows)
    head.append(f"element vertex {len(vertex_rows)}")
    head += [f"property {PLY_NAMES[t]} {n}" for n, t in vertex_fields]
    for name, rows in after:
        head += face_header(name, rows)
    head.append("end_header")
    data = newline.join(head).encode() + newline.encode()
    dt = np.dtype([(n, order + t) for n, t in vertex_fields])
    verts = np.array([tuple(r) for r in vertex_rows], dtype=dt)

    def faces_bytes(rows):
        if fmt == "ascii":
            return "".join(f"{len(r)} " + " ".join(map(str, r)) + newline for r in rows).encode()
        out = b""
        for r in rows:
            out += np.array([len(r)], "u1").tobytes() + np.array(r, order + "i4").tobytes()
        return out

    for _, rows in before:
        data += faces_bytes(rows)
    if fmt == "ascii":
        data += "".join(" ".join(repr(v.item()) for v in row) + newline for row in verts).encode()
    else:
        data += verts.tobytes()
    for _, rows in after:
        data += faces_bytes(rows)
    path.write_bytes(data)
    return path


def grid_points(n=12, scale=1.0):
    i = np.arange(n)
    return np.stack([i * 1.0, (i % 4) * 2.0, (i % 3) * 3.0], axis=1) * scale


ENCODINGS = ["ascii", "binary_little_endian", "binary_big_endian"]


@pytest.mark.parametrize("fmt", ENCODINGS)
@pytest.mark.parametrize("ctype", ["f4", "f8", "i4", "i2", "u2", "u1", "i1", "u4"])
def test_every_scalar_type_and_encoding(tmp_path, fmt, ctype):
    pts = grid_points()
    rows = [tuple(np.array(p).astype(ctype)) for p in pts]
    path = make_ply(tmp_path / "c.ply", fmt, [("x", ctype), ("y", ctype), ("z", ctype)], rows)
    cloud = read_cloud(path)
    assert cloud.xyz.dtype == np.float64
    np.testing.assert_array_equal(cloud.global_xyz(), pts)
    assert cloud.colors is None and cloud.dropped_nonfinite == 0


def test_all_ply_type_names_map_to_numpy():
    for name, code in SCALAR_TYPES.items():
        assert np.dtype(code).kind in "iuf", name


@pytest.mark.parametrize("fmt", ENCODINGS)
def test_extra_properties_in_any_order(tmp_path, fmt):
    pts = grid_points()
    fields = [("nx", "f4"), ("blue", "u1"), ("z", "f8"), ("scalar_intensity", "f4"), ("x", "f8"),
              ("red", "u1"), ("alpha", "u1"), ("y", "f8"), ("green", "u1"), ("nz", "f4")]
    rows = []
    for k, p in enumerate(pts):
        rows.append((0.5, 30 + k, p[2], 100.0 + k, p[0], 10 + k, 255, p[1], 20 + k, -1.0))
    cloud = read_cloud(make_ply(tmp_path / "c.ply", fmt, fields, rows))
    np.testing.assert_array_equal(cloud.global_xyz(), pts)
    k = np.arange(len(pts))
    np.testing.assert_array_equal(cloud.colors, np.stack([10 + k, 20 + k, 30 + k], 1))
    assert cloud.colors.dtype == np.uint8
    np.testing.assert_allclose(cloud.intensity, 100.0 + k)


@pytest.mark.parametrize("fmt", ENCODINGS)
@pytest.mark.parametrize("where", ["before", "after", "both"])
def test_faces_are_skipped_before_and_after_vertices(tmp_path, fmt, where):
    pts = grid_points()
    faces = [[0, 1, 2], [2, 3, 4, 5], [5, 6, 7], [1, 2, 3, 4, 5, 6]]  # variable-length lists
    tris = [[0, 1, 2], [3, 4, 5]]  # constant-length lists (the vectorized path)
    before = [("face", faces)] if where in ("before", "both") else []
    after = [("face", tris)] if where == "after" else ([("edge", faces)] if where == "both" else [])
    path = make_ply(tmp_path / "c.ply", fmt, [("x", "f4"), ("y", "f4"), ("z", "f4")], pts,
                    before=before, after=after)
    np.testing.assert_array_equal(read_cloud(path).global_xyz(), pts)


def test_comments_obj_info_and_crlf_header(tmp_path):
    pts = grid_points()
    path = make_ply(tmp_path / "c.ply", "ascii", [("x", "f8"), ("y", "f8"), ("z", "f8")], pts,
                    comments=("comment made by hand", "obj_info scanner 1", "comment"), newline="\r\n")
    np.testing.assert_array_equal(read_cloud(path).global_xyz(), pts)


def test_binary_crlf_after_end_header(tmp_path):
    pts = grid_points()
    path = make_ply(tmp_path / "c.ply", "binary_little_endian", [("x", "f4"), ("y", "f4"), ("z", "f4")], pts,
                    newline="\r\n")
    np.testing.assert_array_equal(read_cloud(path).global_xyz(), pts)


def test_sixteen_bit_and_float_colours_are_scaled_to_8_bit(tmp_path):
    pts = grid_points(4)
    rows = [(*p, 65535, 32768, 0) for p in pts]
    c = read_cloud(make_ply(tmp_path / "a.ply", "binary_little_endian",
                            [("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "u2"), ("green", "u2"), ("blue", "u2")],
                            rows), min_points=1)
    assert c.colors.tolist() == [[255, 128, 0]] * 4
    rows = [(*p, 1.0, 0.5, 0.0) for p in pts]
    c = read_cloud(make_ply(tmp_path / "b.ply", "binary_little_endian",
                            [("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "f4"), ("green", "f4"), ("blue", "f4")],
                            rows), min_points=1)
    assert c.colors.tolist() == [[255, 128, 0]] * 4


def test_classification_property_allows_class_filter(tmp_path):
    pts = grid_points(12)
    rows = [(*p, 15 if k % 2 else 2) for k, p in enumerate(pts)]
    path = make_ply(tmp_path / "c.ply", "binary_little_endian",
                    [("x", "f8"), ("y", "f8"), ("z", "f8"), ("scalar_classification", "u1")], rows)
    c = read_cloud(path, classes=[15])
    np.testing.assert_array_equal(c.global_xyz(), pts[1::2])
    assert set(c.classification.tolist()) == {15}


@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("double", [True, False])
def test_write_read_round_trip(tmp_path, binary, double):
    rng = np.random.default_rng(1)
    pts = rng.random((500, 3)) * [4.0, 3.5, 35.0]
    colors = rng.integers(0, 256, (500, 3), dtype=np.uint8)
    path = tmp_path / "w.ply"
    write_ply(path, pts, colors=colors, binary=binary, double=double)
    head = path.read_bytes()[:200]
    assert (b"binary_little_endian" in head) == binary
    assert (b"property double x" in head) == double
    c = read_cloud(path)
    want = pts if double else pts.astype(np.float32).astype(np.float64)
    np.testing.assert_array_equal(c.global_xyz(), want)
    np.testing.assert_array_equal(c.colors, colors)


def test_georeferenced_millimetres_survive_write_and_read(tmp_path):
    pts = np.array([[229123.4567, 579456.7891, 12.3456],
                    [229130.0001, 579460.0009, 49.9999],
                    [229125.1234, 579458.5678, 30.0],
                    [229127.9999, 579457.0001, 0.0001],
                    [229124.5, 579459.25, 22.125]])
    path = tmp_path / "geo.ply"
    write_ply(path, pts)
    c = read_cloud(path)
    np.testing.assert_array_equal(c.offset, [229123.0, 579456.0, 0.0])
    assert np.abs(c.xyz).max() < 100  # local coordinates are small (safe for float32 viewers)
    np.testing.assert_array_equal(c.xyz + c.offset, pts)  # exact, not just close
    assert c.global_xyz()[0, 0] == 229123.4567
    # a cloud written back keeps the real-world coordinates
    write_ply(tmp_path / "again.ply", c)
    np.testing.assert_array_equal(read_cloud(tmp_path / "again.ply").global_xyz(), pts)


def test_write_ply_of_a_cloud_writes_its_colors_and_intensity(tmp_path):
    pts = grid_points(6)
    from towerskel.core.cloud import PointCloud

    cloud = PointCloud.from_global(pts, colors=np.full((6, 3), 7, np.uint8), intensity=np.arange(6.0))
    write_ply(tmp_path / "c.ply", cloud)
    back = read_cloud(tmp_path / "c.ply")
    assert back.colors.tolist() == [[7, 7, 7]] * 6
    np.testing.assert_array_equal(back.intensity, np.arange(6.0))


def test_write_ply_refuses_bad_shapes(tmp_path):
    with pytest.raises(InputFileError, match="shape"):
        write_ply(tmp_path / "x.ply", np.zeros((4, 2)))
    with pytest.raises(InputFileError, match="colors"):
        write_ply(tmp_path / "x.ply", np.zeros((4, 3)), colors=np.zeros((3, 3), np.uint8))


def test_large_binary_file_is_read_vectorized(tmp_path):
    # 300k points: a per-point Python loop would take seconds; the structured read takes milliseconds.
    # (The speed target itself is measured in scripts, not asserted here.)
    rng = np.random.default_rng(2)
    pts = rng.random((300_000, 3)) * 30.0
    write_ply(tmp_path / "big.ply", pts, colors=np.zeros((300_000, 3), np.uint8), double=False)
    c = read_cloud(tmp_path / "big.ply")
    assert len(c) == 300_000
    np.testing.assert_array_equal(c.xyz, pts.astype(np.float32).astype(np.float64))


def test_write_ply_interrupted_leaves_the_earlier_file_and_no_part(tmp_path, monkeypatch):
    import towerskel.core.io.ply_write as pw
    from towerskel.core.io import read_cloud, write_ply

    path = tmp_path / "c.ply"
    write_ply(path, np.zeros((5, 3)), binary=False)
    before = path.read_bytes()

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(pw.np, "savetxt", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_ply(path, np.ones((5, 3)), binary=False)
    assert path.read_bytes() == before and not list(tmp_path.glob("*.part"))
    monkeypatch.undo()
    pts = np.arange(15.0).reshape(5, 3)
    write_ply(path, pts)
    assert np.array_equal(read_cloud(path).global_xyz(), pts)


def test_float32_coordinates_far_from_the_origin_are_flagged(tmp_path, capsys):
    # a float PLY at georeferenced coordinates has lost its millimetres in the file: say so, and how much
    from towerskel.core.cli import main

    rng = np.random.default_rng(0)
    local = rng.uniform(0, 3, (500, 3))
    far = local + [512_345.0, 5_412_345.0, 100.0]
    write_ply(tmp_path / "far32.ply", far, binary=True, double=False)
    write_ply(tmp_path / "far32a.ply", far, binary=False, double=False)
    np.save(tmp_path / "far32.npy", far.astype(np.float32))
    for name in ("far32.ply", "far32a.ply", "far32.npy"):
        c = read_cloud(tmp_path / name)
        assert len(c.warnings) == 1 and "32-bit" in c.warnings[0] and "500 mm" in c.warnings[0], (name, c.warnings)
    for name, xyz, double in (("near32.ply", local, False), ("far64.ply", far, True)):
        write_ply(tmp_path / name, xyz, double=double)
        assert read_cloud(tmp_path / name).warnings == []
    assert read_cloud(tmp_path / "far32.ply").subset(np.arange(10)).warnings  # carried along
    assert main(["stats", str(tmp_path / "far32.ply"), "-r", "0.5"]) == 0
    assert "warning: " in capsys.readouterr().err
