"""LAS/LAZ, text, .npy and COLMAP readers, the dispatcher, and the real AHN data."""

import shutil

import laspy
import numpy as np
import pycolmap
import pytest

from towerskel.core.errors import InputFileError
from towerskel.core.io import SUPPORTED_EXTENSIONS, read_cloud, write_ply
from towerskel.core.io.las import epsg_from_wkt

RD_WKT = (
    'COMPD_CS["Amersfoort / RD New + NAP height",PROJCS["Amersfoort / RD New",GEOGCS["Amersfoort",'
    'DATUM["Amersfoort",SPHEROID["Bessel 1841",6377397.155,299.1528128,AUTHORITY["EPSG","7004"]],'
    'AUTHORITY["EPSG","6289"]],PRIMEM["Greenwich",0,AUTHORITY["EPSG","8901"]],'
    'UNIT["degree",0.0174532925199433,AUTHORITY["EPSG","9122"]],AUTHORITY["EPSG","4289"]],'
    'PROJECTION["Oblique_Stereographic"],UNIT["metre",1,AUTHORITY["EPSG","9001"]],AUTHORITY["EPSG","28992"]],'
    'VERT_CS["NAP height",VERT_DATUM["Normaal Amsterdams Peil",2005,AUTHORITY["EPSG","5109"]],'
    'UNIT["metre",1,AUTHORITY["EPSG","9001"]],AUTHORITY["EPSG","5709"]],AUTHORITY["EPSG","7415"]]'
)


def georef_points(n=40, seed=0):
    rng = np.random.default_rng(seed)
    return np.round(rng.random((n, 3)) * [15.0, 6.0, 37.0] + [228903.0, 578611.0, 6.0], 3)


def write_las(path, pts, classes=None, rgb16=None, intensity=None, wkt=None, geokey=None, fmt=7):
    header = laspy.LasHeader(point_format=fmt, version="1.4")
    header.scales = [0.001, 0.001, 0.001]
    header.offsets = [227980.0, 577480.0, 0.0]
    if wkt:
        header.vlrs.append(laspy.vlrs.known.WktCoordinateSystemVlr(wkt))
    if geokey:
        vlr = laspy.vlrs.known.GeoKeyDirectoryVlr()
        vlr.geo_keys_header.key_directory_version = 1
        vlr.geo_keys_header.key_revision = 1
        vlr.geo_keys_header.number_of_keys = 1
        key = laspy.vlrs.known.GeoKeyEntryStruct()
        key.id, key.tiff_tag_location, key.count, key.value_offset = 3072, 0, 1, geokey
        vlr.geo_keys = [key]
        header.vlrs.append(vlr)
    las = laspy.LasData(header)
    las.x, las.y, las.z = pts[:, 0], pts[:, 1], pts[:, 2]
    if classes is not None:
        las.classification = classes
    if rgb16 is not None:
        las.red, las.green, las.blue = rgb16[:, 0], rgb16[:, 1], rgb16[:, 2]
    if intensity is not None:
        las.intensity = intensity
    las.write(str(path))
    return path


# ------------------------------------------------------------------ LAS/LAZ --

@pytest.mark.parametrize("ext", [".las", ".laz"])
def test_las_scaled_coordinates_attributes_and_crs(tmp_path, ext):
    pts = georef_points()
    cls = np.where(np.arange(len(pts)) % 4 == 0, 15, 2).astype(np.uint8)
    rgb = np.stack([np.full(len(pts), 65535), np.full(len(pts), 32768), np.arange(len(pts)) * 256], 1)
    path = write_las(tmp_path / f"t{ext}", pts, cls, rgb.astype(np.uint16), np.arange(len(pts)), wkt=RD_WKT)
    c = read_cloud(path)
    assert c.xyz.dtype == np.float64
    np.testing.assert_allclose(c.global_xyz(), pts, atol=1e-9)  # mm grid survives exactly
    assert c.offset[0] == 228903.0 and c.offset[1] == 578611.0
    assert c.crs == "EPSG:28992"
    np.testing.assert_array_equal(c.classification, cls)
    np.testing.assert_array_equal(c.intensity, np.arange(len(pts)))
    np.testing.assert_array_equal(c.colors[:, 0], 255)
    np.testing.assert_array_equal(c.colors[:, 1], 128)
    np.testing.assert_array_equal(c.colors[:, 2], np.arange(len(pts)))
    kept = read_cloud(path, classes=[15])
    assert len(kept) == 10 and set(kept.classification.tolist()) == {15}
    np.testing.assert_allclose(kept.global_xyz(), pts[::4], atol=1e-9)
    both = read_cloud(path, classes=(2, 15))
    assert len(both) == len(pts)


def test_las_crs_from_geotiff_keys_and_absent(tmp_path):
    pts = georef_points()
    assert read_cloud(write_las(tmp_path / "g.las", pts, geokey=28992)).crs == "EPSG:28992"
    assert read_cloud(write_las(tmp_path / "n.las", pts)).crs is None


@pytest.mark.parametrize("version, fmt", [("1.2", 3), ("1.2", 1), ("1.3", 3), ("1.4", 8)])
def test_las_older_versions_and_formats(tmp_path, version, fmt):
    pts = georef_points()
    header = laspy.LasHeader(point_format=fmt, version=version)
    header.scales = [0.001] * 3
    header.offsets = [228000.0, 578000.0, 0.0]
    las = laspy.LasData(header)
    las.x, las.y, las.z = pts.T
    las.classification = np.full(len(pts), 6, np.uint8)
    las.write(str(tmp_path / "old.las"))
    c = read_cloud(tmp_path / "old.las", classes=[6])
    np.testing.assert_allclose(c.global_xyz(), pts, atol=1e-9)
    assert (c.colors is not None) == (fmt in (3, 8))


def test_las_point_format_without_rgb(tmp_path):
    c = read_cloud(write_las(tmp_path / "p.las", georef_points(), fmt=6))
    assert c.colors is None and c.classification is not None


def test_epsg_from_wkt_variants():
    assert epsg_from_wkt(RD_WKT) == 28992
    assert epsg_from_wkt('GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563,'
                         'AUTHORITY["EPSG","7030"]]],AUTHORITY["EPSG","4326"]]') == 4326
    assert epsg_from_wkt('PROJCRS["ETRS89 / UTM 32N",BASEGEOGCRS["ETRS89",ID["EPSG",4258]],'
                         'CONVERSION["UTM",ID["EPSG",16032]],ID["EPSG",25832]]') == 25832
    assert epsg_from_wkt('LOCAL_CS["site"]') is None


# ------------------------------------------------------------------- text ----

PTS = np.array([[1.5, 2.25, 3.0], [4.0, 5.0, 6.125], [7.0, 8.0, 9.0], [-1.0, 0.5, 2.0],
                [10.0, 11.0, 12.0], [0.0, 0.0, 0.0]])


def write_text(path, lines):
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("sep", [" ", "\t", "  ", ",", ";", ", "])
@pytest.mark.parametrize("ext", [".xyz", ".txt", ".csv", ".pts"])
def test_text_separators(tmp_path, sep, ext):
    lines = [sep.join(repr(v) for v in p) for p in PTS]
    c = read_cloud(write_text(tmp_path / f"p{ext}", lines))
    np.testing.assert_array_equal(c.global_xyz(), PTS)


def test_text_extra_columns_ignored_and_header_detected(tmp_path):
    lines = ["X Y Z Nx Ny Nz"] + [" ".join(map(repr, p)) + " 0.1 0.2 0.3" for p in PTS]
    c = read_cloud(write_text(tmp_path / "p.xyz", lines))
    np.testing.assert_array_equal(c.global_xyz(), PTS)
    assert c.colors is None
    lines = [" ".join(map(repr, p)) + " 200 100 50" for p in PTS]  # no header: columns 4-6 not colours
    c = read_cloud(write_text(tmp_path / "q.xyz", lines))
    np.testing.assert_array_equal(c.global_xyz(), PTS)
    assert c.colors is None


def test_text_named_columns_in_any_order_with_rgb_and_intensity(tmp_path):
    lines = ["id,intensity,z,y,x,r,g,b"]
    lines += [f"{k},{10 * k},{p[2]!r},{p[1]!r},{p[0]!r},{k},{2 * k},255" for k, p in enumerate(PTS)]
    c = read_cloud(write_text(tmp_path / "p.csv", lines))
    np.testing.assert_array_equal(c.global_xyz(), PTS)
    k = np.arange(len(PTS))
    np.testing.assert_array_equal(c.colors, np.stack([k, 2 * k, np.full(len(k), 255)], 1))
    np.testing.assert_array_equal(c.intensity, 10.0 * k)


def test_text_cloudcompare_commented_header(tmp_path):
    lines = ["//X,Y,Z,R,G,B"] + [",".join(map(repr, p)) + ",10,20,30" for p in PTS]
    c = read_cloud(write_text(tmp_path / "cc.txt", lines))
    np.testing.assert_array_equal(c.global_xyz(), PTS)
    assert c.colors.tolist() == [[10, 20, 30]] * len(PTS)


def test_text_comments_count_line_and_blank_lines(tmp_path):
    lines = ["# exported by hand", "// another comment", str(len(PTS))]
    lines += [" ".join(map(repr, p)) for p in PTS[:3]] + [""] + [" ".join(map(repr, p)) for p in PTS[3:]]
    c = read_cloud(write_text(tmp_path / "p.txt", lines))
    np.testing.assert_array_equal(c.global_xyz(), PTS)


def test_text_georeferenced_precision(tmp_path):
    pts = np.array([[229123.4567, 579456.7891, 12.3456]] * 3 + [[229124.0001, 579457.0009, 13.0]] * 3)
    c = read_cloud(write_text(tmp_path / "g.xyz", [" ".join(map(repr, p)) for p in pts]))
    np.testing.assert_array_equal(c.xyz + c.offset, pts)
    np.testing.assert_array_equal(c.offset, [229123.0, 579456.0, 12.0])


# -------------------------------------------------------------------- npy ----

def test_npy_n_by_3_wider_and_structured(tmp_path):
    np.save(tmp_path / "a.npy", PTS)
    np.testing.assert_array_equal(read_cloud(tmp_path / "a.npy").global_xyz(), PTS)
    np.save(tmp_path / "b.npy", np.hstack([PTS, np.ones((len(PTS), 2))]).astype(np.float32))
    np.testing.assert_array_equal(read_cloud(tmp_path / "b.npy").global_xyz(), PTS)
    np.save(tmp_path / "i.npy", PTS.astype(np.int32))
    np.testing.assert_array_equal(read_cloud(tmp_path / "i.npy").global_xyz(), PTS.astype(np.int32))
    rec = np.zeros(len(PTS), dtype=[("x", "f8"), ("y", "f8"), ("z", "f8"), ("t", "f4")])
    rec["x"], rec["y"], rec["z"] = PTS.T
    np.save(tmp_path / "s.npy", rec)
    np.testing.assert_array_equal(read_cloud(tmp_path / "s.npy").global_xyz(), PTS)


# ----------------------------------------------------------------- COLMAP ----

@pytest.fixture(scope="module")
def colmap_model():
    opts = pycolmap.SyntheticDatasetOptions()
    opts.num_points3D = 60
    opts.num_rigs = 1
    opts.num_frames_per_rig = 3
    rec = pycolmap.synthesize_dataset(opts)
    ids = sorted(rec.points3D.keys())
    xyz = np.array([rec.points3D[i].xyz for i in ids])
    return rec, xyz


def _sorted_rows(a):
    return a[np.lexsort(a.T[::-1])]


@pytest.mark.parametrize("kind", ["text", "binary"])
@pytest.mark.parametrize("layout", ["new", "classic"])
def test_colmap_model_folder(tmp_path, colmap_model, kind, layout):
    rec, xyz = colmap_model
    model = tmp_path / "model"
    model.mkdir()
    (rec.write_text if kind == "text" else rec.write_binary)(str(model))
    ext = ".txt" if kind == "text" else ".bin"
    assert (model / f"rigs{ext}").is_file() and (model / f"frames{ext}").is_file()
    if layout == "classic":  # cameras / images / points3D only, as COLMAP < 3.12 wrote
        (model / f"rigs{ext}").unlink()
        (model / f"frames{ext}").unlink()
    c = read_cloud(model)
    assert len(c) == len(xyz)
    np.testing.assert_allclose(_sorted_rows(c.global_xyz()), _sorted_rows(xyz), rtol=0, atol=1e-12)
    assert c.colors is not None and c.colors.shape == (len(xyz), 3)
    # the points3D file itself is accepted too
    assert len(read_cloud(model / f"points3D{ext}")) == len(xyz)


def test_colmap_workspace_sparse_and_dense(tmp_path, colmap_model):
    rec, xyz = colmap_model
    ws = tmp_path / "ws"
    (ws / "sparse" / "0").mkdir(parents=True)
    rec.write_binary(str(ws / "sparse" / "0"))
    c = read_cloud(ws)
    assert len(c) == len(xyz)
    # numbered model other than 0
    ws2 = tmp_path / "ws2"
    shutil.copytree(ws / "sparse" / "0", ws2 / "sparse" / "3")
    assert len(read_cloud(ws2)) == len(xyz)
    # a dense fused.ply is preferred over the sparse points
    dense = np.random.default_rng(3).random((200, 3))
    (ws / "dense").mkdir()
    write_ply(ws / "dense" / "fused.ply", dense, double=False)
    c = read_cloud(ws)
    assert len(c) == 200
    np.testing.assert_array_equal(c.global_xyz(), dense.astype(np.float32).astype(np.float64))
    # and the fused.ply file on its own is just a PLY
    assert len(read_cloud(ws / "dense" / "fused.ply")) == 200


# ------------------------------------------------------------- dispatcher ----

def test_supported_extensions_listed():
    assert {".ply", ".las", ".laz", ".xyz", ".txt", ".csv", ".npy"} <= set(SUPPORTED_EXTENSIONS)


def test_extension_case_is_ignored(tmp_path):
    np.save(tmp_path / "a.npy", PTS)
    (tmp_path / "a.npy").rename(tmp_path / "A.NPY")
    assert len(read_cloud(tmp_path / "A.NPY")) == len(PTS)


def test_max_points_gives_deterministic_subset(tmp_path):
    pts = np.random.default_rng(4).random((1000, 3))
    np.save(tmp_path / "a.npy", pts)
    a = read_cloud(tmp_path / "a.npy", max_points=100)
    b = read_cloud(tmp_path / "a.npy", max_points=100)
    assert len(a) == 100
    np.testing.assert_array_equal(a.xyz, b.xyz)
    rows = {tuple(r) for r in pts}
    assert all(tuple(r) in rows for r in a.xyz)


# -------------------------------------------------------------- real data ----

def test_ahn_tile_class_filter_gives_the_pylon(shared_data):
    tile = shared_data / "ahn_transmission_corridor" / "07CZ2_14.laz"
    pylon = read_cloud(tile, classes=[15])
    assert len(pylon) == 1229
    g = pylon.global_xyz()
    assert 228_000 < g[:, 0].min() < 230_000 and 578_000 < g[:, 1].min() < 580_000
    assert pylon.offset[0] > 228_000 and pylon.offset[1] > 578_000  # carried, not baked in
    assert np.abs(pylon.xyz).max() < 100
    extent = g.max(0) - g.min(0)
    np.testing.assert_allclose(extent, [15.0, 6.4, 37.0], atol=0.2)
    assert pylon.colors is not None and pylon.colors.dtype == np.uint8
    # the derived pylon-only file holds exactly the same points
    alone = read_cloud(shared_data / "ahn_transmission_corridor" / "pylon_07CZ2_14.laz")
    np.testing.assert_array_equal(_sorted_rows(alone.global_xyz()), _sorted_rows(g))
    with pytest.raises(InputFileError, match=r"15 \(1229 pts\)"):
        read_cloud(tile, classes=[99])


def test_ahn_crane_with_crs(shared_data):
    c = read_cloud(shared_data / "ahn_transmission_corridor" / "crane-001.las")
    assert c.crs == "EPSG:28992"
    assert len(c) > 1000 and set(np.unique(c.classification).tolist()) == {26}
