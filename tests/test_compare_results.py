"""``compare_surveys`` of two earlier *results* (the folders of ``towerskel run --clean --appliances``) gives the
report the two clouds give, reading each survey's stored inventory instead of searching its cloud again, and
measuring its members on the voxels its run had; a stored inventory not of that run's lattice (a later run
without ``--appliances``, a file changed by hand) is not used."""

from __future__ import annotations

import json

import numpy as np
import pytest
from compare_pairs import moved_panel_pair

from towerskel.core.compare import CompareParams, compare_surveys
from towerskel.core.compare.survey import load_survey
from towerskel.core.io import write_ply
from towerskel.core.job import JobSpec, output_paths, run_job

N = 150_000


def _plain(report: dict) -> str:
    """The report without what names the inputs and the files (the only things the two ways differ in)."""
    rep = {k: v for k, v in report.items() if k not in ("seconds", "outputs")}
    for tag in ("earlier", "later"):
        rep[tag] = {k: v for k, v in rep[tag].items() if k not in ("name", "source", "inventory_from")}
    return json.dumps(rep, sort_keys=True, default=str)


def _run(cloud, folder, appliances=True):
    spec = JobSpec(cloud=str(cloud), clean=True, appliances=True if appliances else None,
                   outputs=output_paths(folder, cloud.stem, ("txt", "json"), raw=False, clean=True,
                                        appliances=appliances), force=True)
    return run_job(spec)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    a, b = moved_panel_pair(N, (31, 32))
    d = tmp_path_factory.mktemp("results")
    write_ply(d / "a.ply", a)
    write_ply(d / "b.ply", b)
    for s in ("a", "b"):
        _run(d / f"{s}.ply", d / f"run_{s}")
    return d


def test_run_folders_give_the_clouds_report_without_searching_again(runs):
    d = runs
    clouds = compare_surveys(str(d / "a.ply"), str(d / "b.ply"), CompareParams(workers=1))
    results = compare_surveys(str(d / "run_a"), str(d / "run_b"), CompareParams(workers=1))
    assert clouds.report["appliances"]["compared"] and clouds.report["appliances"]["earlier_found"] > 0
    assert _plain(results.report) == _plain(clouds.report)
    # the inventories were read from the runs' files, not searched for
    assert results.report["earlier"]["inventory_from"].endswith("a_appliances.json")
    assert results.report["later"]["inventory_from"].endswith("b_appliances.json")
    assert "inventory_from" not in clouds.report["earlier"]
    assert results.seconds["inventory_earlier"] < 0.2 * clouds.seconds["inventory_earlier"]
    # the members measured on the voxels the run had: the cloud's grid at its resolution, the job's exactly
    va, vb = clouds.earlier.voxels(clouds.offset), results.earlier.voxels(results.offset)
    assert vb is not None and np.array_equal(va[0], vb[0]) and va[1] == vb[1] and np.array_equal(va[2], vb[2])
    # with two workers the two folders are read side by side in two threads (nothing to run, nothing to search:
    # no second process, no cloud handed over as files): the same report
    import towerskel.core.compare.handover as handover

    folders = []
    make_folder = handover.make_folder
    handover.make_folder = lambda: folders.append(make_folder()) or folders[-1]
    try:
        two = compare_surveys(str(d / "run_a"), str(d / "run_b"), CompareParams(workers=2))
    finally:
        handover.make_folder = make_folder
    assert folders == []
    assert two.report["later"]["inventory_from"].endswith("b_appliances.json")
    assert _plain(two.report) == _plain(results.report)
    va, vb = results.later.voxels(results.offset), two.later.voxels(two.offset)
    assert vb is not None and np.array_equal(va[0], vb[0]) and np.array_equal(va[2], vb[2])


def test_surveys_only_read_are_told_from_their_names(runs, tmp_path):
    # what compare reads in a thread rather than a second process: a lattice and its cloud, with the inventory its
    # run wrote when the appliances are compared -- not a cloud (a job), not a folder whose inventory is missing
    from towerskel.core.compare.survey import read_only

    d = runs
    assert read_only(str(d / "run_a")) and read_only(str(d / "run_a" / "a_clean.txt"))
    assert not read_only(str(d / "a.ply")) and not read_only(str(d / "a.ply"), appliances=False)
    lattice = str(d / "run_a" / "a_clean.txt")  # given with a cloud: the run's inventory is not of it
    assert not read_only(lattice, str(d / "b.ply")) and read_only(lattice, str(d / "b.ply"), appliances=False)
    _run(d / "a.ply", tmp_path / "plain", appliances=False)
    assert not read_only(str(tmp_path / "plain")) and read_only(str(tmp_path / "plain"), appliances=False)
    assert not read_only(str(tmp_path / "missing")) and not read_only(str(tmp_path))  # no lattice: not read here
    s = load_survey(str(tmp_path / "plain"))
    assert s.inventory is None and not read_only(s) and read_only(s, appliances=False)
    assert read_only(load_survey(str(d / "run_b")))
    # a folder without its inventory compared with one that has it: the second process as before, the same report
    two = compare_surveys(str(tmp_path / "plain"), str(d / "run_b"), CompareParams(workers=2))
    one = compare_surveys(str(tmp_path / "plain"), str(d / "run_b"), CompareParams(workers=1))
    assert "inventory_from" not in two.report["earlier"] and _plain(two.report) == _plain(one.report)


def test_a_stored_inventory_not_of_the_lattice_is_not_used(runs, tmp_path):
    d = runs
    # a later run into the folder without --appliances: its lattice beside the older run's inventory
    _run(d / "a.ply", tmp_path / "run", appliances=True)
    s = load_survey(str(tmp_path / "run"))
    assert s.inventory is not None and s.inventory_file.endswith("a_appliances.json")
    _run(d / "a.ply", tmp_path / "run", appliances=False)
    assert (tmp_path / "run" / "a_appliances.json").is_file()
    s = load_survey(str(tmp_path / "run"))
    assert s.inventory is None and s.inventory_file == ""
    # an inventory changed by hand is not the run's either
    _run(d / "a.ply", tmp_path / "run2", appliances=True)
    inv = tmp_path / "run2" / "a_appliances.json"
    data = json.loads(inv.read_text())
    data["items"] = data["items"][1:]
    inv.write_text(json.dumps(data))
    s = load_survey(str(tmp_path / "run2"))
    assert s.inventory is None
    # nor one of another cloud: the lattice given with a cloud other than the one its run read
    s = load_survey(str(d / "run_a" / "a_clean.txt"), cloud=str(d / "b.ply"))
    assert s.inventory is None


def test_a_run_folder_of_one_class_is_compared_on_that_class(shared_data, tmp_path):
    """'run 07CZ2_14.laz --classes 15 --clean -o run_tile' then 'compare run_ahn run_tile' read the whole tile
    (774,412 points: ground, trees, wires) for the later survey; the lattice file now names the classes its run
    kept and the survey reads its cloud as the run did."""
    from towerskel.core.export.text_format import read_lattice_text

    ahn = shared_data / "ahn_transmission_corridor"
    tile_run = tmp_path / "run_tile"
    job = run_job(JobSpec(cloud=ahn / "07CZ2_14.laz", classes=[15], clean=True,
                          outputs=output_paths(tile_run, "07CZ2_14", ["txt"], clean=True)))
    clean_txt = tile_run / "07CZ2_14_clean.txt"
    assert read_lattice_text(clean_txt).meta["classes"] == [15]
    later = load_survey(clean_txt)
    assert later.cloud.n_total == job.cloud.n_total == 1229
