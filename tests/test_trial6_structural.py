"""The sixth user trial, a structural engineer's: a free end a few decimetres from another member names that
member and where its line passes, so the modeller knows the joint to make (the AHN pylon's clean lattice has
98 free ends, 42 of them within 0.5 m of a member -- its traced braces stop 0.2-0.45 m short of the template
legs -- and 'analyse' said only 'it meets no other member')."""

from __future__ import annotations

from towerskel.core.lattice import Lattice
from towerskel.core.structural import build_frame_model
from towerskel.core.structural.mechanisms import find_mechanisms


def _cube_with(extra_nodes, extra_edges, extra_cls):
    nodes = [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0), (0, 0, 3), (2, 0, 3), (2, 2, 3), (0, 2, 3)]
    edges = [(0, 4), (1, 5), (2, 6), (3, 7), (4, 5), (5, 6), (6, 7), (7, 4), (0, 5), (1, 4), (1, 6), (2, 5),
             (2, 7), (3, 6), (3, 4), (0, 7), (4, 6)]
    cls = ["leg"] * 4 + ["horizontal"] * 4 + ["diagonal"] * 8 + ["plan"]
    return Lattice(nodes=nodes + extra_nodes, edges=edges + extra_edges, offset=[155000.0, 463000.0, 2.0],
                   edge_class=cls + extra_cls)


def _free_texts(lat):
    return [m.text for m in find_mechanisms(build_frame_model(lat)) if m.kind == "free end"]


def test_a_free_end_near_a_members_line_names_it_and_where():
    # a brace from foot 3 stopping 0.25 m short of leg 2-6, half way up it
    (text,) = _free_texts(_cube_with([(1.75, 2.0, 1.5)], [(3, 8)], ["diagonal"]))
    assert "it meets no other member (0.25 m from leg 2, its line between nodes 2 and 6, 1.50 m from node 2: " \
           "join it there, or delete it)" in text, text


def test_a_free_end_near_a_joint_names_the_joint_and_a_far_one_nothing():
    (near,) = _free_texts(_cube_with([(2.0, 2.15, 3.1)], [(7, 8)], ["horizontal"]))
    assert "(0.18 m from " in near and "its joint at node 6" in near, near
    (far,) = _free_texts(_cube_with([(1.0, 1.0, 4.5)], [(6, 8)], ["other"]))
    assert far.endswith("it meets no other member"), far


def test_a_frame_model_that_does_not_solve_is_not_told_to_use_frame_bracing():
    # a generated pylon's clean lattice (all frames) did not solve under its own weight and was told
    # '--bracing frame holds joints that truss members alone do not': it has no truss member
    from types import SimpleNamespace

    import numpy as np

    from towerskel.core.structural.analysis import check_solution

    lat = _cube_with([], [], [])
    loads = np.zeros((8, 3))
    loads[4:, 2] = -1000.0
    broken = SimpleNamespace(reactions=np.zeros((8, 3)), displacements=np.zeros((8, 3)))  # balances nothing
    frame = check_solution(build_frame_model(lat), loads, broken)
    assert frame.startswith("the stiffness matrix is singular") and "--bracing" not in frame, frame
    truss = check_solution(build_frame_model(lat, bracing="truss"), loads, broken)
    assert "--bracing frame holds joints that truss members alone do not" in truss, truss


def test_the_lattice_text_says_in_its_header_how_many_beams_are_inferred(tmp_path):
    # the AHN pylon's clean text said it only in the evidence JSON and the 'origin' column of 293 attr rows
    import numpy as np

    from towerskel.core import read_lattice_text, write_lattice_text

    lat = _cube_with([], [], [])
    origin = np.array(["measured"] * lat.n_edges, dtype=object)
    origin[[0, 3]] = "template"
    origin[5] = "unsupported"
    lat.edge_attrs["origin"] = origin
    path = write_lattice_text(lat, tmp_path / "t.txt")
    head = path.read_text().splitlines()[:6]
    assert ("# 3 of the 17 beams are inferred (2 template, 1 unsupported), the points do not back them: their attr "
            "rows' origin is not 'measured'; check them before any analysis.") in head, head
    assert list(read_lattice_text(path).edge_attrs["origin"]) == list(origin)
    lat.edge_attrs["origin"][:] = "measured"
    assert not any("inferred" in line for line in write_lattice_text(lat, tmp_path / "m.txt").read_text().splitlines()[:6])


def test_the_ifc_warning_without_a_crs_names_a_national_grid_beside_utm(tmp_path):
    # the AHN pylon (RD New coordinates, its LAZ names no CRS) was told 'give --crs (e.g. EPSG:32631)', a UTM zone
    from towerskel.core.export.bim import write_bim_outputs

    lat = _cube_with([], [], [])
    lat.offset[:] = [228903.0, 578611.0, 6.0]
    _, summary = write_bim_outputs(lat, {"ifc": tmp_path / "t.ifc"})
    (warning,) = [w for w in summary["warnings"] if "no CRS is known" in w]
    assert "EPSG:28992 RD New" in warning and "EPSG:32631 UTM zone 31N" in warning, warning


def test_a_lattice_read_from_its_ifc_keeps_its_node_ids(tmp_path):
    # 'analyse tower_clean.ifc' named node 31 what 'analyse tower_clean.txt' (and Blender) call node 94: the IFC
    # reader numbered the joints in the order it met the members' ends
    import numpy as np

    from towerskel.core.export.ifc import read_ifc, write_ifc

    lat = _cube_with([(1.0, 1.0, 4.5), (9.0, 9.0, 9.0)], [(6, 8)], ["other"])  # node 9 carries no member
    order = np.random.default_rng(3).permutation(lat.n_edges)
    lat = Lattice(nodes=lat.nodes, edges=lat.edges[order], offset=lat.offset,
                  edge_class=[lat.edge_class[k] for k in order])
    write_ifc(lat, tmp_path / "t.ifc")
    back = read_ifc(tmp_path / "t.ifc")
    assert np.array_equal(back.edges, lat.edges) and "node_ids" not in back.meta
    assert np.abs(back.global_nodes() - lat.global_nodes()[:9]).max() < 1e-6
    # a gap in the ids (the last joint's members deleted): the others keep their ids in the model
    gap = Lattice(nodes=lat.nodes, edges=lat.edges[[k for k in range(lat.n_edges) if 0 not in lat.edges[k]]],
                  offset=lat.offset)
    write_ifc(gap, tmp_path / "g.ifc")
    back = read_ifc(tmp_path / "g.ifc")
    assert back.meta["node_ids"] == list(range(1, 9))
    assert sorted(build_frame_model(back).node_of.tolist()) == list(range(1, 9))
    (free,) = _free_texts(back)
    assert "at node 8 " in free, free


def test_analyse_names_the_inferred_legs_to_check_first():
    # 'analyse' of the AHN pylon counted 49 inferred elements and named none: 38 of them legs, 79 m of load path
    import numpy as np

    from towerskel.core.structural.analysis import analyse, model_summary, summary_lines

    lat = _cube_with([], [], [])
    origin = np.array(["measured"] * lat.n_edges, dtype=object)
    origin[[1, 2, 9]] = "template"  # legs 1 and 2 (3 m each), diagonal 9
    lat.edge_attrs["origin"] = origin
    lat.nodes[6, 2] = 3.5  # leg 2 the longer one now
    model = build_frame_model(lat)
    summary = model_summary(model)
    assert [d["member"] for d in summary["inferred_legs"]] == [2, 1], summary["inferred_legs"]
    line = summary_lines(analyse(model))[1]
    assert line.startswith("inferred: 3 of the 17 elements") and line.endswith(
        "; 2 of them legs, 6.5 m of the tower's load path: check them first, longest first: leg 2 (3.50 m), "
        "leg 1 (3.00 m)"), line


def test_an_appliance_whose_up_was_found_pointing_down_is_placed_upright_in_the_ifc(tmp_path):
    # the default tower's panel P01 (generate --points 1000000 --seed 3, run --clean --appliances) was found
    # with up (-0.01, -0.0006, -1.0): its IfcCommunicationsAppliance stood on its head (placement z down)
    import numpy as np

    from towerskel.core.export.ifc import write_ifc
    from towerskel.core.export.ifc_appliances import read_ifc_appliances
    from towerskel.core.inventory.record import ApplianceRecord

    rec = ApplianceRecord(type="panel", centre=(155001.0, 463001.0, 30.0), length_m=1.3, width_m=0.3, depth_m=0.1,
                          up=(-0.01, 0.0, -1.0), boresight=(0.0, 1.0, 0.0), id="P01")
    lat = _cube_with([], [], [])
    (got,) = read_ifc_appliances(write_ifc(lat, tmp_path / "t.ifc", appliances=[rec]))
    assert got.up[2] > 0.99, got.up
    assert np.abs(np.subtract(got.centre, rec.centre)).max() < 1e-6 and np.allclose(got.size, rec.size)
    assert abs(got.azimuth_deg - rec.azimuth_deg) < 1e-6 and abs(got.tilt_deg - rec.tilt_deg) < 1e-6
