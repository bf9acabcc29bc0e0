"""The sparse path's clean lattice tied into one structure (core/sparse/tie.py): free ends tied to the member
they stop short of, pieces hanging on one node held at a second, free leg tops tied -- within the tolerance."""

from __future__ import annotations

import numpy as np

from towerskel.core.cloud import PointCloud
from towerskel.core.export.bim import BimOptions, frame_model
from towerskel.core.job import JobSpec, run_job
from towerskel.core.lattice import Lattice
from towerskel.core.pipeline import PipelineParams
from towerskel.core.sparse.tie import tie_structure
from towerskel.core.structural.mechanisms import find_mechanisms
from towerskel.core.synthetic.pylons import CLASS_PYLON, pylon_spec, sample_pylon


def _kinds(lat) -> dict:
    out = {}
    for m in find_mechanisms(frame_model(lat, None, BimOptions())):
        out[m.kind] = out.get(m.kind, 0) + 1
    return out


def _frame():
    """A 2 m square body 6 m high: four legs in two stretches, a top frame on two sides only (leg 3's top free),
    a horizontal stopping 0.3 m short of leg 1, an arm of two members hanging on leg 0's top joint."""
    c = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], dtype=float)
    nodes = [np.r_[p, z] for z in (0.0, 3.0, 6.0) for p in c]  # node 4 * level + leg
    edges, cls = [], []
    for leg in range(4):
        for lv in range(2):
            edges.append((4 * lv + leg, 4 * (lv + 1) + leg))
            cls.append("leg")
    for leg in range(2):  # the top frame and upper diagonals in faces 0 and 1: leg 3's top (node 11) free
        edges += [(8 + leg, 9 + leg), (4 + leg, 9 + leg)]
        cls += ["horizontal", "diagonal"]
    for leg in range(4):  # mid-height frame, diagonals in each face below it
        edges += [(4 + leg, 4 + (leg + 1) % 4), (leg, 4 + (leg + 1) % 4)]
        cls += ["horizontal", "diagonal"]
    nodes.append(np.array([0.0, 1.7, 6.0]))  # a horizontal from leg 0's top stopping 0.3 m short of leg 3's...
    edges.append((8, 12))  # ...top chain (it runs to x 0, y 2): its end 0.3 m from leg 3's top node
    cls.append("horizontal")
    nodes += [np.array([-3.0, 0.0, 6.0]), np.array([-3.0, 0.0, 5.0])]  # an arm on node 8 alone
    edges += [(8, 13), (13, 14)]
    cls += ["arm", "arm"]
    nodes.append(np.array([-0.2, 0.0, 5.2]))  # its bottom end 0.2 m from leg 0's line: a join within tolerance
    edges.append((14, 15))
    cls.append("arm")
    return Lattice(np.array(nodes), np.array(edges), edge_class=cls,
                   edge_attrs={"origin": ["measured"] * len(edges)})


def test_free_ends_joined_and_pieces_held_within_the_tolerance():
    lat = _frame()
    before = _kinds(lat)
    assert before.get("free end", 0) >= 2  # the short horizontal and the arm's end
    out, report = tie_structure(lat, 0.4)
    after = _kinds(out)
    assert after.get("free end", 0) == 0 and after.get("hangs on one node", 0) == 0, after
    assert report["free_ends_joined"] >= 2
    # the arm's end joined onto leg 0 between its joints: that leg split there, a joint at z 5.2
    z = out.nodes[:, 2]
    assert np.any((np.abs(out.nodes[:, 0]) < 1e-9) & (np.abs(out.nodes[:, 1]) < 1e-9) & (np.abs(z - 5.2) < 1e-9))
    # no member moved: the members other than the ties are the input's, split (the same length), and each tie
    # (origin bridge) is at most the tolerance long
    origin = np.asarray(out.edge_attrs["origin"], dtype=object)
    length = out.edge_lengths()
    assert abs(length[origin != "bridge"].sum() - lat.edge_lengths().sum()) < 1e-9
    assert (origin == "bridge").any() and length[origin == "bridge"].max() <= 0.4 + 1e-9


def test_nothing_joined_beyond_the_tolerance():
    lat = _frame()
    out, report = tie_structure(lat, 0.1)  # the short horizontal stops 0.3 m short, the arm's end 0.2 m off
    assert report["free_ends_joined"] == 0 and report["pieces_held"] == 0
    assert _kinds(out).get("free end", 0) >= 2


def test_a_free_leg_top_is_tied_to_the_next_leg_as_an_inferred_member():
    lat = _frame()
    out, report = tie_structure(lat, 0.4)
    assert report["leg_tops_tied"] == 0  # leg 3's top was reached by the short horizontal (joined to it)
    keep = np.array([set(e) != {8, 12} for e in lat.edges.tolist()])
    bare = lat.select_edges(keep)  # without that horizontal leg 3's top is free
    out, report = tie_structure(bare, 0.4)
    assert report["leg_tops_tied"] == 1
    origin = np.asarray(out.edge_attrs["origin"], dtype=object)
    assert (origin == "bridge").sum() == sum(report[k] for k in ("free_ends_joined", "pieces_held", "pieces_tied",
                                                                 "leg_tops_tied"))
    top = [k for k, (a, b) in enumerate(out.edges.tolist()) if origin[k] == "bridge"
           and {tuple(out.nodes[a]), tuple(out.nodes[b])} & {(0.0, 2.0, 6.0)}]
    assert len(top) == 1 and abs(out.edge_lengths()[top[0]] - 2.0) < 1e-9  # to leg 0's or leg 2's top, 2 m off
    assert _kinds(out).get("free end", 0) == 0


def test_a_generated_sparse_pylon_has_no_piece_hanging_on_one_node():
    """A generated airborne single pylon (density 20): its clean lattice had three pieces hanging on one node
    (cross-arm pieces) and free ends within the tolerance of a member; tied, none."""
    cloud, _, _ = sample_pylon(pylon_spec("single", 1, density=20.0), 1)
    keep = cloud.classification == CLASS_PYLON
    cloud = PointCloud(cloud.xyz[keep], offset=cloud.offset, classification=cloud.classification[keep])
    lat = run_job(JobSpec(cloud=cloud, params=PipelineParams(resolution=None, threshold=None), clean=True)).clean
    tied = lat.meta["tied"]
    assert tied["free_ends_joined"] + tied["pieces_held"] + tied["pieces_tied"] >= 1
    model = frame_model(lat, None, BimOptions())
    mech = find_mechanisms(model)
    assert not [m for m in mech if m.kind == "hangs on one node"], [m.text for m in mech][:3]
    near = [m for m in mech if m.kind == "free end" and "join it there" in m.text]
    tol = tied["tolerance_m"]
    assert all(float(m.text.split("(")[2].split(" m from")[0]) > tol for m in near), [m.text for m in near]
