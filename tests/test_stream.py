"""Clouds read in blocks (``towerskel.core.stream``): the same grids, samples and lattices as the
whole cloud in memory, for every format read in blocks, with several blocks per file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.cloud import PointCloud
from towerskel.core.errors import InputFileError
from towerskel.core.io import read_cloud
from towerskel.core.io.las_write import write_las
from towerskel.core.io.ply_write import write_ply
from towerskel.core.job import JobSpec, run_job
from towerskel.core.pipeline import PipelineParams
from towerskel.core.stream import NotStreamable, StreamedCloud
from towerskel.core.synthetic.files import default_tower
from towerskel.core.synthetic.pylons import CLASS_PYLON, pylon_spec, sample_pylon
from towerskel.core.voxels import voxelize

BLOCK = 23_456  # points per block in these tests: many blocks, none aligned with anything


@pytest.fixture(scope="module")
def tower_files(tmp_path_factory):
    """A 150 k-point tower in national-grid coordinates, written in every format read in blocks, plus
    a float32 PLY with colours and classes, and NaN / far-away points in the .npy."""
    d = tmp_path_factory.mktemp("stream")
    cloud, _ = default_tower(n_points=150_000, seed=5)
    g = cloud.global_xyz() + np.array([155_000.0, 463_000.0, 2.0])
    gc = PointCloud.from_global(g)
    write_ply(d / "t.ply", gc)
    write_las(d / "t.las", gc)
    write_las(d / "t.laz", gc)
    bad = g.copy()
    bad[7] = np.nan
    bad[1000, 2] = np.inf
    bad[2000] = [3e9, 0.0, 0.0]
    np.save(d / "t.npy", bad)
    np.savetxt(d / "t.xyz", g, fmt="%.4f", header="x y z", comments="")
    rng = np.random.default_rng(1)
    local = cloud.xyz.astype(np.float32)
    write_ply(d / "f32.ply", local.astype(np.float64), double=False,
              colors=rng.integers(0, 255, (len(local), 3), dtype=np.uint8))
    return d


FILES = ["t.ply", "t.las", "t.laz", "t.npy", "t.xyz", "f32.ply"]


@pytest.mark.parametrize("name", FILES)
def test_scan_matches_the_whole_file_reader(tower_files, name):
    whole = read_cloud(tower_files / name)
    sc = StreamedCloud.open(tower_files / name, chunk_points=BLOCK)
    assert sc.n_points == len(whole)
    assert np.array_equal(sc.offset, whole.offset)
    assert sc.dropped_nonfinite == whole.dropped_nonfinite
    assert sc.warnings == whole.warnings
    lo = whole.xyz.min(axis=0)
    assert np.array_equal(sc.lo, lo) and np.array_equal(sc.hi, whole.xyz.max(axis=0))


@pytest.mark.parametrize("name", FILES)
@pytest.mark.parametrize("key_path", ["dense", "bricks", "hash"])
def test_grid_is_the_whole_clouds_grid_to_the_last_bit(tower_files, name, key_path, monkeypatch):
    import towerskel.core.stream as stream

    if key_path == "hash":
        monkeypatch.setattr(stream, "BRICK_TABLE_MAX", 0)
    whole = read_cloud(tower_files / name)
    sc = StreamedCloud.open(tower_files / name, chunk_points=BLOCK)
    for r in (0.05, 0.12):
        g = voxelize(whole.xyz, r)
        h = sc.voxelize(r, dense_table_max=10**12 if key_path == "dense" else 0)
        assert h.dims == g.dims and np.array_equal(h.origin, g.origin)
        assert np.array_equal(h.linear, g.linear) and np.array_equal(h.counts, g.counts)
        assert np.array_equal(h.voxel_sums(), g.voxel_sums())  # bit for bit: same order of additions
        keep = np.flatnonzero(g.counts >= 4)
        assert np.array_equal(h.centres_of_mass(keep), g.sums_of(keep) / g.counts[keep, None])
        assert h.point_voxel is None and h.xyz is None  # no per-point array is held


@pytest.mark.parametrize("key_path", ["bricks", "hash"])
def test_one_centimetre_grid_on_a_small_tower_is_sparse(tower_files, key_path, monkeypatch):
    """A 1 cm grid of a 35 m tower has ~10^9 voxels: the stream keeps only the occupied ones (a table of
    2 x 2 x 2 bricks or a hash table, no dense table of voxels) and gives the in-memory grid."""
    import towerskel.core.stream as stream

    if key_path == "hash":
        monkeypatch.setattr(stream, "BRICK_TABLE_MAX", 0)
    whole = read_cloud(tower_files / "t.ply")
    sc = StreamedCloud.open(tower_files / "t.ply", chunk_points=BLOCK)
    h = sc.voxelize(0.01)
    assert h.n_voxels > 10**8 and h.n_active < 200_000
    g = voxelize(whole.xyz, 0.01)
    assert np.array_equal(h.linear, g.linear) and np.array_equal(h.counts, g.counts)
    assert np.array_equal(h.voxel_sums(), g.voxel_sums())


def test_sample_holds_exactly_the_even_subsets(tower_files):
    whole = read_cloud(tower_files / "t.npy")
    for first_pass in (True, False):
        sizes = (40_000, 9_000, 70_001)
        sc = StreamedCloud.open(tower_files / "t.npy", chunk_points=BLOCK, sample_sizes=sizes if first_pass else None)
        s = sc.sample(sizes)
        assert s.is_sample and s.n_total == len(whole) and len(s) < len(whole)
        for n in sizes:
            assert np.array_equal(s.even_subset(n), whole.even_subset(n))
        with pytest.raises(ValueError):
            s.even_subset(1234)  # a subset it was not asked to hold


def test_automatic_run_gives_the_same_lattices(tower_files):
    """The whole job, automatic parameters and clean lattice, on the LAS file: read whole or in blocks."""
    a = run_job(JobSpec(cloud=tower_files / "t.las", clean=True, stream=False))
    b = run_job(JobSpec(cloud=tower_files / "t.las", clean=True, stream=True))
    assert b.cloud.is_sample and not a.cloud.is_sample
    assert (a.params.resolution, a.params.threshold) == (b.params.resolution, b.params.threshold)
    assert a.auto.measurements == b.auto.measurements
    for x, y in ((a.raw, b.raw), (a.clean, b.clean)):
        assert np.array_equal(x.nodes, y.nodes) and np.array_equal(x.edges, y.edges)
        assert x.edge_class == y.edge_class
    assert a.clean.n_edges > 50
    assert a.quality["verdict"] == b.quality["verdict"]
    assert b.report["cloud"]["points"] == len(a.cloud) and b.report["cloud"]["read_in_blocks"] is True


def test_given_parameters_and_class_filter(tmp_path):
    """A LAS with classes, filtered while read in blocks: the points, the grid and the lattice of the
    whole-file reader's filter."""
    cloud, _ = default_tower(n_points=80_000, seed=2)
    cls = np.where(np.arange(len(cloud)) % 5 == 0, 7, 14).astype(np.uint8)
    path = tmp_path / "c.las"
    write_las(path, PointCloud(cloud.xyz, offset=np.array([1e5, 4e5, 0.0]), classification=cls))
    params = PipelineParams(resolution=0.06, threshold=2)
    a = run_job(JobSpec(cloud=path, classes=[14], params=params, stream=False))
    b = run_job(JobSpec(cloud=path, classes=[14], params=params, stream=True))
    assert a.pipeline.n_points == b.pipeline.n_points == int((cls == 14).sum())
    assert np.array_equal(a.raw.nodes, b.raw.nodes) and np.array_equal(a.raw.edges, b.raw.edges)
    with pytest.raises(InputFileError, match=r"c\.las.*no points of class 3") as streamed:
        StreamedCloud.open(path, classes=[3])
    with pytest.raises(InputFileError) as whole:
        read_cloud(path, classes=[3])
    assert str(streamed.value) == str(whole.value)  # "(classes in file: 7 (16000 pts), 14 (64000 pts))"


def test_bad_files_one_line_naming_the_file(tmp_path):
    p = tmp_path / "nan.npy"
    np.save(p, np.full((50, 3), np.nan))
    with pytest.raises(InputFileError, match=r"nan\.npy.*all 50 points have NaN"):
        StreamedCloud.open(p)
    p = tmp_path / "few.npy"
    np.save(p, np.zeros((3, 3)))
    with pytest.raises(InputFileError, match=r"few\.npy.*only 3 points"):
        StreamedCloud.open(p)
    p = tmp_path / "cut.ply"
    write_ply(p, np.random.default_rng(0).random((1000, 3)))
    p.write_bytes(p.read_bytes()[:-100])
    with pytest.raises(InputFileError, match=r"cut\.ply.*truncated"):
        run_job(JobSpec(cloud=p, params=PipelineParams(resolution=0.1, threshold=1), stream=True))
    p = tmp_path / "bad.xyz"
    p.write_text("1 2 3\n4 5 6\n7 x 9\n" + "1 1 1\n" * 10)
    with pytest.raises(InputFileError, match=r"bad\.xyz.*non-numeric value 'x' on line 3"):
        StreamedCloud.open(p)


def test_format_read_whole_is_read_whole_with_a_note(tmp_path):
    cloud, _ = default_tower(n_points=30_000, seed=1)
    p = tmp_path / "a.ply"
    write_ply(p, cloud, binary=False)
    with pytest.raises(NotStreamable):
        StreamedCloud.open(p)
    params = PipelineParams(resolution=0.08, threshold=2)
    b = run_job(JobSpec(cloud=p, params=params, stream=True))
    a = run_job(JobSpec(cloud=p, params=params, stream=False))
    assert not b.cloud.is_sample and any("read whole" in w for w in b.cloud.warnings)
    assert np.array_equal(a.raw.nodes, b.raw.nodes)


def test_sparse_cloud_is_read_whole_for_its_choice(tmp_path):
    """An airborne pylon's automatic choice needs every point: the job reads it whole and gives the
    in-memory result."""
    cloud, _, _ = sample_pylon(pylon_spec("donau", None), 0)
    keep = cloud.classification == CLASS_PYLON
    p = tmp_path / "pylon.npy"
    np.save(p, cloud.global_xyz()[keep])
    a = run_job(JobSpec(cloud=p, clean=True, stream=False))
    b = run_job(JobSpec(cloud=p, clean=True, stream=True))
    assert a.auto.regime == b.auto.regime == "sparse"
    assert not b.cloud.is_sample and "read_whole" in b.timings
    assert np.array_equal(a.clean.nodes, b.clean.nodes) and a.clean.edge_class == b.clean.edge_class


def test_cli_stream_flag_same_outputs(tower_files, tmp_path, capsys):
    outs = {}
    for flag in ("--stream", "--no-stream"):
        out = tmp_path / flag.strip("-")
        assert main(["run", str(tower_files / "t.ply"), "--clean", flag, "-o", str(out), "-q", "--no-plots"]) == 0
        outs[flag] = out
    for name in ("t_lattice.txt", "t_clean.txt"):
        body = [[ln for ln in (o / name).read_text().splitlines() if not ln.startswith("#")] for o in outs.values()]
        assert body[0] == body[1] and len(body[0]) > 100
    rep = json.loads((outs["--stream"] / "t_report.json").read_text())
    assert rep["cloud"]["read_in_blocks"] is True and rep["cloud"]["points"] == 150_000


def test_stats_in_blocks_prints_the_same_table(tower_files, capsys):
    tables = []
    for flag in ("--stream", "--no-stream"):
        assert main(["stats", str(tower_files / "t.laz"), "-r", "0.05", "0.2", flag]) == 0
        tables.append(capsys.readouterr().out)
    assert tables[0] == tables[1] and "150,000 points" in tables[0] and "active voxels" in tables[0]


def test_truncated_laz_read_in_blocks_says_what_the_whole_reader_says(tower_files, tmp_path):
    p = tmp_path / "cut.laz"
    data = (tower_files / "t.laz").read_bytes()
    p.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(InputFileError) as whole:
        read_cloud(p)
    with pytest.raises(InputFileError) as streamed:
        StreamedCloud.open(p, chunk_points=BLOCK)
    assert str(streamed.value) == str(whole.value) and "cut.laz" in str(whole.value)


def test_key_table_maps_every_key_to_its_slot():
    """The stream's hash table of occupied voxels (grids too large for a dense table): every key
    inserted is found with its slot through several growths, absent keys are not, and colliding
    keys (equal low bits, equal hash buckets) are kept apart."""
    from towerskel.core.stream import _KeyTable

    rng = np.random.default_rng(3)
    table = _KeyTable(bits=4)
    keys = np.unique(rng.integers(0, 10**12, 50_000))
    keys = np.concatenate([keys, np.arange(16) << 40])  # the same low bits
    keys = np.unique(keys)
    rng.shuffle(keys)
    slots = np.arange(len(keys)) * 7
    for part in np.array_split(np.arange(len(keys)), 9):  # in blocks, as the stream adds them
        table.insert(keys[part], slots[part])
    assert table.n == len(keys) and 2 * table.n <= len(table.keys)
    assert np.array_equal(table.lookup(keys), slots)
    absent = np.setdiff1d(rng.integers(0, 10**12, 5000), keys)
    assert np.all(table.lookup(absent) == -1)
