"""The finite-element model: sections, member measures, OpenSees against closed forms, mechanisms, STAAD.

Closed forms: a symmetric two-bar truss under a vertical load at the apex
(bar force ``P / (2 sin t)``, apex deflection ``P L / (2 E A sin² t)``) and
a fixed-base portal frame under a horizontal load at the beam (sway
``H h³ (2 + 3k) / (12 E Ic (1 + 6k))``, ``k = (Ib / L) / (Ic / h)``, axial
and shear deformation left out: the sections are axially stiff).
"""

import subprocess
import sys

import numpy as np
import pytest

from towerskel.core.errors import InputFileError, ParameterError, TowerSkelError
from towerskel.core.lattice import Lattice
from towerskel.core.structural import MemberMeasures, build_frame_model, measure_members
from towerskel.core.structural.analysis import analyse, summary_lines
from towerskel.core.structural.mechanisms import find_mechanisms
from towerskel.core.structural.opensees import run_case, write_opensees_script
from towerskel.core.structural.sections import ANGLE, TUBE, PrismaticSection, section_for
from towerskel.core.structural.staad import read_staad, write_staad
from towerskel.core.synthetic.members import profile_uv


# ------------------------------------------------------------------ sections
def test_equal_angle_properties_match_the_thin_walled_formulas():
    s = section_for(0.1004, ANGLE)  # rounded to whole millimetres, t = b / 10
    assert s.name == "L100x100x10" and s.width == pytest.approx(0.1) and s.thickness == pytest.approx(0.01)
    assert s.area == pytest.approx(19.0e-4)  # t (2b - t); EN 10056-1 lists 19.2 cm² with the root radius
    assert s.centroid == pytest.approx(0.02868, abs=1e-5)  # e; the table's 28.2 mm includes the root radius
    assert s.inertia == pytest.approx(1.80e-6, rel=0.01)  # the table's 177 cm⁴
    tube = section_for(0.1143, TUBE)
    assert tube.name == "CHS114x6"
    d, t = 0.114, 0.006
    assert tube.area == pytest.approx(np.pi * (d ** 2 - (d - 2 * t) ** 2) / 4)
    assert tube.torsion == pytest.approx(2 * tube.inertia)
    assert section_for(0.004, ANGLE).width == pytest.approx(0.02)  # never below 20 mm


# ------------------------------------------------------------------ measures
def _member_cloud(rng, a, b, width, code, n, noise):
    """Points on the surface of a straight member a-b of the generator's section ``code`` (0 angle, 2 round)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    u = (b - a) / np.linalg.norm(b - a)
    e1 = np.cross(u, [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    t = rng.random(n)
    pu, pv = profile_uv(rng.random(n), code, np.full(n, width), np.full(n, width))
    return a + t[:, None] * (b - a) + pu[:, None] * e1 + pv[:, None] * e2 + rng.normal(0, noise, (n, 3))


def test_member_widths_and_shapes_are_measured_in_the_cloud():
    rng = np.random.default_rng(4)
    lat = Lattice(nodes=[(0, 0, 0), (0, 0, 4), (3, 0, 0), (3, 0, 4), (6, 0, 0), (6, 0.0, 0.3)],
                  edges=[(0, 1), (2, 3), (4, 5)], edge_class=["leg", "other", "diagonal"])
    xyz = np.vstack([_member_cloud(rng, (0, 0, 0), (0, 0, 4), 0.10, 0, 6000, 0.005),
                     _member_cloud(rng, (3, 0, 0), (3, 0, 4), 0.114, 2, 6000, 0.005),
                     _member_cloud(rng, (6, 0, 0), (6, 0, 0.3), 0.06, 0, 15, 0.005)])  # too few points
    m = measure_members(lat, xyz)
    assert list(m.measured) == [True, True, False]
    assert m.kind[:2] == ["angle", "tube"]
    assert m.width[0] == pytest.approx(0.10, rel=0.05) and m.width[1] == pytest.approx(0.114, rel=0.03)
    assert m.width[2] == 0.06 and m.kind[2] == "angle"  # the class default
    assert np.all(m.width_sigma[:2] < 0.005) and np.all(m.residual[:2] < 0.02)
    assert m.points[0] > 2000 and m.points[1] > 2000
    sections, of = m.sections()
    assert [sections[i].kind for i in of] == ["angle", "tube", "angle"]
    s = m.summary(lat.edge_class)
    assert s["measured"] == 2 and s["by_class"]["other"]["tubes"] == 1


# ------------------------------------------------------------------ closed forms
def test_two_bar_truss_matches_the_closed_form():
    a, h, P = 3.0, 4.0, 10e3
    lat = Lattice(nodes=[(-a, 0, 0), (a, 0, 0), (0, 0, h)], edges=[(0, 2), (1, 2)], edge_class=["diagonal"] * 2)
    model = build_frame_model(lat, bracing="truss")
    assert list(model.support_nodes) == [0, 1] and model.element_type == ["truss", "truss"]
    loads = np.zeros((3, 3))
    loads[2, 2] = -P
    # a two-bar truss in 3-D has no stiffness out of its plane: a mechanism, and OpenSees finds it singular
    mech = find_mechanisms(model)
    assert [m.kind for m in mech] == ["zero stiffness"] and mech[0].nodes == [2]
    assert not run_case(model, loads).converged
    model.extra_fix = {2: (0, 1, 0, 0, 0, 0)}  # held out of plane, as in the plane problem
    r = run_case(model, loads)
    assert r.converged
    L, E, A = np.hypot(a, h), model.steel.E, model.sections[0].area
    assert r.displacements[2, 2] == pytest.approx(-P * L / (2 * E * A * (h / L) ** 2), rel=1e-9)
    assert r.reactions[:, 2] == pytest.approx([P / 2, P / 2], rel=1e-9)
    assert r.reactions[:, 0] == pytest.approx([P * a / (2 * h), -P * a / (2 * h)], rel=1e-9)


def test_portal_frame_matches_the_closed_form():
    h, span, H = 4.0, 6.0, 5e3
    lat = Lattice(nodes=[(0, 0, 0), (0, 0, h), (span, 0, h), (span, 0, 0)], edges=[(0, 1), (1, 2), (2, 3)],
                  edge_class=["leg", "horizontal", "leg"])
    model = build_frame_model(lat, support="fixed")
    ic, ib = 2e-5, 3e-5
    model.sections = [PrismaticSection("column", 1.0, ic, 1e-5), PrismaticSection("beam", 1.0, ib, 1e-5)]
    model.section_of = np.array([0, 1, 0])
    assert sorted(model.support_nodes) == [0, 3] and sorted(model.top_nodes) == [1, 2]
    loads = np.zeros((4, 3))
    loads[1, 0] = H
    r = run_case(model, loads)
    assert r.converged
    k = (ib / span) / (ic / h)
    sway = H * h ** 3 * (2 + 3 * k) / (12 * model.steel.E * ic * (1 + 6 * k))
    assert r.displacements[1, 0] == pytest.approx(sway, rel=1e-4)
    assert r.displacements[2, 0] == pytest.approx(sway, rel=1e-4)
    assert r.reactions[:, 0] == pytest.approx([-H / 2, -H / 2], rel=1e-4)
    assert r.reactions[:, 2].sum() == pytest.approx(0.0, abs=1e-6 * H)
    # base moments (2 E Ic / h)(theta - 3 sway / h), theta = 3 sway / (h (2 + 3k)), take part of the overturning
    base_moment = 2 * model.steel.E * ic / h * (3 * sway / (h * (2 + 3 * k)) - 3 * sway / h)
    assert r.reactions[1, 2] == pytest.approx((H * h + 2 * base_moment) / span, rel=1e-4)


# ------------------------------------------------------------------ a small tower and its mechanisms
def _panel_tower(dangling=True, floating=True, unmerged=True):
    """One braced cube 2 x 2 x 3 m (4 legs, 4 horizontals at the top, X bracing on two faces), plus the
    mistakes a hand-edited lattice makes."""
    nodes = [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0), (0, 0, 3), (2, 0, 3), (2, 2, 3), (0, 2, 3)]
    edges = [(0, 4), (1, 5), (2, 6), (3, 7), (4, 5), (5, 6), (6, 7), (7, 4), (0, 5), (1, 4), (1, 6), (2, 5),
             (2, 7), (3, 6), (3, 4), (0, 7), (4, 6)]
    cls = ["leg"] * 4 + ["horizontal"] * 4 + ["diagonal"] * 8 + ["plan"]
    if dangling:
        nodes.append((1.0, 1.0, 4.0))
        edges.append((6, len(nodes) - 1))
        cls.append("other")
    if floating:
        nodes += [(5, 5, 1), (5, 5, 2)]
        edges.append((len(nodes) - 2, len(nodes) - 1))
        cls.append("other")
    if unmerged:
        nodes.append((2.0, 2.0, 3.0004))  # 0.4 mm from node 6, not the same node
        edges.append((5, len(nodes) - 1))
        cls.append("horizontal")
    return Lattice(nodes=nodes, edges=edges, offset=[155000.0, 463000.0, 2.0], edge_class=cls)


def test_a_dangling_member_is_listed_as_a_mechanism():
    lat = _panel_tower()
    model = build_frame_model(lat)
    kinds = {m.kind: m for m in find_mechanisms(model)}
    assert set(kinds) == {"unconnected", "free end", "unmerged joints"}
    assert kinds["unconnected"].members == [18]
    assert "not connected to any support" in kinds["unconnected"].text
    free = [m for m in find_mechanisms(model) if m.kind == "free end"]
    assert {tuple(m.members) for m in free} == {(17,), (19,)}  # the dangling member and the unmerged one
    assert "(155001.000, 463001.000, 6.000)" in next(m.text for m in free if m.members == [17])
    assert kinds["unmerged joints"].nodes == [6, 11] and "0.40 mm apart" in kinds["unmerged joints"].text
    # the sound tower has none
    assert find_mechanisms(build_frame_model(_panel_tower(False, False, False))) == []


def test_self_weight_reactions_equal_the_weight_and_the_script_gives_the_same(tmp_path):
    lat = _panel_tower()
    model = build_frame_model(lat)
    res = analyse(model, lateral_force=2e3)
    sw, lat_case = res["self_weight"], res["lateral"]
    assert res["analysed"]["left_out_members"] == [18]  # the floating member: no support holds it
    assert sw["converged"] and lat_case["converged"]
    assert sw["reaction_kN"][2] == pytest.approx(sw["weight_kN"], rel=1e-9)
    assert abs(sw["difference_pct"]) < 0.1
    assert lat_case["reaction_kN"][0] == pytest.approx(-2.0, rel=1e-9) and lat_case["top_displacement_mm"] > 0
    assert any("unconnected" in line for line in summary_lines(res))
    script = write_opensees_script(model, tmp_path / "panel_opensees.py", 2e3)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    sw_line = next(line for line in out.stdout.splitlines() if line.startswith("self weight"))
    assert float(sw_line.split()[5]) == pytest.approx(sw["reaction_kN"][2], rel=1e-6)
    lat_line = next(line for line in out.stdout.splitlines() if line.startswith("lateral"))
    assert float(lat_line.split()[9]) == pytest.approx(lat_case["top_displacement_mm"], rel=1e-6)


def test_truss_bracing_makes_pin_ended_elements_and_frees_their_rotations():
    model = build_frame_model(_panel_tower(False, False, False), bracing="truss", support="fixed")
    assert model.element_type.count("truss") == 13 and model.element_type.count("frame") == 4
    fix = model.restraints()
    assert fix[model.support_nodes].all()  # fixed feet
    res = analyse(model, lateral_force=1e3)
    assert res["self_weight"]["converged"] and res["lateral"]["converged"]
    with pytest.raises(ParameterError, match="supports must be one of"):
        build_frame_model(_panel_tower(), support="hinged")


def _crossed_panel(levels=3, jitter=0.0):
    """A 2 x 2 m tower of 3 m panels, X bracing on all four faces meeting at a joint at each face's centre (as a
    clean lattice has it): with truss bracing nothing holds a crossing joint out of its face's plane.  ``jitter``
    (m) moves every joint a little, as fitted joints are (legs no longer exactly straight)."""
    rng = np.random.default_rng(3)
    nodes = [(x, y, 3.0 * j) for j in range(levels + 1) for x, y in ((0, 0), (2, 0), (2, 2), (0, 2))]
    edges, cls = [], []
    for j in range(levels):
        lo, hi = 4 * j, 4 * (j + 1)
        for i in range(4):
            edges.append((lo + i, hi + i)); cls.append("leg")
            edges.append((hi + i, hi + (i + 1) % 4)); cls.append("horizontal")
            f = (i + 1) % 4
            c = 0.25 * (np.array(nodes[lo + i]) + nodes[lo + f] + nodes[hi + i] + nodes[hi + f])
            nodes.append(tuple(c))
            x = len(nodes) - 1
            for e in (lo + i, lo + f, hi + i, hi + f):
                edges.append((e, x)); cls.append("diagonal")
    nodes = np.array(nodes) + rng.normal(0, jitter, (len(nodes), 3)) * (np.arange(len(nodes)) >= 4)[:, None]
    return Lattice(nodes=nodes, edges=edges, offset=[0.0, 0.0, 0.0], edge_class=cls)


def test_a_singular_truss_model_is_not_called_converged():
    """The banded solver returns for a stiffness matrix singular to rounding (crossing joints nothing holds
    across): reactions that do not balance the loads and displacements of 1e18 mm.  That is no solution."""
    # without the braces made continuous through the crossings (continuous=False) nothing holds them across
    exact = analyse(build_frame_model(_crossed_panel(), bracing="truss", continuous=False), lateral_force=10e3)
    assert not exact["self_weight"]["converged"] and "singular" in exact["self_weight"]["message"]  # OpenSees says
    lat = _crossed_panel(jitter=0.002)  # joints 2 mm off: the factorization goes through, nearly singular
    truss = analyse(build_frame_model(lat, bracing="truss", continuous=False), lateral_force=10e3)
    lat_case = truss["lateral"]
    assert not lat_case["converged"] and "singular or nearly so" in lat_case["message"]
    assert "nodes move up to" in lat_case["message"] or "do not balance" in lat_case["message"]
    assert "reaction_kN" not in lat_case and "top_displacement_mm" not in lat_case  # no figures of no solution
    assert any(line.startswith("lateral: did not converge") for line in summary_lines(truss))
    frame = analyse(build_frame_model(lat), lateral_force=10e3)  # rigid joints hold the crossings
    assert frame["self_weight"]["converged"] and frame["lateral"]["converged"]
    assert frame["self_weight"]["reaction_kN"][2] == pytest.approx(frame["self_weight"]["weight_kN"], rel=1e-9)
    # a sound model under a huge load moves as a whole: still a solution (the load is the user's)
    huge = analyse(build_frame_model(lat), lateral_force=1e9)
    assert huge["lateral"]["converged"]


def test_check_solution_refuses_unbalanced_reactions_and_runaway_nodes():
    """44.2 kN of reactions for a 48.5 kN weight, 4.2 kN horizontal under gravity, a node at 5.7e18 mm."""
    from towerskel.core.structural.analysis import check_solution
    from towerskel.core.structural.opensees import CaseResult

    model = build_frame_model(_crossed_panel())
    loads = np.zeros((model.n_nodes, 3))
    loads[:, 2] = -48.5e3 / model.n_nodes
    s = len(model.support_nodes)
    u = np.full((model.n_nodes, 3), 1e-4)
    good = CaseResult(True, np.tile([0.0, 0.0, 48.5e3 / s], (s, 1)), u)
    assert check_solution(model, loads, good) == ""
    bad = CaseResult(True, np.tile([4.2e3 / s, 0.0, 44.2e3 / s], (s, 1)), u)
    assert "do not balance the loads" in check_solution(model, loads, bad)
    runaway = u.copy()
    runaway[7] = [5.7e15, 0, 0]
    assert "nodes move up to 5.7e+18 mm" in check_solution(model, loads, CaseResult(True, good.reactions, runaway))


def test_cli_analyse_refuses_an_absurd_lateral_load(tmp_path, capsys):
    from towerskel.core.cli import main
    from towerskel.core.export.text_format import write_lattice_text

    write_lattice_text(_crossed_panel(), tmp_path / "x.txt")
    assert main(["analyse", str(tmp_path / "x.txt"), "--lateral", "1e308", "-q"]) == 2
    assert "--lateral must be a force in kN from 0 to" in capsys.readouterr().err
    assert main(["analyse", str(tmp_path / "x.txt"), "--bracing", "truss", "-q"]) == 0  # the braces hold the crossings
    out = capsys.readouterr().out
    assert "truss bracing: 12 joint(s)" in out and "did not converge" not in out


# ------------------------------------------------------------------ STAAD
def test_staad_file_reads_back_as_the_model(tmp_path):
    model = build_frame_model(_panel_tower(False, True, False), bracing="truss")
    path = write_staad(model, tmp_path / "panel.std", lateral_force=4e3, azimuth_deg=90.0, title="panel tower")
    text = path.read_text()
    assert max(len(line) for line in text.splitlines()) <= 79
    assert "SET Z UP" in text and "UNIT METER KN" in text and "left out, no support holds them: lattice beams 17" in text
    st = read_staad(path)
    sub = model.subset(np.arange(model.n_elements) != model.n_elements - 1)  # without the floating member
    assert st.z_up and st.units == ("METER", "KN")
    assert len(st.joints) == sub.n_nodes and len(st.members) == sub.n_elements
    for i, xyz in enumerate(sub.nodes):
        assert st.joints[i + 1] == tuple(xyz)  # full precision
    assert [st.members[k + 1] for k in range(sub.n_elements)] == [(a + 1, b + 1) for a, b in sub.elements]
    for k in range(sub.n_elements):
        sec = sub.sections[sub.section_of[k]]
        assert st.properties[k + 1]["AX"] == pytest.approx(sec.area, rel=1e-7)
        assert st.properties[k + 1]["IZ"] == pytest.approx(sec.inertia, rel=1e-7)
    assert st.supports == {i + 1: "PINNED" for i in sub.support_nodes}
    assert st.truss == {k + 1 for k, t in enumerate(sub.element_type) if t == "truss"}
    mat = next(iter(st.materials.values()))
    assert mat["E"] == pytest.approx(model.steel.E / 1e3) and mat["DENSITY"] == pytest.approx(76.982, rel=1e-4)
    assert st.loads[1]["selfweight"] == ("Z", -1.0)
    fy = [v["FY"] for v in st.loads[2]["joint"].values()]
    assert sum(fy) == pytest.approx(4.0) and all("FX" not in v for v in st.loads[2]["joint"].values())


def test_a_malformed_staad_file_is_one_line(tmp_path):
    bad = tmp_path / "bad.std"
    bad.write_text("STAAD SPACE\nJOINT COORDINATES\n1 0 0 zero;\n")
    with pytest.raises(InputFileError, match=r"bad.std: cannot read STAAD record '1 0 0 zero'") as exc:
        read_staad(bad)
    assert "\n" not in str(exc.value)
    other = tmp_path / "other.std"
    other.write_text("hello\n")
    with pytest.raises(InputFileError, match="not a STAAD input file"):
        read_staad(other)


def test_measures_must_fit_the_lattice():
    lat = _panel_tower()
    with pytest.raises(TowerSkelError, match="member measures are for 2 members"):
        build_frame_model(lat, MemberMeasures.defaults(["leg", "leg"]))


def test_the_lateral_load_goes_on_the_legs_tops_not_on_a_mast_above_them():
    """Four legs to 10 m, and above them a small two-legged mast the clean stage classes as leg (the default
    tower's top: the load went on its 13 m tip alone, 1 node, a 1.4 m sway): the top is the legs' four tops;
    a pylon whose legs meet at one peak keeps the peak."""
    from towerskel.core.structural.model import feet_and_top

    base = [(0, 0), (4, 0), (4, 4), (0, 4)]
    nodes = [(x, y, 0.0) for x, y in base] + [(x, y, 10.0) for x, y in base]
    nodes += [(1.8, 2.0, 11.0), (2.2, 2.0, 11.0), (2.0, 2.0, 13.0)]  # the mast: two legs to one tip
    edges = [(k, k + 4) for k in range(4)] + [(4, 8), (6, 9), (8, 10), (9, 10)]
    feet, top = feet_and_top(np.array(nodes, float), np.array(edges), ["leg"] * len(edges))
    assert sorted(feet.tolist()) == [0, 1, 2, 3] and sorted(top.tolist()) == [4, 5, 6, 7]
    peak = [(x, y, 0.0) for x, y in base] + [(2.0, 2.0, 12.0)]  # four legs meeting at a peak
    feet, top = feet_and_top(np.array(peak, float), np.array([(k, 4) for k in range(4)]), ["leg"] * 4)
    assert top.tolist() == [4]


def test_a_self_weight_case_moving_beyond_a_share_of_the_height_is_said_suspect():
    import dataclasses

    from towerskel.core.structural.analysis import SELF_WEIGHT_SHARE, percent_words

    model = build_frame_model(_panel_tower(False, False, False))
    sound = analyse(model)["self_weight"]
    assert sound["converged"] and "warning" not in sound and sound["max_displacement_mm"] < 0.1
    model.steel = dataclasses.replace(model.steel, E=model.steel.E / 1e4)  # a broken model: 1e4 times as soft
    res = analyse(model)
    sw = res["self_weight"]
    assert sw["max_displacement_mm"] > 1e3 * SELF_WEIGHT_SHARE * 3.0
    assert "near-mechanism or a broken model" in sw["warning"]
    line = next(x for x in summary_lines(res) if x.startswith("self weight"))
    assert line.startswith("self weight: solved but suspect: nodes move up to") and "converged" not in line
    assert "e+00 %" not in line and "difference below 1e-7 %" in line
    assert percent_words(-0.0) == "difference below 1e-7 %" and percent_words(0.01234) == "+0.0123 %"
