"""The scorer on identical and deliberately damaged lattices, and the score command."""

import json

import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.errors import ParameterError
from towerskel.core.export.dxf import write_dxf
from towerskel.core.export.text_format import write_lattice_text
from towerskel.core.lattice import Lattice
from towerskel.core.score import STRUCTURAL, format_score, score_lattice
from towerskel.core.synthetic import TowerSpec, build_tower, truth_for_file

SPEC = TowerSpec(height=12.0, taper_levels=2, straight_levels=1, base=(3.0, 2.8), top=(1.6, 1.6), plan_levels=(2, 3),
                 ladder=False)


@pytest.fixture(scope="module")
def truth():
    return build_tower(SPEC)


def _copy(t: Lattice, nodes=None, edges=None, classes=None, offset=None) -> Lattice:
    return Lattice(t.nodes if nodes is None else nodes, t.edges if edges is None else edges,
                   offset=t.offset if offset is None else offset,
                   edge_class=list(t.edge_class) if classes is None else classes)


def _structural_length(t):
    return sum(l for l, c in zip(t.edge_lengths(), t.edge_class) if c in STRUCTURAL)


def test_identical_lattice_scores_perfectly(truth):
    r = score_lattice(truth, truth)
    assert r["recall"] == pytest.approx(1.0) and r["precision"] == pytest.approx(1.0)
    assert r["members_covered"] == 1.0 and r["joints_found"] == 1.0
    assert r["joint_rmse"] == pytest.approx(0.0, abs=1e-12)
    assert r["pieces_per_member"] == 1.0 and r["members_with_pieces"] == 1.0
    assert r["class_accuracy"] == pytest.approx(1.0)
    assert r["ancillary_recall"] == pytest.approx(1.0)
    assert r["truth_joints"] == len([n for n in range(truth.n_nodes) if truth.node_kind[n] == 3])
    assert r["truth_length"] == pytest.approx(_structural_length(truth))


def test_ancillary_items_count_for_precision_only():
    full = build_tower(TowerSpec(height=6.0, taper_levels=1, straight_levels=1, plan_levels=(2,), rung_spacing=0.5))
    keep = [k for k, item in enumerate(full.meta["member_item"]) if not item.startswith("ladder")]
    no_ladder = _copy(full, edges=full.edges[keep], classes=[full.edge_class[k] for k in keep])
    r = score_lattice(full, no_ladder)
    assert r["recall"] == pytest.approx(1.0) and r["precision"] == pytest.approx(1.0)  # pole, arms, antennas excused
    assert r["ancillary_recall"] < 0.5  # the ladder is missing
    only_structure = [k for k, c in enumerate(full.edge_class) if c != "other"]
    r2 = score_lattice(full, _copy(full, edges=full.edges[only_structure],
                                   classes=[full.edge_class[k] for k in only_structure]))
    assert r2["recall"] == pytest.approx(1.0) and r2["ancillary_recall"] < 0.1


def test_other_offset_same_place_same_score(truth):
    moved = _copy(truth, nodes=truth.nodes - [1000.0, 2000.0, 50.0], offset=truth.offset + [1000.0, 2000.0, 50.0])
    r = score_lattice(truth, moved)
    assert r["recall"] == pytest.approx(1.0) and r["joint_rmse"] == pytest.approx(0.0, abs=1e-9)


def test_deleting_a_member_lowers_recall_by_its_length(truth):
    L = truth.edge_lengths()
    total = _structural_length(truth)
    for cls in ("leg", "plan"):
        k = next(i for i, c in enumerate(truth.edge_class) if c == cls)
        keep = np.arange(truth.n_edges) != k
        damaged = _copy(truth, edges=truth.edges[keep], classes=[c for i, c in enumerate(truth.edge_class) if i != k])
        # near its ends the member lies within the tolerance of its neighbours at the joints
        fine = score_lattice(truth, damaged, tolerance=0.002)
        assert 1 - fine["recall"] == pytest.approx(L[k] / total, rel=0.01)
        r = score_lattice(truth, damaged, tolerance=0.05)
        drop = (1 - r["recall"]) * total
        assert L[k] - 0.3 < drop <= L[k] + 1e-9
        assert r["precision"] == pytest.approx(1.0)
        assert r["members_covered"] == pytest.approx(1 - 1 / r["truth_members"])
        assert r["members_with_pieces"] == pytest.approx(1 - 1 / r["truth_members"])


def test_spurious_member_lowers_precision(truth):
    n = truth.n_nodes
    nodes = np.vstack([truth.nodes, [[8.0, 8.0, 0.0], [8.0, 8.0, 2.0]]])
    edges = np.vstack([truth.edges, [[n, n + 1]]])
    r = score_lattice(truth, _copy(truth, nodes=nodes, edges=edges, classes=truth.edge_class + ["leg"]))
    total = truth.edge_lengths().sum()
    assert r["precision"] == pytest.approx(total / (total + 2.0), rel=1e-4)
    assert r["recall"] == pytest.approx(1.0)


def test_shifted_nodes_give_the_shift_as_joint_rmse(truth):
    d = np.array([0.03, 0.0, 0.0])
    r = score_lattice(truth, _copy(truth, nodes=truth.nodes + d), tolerances=[0.02, 0.05])
    assert r["joints_found"] == 1.0
    assert r["joint_rmse"] == pytest.approx(0.03, abs=1e-9) and r["joint_max"] == pytest.approx(0.03, abs=1e-9)
    assert r["recall"] == pytest.approx(1.0) and r["precision"] == pytest.approx(1.0)
    at2 = r["sweep"][0]
    assert at2["tolerance"] == 0.02 and at2["joints_found"] == 0.0 and at2["joint_rmse"] is None
    assert at2["recall"] < 0.3  # only members running along x stay within 2 cm
    d3 = np.array([0.02, 0.02, 0.01])  # |d| = 3 cm in an oblique direction
    r3 = score_lattice(truth, _copy(truth, nodes=truth.nodes + d3))
    assert r3["joint_rmse"] == pytest.approx(0.03, abs=1e-9)


def test_split_members_count_three_pieces(truth):
    nodes = [truth.nodes]
    edges, classes = [], []
    n = truth.n_nodes
    for k, (a, b) in enumerate(truth.edges):
        p, q = truth.nodes[a], truth.nodes[b]
        nodes.append([p + (q - p) / 3, p + 2 * (q - p) / 3])
        edges += [(a, n), (n, n + 1), (n + 1, b)]
        classes += [truth.edge_class[k]] * 3
        n += 2
    split = Lattice(np.vstack(nodes), np.array(edges), offset=truth.offset, edge_class=classes)
    r = score_lattice(truth, split)
    assert r["pieces_per_member"] == pytest.approx(3.0)
    assert r["recall"] == pytest.approx(1.0) and r["precision"] == pytest.approx(1.0)
    assert r["joints_found"] == 1.0 and r["class_accuracy"] == pytest.approx(1.0)


def test_wrong_classes_lower_class_accuracy(truth):
    wrong = ["diagonal" if c == "horizontal" else c for c in truth.edge_class]
    r = score_lattice(truth, _copy(truth, classes=wrong))
    hor = sum(l for l, c in zip(truth.edge_lengths(), truth.edge_class) if c == "horizontal")
    assert r["class_accuracy"] == pytest.approx(1 - hor / _structural_length(truth), abs=1e-6)
    assert r["class_confusion"]["horizontal"] == {"diagonal": pytest.approx(hor, abs=0.01)}
    assert r["recall"] == pytest.approx(1.0)
    unclassified = score_lattice(truth, _copy(truth, classes=[""] * truth.n_edges))
    assert unclassified["class_accuracy"] is None and unclassified["recall"] == pytest.approx(1.0)


def test_followed_paths_count_not_just_the_chords():
    t = Lattice(np.array([[0.0, 0, 0], [0, 0, 2.0], [1.0, 0, 0]]), np.array([[0, 1], [0, 2]]),
                edge_class=["leg", "horizontal"])
    t2 = Lattice(np.array([[0.0, 0, 0], [0, 0, 2.0], [1.0, 0, 0]]), np.array([[0, 1], [0, 2]]),
                 edge_paths=[np.array([[0, 0, 0], [0.2, 0, 1.0], [0, 0, 2.0]]), np.array([[0, 0, 0], [1.0, 0, 0]])],
                 edge_class=["leg", "horizontal"])
    bent = score_lattice(t, t2)
    straight = score_lattice(t, t2, use_paths=False)
    assert straight["recall"] == pytest.approx(1.0)
    assert bent["recall"] < 0.75 and bent["precision"] < 0.8
    assert bent["lattice_length"] == pytest.approx(1.0 + 2 * np.hypot(0.2, 1.0), rel=1e-6)


def test_empty_and_bad_input(truth):
    r = score_lattice(truth, Lattice.empty())
    assert r["recall"] == 0.0 and r["precision"] is None and r["joints_found"] == 0.0
    assert r["pieces_per_member"] is None
    assert "-" in format_score(r)
    with pytest.raises(ParameterError):
        score_lattice(truth, truth, tolerance=0)
    with pytest.raises(ParameterError):
        score_lattice(Lattice(np.zeros((2, 3)) + [[0, 0, 0], [1, 0, 0]], [[0, 1]], edge_class=["other"]), truth)
    bare = _copy(truth, classes=[""] * truth.n_edges)  # an unclassified truth: every member is structural
    rb = score_lattice(bare, truth)
    assert rb["truth_members"] == truth.n_edges and rb["recall"] == pytest.approx(1.0)
    assert rb["class_accuracy"] is None


def test_sweep_is_monotonic_on_a_jittered_lattice(truth):
    rng = np.random.default_rng(0)
    jit = _copy(truth, nodes=truth.nodes + rng.normal(0, 0.03, truth.nodes.shape))
    r = score_lattice(truth, jit, tolerances=[0.01, 0.02, 0.05, 0.1, 0.2])
    rec = [s["recall"] for s in r["sweep"]]
    prec = [s["precision"] for s in r["sweep"]]
    joints = [s["joints_found"] for s in r["sweep"]]
    assert rec == sorted(rec) and prec == sorted(prec) and joints == sorted(joints)
    assert rec[0] < 0.6 and rec[-1] == pytest.approx(1.0)
    table = format_score(r)
    assert "tol 1 cm" in table and "tol 20 cm" in table and "recall" in table


def test_score_command(tmp_path, truth, capsys):
    tpath = write_lattice_text(truth_for_file(truth), tmp_path / "truth.txt")
    k = next(i for i, c in enumerate(truth.edge_class) if c == "leg")
    keep = np.arange(truth.n_edges) != k
    damaged = _copy(truth, edges=truth.edges[keep], classes=[c for i, c in enumerate(truth.edge_class) if i != k])
    lpath = write_lattice_text(damaged, tmp_path / "lattice.txt")
    dpath = tmp_path / "lattice.dxf"
    write_dxf(damaged, dpath)
    jpath = tmp_path / "score.json"
    assert main(["score", str(tpath), str(lpath), "--sweep", "0.02", "0.1", "--json", str(jpath)]) == 0
    out = capsys.readouterr().out
    assert "recall" in out and "tol 10 cm" in out
    data = json.loads(jpath.read_text())
    assert 0.9 < data["recall"] < 1.0 and len(data["sweep"]) == 3
    assert main(["score", str(tpath), str(dpath)]) == 0
    out_dxf = capsys.readouterr().out
    assert out_dxf.split("\n")[3:5] == out.split("\n")[3:5] or "recall" in out_dxf
    assert main(["score", str(tpath), str(tmp_path / "missing.txt")]) == 2
    assert "file not found" in capsys.readouterr().err
    (tmp_path / "x.csv").write_text("1,2,3\n")
    assert main(["score", str(tpath), str(tmp_path / "x.csv")]) == 2
    assert "unknown lattice file type" in capsys.readouterr().err
    assert main(["score", str(tpath), str(lpath), "--tolerance", "-1"]) == 2
    assert "above 0" in capsys.readouterr().err
    # NaN is refused by the command like any bad tolerance (not blamed on the truth file)
    assert main(["score", str(tpath), str(lpath), "--tolerance", "nan"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: tolerances must be lengths in metres above 0 and at most 10, got nan") and str(tpath) not in err


def test_a_sampling_step_beyond_memory_is_refused_before_any_work(monkeypatch):
    import numpy as np

    from towerskel.core.errors import ParameterError
    from towerskel.core.lattice import Lattice
    from towerskel.core.score import score_lattice

    truth = Lattice(np.array([[0.0, 0, 0], [0, 0, 30.0]]), np.array([[0, 1]]), edge_class=["leg"])
    with pytest.raises(ParameterError, match=r"sampling step of 1e-07 m .* use a step of at least"):
        score_lattice(truth, truth, step=1e-7)
    assert score_lattice(truth, truth, step=0.01)["recall"] == 1.0
