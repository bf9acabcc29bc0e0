"""The inventory's search rules one by one, each on a small generated case it decides (fast: points sampled on
box surfaces here, no tower):

* a small face behind large ones of the same direction is still a plane (:data:`faces.PEAK_MIN_CUBES`): the
  radio unit behind two panels;
* two boxes of opposite faces are joined only when flush (:func:`detect._flush`): the two halves of an occluded
  panel are, a radio unit below a panel on the same pipe (the same section, standing off by its bracket) is not;
* a radio unit needs a solid box with two opposite faces seen (:data:`detect.MIN_RRU_FILL`,
  :data:`detect.RRU_MIN_FACES`): a T-junction of an arm and a pipe is none;
* a half-empty piece of a radio unit and the pipe behind it is kept as the box of the unit's own faces
  (:data:`detect.PIECE_RRU_FACES`);
* in a cloud noisier than the search assumes, a box's length and width measured without their two faces come
  from the edges of the points' spread in the front face's own scatter (:data:`measure.NOISIER`,
  :func:`measure.spread_edges`): a 0.35 m panel in 3 cm of noise is not read 0.41 m wide.
"""

from __future__ import annotations

import numpy as np
import pytest
from appliance_points import NOISE, box_points, pipe_points

from towerskel.core.inventory import detect as D
from towerskel.core.inventory import faces as F
from towerskel.core.inventory import measure as M
from towerskel.core.inventory.shapes import Box
from towerskel.core.inventory.voxels import voxelize


def _face_boxes(p, cube=0.03):
    vx = voxelize(p, cube)
    return [b for b, _ in F.face_boxes(vx.centre, vx.count, cube, noise=NOISE)]


def _has_box(boxes, size, tol=0.07):
    return any(np.all(np.abs(np.sort(2 * b.half)[::-1] - np.sort(size)[::-1]) <= tol) for b in boxes)


def test_radio_unit_behind_two_panels_is_a_box_of_its_own(monkeypatch):
    """Two 2 m panels side by side facing +y and a 0.4 m radio unit 0.2 m behind them: along +y the unit's faces
    hold under a tenth of the panels' plane's weight; they are a plane, and a box, all the same."""
    rng = np.random.default_rng(1)
    p = np.vstack([box_points(rng, (-0.35, 0.0, 1.0), (0.35, 0.15, 2.0)),
                   box_points(rng, (0.35, 0.0, 1.0), (0.35, 0.15, 2.0)),
                   box_points(rng, (-0.35, -0.35, 1.6), (0.3, 0.13, 0.4))])
    rru = (0.3, 0.13, 0.4)
    assert _has_box(_face_boxes(p), rru)
    monkeypatch.setattr(F, "PEAK_MIN_CUBES", 1e9)  # only planes of a tenth of the strongest: the unit is lost
    assert not _has_box(_face_boxes(p), rru)


def _raw_box(p, centre, size):
    """A raw item of :func:`detect.join_pieces`: a box of opposite faces (axes rows length up, width x, depth y)."""
    axes = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]])
    return ("box", p, Box(np.asarray(centre, float), axes, 0.5 * np.asarray(size, float)))


def test_radio_unit_below_its_panel_not_joined_to_it(monkeypatch):
    """A 1.6 m panel and, 0.2 m below it on the same pipe, a radio unit of the same section 4 cm further out
    (its own bracket), their facing ends barely seen: two items.  An occluded panel's two halves, flush, are one."""
    rng = np.random.default_rng(2)
    panel = box_points(rng, (0, 0, 1.0), (0.3, 0.13, 1.6), caps=0.1)
    unit = box_points(rng, (0, 0.04, -0.2), (0.3, 0.13, 0.4), caps=0.1)
    raw = [_raw_box(panel, (0, 0, 1.0), (1.6, 0.3, 0.13)), _raw_box(unit, (0, 0.04, -0.2), (0.4, 0.3, 0.13))]
    assert len(D.join_pieces(raw)) == 2
    monkeypatch.setattr(D, "_flush", lambda a, b: True)  # joined as pieces of one were: one 2.2 m "panel"
    assert len(D.join_pieces(raw)) == 1
    monkeypatch.undo()
    # the occluded panel: a 1.9 m panel with a 0.25 m hole through it at 0.8 m, found as two boxes
    whole = box_points(rng, (0, 0, 0.95), (0.3, 0.13, 1.9), hole=((0, 0, 0.8), 0.16))
    lo, hi = whole[whole[:, 2] < 0.8], whole[whole[:, 2] >= 0.8]
    raw = [_raw_box(lo, (0, 0, 0.32), (0.64, 0.3, 0.13)), _raw_box(hi, (0, 0, 1.37), (1.06, 0.3, 0.13))]
    joined = D.join_pieces(raw)
    assert len(joined) == 1 and 2 * joined[0][2].half.max() == pytest.approx(1.9, abs=0.1)


def _junction(rng):
    """The end of a T-arm (a 0.08 m box beam along x) at its T-bar (a 0.076 m pipe along y) and the clamp block
    holding them: 0.4 m of stubs, no radio unit."""
    return np.vstack([box_points(rng, (-0.15, 0.0, 0.0), (0.3, 0.08, 0.08)),
                      pipe_points(rng, (0.04, -0.2, 0.0), (0.04, 0.2, 0.0), 0.076),
                      box_points(rng, (0.04, 0.0, 0.0), (0.12, 0.14, 0.14))])


class _Body:
    """The tower body :func:`detect._measure` asks the outward direction of: a tower at the origin's far side."""

    def centre_at(self, z):
        return np.array([-3.0, 0.0])


def _measured(p, body=None):
    from towerskel.core.inventory.shapes import robust_box

    zorder = (np.sort(p[:, 2]), np.argsort(p[:, 2], kind="stable"))
    box, keep = robust_box(p)
    return D._measure("piece", p[keep], D._sorted_box(box), p, zorder, NOISE, body or _Body(), 0.04)


def test_a_junction_of_arm_and_pipes_is_no_radio_unit(monkeypatch):
    """Six junctions (independent points): none typed a radio unit; without the rule most are (a 0.4 x 0.2 m
    box covering 0.6-0.7 of its surface), while a real radio unit still is one."""
    clouds = [_junction(np.random.default_rng(seed)) for seed in range(6)]
    assert all(f is None or f.kind != "rru" for f in map(_measured, clouds))
    unit = box_points(np.random.default_rng(7), (0.3, 0.0, 0.0), (0.13, 0.3, 0.45))
    f = _measured(unit)
    assert f is not None and f.kind == "rru" and f.faces >= D.RRU_MIN_FACES and f.fill >= D.MIN_RRU_FILL
    monkeypatch.setattr(D, "MIN_RRU_FILL", 0.0)
    monkeypatch.setattr(D, "RRU_MIN_FACES", 0)
    monkeypatch.setattr(D, "RRU_MAX_ELEVATION_DEG", 90.0)  # these junctions' boxes also look up: that bound off too
    assert sum(f is not None and f.kind == "rru" for f in map(_measured, clouds)) >= 3


def _noisy_panel(seed, noise):
    """A 2 m x 0.35 m x 0.15 m panel facing +y whose sides are barely seen (panels side by side), in ``noise``,
    and its first box (axes rows length up, width x, depth y)."""
    rng = np.random.default_rng(seed)
    sides_last = np.array([[0, 0, 1.0], [0, 1.0, 0], [1.0, 0, 0]])  # _box_points thins the faces across x
    p = box_points(rng, (0, 0, 1.0), (2.0, 0.15, 0.35), axes=sides_last, noise=noise, caps=0.3)
    return p, Box(np.array([0, 0, 1.0]), np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]]), np.array([1.0, 0.175, 0.075]))


def test_noisy_panel_width_from_the_edges_of_its_spread(monkeypatch):
    """In 3 cm noise (the search assuming 1.5 cm) the panel's width has no two faces to be measured between: from
    the percentiles it reads 0.41-0.42 m (+18-20 %), from the edges of its spread within 10 %; its length too.  In
    1.5 cm noise the rule does not act (the front's scatter is the noise assumed): the same sizes either way."""
    outward = np.array([0.0, 1.0, 0.0])
    fronted = 0
    for seed in range(5):
        p, box = _noisy_panel(seed, 0.03)
        m = M.measure_box(p, box, NOISE, outward)
        with monkeypatch.context() as mp:
            mp.setattr(M, "NOISIER", np.inf)
            wide = M.measure_box(p, box, NOISE, outward)
        assert wide.size[1] > 0.35 * 1.15
        if abs(m.size[2] - 0.15) <= 0.02:  # its front and back measured from their faces (in 3 cm noise not always)
            fronted += 1
            assert m.size[1] == pytest.approx(0.35, rel=0.1) and m.size[0] == pytest.approx(2.0, rel=0.03)
    assert fronted >= 3
    for seed in range(3):
        p, box = _noisy_panel(seed, NOISE)
        m = M.measure_box(p, box, NOISE, outward)
        with monkeypatch.context() as mp:
            mp.setattr(M, "NOISIER", np.inf)
            same = M.measure_box(p, box, NOISE, outward)
        assert np.allclose(m.size, same.size) and m.size[1] == pytest.approx(0.35, rel=0.05)


def test_face_scatter_is_the_noise():
    """The front face's scatter is the points' noise (within 10 %), a back face 0.1 m behind it left out."""
    for noise in (0.015, 0.03):
        rng = np.random.default_rng(5)
        front = np.r_[rng.normal(0.0, noise, 4000), rng.normal(-0.1, noise, 4000)]
        assert M.face_scatter(front, 0.1) == pytest.approx(noise, rel=0.1)


def _unit_on_pipe(seed, pipe_reach=0.26):
    """A 0.5 x 0.32 x 0.16 m radio unit facing +x, away from :class:`_Body`'s tower (length up), on a vertical
    0.076 m pipe 3 cm behind it with a 4 cm bracket between them (a unit below its panel); the pipe's points up
    to ``pipe_reach`` above and below the unit's centre (beyond, a rod, it is no body cube of the cluster)."""
    rng = np.random.default_rng(seed)
    unit = box_points(rng, (0.0, 0.0, 0.0), (0.16, 0.32, 0.5))  # rows x, y, z: depth, width, length
    x_pipe = -(0.08 + 0.03 + 0.038)
    pipe = pipe_points(rng, (x_pipe, 0.0, -pipe_reach), (x_pipe, 0.0, pipe_reach), 0.076)
    bracket = box_points(rng, (-0.095, 0.0, 0.0), (0.03, 0.04, 0.04))
    return np.vstack([unit, pipe, bracket])


def test_a_radio_unit_with_its_pipe_in_one_piece_is_kept(monkeypatch):
    """A piece holding a radio unit, its bracket and the pipe behind it (a little beyond its ends) is almost twice
    the unit's depth and less than half covered; the box measured from the unit's own faces (its depth and one
    more axis between two faces, :data:`detect.PIECE_RRU_FACES`) covers its surface and is kept, as deep and as
    wide as the unit.  Without the rule (and without the cut where the section narrows to the pipe beyond the
    unit's ends, which would keep the unit's part another way) the piece is dropped."""
    from towerskel.core.inventory.shapes import robust_box

    for seed in (4, 6):
        p = _unit_on_pipe(seed, pipe_reach=0.35)
        box, keep = robust_box(p)
        raw = [("piece", p[keep], D._sorted_box(box))]
        assert 2 * D._sorted_box(box).half[2] > 0.25
        kept = D._filled(raw, 0.04, NOISE, _Body())
        assert len(kept) == 1 and kept[0][0] == "box"
        half = np.sort(kept[0][2].half)[::-1]
        assert 2 * half[2] == pytest.approx(0.16, abs=0.02) and 2 * half[1] == pytest.approx(0.32, rel=0.1)
        with monkeypatch.context() as mp:
            mp.setattr(D, "PIECE_RRU_FACES", 99)
            mp.setattr(D, "section_runs", lambda *a: None)
            assert D._filled(raw, 0.04, NOISE, _Body()) == []
