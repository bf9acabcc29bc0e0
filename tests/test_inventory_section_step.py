"""A body in one box with the pipe, clamp or bracket beyond its end, or with a second body on the same pipe: the box's
points cut along its length where their section narrows (:func:`.segment.section_runs`), each body judged alone
(``detect._filled`` of a refused piece, ``detect._measure_all`` of a panel)."""

from __future__ import annotations

import numpy as np

from appliance_points import box_points, busy_tower_item, item_score, pipe_points
from towerskel.core.inventory import detect as D
from towerskel.core.inventory.segment import section_runs

PIPE_D = 0.076
FRAME = np.eye(3)[[2, 1, 0]]  # rows: length (z), width (y), depth (x)


def _along(p: np.ndarray, runs) -> list[tuple[float, float]]:
    return [(round(float(p[r, 2].min()), 2), round(float(p[r, 2].max()), 2)) for r in runs]


def test_a_panel_and_the_unit_below_it_on_one_pipe_part_where_the_pipe_shows():
    """A 1.4 x 0.3 x 0.1 m panel on a pipe (its bottom at 1.0 m), the pipe bare over 0.25 m below it, a 0.5 x 0.35 x
    0.2 m unit below on its own bracket: two runs, the panel's and the unit's, the pipe between them in neither."""
    rng = np.random.default_rng(3)
    panel = box_points(rng, (0.12, 0.0, 1.7), (0.1, 0.3, 1.4))
    unit = box_points(rng, (0.17, 0.0, 0.5), (0.2, 0.35, 0.5))
    pipe = pipe_points(rng, (0, 0, 0.1), (0, 0, 2.5), PIPE_D)
    p = np.vstack([panel, unit, pipe])
    runs = section_runs(p, p.mean(axis=0), FRAME)
    assert runs is not None and len(runs) == 2
    (u0, u1), (p0, p1) = sorted(_along(p, runs))
    assert 0.18 <= u0 <= 0.3 and 0.7 <= u1 <= 0.85, (u0, u1)  # the unit, 0.25-0.75 m (5 cm slices)
    assert 0.92 <= p0 <= 1.05 and p1 >= 2.35, (p0, p1)      # the panel from 1.0 m up (and the pipe's top beside it)


def test_a_unit_with_the_pipe_beyond_its_end_is_trimmed_to_its_body():
    """A 0.45 m unit on a pipe that goes on 0.3 m above it (to the panel's bracket): one run, the unit's."""
    rng = np.random.default_rng(4)
    unit = box_points(rng, (0.1, 0.0, 0.5), (0.12, 0.27, 0.45))
    pipe = pipe_points(rng, (0, 0, 0.25), (0, 0, 1.05), PIPE_D)
    p = np.vstack([unit, pipe])
    runs = section_runs(p, p.mean(axis=0), FRAME)
    assert runs is not None and len(runs) == 1
    lo, hi = _along(p, runs)[0]
    assert 0.2 <= lo <= 0.3 and 0.7 <= hi <= 0.85, (lo, hi)


def test_one_body_or_one_hidden_in_a_band_is_not_cut():
    """A panel alone, and a panel whose middle 0.3 m an arm hid (no points there at all), do not narrow."""
    rng = np.random.default_rng(5)
    panel = box_points(rng, (0.0, 0.0, 1.0), (0.1, 0.3, 2.0))
    assert section_runs(panel, panel.mean(axis=0), FRAME) is None
    hidden = panel[np.abs(panel[:, 2] - 1.0) > 0.15]
    assert section_runs(hidden, hidden.mean(axis=0), FRAME) is None


def test_parts_as_wide_and_flush_are_one_body():
    """Two measured parts along one panel, as wide with their faces in the same planes, are one body (a long panel
    whose middle showed only its pipe); a unit standing 5 cm off the panel's planes is another."""
    ax = FRAME

    def part(z, length, width=0.3, x=0.0):
        return D.Found("panel", np.array([x, 0.0, z]), ax, np.array([length, width, 0.1]), 500, 0.9, 2)

    assert D._one_body([part(0.7, 1.4), part(2.0, 0.8)])
    assert not D._one_body([part(0.7, 1.4), part(2.0, 0.5, width=0.35, x=0.05)])
    assert not D._one_body([part(0.7, 1.4), part(2.0, 0.5, width=0.22)])


def test_a_unit_below_its_panel_with_the_pipe_in_its_piece_is_found(monkeypatch):
    """The generated busy tower (layout seed 10, default noise, 2 M points as in scripts/benchmark_appliances.py) cut
    to 1.5 m about the radio unit R09 below its panel on a T-arm: its piece holds the pipe and bracket up to the panel
    (0.73 m for the 0.45 m unit) and is refused whole; cut where its section narrows, the unit is found within 5 cm of
    its centre and 10 % of its size.  Without the cut it is missed."""
    truth, want, crop = busy_tower_item("default", "R09")
    assert want.type == "rru" and "below its panel" in str(want.mount_ref)
    s = item_score(truth, crop, want, "rru")
    assert s["matched"] == 1 and s["centre_m_max"] <= 0.05 and s["size_rel_max"] <= 0.10, s
    assert s["azimuth_deg_max"] <= 2.0 and s["tilt_deg_max"] <= 1.0, s
    with monkeypatch.context() as mp:
        mp.setattr(D, "section_runs", lambda *a: None)
        assert item_score(truth, crop, want, "rru")["matched"] == 0
