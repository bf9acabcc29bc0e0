"""Whether the sparse path makes the ``framed`` candidate rests on the traced lattice the choice judges: the
one whose joints were fitted and braces found (towerskel.core.sparse.member_true), not the lattice as traced.

A small generated UAV pylon (3.5 k points of its pylon class): its traced members explain the points and have
four legs, so no framed lattice is made; when the steps after the tracing leave the traced lattice without its
legs (here: its leg members told apart from the legs, as a joint moved off a leg's line or a leg split at a
found brace does to a leg walk), the framed lattice is made and is the one chosen with four legs."""

from __future__ import annotations

import numpy as np
import pytest

import towerskel.core.sparse as sparse
from towerskel.core.lattice import Lattice
from towerskel.core.sparse.choice import TRACED_COVERAGE, framed_needed, has_four_legs
from towerskel.core.cloud import PointCloud
from towerskel.core.synthetic.pylons import CLASS_PYLON
from towerskel.core.synthetic.uav import sample_uav_pylon, uav_pylon_spec


@pytest.fixture(scope="module")
def cloud():
    scan, _, _ = sample_uav_pylon(uav_pylon_spec("single", 0, vegetation=0), 0)
    keep = scan.classification == CLASS_PYLON  # what a delivery's pylon class holds
    return PointCloud(scan.xyz[keep], offset=scan.offset, classification=scan.classification[keep])


def _legs(n_up: int, height: float = 10.0) -> Lattice:
    """Four vertical legs of ``n_up`` members each, ``height`` tall."""
    nodes, edges = [], []
    for x, y in ((0, 0), (4, 0), (4, 4), (0, 4)):
        base = len(nodes)
        nodes += [(x, y, height * k / n_up) for k in range(n_up + 1)]
        edges += [(base + k, base + k + 1) for k in range(n_up)]
    return Lattice(nodes=np.array(nodes, float), edges=np.array(edges), edge_class=["leg"] * len(edges))


def test_framed_is_needed_on_a_sparse_scan_or_without_four_legs_only():
    four = _legs(3)
    assert has_four_legs(four, 10.0)
    assert not framed_needed(TRACED_COVERAGE, four, 10.0)  # the traced members explain the points, four legs
    assert framed_needed(TRACED_COVERAGE - 0.01, four, 10.0)  # a sparse scan: the fit's frame added
    three = four.select_edges(np.arange(four.n_edges) >= 3)  # one leg gone
    assert not has_four_legs(three, 10.0) and framed_needed(0.95, three, 10.0)
    assert framed_needed(0.95, None, 10.0)


def test_a_traced_lattice_with_its_legs_gets_no_framed_candidate(cloud):
    lat = sparse.structure_clean(cloud, None, None, {})
    ch = lat.meta["lattice_choice"]
    assert ch["candidates"]["traced"]["four_legs"]  # judged with its legs
    assert "framed" not in ch["candidates"] and "framed" in ch["not_made"]
    assert ch["chosen"] == "traced"


def test_a_traced_lattice_that_loses_its_legs_after_the_tracing_gets_the_framed_candidate(cloud, monkeypatch):
    made_true, fit = sparse.member_true, sparse.fit_structure
    seen = {}

    def legs_lost(lat, pts, line_tol, spacing):  # the later steps leave no leg walk up the body
        seen["as_traced"] = lat
        out = made_true(lat, pts, line_tol, spacing)
        out.edge_class = ["other" if c == "leg" else c for c in out.edge_class]
        return out

    def fitted(*args, **kw):
        seen["fit"] = fit(*args, **kw)
        return seen["fit"]

    monkeypatch.setattr(sparse, "member_true", legs_lost)
    monkeypatch.setattr(sparse, "fit_structure", fitted)
    lat = sparse.structure_clean(cloud, None, None, {})
    ch = lat.meta["lattice_choice"]
    body = float(seen["fit"].lattice.meta["structure"]["body"]["height_m"])
    assert has_four_legs(seen["as_traced"], body)  # as traced it had its four legs
    assert ch["candidates"]["traced"]["four_legs"] is False  # as judged it has none
    assert "framed" in ch["candidates"] and "framed" not in ch["not_made"]
    assert ch["candidates"]["framed"]["four_legs"]
    assert ch["chosen"] in ("framed", "structure")  # a lattice with the pylon's four legs
