"""A radio unit behind its panel in one piece with the pipe it stands on (:func:`.segment.cut_at_step`): the piece is
cut along its length where its section steps from the pipe's to the unit's, and the unit's part is measured as a
unit (``detect._measure`` of a "cut")."""

from __future__ import annotations


import numpy as np

from appliance_points import box_points, busy_tower_item, item_score, pipe_points
from towerskel.core.inventory import detect as D
from towerskel.core.inventory.segment import cut_at_step

PIPE_D = 0.076
UNIT = (0.45, 0.3, 0.15)  # length (along the pipe), width, depth


def _pipe_and_unit(rng, hidden_below: float | None = None, bracket: bool = True):
    """(points, the unit's mask, the pipe's mask): a 1.2 m pipe along z at the origin, the unit behind it (towards
    -x, its front 3 cm off the pipe) at its top; the bracket of a panel in front (towards +x); ``hidden_below``: the
    unit's points below this height left out (the panel and the platform hide them)."""
    zc = 1.2 - 0.05 - UNIT[0] / 2
    xc = -(PIPE_D / 2 + 0.03 + UNIT[2] / 2)
    unit = box_points(rng, (xc, 0.0, zc), (UNIT[2], UNIT[1], UNIT[0]))
    if hidden_below is not None:
        unit = unit[unit[:, 2] >= hidden_below]
    pipe = pipe_points(rng, (0, 0, 0), (0, 0, 1.2), PIPE_D)
    parts = [unit, pipe]
    if bracket:
        parts.append(box_points(rng, (PIPE_D / 2 + 0.04, 0.0, 1.0), (0.08, 0.04, 0.04)))
    p = np.vstack(parts)
    is_unit = np.zeros(len(p), dtype=bool)
    is_unit[:len(unit)] = True
    is_pipe = np.zeros(len(p), dtype=bool)
    is_pipe[len(unit):len(unit) + len(pipe)] = True
    return p, is_unit, is_pipe


def test_the_piece_is_cut_where_the_pipe_meets_the_unit():
    """The unit's part holds nearly all its points, few of the pipe's and none of the bracket in front; its axes run
    along the pipe and from the pipe to the unit.  With the unit's lower half hidden it is still cut off."""
    for hidden in (None, 1.2 - 0.05 - UNIT[0] / 2):
        rng = np.random.default_rng(3)
        p, is_unit, is_pipe = _pipe_and_unit(rng, hidden)
        cut = cut_at_step(p)
        assert cut is not None
        body, axes, rest = cut
        got = np.zeros(len(p), dtype=bool)
        got[body] = True
        assert (got & is_unit).sum() >= 0.85 * is_unit.sum()
        assert (got & is_pipe).sum() <= 0.05 * is_pipe.sum()
        assert not (got & ~is_unit & ~is_pipe).any()  # the panel's bracket stays out
        assert abs(axes[0][2]) >= np.cos(np.radians(3.0))
        assert axes[2] @ np.array([-1.0, 0.0, 0.0]) >= np.cos(np.radians(10.0))
        assert sum(len(r) for r in rest) + len(body) == len(p)


def test_a_pipe_alone_or_with_its_brackets_is_not_cut():
    """No body on the pipe: a bare pipe, a pipe with a panel's bracket, a panel-wide flat strip."""
    rng = np.random.default_rng(5)
    pipe = pipe_points(rng, (0, 0, 0), (0, 0, 1.2), PIPE_D)
    assert cut_at_step(pipe) is None
    bracket = box_points(rng, (PIPE_D / 2 + 0.04, 0.0, 1.0), (0.08, 0.04, 0.04))
    assert cut_at_step(np.vstack([pipe, bracket])) is None
    panel = box_points(rng, (0.0, 0.0, 0.6), (0.1, 0.3, 1.2))  # as wide all along: no step
    assert cut_at_step(panel) is None


def test_a_unit_behind_its_panel_on_the_pole_is_found(monkeypatch):
    """The generated busy tower (layout seed 10, default noise, 2 M points as in scripts/benchmark_appliances.py), the
    cloud cut to 1.5 m about the radio unit R02 behind its 1.4 m panel on an arm of the pole: found within 5 cm of its
    centre and 10 % of its size; without the cut the piece's box keeps the pipe and the unit is missed."""
    truth, want, crop = busy_tower_item("default", "R02")
    assert want.type == "rru" and "behind its panel" in str(want.mount_ref)

    def found():
        return item_score(truth, crop, want, "rru")

    s = found()
    assert s["matched"] == 1 and s["centre_m_max"] <= 0.05 and s["size_rel_max"] <= 0.10, s
    with monkeypatch.context() as mp:
        mp.setattr(D, "cut_at_step", lambda p: None)
        assert found()["matched"] == 0
