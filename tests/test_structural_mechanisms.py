"""The truss model's braces continuous through the joints nothing else holds, and the pieces that hang on one node.

A truss model (``--bracing truss``) of a lattice whose X braces cross at a joint, or whose horizontal has a
mid-joint, had no stiffness across those joints (only pin-ended members in one plane or on one line meet there):
every such model was singular.  The member running straight through the joint is now continuous there (frame
elements, bending released at its other ends), as a brace is one angle bolted through the crossing.  A lattice
whose piece hangs on one joint (a leg's loose top chain, a cross-arm or a top joined by one node) is a
near-mechanism in a frame model: the piece is named before solving, and can be left out.
"""

import numpy as np
import pytest

from towerskel.core.lattice import Lattice
from towerskel.core.structural import build_frame_model
from towerskel.core.structural.analysis import analyse, summary_lines
from towerskel.core.structural.mechanisms import dangling_mask, find_mechanisms
from towerskel.core.structural.pieces import hanging_pieces
from towerskel.core.structural.opensees import run_case
from towerskel.core.structural.sections import PrismaticSection

from test_structural import _crossed_panel


def test_a_beam_continuous_through_its_mid_joint_is_simply_supported_on_the_legs():
    """Two fixed-foot legs h high, a horizontal L long between their tops with a joint at midspan, P down there:
    with truss bracing the horizontal's halves are one beam pinned to the legs -- midspan deflection
    P L^3 / (48 E I) plus the legs' shortening P h / (2 E A), no moment in the legs."""
    h, span, P = 3.0, 4.0, 2e3
    lat = Lattice(nodes=[(0, 0, 0), (0, 0, h), (span, 0, 0), (span, 0, h), (span / 2, 0, h)],
                  edges=[(0, 1), (2, 3), (1, 4), (4, 3)], edge_class=["leg", "leg", "horizontal", "horizontal"])
    model = build_frame_model(lat, bracing="truss", support="fixed")
    mid = int(np.flatnonzero(model.node_of == 4)[0])
    assert list(model.continuous_nodes) == [mid] and model.element_type == ["frame"] * 4
    rel = model.end_released()
    assert rel[:2].sum() == 0 and rel[2:].sum() == 2  # the legs whole, the beam pinned at its two leg ends only
    assert not rel[2:][model.elements[2:] == mid].any()
    ib, ileg, area = 2e-6, 4e-6, 1e-3
    model.sections = [PrismaticSection("leg", area, ileg, 1e-6), PrismaticSection("beam", area, ib, 1e-6)]
    model.section_of = np.array([0, 0, 1, 1])
    loads = np.zeros((model.n_nodes, 3))
    loads[mid, 2] = -P
    r = run_case(model, loads)
    assert r.converged
    E = model.steel.E
    assert r.displacements[mid, 2] == pytest.approx(-(P * span ** 3 / (48 * E * ib) + P * h / (2 * E * area)),
                                                     rel=1e-6)
    assert r.reactions[:, 0] == pytest.approx([0.0, 0.0], abs=1e-6 * P)  # pinned to the legs: no sway force
    # as pin-ended trusses alone the mid-joint has nothing across it: singular
    bare = build_frame_model(lat, bracing="truss", support="fixed", continuous=False)
    assert [m.kind for m in find_mechanisms(bare)] == ["zero stiffness"]
    assert not run_case(bare, loads).converged


@pytest.mark.parametrize("jitter", [0.0, 0.002])
def test_a_truss_model_of_crossed_bracing_solves_with_the_braces_continuous_through_the_crossings(jitter):
    lat = _crossed_panel(jitter=jitter)
    truss_model = build_frame_model(lat, bracing="truss")
    assert len(truss_model.continuous_nodes) == 12  # every face's crossing, one per face and panel
    for i in truss_model.continuous_nodes:  # one brace through it (2 frames), the other pinned to it (2 trusses)
        at = np.flatnonzero((truss_model.elements == i).any(axis=1))
        assert sorted(truss_model.element_type[k] for k in at) == ["frame", "frame", "truss", "truss"]
    assert not find_mechanisms(truss_model)
    truss = analyse(truss_model, lateral_force=10e3)
    frame = analyse(build_frame_model(lat), lateral_force=10e3)
    for res in (truss, frame):
        sw, lat_case = res["self_weight"], res["lateral"]
        assert sw["converged"] and lat_case["converged"] and "warning" not in sw
        assert sw["reaction_kN"][2] == pytest.approx(sw["weight_kN"], rel=1e-9)
        assert lat_case["reaction_kN"][0] == pytest.approx(-10.0, rel=1e-9)
    # pinned braces: a little softer than rigid joints, not a different structure
    ratio = truss["lateral"]["top_displacement_mm"] / frame["lateral"]["top_displacement_mm"]
    assert 1.0 <= ratio < 1.2
    assert any(line.startswith("truss bracing: 12 joint(s)") for line in summary_lines(truss))


def _tower_with_loose_pieces():
    """The crossed panel tower with a chain of 3 members hanging out from a top corner and a small triangle joined
    to another top corner by one node; and a single free brace on a third."""
    lat = _crossed_panel()
    nodes = [tuple(v) for v in lat.nodes]
    edges = [tuple(e) for e in lat.edges]
    cls = list(lat.edge_class)
    top = [i for i, v in enumerate(nodes) if v[2] == 9.0]
    a, b, c = top[0], top[1], top[2]
    x, y, z = nodes[a]
    chain = []
    for k in range(3):  # out along -x from the corner: 4.5 m of cantilever
        nodes.append((x - 1.5 * (k + 1), y, z))
        edges.append((a if k == 0 else len(nodes) - 2, len(nodes) - 1)); cls.append("other")
        chain.append(len(edges) - 1)
    x, y, z = nodes[b]
    nodes += [(x + 1.0, y, z + 1.0), (x + 1.0, y, z + 2.0)]
    p, q = len(nodes) - 2, len(nodes) - 1
    edges += [(b, p), (p, q), (q, b)]; cls += ["other"] * 3
    triangle = [len(edges) - 3, len(edges) - 2, len(edges) - 1]
    x, y, z = nodes[c]
    nodes.append((x, y, z + 1.0))
    edges.append((c, len(nodes) - 1)); cls.append("diagonal")  # a truss element with --bracing truss
    single = len(edges) - 1
    return Lattice(nodes=nodes, edges=edges, offset=[0.0, 0.0, 0.0], edge_class=cls), a, b, chain, triangle, single


def test_pieces_hanging_on_one_node_are_named_before_solving_and_can_be_left_out():
    lat, a, b, chain, triangle, single = _tower_with_loose_pieces()
    model = build_frame_model(lat)
    mech = find_mechanisms(model)
    hang = [m for m in mech if m.kind == "hangs on one node"]
    assert sorted(sorted(m.members) for m in hang) == sorted([chain, triangle])  # the chain once, not its tail too
    by_hinge = {m.nodes[0]: m for m in hang}
    assert set(by_hinge) == {a, b}
    assert "3 members hang on node" in by_hinge[a].text and "out to node" in by_hinge[a].text
    free = [m for m in mech if m.kind == "free end"]
    assert sorted(m.members[0] for m in free) == sorted([chain[-1], single])
    # the sound tower alone has no piece on one node: a crossing's four braces or a leg joint are no hinge
    sound = build_frame_model(_crossed_panel())
    assert hanging_pieces(sound.n_nodes, sound.elements, sound.support_nodes) == []
    left = dangling_mask(model)
    assert sorted(int(e) for e in model.edge_of[left]) == sorted(chain + triangle + [single])
    whole = analyse(model, lateral_force=1e3)
    assert "warning" in whole["self_weight"]  # the 4.5 m cantilever of a brace-sized angle sags by metres
    kept = analyse(model, lateral_force=1e3, leave_out_hanging=True)
    sw = kept["self_weight"]
    assert sw["converged"] and "warning" not in sw
    assert sorted(kept["analysed"]["left_out_hanging"]) == sorted(chain + triangle + [single])
    lines = summary_lines(kept)
    assert any(line.startswith("warning: left out of the analysis as asked: 7 member(s)") for line in lines)
    assert any("(the part analysed)" in line for line in lines)
    # as a truss model the loose pieces are a mechanism no solver gets past: the message says how to go on
    truss = analyse(build_frame_model(lat, bracing="truss"), lateral_force=1e3)
    assert not truss["self_weight"]["converged"] and "--leave-out-hanging" in truss["self_weight"]["message"]
    assert analyse(build_frame_model(lat, bracing="truss"), lateral_force=1e3,
                   leave_out_hanging=True)["self_weight"]["converged"]


def test_the_staad_file_holds_the_continuous_braces_pin_ended_ends(tmp_path):
    from towerskel.core.structural.staad import read_staad, write_staad

    model = build_frame_model(_crossed_panel(), bracing="truss")
    st = read_staad(write_staad(model, tmp_path / "x.std", lateral_force=1e3))
    rel = model.end_released()
    want = {k + 1: {w: {"MY", "MZ"} for end, w in ((0, "START"), (1, "END")) if rel[k, end]}
            for k in np.flatnonzero(rel.any(axis=1))}
    assert st.releases == want and len(want) == 24  # each crossing's brace: two halves, pinned at the legs
    assert st.truss == {k + 1 for k, t in enumerate(model.element_type) if t == "truss"}
