"""The default tower's panels at 1 M points (a user's trial): ``towerskel generate --points 1000000 --seed 1``
found 1 panel and 3 radio units where the truth has 3 panels.  A sparser cloud cuts a panel into pieces (occlusion
gaps, its end apart in depth), which :func:`detect.join_pieces` must join:

* two boxes of opposite faces of one panel (:mod:`.faces`: the faces' inner part, 0.2 m of a 0.3 m panel) are
  compared by their points' spread across, taken the same way for both (:func:`detect._spread_across`; before, one
  box's half width against the other's points: 0.10 against 0.14 m, "not alike");
* joined pieces are judged again against the rest (a middle piece, squarish, joins its two ends);
* a panel or radio unit whose centre lies inside a larger one's measured box is a piece of it
  (:func:`detect._outside_others`): the slice of the 240 degree panel's end measured as a 0.3 m radio unit."""

from __future__ import annotations

import numpy as np
import pytest

from towerskel.core.inventory import detect as D
from towerskel.core.inventory.shapes import Box

NOISE = 0.015
RHO = 1500.0  # points per square metre of a panel's faces, as on the default tower's panels at 1 M points


def _panel_points(rng, length=1.4, width=0.3, depth=0.1, rho=RHO):
    """A panel's four long faces (length along z, width x, depth y), no end caps, jittered."""
    out = []
    for n_ax, half_n, t_ax, half_t in ((1, depth / 2, 0, width / 2), (0, width / 2, 1, depth / 2)):
        n = int(rho * 2 * half_t * length)
        for s in (-1, 1):
            q = np.zeros((n, 3))
            q[:, n_ax] = s * half_n
            q[:, t_ax] = rng.uniform(-half_t, half_t, n)
            q[:, 2] = rng.uniform(0.0, length, n)
            out.append(q)
    p = np.vstack(out)
    return p + rng.normal(0, NOISE, p.shape)


def _face_box(p, z0, z1, half_width=0.1, depth=0.1):
    """A raw item as :func:`detect._cluster_items` makes it from a box of opposite faces: the box the faces' inner
    part (``half_width`` of the panel's 0.15 m), its points those within 3 cm of it."""
    axes = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]])
    box = Box(np.array([0.0, 0.0, 0.5 * (z0 + z1)]), axes, np.array([0.5 * (z1 - z0), half_width, depth / 2]))
    return ("box", p[D.inside(p, box, 0.03)], box)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_two_face_boxes_of_one_panel_an_occlusion_cut_are_joined(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    p = _panel_points(rng)
    p = p[(p[:, 2] < 0.70) | (p[:, 2] > 0.78)]  # an occlusion gap 8 cm high across the panel
    raw = [_face_box(p, 0.0, 0.68), _face_box(p, 0.80, 1.4)]
    joined = D.join_pieces(raw)
    assert len(joined) == 1
    assert 2 * joined[0][2].half.max() == pytest.approx(1.4, abs=0.1)
    # the widths compared as before (one box's half width, the other's points): not alike, two pieces
    monkeypatch.setattr(D, "_spread_across", lambda q, box: float(box.half[1]))
    assert len(D.join_pieces(raw)) == 2


def _found(kind, centre, size):
    axes = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]])
    return D.Found(kind, np.asarray(centre, float), axes, np.asarray(size, float), 500, 0.8, 2)


def test_a_radio_unit_inside_a_panels_box_is_dropped_one_below_or_behind_it_kept():
    panel = _found("panel", (0, 0, 0.7), (1.4, 0.3, 0.1))
    inside_it = _found("rru", (0, 0.01, 0.15), (0.3, 0.28, 0.09))  # its lower end measured on its own
    below = _found("rru", (0, 0.0, -0.35), (0.4, 0.28, 0.12))
    behind = _found("rru", (0, -0.2, 0.5), (0.4, 0.28, 0.12))
    kept = D._outside_others([inside_it, panel, below, behind])
    assert [f.kind for f in kept] == ["panel", "rru", "rru"]
    assert kept[1] is below and kept[2] is behind


def test_default_tower_at_one_million_points_seed_1_has_its_three_panels():
    """The user's case, the cloud cut to the tower's top 6 m (the panels at 36.1-37.5 m): 3 panels within 5 cm and
    10 % of their length, no radio unit (the truth has none).  Before: 2 panels (one 0.92 m long), 4 radio units."""
    from towerskel.core.inventory import take_inventory
    from towerskel.core.synthetic import appliances as A
    from towerskel.core.synthetic import build_tower, get_preset, sample_cloud

    truth = build_tower(get_preset("default"))
    xyz = sample_cloud(truth, 1_000_000, seed=1).xyz_at(truth.offset)
    xyz = xyz[xyz[:, 2] >= truth.nodes[:, 2].max() - 6.0]
    recs = take_inventory(truth, xyz)["records"]
    want = [w for w in A.appliance_records(truth) if w.type == "panel"]
    assert len(want) == 3
    panels = [r for r in recs if r.type == "panel"]
    assert len(panels) == 3 and not [r for r in recs if r.type == "rru"], [(r.id, r.length_m) for r in recs]
    for w in want:
        near = min(panels, key=lambda r: np.linalg.norm(np.subtract(r.centre, w.centre)))
        assert np.linalg.norm(np.subtract(near.centre, w.centre)) <= 0.05
        assert near.length_m == pytest.approx(w.length_m, rel=0.10)
