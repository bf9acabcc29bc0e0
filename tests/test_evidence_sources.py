"""Members built without their own points say so: the origins the builders give (towerskel.core.evidence)."""

import numpy as np
import pytest

from towerskel.core.evidence import attach_evidence, evidence_tolerance, inferred_mask
from towerskel.core.io import read_cloud
from towerskel.core.lattice import Lattice
from towerskel.core.sparse import fit_structure
from towerskel.core.sparse.build import LatticeBuilder, _leg_origins
from towerskel.core.sparse.connect import keep_connected
from towerskel.core.sparse.faces import Faces

AHN = "ahn_transmission_corridor"


def test_builder_edges_carry_their_origin():
    B = LatticeBuilder()
    a, b, c = B.node("a", [0, 0, 0]), B.node("b", [0, 0, 1]), B.node("c", [1, 0, 1])
    B.edge(a, b, "leg")
    B.edge(b, c, "horizontal", "template")
    B.edge(c, c, "other", "bridge")  # a self-loop is not drawn, nor its origin kept
    assert B.origin == ["measured", "template"] and len(B.edges) == 2


def test_legs_on_a_shadowed_face_are_placed_by_symmetry():
    faces = Faces(knots=np.array([0.0, 10.0]), values=np.array([[1, 1], [1, 1], [-1, -1], [-1, -1]], float),
                  knee=10.0, lower_top=10.0, support=np.array([24.0, 10.0, 26.0, 25.0]))
    # face 1 (t+) holds points in 10 slices, its opposite in 25: legs 1 and 2 lie on it
    assert _leg_origins(faces) == ["measured", "symmetry", "symmetry", "measured"]
    faces.support = np.array([24.0, 20.0, 26.0, 25.0])
    assert _leg_origins(faces) == ["measured"] * 4


def test_gap_bridges_of_a_voxel_lattice_are_bridges():
    z = np.arange(11.0)
    raw = Lattice(np.c_[np.zeros(11), np.zeros(11), z], np.c_[np.arange(10), np.arange(1, 11)])
    clean = Lattice(np.array([[0, 0, 0], [0, 0, 4.0], [0, 0, 6.0], [0, 0, 10.0]]), np.array([[0, 1], [2, 3]]),
                    edge_class=["leg", "leg"])
    out, n = keep_connected(clean, raw, tol=0.3)
    assert n == 1
    assert list(out.edge_attrs["origin"]) == ["measured", "measured", "bridge", "bridge"]
    # points along the posts but none in the gap: the bridges stay inferred, for their reason
    rng = np.random.default_rng(0)
    zz = np.r_[rng.uniform(0, 4, 400), rng.uniform(6, 10, 400)]
    pts = np.c_[rng.normal(0, 0.01, 800), rng.normal(0, 0.01, 800), zz]
    attach_evidence(out, pts, 0.1)
    assert list(out.edge_attrs["origin"]) == ["measured", "measured", "bridge", "bridge"]
    assert list(inferred_mask(out)) == [False, False, True, True]


def test_real_pylon_shadowed_legs_inferred(shared_data):
    """The AHN pylon: one face barely seen; its legs are placed by symmetry and, where their own points do
    not back them, inferred as such; the body's closing frame is the template's."""
    cloud = read_cloud(shared_data / AHN / "pylon_07CZ2_14.laz")
    lat = fit_structure(cloud).lattice
    o = lat.edge_attrs["origin"]
    legs = np.array([c == "leg" for c in lat.edge_class])
    assert (o[legs] == "symmetry").any() and (o[legs] == "measured").any()
    assert set(o[~legs]) <= {"measured", "template"} and (o == "template").sum() in (0, 4)
    attach_evidence(lat, cloud, evidence_tolerance(0.2355, None))
    o2 = lat.edge_attrs["origin"]
    sym = o == "symmetry"
    assert (o2[sym] == "symmetry").any()  # some of them the points do not back
    assert set(o2[sym]) <= {"symmetry", "measured"}
    assert lat.meta["evidence"]["inferred"]["by_class"]["leg"]["count"] >= 1

