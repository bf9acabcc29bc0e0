"""Work made once and handed on, the same answer as made where it is used: the clean stage's fit points and
cells made ahead of the raw lattice (``clean.clean.FitCells``) and the evidence's points, KD-tree and order
made ahead of the clean lattice (``evidence.EvidencePoints``), both beside the graph and clean stages when a
second core is free; and the automatic threshold's parts of the kept voxels taken again by the noise removal
(``VoxelGrid.remember_parts`` / ``parts_of``)."""

from copy import deepcopy
from dataclasses import replace

import numpy as np
import pytest

from towerskel.core.autoparams import MIN_PART_EXTENT, choose_parameters
from towerskel.core.background import Background
from towerskel.core.clean import CleanParams, clean_lattice
from towerskel.core.clean.clean import FitCells
from towerskel.core.evidence import EvidencePoints, attach_evidence
from towerskel.core.pipeline import PipelineParams, run_pipeline
from towerskel.core.synthetic import default_tower
from towerskel.core.voxel_parts import remove_small_parts, voxel_parts


@pytest.fixture(scope="module")
def tower():
    cloud, _ = default_tower(n_points=250_000, seed=5, spec="k-brace")
    res = run_pipeline(cloud, PipelineParams(resolution=0.05, threshold=3))
    return cloud, res.lattice


def _same(a, b):
    assert np.array_equal(a.nodes, b.nodes)
    assert np.array_equal(a.edges, b.edges)
    assert list(a.edge_class) == list(b.edge_class)
    assert np.array_equal(a.node_kind, b.node_kind)
    assert a.meta["clean_stats"] == b.meta["clean_stats"]


def test_cells_made_ahead_give_the_same_clean_lattice(tower):
    cloud, raw = tower
    cp = CleanParams(resolution=0.05)
    base = clean_lattice(raw, cloud, cp)
    ahead = FitCells(cloud, cp.resolved(0.05), raw.offset)
    assert ahead.cells is not None and len(ahead.xyz) == len(cloud.even_subset(cp.max_fit_points))
    _same(base, clean_lattice(raw, cloud, cp, ahead=ahead))
    # made in a thread (as the pipeline makes them beside its next stages): the same
    _same(base, clean_lattice(raw, cloud, cp, ahead=Background(FitCells, cloud, cp.resolved(0.05), raw.offset)))


def test_cells_made_for_other_parameters_are_not_used(tower):
    cloud, raw = tower
    cp = CleanParams(resolution=0.05)
    base = clean_lattice(raw, cloud, cp)
    other = FitCells(cloud, cp.resolved(0.07), raw.offset)  # another resolution: other cells
    _same(base, clean_lattice(raw, cloud, cp, ahead=other))
    moved = FitCells(cloud, cp.resolved(0.05), raw.offset + 1.0)  # another frame
    _same(base, clean_lattice(raw, cloud, cp, ahead=moved))
    other_cloud = replace(cloud, xyz=cloud.xyz + 0.5)  # another cloud (its points half a metre off)
    _same(base, clean_lattice(raw, cloud, cp, ahead=FitCells(other_cloud, cp.resolved(0.05), raw.offset)))
    # and cells made ahead under this key really stand in (they are not made again): other cells under it
    # change the fit
    other.key = FitCells(cloud, cp.resolved(0.05), raw.offset).key
    assert not np.array_equal(clean_lattice(raw, cloud, cp, ahead=other).nodes, base.nodes)


def test_an_error_made_ahead_surfaces_in_the_clean_stage(tower):
    cloud, raw = tower

    def broken(*_):
        raise MemoryError("no room for the cells")

    with pytest.raises(MemoryError, match="no room"):
        clean_lattice(raw, cloud, CleanParams(resolution=0.05), ahead=Background(broken))


def test_the_chains_are_built_before_the_cells_are_waited_for(tower, monkeypatch):
    # the cells made beside the graph stage are taken only where the fits need them: the chains and their
    # split (which need no cloud points) run first, so the thread has them to overlap with
    import threading

    from towerskel.core.clean import clean as clean_module

    cloud, raw = tower
    cp = CleanParams(resolution=0.05)
    base = clean_lattice(raw, cloud, cp)
    split_done = threading.Event()
    split = clean_module.split_chains

    def split_then_say(*a, **k):
        out = split(*a, **k)
        split_done.set()
        return out

    def cells_after_the_split():
        if not split_done.wait(10):
            raise AssertionError("the clean stage waited for the cells before splitting its chains")
        return FitCells(cloud, cp.resolved(0.05), raw.offset)

    monkeypatch.setattr(clean_module, "split_chains", split_then_say)
    _same(base, clean_lattice(raw, cloud, cp, ahead=Background(cells_after_the_split)))


def test_noise_removal_takes_the_threshold_parts_again():
    cloud, _ = default_tower(n_points=200_000, seed=2, spec="default")
    ap = choose_parameters(cloud)
    grid = ap.grid
    filtered = grid.filter(ap.threshold)
    kept = grid.parts_of(filtered)
    assert kept is not None, "the automatic threshold's parts at its threshold are remembered"
    fresh = voxel_parts(grid.ijk(filtered.keep), grid.counts[filtered.keep], grid.resolution)
    for name in ("labels", "voxels", "points", "extent"):
        assert np.array_equal(getattr(kept, name), getattr(fresh, name))
    out, removal = remove_small_parts(filtered, MIN_PART_EXTENT)
    grid._parts = None  # the same removal computed afresh
    out2, removal2 = remove_small_parts(filtered, MIN_PART_EXTENT)
    assert np.array_equal(out.keep, out2.keep) and removal == removal2


def test_parts_of_other_voxels_are_not_taken():
    cloud, _ = default_tower(n_points=200_000, seed=2, spec="default")
    ap = choose_parameters(cloud)
    grid = ap.grid
    assert grid.parts_of(grid.filter(ap.threshold + 1)) is None  # another threshold
    f = grid.filter(ap.threshold)
    assert grid.parts_of(replace(f, keep=f.keep[1:])) is None  # fewer voxels
    shuffled = f.keep.copy()
    shuffled[[0, 1]] = shuffled[[1, 0]]
    assert grid.parts_of(replace(f, keep=shuffled)) is None  # not in the grid's order


def _evidence(lat):
    return {k: np.asarray(v).tolist() for k, v in lat.edge_attrs.items()}, \
        {k: v for k, v in lat.meta["evidence"].items() if k != "seconds"}


def test_evidence_points_made_ahead_give_the_same_evidence(tower):
    cloud, raw = tower
    clean = clean_lattice(raw, cloud, CleanParams(resolution=0.05))
    tol, spacing = 0.06, 0.004
    base = _evidence(attach_evidence(deepcopy(clean), cloud, tol, spacing=spacing))
    ahead = EvidencePoints(cloud, tol, spacing, clean.offset)
    assert ahead.tree is not None and len(ahead.order) == len(ahead.pts)
    assert _evidence(attach_evidence(deepcopy(clean), cloud, tol, spacing=spacing, ahead=ahead)) == base
    made = Background(EvidencePoints, cloud, tol, spacing, clean.offset)  # in a thread, as a job makes them
    assert _evidence(attach_evidence(deepcopy(clean), cloud, tol, spacing=spacing, ahead=made)) == base
    # made for another tolerance, other points or another frame: not used, the same evidence
    for other in (EvidencePoints(cloud, 0.09, spacing, clean.offset),
                  EvidencePoints(cloud.copy(), tol, spacing, clean.offset),
                  EvidencePoints(cloud, tol, spacing, clean.offset + 1.0)):
        assert _evidence(attach_evidence(deepcopy(clean), cloud, tol, spacing=spacing, ahead=other)) == base
    # and points made ahead under this key really stand in: others under it change the evidence
    wrong = EvidencePoints(cloud, tol, spacing, clean.offset + 0.5)  # its points half a metre off
    wrong.key = ahead.key
    assert _evidence(attach_evidence(deepcopy(clean), cloud, tol, spacing=spacing, ahead=wrong)) != base


def test_coordinate_texts_made_once_give_the_same_files(tower, tmp_path):
    from towerskel.core.export.coord_text import CoordinateText
    from towerskel.core.export.dxf import write_dxf
    from towerskel.core.export.text_format import write_lattice_text

    cloud, raw = tower
    assert any(len(p) > 2 for p in raw.edge_paths)  # curved paths: most of the coordinates
    for lat in (raw, clean_lattice(raw, cloud, CleanParams(resolution=0.05))):
        ct = CoordinateText(lat)
        write_lattice_text(lat, tmp_path / "a.txt")
        write_lattice_text(lat, tmp_path / "b.txt", coords=ct)
        assert (tmp_path / "a.txt").read_bytes() == (tmp_path / "b.txt").read_bytes()
        write_dxf(lat, tmp_path / "a.dxf")
        write_dxf(lat, tmp_path / "b.dxf", coords=ct)
        # the same entities (the header's dates and GUIDs differ from file to file)
        a, b = ((tmp_path / f).read_text() for f in ("a.dxf", "b.dxf"))
        assert a[a.index("ENTITIES"):a.index("ENDSEC", a.index("ENTITIES"))] == \
            b[b.index("ENTITIES"):b.index("ENDSEC", b.index("ENTITIES"))]
    # texts of another lattice are not used: other coordinates are written as they are
    shifted = deepcopy(raw)
    shifted.offset = raw.offset + 0.25
    write_lattice_text(shifted, tmp_path / "a.txt")
    write_lattice_text(shifted, tmp_path / "b.txt", coords=CoordinateText(raw))
    assert (tmp_path / "a.txt").read_bytes() == (tmp_path / "b.txt").read_bytes()
