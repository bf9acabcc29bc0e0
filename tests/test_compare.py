"""``towerskel compare``: two surveys of one generated tower, unchanged and with planted member changes; the
alignment, the stable ids across three surveys, the outputs, and bad inputs (one-line errors)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from towerskel.core.cloud import PointCloud
from towerskel.core.compare import CompareParams, compare_surveys, output_paths, write_outputs
from towerskel.core.compare.align import align_surveys
from towerskel.core.compare.evidence import ChordGrid, Chords, measure
from towerskel.core.errors import TowerSkelError
from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
from towerskel.core.synthetic.deform import find_member, plant_changes

N = 300_000
#: the georeference error planted on the later survey: a shift (m) and a turn about the vertical (deg)
SHIFT = np.array([0.03, -0.02, 0.04])
TURN_DEG = 0.02


def _misregister(cloud: PointCloud, shift=SHIFT, turn_deg=TURN_DEG) -> PointCloud:
    g = cloud.global_xyz()
    c = g.mean(axis=0)
    a = math.radians(turn_deg)
    R = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return PointCloud.from_global((g - c) @ R.T + c + shift, offset=cloud.offset, source=cloud.source), (R, c)


@pytest.fixture(scope="module")
def tower():
    return build_tower(get_preset("default"))


@pytest.fixture(scope="module")
def planted(tower):
    """The members changed: a 3 m diagonal bowed 6 cm (a rise well above the small clouds' level of detection)
    and another diagonal taken out."""
    bow = find_member(tower, "diagonal", 3.0)
    gone = find_member(tower, "diagonal", 2.2, 20.0)
    return bow, gone, plant_changes(tower, [{"kind": "bow", "member": bow, "rise_m": 0.06},
                                            {"kind": "missing", "member": gone}])


@pytest.fixture(scope="module")
def earlier(tower):
    return sample_cloud(tower, N, seed=11, source="earlier")


@pytest.fixture(scope="module")
def unchanged(tower, earlier):
    later, _ = _misregister(sample_cloud(tower, int(0.8 * N), seed=12, noise=0.02, source="later"))
    return compare_surveys(earlier, later, CompareParams(appliances=False))


@pytest.fixture(scope="module")
def changed(planted, earlier):
    later, _ = _misregister(sample_cloud(planted[2], int(0.8 * N), seed=13, noise=0.02, source="later"))
    return compare_surveys(earlier, later, CompareParams(appliances=False))


def test_unchanged_pair_reports_no_change(unchanged):
    rep = unchanged.report
    assert rep["summary"]["changes"] == 0, rep["changes"]
    assert rep["summary"]["verdict"] == "no change found"
    measured = rep["summary"]["member_states"].get("measured", 0)
    assert measured >= 0.95 * rep["summary"]["members"]
    # the thresholds come from the errors: a few cm for these small clouds, the calibration near 1
    assert 4.0 < rep["thresholds"]["detection_sigmas"] < 5.0
    assert 1.0 <= rep["thresholds"]["calibration"]["bow"] < 1.5


def test_alignment_takes_out_the_georeference_error(unchanged, tower):
    al = unchanged.alignment
    s = al.summary()
    assert s["joint_pairs"] >= 0.8 * s["joints_earlier"]
    assert s["residual_rms_m"] < 0.01
    assert s["georeference_difference_m"] == pytest.approx(np.linalg.norm(SHIFT), abs=0.01)
    # the fitted transform maps the misregistered truth back onto the truth within a few mm
    g = tower.nodes + tower.offset
    c = unchanged.later.cloud.global_xyz().mean(axis=0) - SHIFT  # the turn's centre (the generated cloud's mean)
    a = math.radians(TURN_DEG)
    R = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    moved = (g - c) @ R.T + c + SHIFT - unchanged.offset
    back = al.apply(moved) + unchanged.offset
    err = np.linalg.norm(back - g, axis=1)
    assert np.median(err) < 0.005 and err.max() < 0.02
    assert all(v > 0 for v in s["translation_sigma_m"]) and s["rotation_sigma_deg"][2] > 0


def test_planted_bow_and_missing_member_are_found(changed, planted, tower):
    rep = changed.report
    kinds = sorted(c["kind"] for c in rep["changes"])
    assert kinds == ["bent", "missing"], rep["changes"]
    bent = next(c for c in rep["changes"] if c["kind"] == "bent")
    row = next(r for r in rep["members"] if r["id"] == bent["id"])
    a, b = tower.nodes[tower.edges[planted[0]]] + tower.offset
    assert np.allclose(sorted([row["from"], row["to"]]), sorted([a.tolist(), b.tolist()]), atol=0.1)
    assert bent["value"] == pytest.approx(0.06, abs=3 * bent["sigma"] + 0.005)
    assert bent["threshold"] < 0.06
    # the change's direction: outward, as planted
    planted_dir = np.asarray(next(r["direction"] for r in planted[2].meta["planted_changes"] if r["kind"] == "bow"))
    v = np.asarray(row["bow_change_vector"])
    assert v @ planted_dir / np.linalg.norm(v) > 0.9
    gone = next(c for c in rep["changes"] if c["kind"] == "missing")
    row = next(r for r in rep["members"] if r["id"] == gone["id"])
    a, b = tower.nodes[tower.edges[planted[1]]] + tower.offset
    mid = 0.5 * (np.asarray(row["from"]) + np.asarray(row["to"]))
    assert np.linalg.norm(mid - 0.5 * (a + b)) < 0.1
    assert row["coverage_earlier"] >= 0.7 and row["coverage_later"] < 0.25


def test_outputs_and_ids_carry_to_a_third_survey(changed, planted, tmp_path):
    from towerskel.core.export.dxf import read_dxf
    from towerskel.core.export.text_format import read_lattice_text

    paths = output_paths(tmp_path / "ab", "compare", "a", "b", html=False)
    written = write_outputs(changed, paths, figures=False)
    assert set(written) >= {"json", "csv", "changes_txt", "changes_dxf", "earlier_members", "later_members"}
    rep = json.loads(paths["json"].read_text())
    assert rep["format"] == "towerskel.compare" and rep["summary"]["changes"] == 2
    csv_lines = paths["csv"].read_text().splitlines()
    assert csv_lines[0].startswith("kind,what,id,class") and len(csv_lines) == 3
    lat = read_lattice_text(paths["changes_txt"])
    ch = dict(zip(lat.edge_attrs["member_id"], lat.edge_attrs["change"]))
    assert sorted(v for v in ch.values() if v) == ["bent", "missing"]
    import ezdxf

    doc = ezdxf.readfile(paths["changes_dxf"])
    layers = {e.dxf.layer for e in doc.modelspace().query("LINE")}
    assert {"CHANGE_BENT", "CHANGE_MISSING", "CHANGE_NONE"} <= layers
    assert len(doc.modelspace().query("LINE[layer=='CHANGE_MISSING']")) == 1
    read_dxf(paths["changes_dxf"])  # a DXF the reader takes
    later = read_lattice_text(paths["later_members"])
    ids_b = later.edge_attrs["member_id"]
    assert sum(1 for v in ids_b if v) >= 0.9 * sum(1 for c in later.edge_class if c != "other")
    # the third survey: the later lattice with its ids (and its cloud) against a new cloud of the changed tower
    third, _ = _misregister(sample_cloud(planted[2], N, seed=14, source="third"), shift=-SHIFT)
    cmp2 = compare_surveys(paths["later_members"], third, CompareParams(appliances=False),
                           cloud_a=changed.later.cloud)
    assert cmp2.report["summary"]["changes"] == 0, cmp2.report["changes"]
    assert cmp2.earlier.ids is not None
    ids_ab = {r["id"] for r in changed.report["members"] if r["state"] != "merged" and r["change"] != "missing"}
    ids_bc = {r["id"] for r in cmp2.report["members"]}
    assert len(ids_ab & ids_bc) >= 0.95 * len(ids_ab)


def test_two_different_towers_are_refused(earlier):
    other = sample_cloud(build_tower(get_preset("triangular")), N, seed=3, source="other")
    with pytest.raises(TowerSkelError, match="do not show the same tower") as exc:
        compare_surveys(earlier, other, CompareParams(appliances=False))
    assert "\n" not in str(exc.value)
    # the files named: two clouds both called tower.ply used to read "the earlier (tower) survey's ... the later
    # (tower) one"
    a = PointCloud.from_global(earlier.global_xyz(), offset=earlier.offset, source="survey2024/tower.ply")
    b = PointCloud.from_global(other.global_xyz(), offset=other.offset, source="survey2026/tower.ply")
    with pytest.raises(TowerSkelError, match="do not show the same tower") as exc:
        compare_surveys(a, b, CompareParams(appliances=False))
    assert "earlier (survey2024/tower.ply)" in str(exc.value) and "later (survey2026/tower.ply)" in str(exc.value)


def test_bad_inputs_one_line_errors(tmp_path, capsys):
    from towerskel.core.cli import main

    assert main(["compare", str(tmp_path / "nope.ply"), str(tmp_path / "nope2.ply"), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "nope.ply" in err[0]
    assert main(["compare", "a.ply", "b.ply", "--georef-accuracy", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--georef-accuracy" in err[0]
    with pytest.raises(TowerSkelError, match="--fit"):
        CompareParams(fit="affine").validate()


def test_evidence_measures_an_exact_bow_and_its_error():
    """Points on the surface of a tube along a parabola: the fitted bow is the planted rise, its error
    shrinks with the points, and a straight member next to it reads no bow."""
    rng = np.random.default_rng(0)
    a, b = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]), np.array([[0.0, 0.0, 3.0], [2.0, 0.0, 3.0]])
    ch = Chords(a, b)
    pts = []
    for k, rise in enumerate((0.02, 0.0)):
        t = rng.uniform(0, 1, 20_000)
        phi = rng.uniform(0, 2 * np.pi, len(t))
        off = np.stack([0.04 * np.cos(phi), 0.04 * np.sin(phi)], axis=1)
        off[:, 0] += rise * 4 * t * (1 - t)  # across, along e1
        p = a[k] + np.outer(t, b[k] - a[k]) + off[:, :1] * ch.e1[k] + off[:, 1:] * ch.e2[k]
        pts.append(p + rng.normal(0, 0.005, p.shape))
    ev = measure(ChordGrid(ch, 0.15), np.vstack(pts))
    bow, sig = ev.bow()
    assert bow[0, 0] == pytest.approx(0.02, abs=4 * sig[0]) and abs(bow[0, 1]) < 4 * sig[0]
    assert np.hypot(*bow[1]) < 4 * sig[1]
    assert 0 < sig[0] < 0.003
    assert ev.coverage.min() == 1.0


def test_alignment_recovers_a_known_rigid_motion(tower):
    a = math.radians(0.3)
    R = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    moved = tower.nodes @ R.T + np.array([0.05, 0.02, -0.03])
    al = align_surveys(tower, moved, tower, accuracy=0.1)
    assert np.allclose(al.apply(moved), tower.nodes, atol=1e-9)
    assert al.rms < 1e-9



def test_python_compare_refuses_clouds_in_different_crss(earlier):
    """The Python call (and ``compare --pairs``, which makes it) refuses two clouds whose files name different
    CRSs, as the command line does: their coordinates would be compared as one place."""
    import dataclasses

    a = dataclasses.replace(earlier, crs="EPSG:32632")
    b = dataclasses.replace(earlier, crs="EPSG:32633", source="later")
    with pytest.raises(TowerSkelError, match="different CRSs"):
        compare_surveys(a, b, CompareParams(appliances=False))
