"""The lattice text format: exact round trip and clear errors on bad files."""

import numpy as np
import pytest

from towerskel.core.errors import InputFileError
from towerskel.core.export.text_format import SIGNATURE, read_lattice_text, write_lattice_text
from towerskel.core.lattice import NODE_END, NODE_JOINT, NODE_JUNCTION, Lattice


def _lattice(offset=(0.0, 0.0, 0.0)):
    rng = np.random.default_rng(3)
    nodes = rng.uniform(-5, 40, size=(6, 3))
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 1], [4, 5], [1, 0]])  # parallel and reversed edges
    paths = [nodes[[a, b]] for a, b in edges]
    paths[4] = np.vstack([nodes[0], rng.uniform(0, 1, size=(5, 3)), nodes[1]])
    paths[6] = np.vstack([nodes[1], [[0.1, 0.2, 0.3]], nodes[0]])
    return Lattice(nodes, edges, offset=offset, node_points=[5, 0, 12, 7, 1, 99],
                   node_kind=[NODE_END, NODE_JUNCTION, NODE_JOINT, 0, NODE_END, NODE_END],
                   edge_paths=paths, edge_voxels=[3, 4, 5, 6, 7, 8, 9],
                   edge_class=["leg", "diagonal", "", "plan", "other", "horizontal", ""],
                   meta={"source": "tower 1.ply", "params": {"resolution": 0.05, "threshold": 3}})


def _assert_same(a: Lattice, b: Lattice, tol=1e-9):
    assert a.n_nodes == b.n_nodes and a.n_edges == b.n_edges
    assert np.abs(a.nodes - b.nodes).max(initial=0) <= tol
    assert np.array_equal(a.edges, b.edges)
    assert a.edge_class == b.edge_class
    assert np.array_equal(a.node_points, b.node_points)
    assert np.array_equal(a.node_kind, b.node_kind)
    assert np.array_equal(a.edge_voxels, b.edge_voxels)
    assert np.array_equal(a.offset, b.offset)
    for p, q in zip(a.edge_paths, b.edge_paths):
        assert p.shape == q.shape
        assert np.abs(p - q).max() <= tol


def test_round_trip_is_exact_with_parallel_edges_classes_paths(tmp_path):
    lat = _lattice()
    f = write_lattice_text(lat, tmp_path / "l.txt", header={"threshold": np.int64(3), "resolution": np.float64(0.05)})
    back = read_lattice_text(f)
    _assert_same(lat, back, tol=0.0)
    assert back.meta == {"source": "tower 1.ply", "params": {"resolution": 0.05, "threshold": 3},
                         "threshold": 3, "resolution": 0.05}
    # a second round trip writes the identical file
    f2 = write_lattice_text(back, tmp_path / "l2.txt")
    assert f2.read_text() == f.read_text()


def test_georeferenced_offset_keeps_sub_millimetre(tmp_path):
    off = np.array([155000.0, 463000.0, 12.0]) * [10, 1, 1]  # x at 1.55e6 m
    lat = _lattice(offset=off)
    lat.nodes += 0.0004567  # below a millimetre
    back = read_lattice_text(write_lattice_text(lat, tmp_path / "g.txt"))
    _assert_same(lat, back, tol=1e-9)
    # the file holds real-world coordinates a GIS can use directly
    rows = [l.split() for l in (tmp_path / "g.txt").read_text().splitlines() if l.startswith("node ")]
    x0 = float(rows[0][2])
    assert x0 == pytest.approx(lat.nodes[0, 0] + off[0], abs=1e-9)
    assert x0 > 1.5e6


def test_non_integer_offset_round_trip(tmp_path):
    lat = _lattice(offset=(123456.789, -98765.4321, 0.5))
    back = read_lattice_text(write_lattice_text(lat, tmp_path / "g.txt"))
    _assert_same(lat, back, tol=1e-9)


def test_meta_keys_that_clash_with_structural_keys_survive(tmp_path):
    lat = _lattice()
    lat.meta = {"offset": "mine", "meta.x": 1, "nodes": [1, 2]}
    back = read_lattice_text(write_lattice_text(lat, tmp_path / "m.txt"))
    assert back.meta == lat.meta
    assert np.array_equal(back.offset, lat.offset)


def test_empty_lattice_round_trip(tmp_path):
    lat = Lattice.empty(offset=[1e6, 2e6, 0], meta={"note": "empty volume"})
    back = read_lattice_text(write_lattice_text(lat, tmp_path / "e.txt"))
    assert back.n_nodes == 0 and back.n_edges == 0
    assert back.meta == {"note": "empty volume"}
    assert np.array_equal(back.offset, [1e6, 2e6, 0])


def test_without_paths_beams_are_straight(tmp_path):
    lat = _lattice()
    f = write_lattice_text(lat, tmp_path / "s.txt", include_paths=False)
    assert "\npath " not in f.read_text()
    back = read_lattice_text(f)
    assert all(len(p) == 2 for p in back.edge_paths)
    assert np.array_equal(back.edges, lat.edges)


def test_rows_parse_as_a_whitespace_table(tmp_path):
    lat = _lattice()
    f = write_lattice_text(lat, tmp_path / "t.txt")
    rows = [l.split() for l in f.read_text().splitlines() if l.strip() and not l.startswith("#")]
    beams = [r for r in rows if r[0] == "beam"]
    nodes = [r for r in rows if r[0] == "node"]
    assert len(nodes) == 6 and all(len(r) == 8 for r in nodes)
    assert len(beams) == 7 and all(len(r) == 7 for r in beams)
    assert [r[6] for r in beams] == ["leg", "diagonal", "-", "plan", "other", "horizontal", "-"]
    assert [int(r[5]) for r in nodes] == lat.degree().tolist()
    assert [float(r[4]) for r in beams] == pytest.approx(lat.edge_lengths(), abs=1e-6)


def test_hand_edited_ids_are_renumbered(tmp_path):
    f = tmp_path / "hand.txt"
    f.write_text(SIGNATURE + "\n"
                 "# written by hand: no counts, sparse ids, minimal columns\n"
                 "node 10 0 0 0\n"
                 "node 5 1 0 0 0 0 end\n"
                 "\n"
                 "beam 7 10 5\n"
                 "beam 2 5 10 1.0 4 leg\n")
    lat = read_lattice_text(f)
    assert lat.nodes.tolist() == [[1, 0, 0], [0, 0, 0]]  # id 5 first
    assert lat.edges.tolist() == [[0, 1], [1, 0]]  # beam 2 first
    assert lat.edge_class == ["leg", ""]
    assert lat.edge_voxels.tolist() == [4, 0]
    assert lat.node_kind[0] == NODE_END


BAD = {
    "empty": ("", 1, "empty file"),
    "foreign": ("ply\nformat ascii 1.0\n", 1, "not a TowerSkel lattice"),
    "version": ("# towerskel-lattice 9\n", 1, "version 9"),
    "bad_number": (SIGNATURE + "\nnode 0 1.0 abc 0\n", 2, "'abc'"),
    "nan": (SIGNATURE + "\nnode 0 1.0 nan 0\n", 2, "finite"),
    "short_node": (SIGNATURE + "\nnode 0 1.0\n", 2, "node row"),
    "dup_node": (SIGNATURE + "\nnode 0 0 0 0\nnode 0 1 1 1\n", 3, "appears twice"),
    "unknown_node": (SIGNATURE + "\nnode 0 0 0 0\nnode 1 1 0 0\nbeam 0 0 4\n", 4, "node 4"),
    "self_loop": (SIGNATURE + "\nnode 0 0 0 0\nbeam 0 0 0\n", 3, "itself"),
    "row_type": (SIGNATURE + "\nnode 0 0 0 0\nvertex 1 2 3\n", 3, "unknown row type"),
    "header_json": (SIGNATURE + "\n#: resolution = 0.05m\n", 2, "not valid JSON"),
    "offset": (SIGNATURE + "\n#: offset = [1, 2]\n", 2, "offset"),
    "truncated": (SIGNATURE + "\n#: nodes = 3\nnode 0 0 0 0\nnode 1 1 0 0\n", 2, "header says 3 nodes"),
    "orphan_path": (SIGNATURE + "\nnode 0 0 0 0\nnode 1 1 0 0\nbeam 0 0 1\npath 3 0 0 0 0\npath 3 1 1 0 0\n", 5,
                    "beam 3"),
    "kind": (SIGNATURE + "\nnode 0 0 0 0 0 0 corner\n", 2, "node kind"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_malformed_files_name_file_and_line(tmp_path, name):
    text, line, words = BAD[name]
    f = tmp_path / f"{name}.txt"
    f.write_text(text)
    with pytest.raises(InputFileError) as exc:
        read_lattice_text(f)
    msg = str(exc.value)
    assert msg.startswith(str(f))
    assert f"line {line}:" in msg
    assert words in msg
    assert "\n" not in msg


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(InputFileError, match="no such file"):
        read_lattice_text(tmp_path / "nope.txt")
    with pytest.raises(InputFileError, match="folder"):
        read_lattice_text(tmp_path)


def test_binary_file_is_refused(tmp_path):
    f = tmp_path / "b.txt"
    f.write_bytes(b"\xff\xfe\x00\x01" * 10)
    with pytest.raises(InputFileError, match="not a text file"):
        read_lattice_text(f)


def test_failed_write_leaves_no_file(tmp_path):
    lat = _lattice()
    lat.edge_class[0] = "two words"
    with pytest.raises(ValueError):
        write_lattice_text(lat, tmp_path / "x.txt")
    assert list(tmp_path.iterdir()) == []


def test_local_coordinates_file_is_read_with_its_offset(tmp_path):
    f = tmp_path / "local.txt"
    f.write_text(SIGNATURE + "\n"
                 '#: coordinates = "local"\n'
                 "#: offset = [1000.0, 2000.0, 0.0]\n"
                 "node 0 1 2 3\nnode 1 4 5 6\nbeam 0 0 1 0 0 leg\n")
    lat = read_lattice_text(f)
    assert lat.nodes.tolist() == [[1, 2, 3], [4, 5, 6]]
    assert lat.global_nodes()[0].tolist() == [1001, 2002, 3]
    assert lat.edge_class == ["leg"]
