"""A pylon's cross-arms are members of class ``arm``, in every output.

Every member of a pylon's cross-arms was ``other`` (with the pole, the ladder and the cables): the
finite-element model gave them the ancillary tube section, and a BIM user could not select the arms.  A
member neither leg nor in a face whose middle lies outside the body's section, above the legs' lowest
quarter, is now an arm (core/clean/classify.py rule 5); a finished lattice whose legs are known gets its
classes again from them (``classify_lattice``: the sparse path's braces, found after its classification,
were ``diagonal`` or ``horizontal`` by their slope alone, in the arms too)."""

from __future__ import annotations

import numpy as np
import pytest

from towerskel.core.clean.classify import classify_lattice, classify_members
from towerskel.core.clean.params import CleanParams
from towerskel.core.lattice import MEMBER_CLASSES, Lattice
from towerskel.core.score import score_lattice
from towerskel.core.synthetic.pylon_families import build_family, family_spec

STRUCTURAL = ("leg", "diagonal", "horizontal", "plan")


@pytest.fixture(scope="module")
def pylon():
    """A double-circuit pylon's members (three arms a side) as the generator draws them, with their classes."""
    return build_family(family_spec("double", seed=2))[0]


def _agreement(lat: Lattice, classes) -> dict:
    """Per truth class, the share of its length given that class."""
    t = np.asarray(lat.edge_class, dtype=object)
    c = np.asarray(classes, dtype=object)
    L = lat.edge_lengths()
    return {k: float(L[(t == k) & (c == k)].sum() / L[t == k].sum()) for k in STRUCTURAL + ("arm",) if (t == k).any()}


def test_the_arms_of_a_pylon_are_arms(pylon):
    classes, info = classify_members(pylon.nodes, pylon.edges, None, None, params=CleanParams().resolved(0.1))
    got = _agreement(pylon, classes)
    assert info["legs"] == 4 and info["faces"] == 4
    assert got["arm"] >= 0.95, got  # was 0: "other"
    assert min(got[k] for k in STRUCTURAL) >= 0.95, got  # the body as before


def test_braces_labelled_by_slope_take_their_class_from_the_legs(pylon):
    """The legs known, every other member a 'diagonal' (as the sparse path's found braces were, by slope): the
    arms become arms, the body's horizontals and plan bracing theirs again; a member low down beside the
    body (the ground's skeleton, a fence) is no arm."""
    t = np.asarray(pylon.edge_class, dtype=object)
    foot = pylon.nodes[pylon.edges[t == "leg"].ravel()]
    low = foot[np.argmin(foot[:, 2])]
    nodes = np.vstack([pylon.nodes, low + [3.0, 0.0, 0.3], low + [5.0, 0.5, 0.3]])
    edges = np.vstack([pylon.edges, [[len(nodes) - 2, len(nodes) - 1]]])
    lat = Lattice(nodes=nodes, edges=edges, edge_class=[c if c == "leg" else "diagonal" for c in t] + ["other"],
                  meta={"clean_params": CleanParams().resolved(0.1).as_dict()})
    classify_lattice(lat)
    got = _agreement(pylon, lat.edge_class[:-1])
    assert got["arm"] >= 0.95 and min(got[k] for k in STRUCTURAL) >= 0.95, got
    assert lat.edge_class[-1] == "other"
    assert lat.meta["classification"]["from_legs"]["legs"] == 4


def test_arm_in_every_writer(tmp_path, pylon):
    from towerskel.core.export import dxf, ifc
    from towerskel.core.palette import CLASS_SWATCHES
    from towerskel.core.structural.sections import CLASS_DEFAULTS

    assert "arm" in MEMBER_CLASSES and MEMBER_CLASSES.index("arm") == len(MEMBER_CLASSES) - 1  # Blender's codes kept
    assert CLASS_DEFAULTS["arm"] == (0.07, "angle")  # a truss of angles, not the ancillary tube
    assert ifc.PREDEFINED_TYPE["arm"] == "USERDEFINED" and "arm" in CLASS_SWATCHES
    back = dxf.read_dxf(dxf.write_dxf(pylon, tmp_path / "p.dxf"))
    assert sorted(set(back.edge_class)) == sorted(set(pylon.edge_class))
    assert dxf.LAYER_COLOURS["BEAMS_ARM"] == CLASS_SWATCHES["arm"].aci


def test_score_counts_arm_agreement(pylon):
    same = score_lattice(pylon, pylon, 0.05, step=0.05)
    assert same["arm_class_accuracy"] == pytest.approx(1.0)
    assert same["class_confusion"]["arm"] == {"arm": pytest.approx(same["class_confusion"]["arm"]["arm"])}
    other = Lattice(nodes=pylon.nodes, edges=pylon.edges,
                    edge_class=["other" if c == "arm" else c for c in pylon.edge_class])
    r = score_lattice(pylon, other, 0.05, step=0.05)
    assert r["arm_class_accuracy"] == 0.0 and r["class_accuracy"] == pytest.approx(1.0)


def test_no_arms_when_the_legs_found_leave_the_body_outside(pylon):
    """Three legs of four make a triangle: half a face of the body lies outside it, low down as high up.  Its
    members are no arms then, and the classes stay as they were (a real tower's legs found on three corners
    made every member of the fourth side's faces an arm)."""
    from towerskel.core.clean.classify import lattice_classes

    t = np.asarray(pylon.edge_class, dtype=object)
    P = pylon.nodes[pylon.edges].mean(axis=1)
    c = pylon.nodes[pylon.edges[t == "leg"].ravel()].mean(axis=0)
    quadrant = (P[:, 0] > c[0]) & (P[:, 1] > c[1])  # the legs of one corner dropped, its members stay
    keep = ~((t == "leg") & quadrant)
    given = np.where(t[keep] == "leg", "leg", "diagonal")
    classes, info = lattice_classes(pylon.nodes, pylon.edges[keep], given, None, CleanParams().resolved(0.1))
    assert info["legs"] == 3 and info["outside_low"] > 0.25 and info.get("arms_note")
    assert list(classes) == list(given)
